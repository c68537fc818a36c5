// A small driver that runs SCOTS v0.2 on a discrete-time affine map with a
// bounded disturbance, for benchmarks/bench_synthesis.py.
//
//   x+ = A x + B u + c + w,   |w - wc| <= wr (componentwise),
//
// abstracted with SCOTS's growth bound r+ = |A| r + wr, then SCOTS's safety
// game on the cells that lie wholly inside a safe box. The problem is read
// from stdin as whitespace-separated numbers (see read_problem); the driver
// prints one JSON object (timings, transitions, peak RSS, grid) on stdout
// and writes the winning set, one "cell input input ..." line per winning
// cell, to the file named on the command line.
//
// Build: g++ -O3 -std=c++11 -I $SCOTS_DIR/src -I $SCOTS_DIR/utils driver.cc
#include <limits>   // SCOTS v0.2 uses std::numeric_limits without including it
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <sys/resource.h>
#include <vector>

#include "UniformGrid.hh"
#include "TransitionFunction.hh"
#include "Abstraction.hh"
#include "GameSolver.hh"
#include "WinningDomain.hh"

struct Problem {
  int dim = 0, m = 0, repeat = 1;
  std::vector<double> A, B, c, wc, wr, lb, ub, eta, slo, shi, ulb, uub, ueta;
};

static std::vector<double> numbers(std::istream& in, int n) {
  std::vector<double> v(n);
  for (int i = 0; i < n; i++) in >> v[i];
  return v;
}

// dim m, A (dim x dim, row-major), B (dim x m), c, wc, wr, lb, ub, eta,
// slo, shi (each dim), ulb, uub, ueta (each m), repeat.
static Problem read_problem(std::istream& in) {
  Problem p;
  in >> p.dim >> p.m;
  p.A = numbers(in, p.dim * p.dim);
  p.B = numbers(in, p.dim * p.m);
  p.c = numbers(in, p.dim);
  p.wc = numbers(in, p.dim);
  p.wr = numbers(in, p.dim);
  p.lb = numbers(in, p.dim);
  p.ub = numbers(in, p.dim);
  p.eta = numbers(in, p.dim);
  p.slo = numbers(in, p.dim);
  p.shi = numbers(in, p.dim);
  p.ulb = numbers(in, p.m);
  p.uub = numbers(in, p.m);
  p.ueta = numbers(in, p.m);
  in >> p.repeat;
  if (!in) throw std::runtime_error("driver: malformed problem on stdin");
  return p;
}

// Peak resident set of this process image, in kB: VmHWM starts afresh at exec,
// unlike ru_maxrss, which keeps the high-water mark of the forking parent.
static long peak_rss_kb() {
  std::ifstream status("/proc/self/status");
  std::string key;
  long value;
  while (status >> key) {
    if (key == "VmHWM:" && status >> value) return value;
  }
  struct rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

static double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

template <int D, int M>
static int run(const Problem& p, const char* out_path) {
  typedef std::array<double, D> state_type;
  typedef std::array<double, M> input_type;
  state_type lb, ub, eta;
  input_type ulb, uub, ueta;
  for (int k = 0; k < D; k++) { lb[k] = p.lb[k]; ub[k] = p.ub[k]; eta[k] = p.eta[k]; }
  for (int k = 0; k < M; k++) { ulb[k] = p.ulb[k]; uub[k] = p.uub[k]; ueta[k] = p.ueta[k]; }
  scots::UniformGrid ss(D, lb, ub, eta);
  scots::UniformGrid is(M, ulb, uub, ueta);

  auto post = [&p](state_type& x, const input_type& u) {
    state_type y;
    for (int a = 0; a < D; a++) {
      double s = p.c[a] + p.wc[a];
      for (int b = 0; b < D; b++) s += p.A[a * D + b] * x[b];
      for (int b = 0; b < M; b++) s += p.B[a * M + b] * u[b];
      y[a] = s;
    }
    x = y;
  };
  auto radius = [&p](state_type& r, const state_type&, const input_type&) {
    state_type y;
    for (int a = 0; a < D; a++) {
      double s = p.wr[a];
      for (int b = 0; b < D; b++) s += std::fabs(p.A[a * D + b]) * r[b];
      y[a] = s;
    }
    r = y;
  };
  // Safe: the whole cell (centre +- eta/2) inside [slo, shi]; a cell sticks out
  // by a multiple of eta/2, so the small slack only absorbs rounding.
  auto safe = [&ss, &p](const scots::abs_type& i) {
    state_type x;
    ss.itox(i, x);
    for (int k = 0; k < D; k++) {
      double h = p.eta[k] / 2, tol = p.eta[k] * 1e-6;
      if (x[k] - h < p.slo[k] - tol || x[k] + h > p.shi[k] + tol) return false;
    }
    return true;
  };

  double best_abs = 1e300, best_syn = 1e300;
  unsigned long long transitions = 0;
  std::vector<std::vector<scots::abs_type>> rows;
  std::vector<scots::abs_type> cells;
  for (int rep = 0; rep < p.repeat; rep++) {
    scots::Abstraction<state_type, input_type> abs(ss, is);
    abs.verbose_off();
    scots::TransitionFunction tf;
    auto t0 = std::chrono::steady_clock::now();
    abs.compute_gb(tf, post, radius);
    double t_abs = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    scots::WinningDomain win = scots::solve_invariance_game(tf, safe);
    double t_syn = seconds_since(t0);
    if (t_abs < best_abs) best_abs = t_abs;
    if (t_syn < best_syn) best_syn = t_syn;
    transitions = tf.get_no_transitions();
    if (rep == p.repeat - 1) {
      cells = win.get_winning_domain();
      for (auto i : cells) rows.push_back(win.get_inputs(i));
    }
  }
  std::ofstream out(out_path);
  for (size_t n = 0; n < cells.size(); n++) {
    out << cells[n];
    for (auto j : rows[n]) out << ' ' << j;
    out << '\n';
  }
  out.close();
  std::printf("{\"abstraction_s\": %.9g, \"synthesis_s\": %.9g, \"transitions\": %llu, "
              "\"peak_rss_kb\": %ld, \"cells\": %llu, \"inputs\": %llu, \"winning\": %llu, "
              "\"first\": [", best_abs, best_syn, transitions, peak_rss_kb(),
              (unsigned long long)ss.size(), (unsigned long long)is.size(),
              (unsigned long long)cells.size());
  for (int k = 0; k < D; k++) std::printf("%s%.17g", k ? ", " : "", ss.get_lower_left()[k]);
  std::printf("], \"count\": [");
  for (int k = 0; k < D; k++) std::printf("%s%llu", k ? ", " : "",
                                          (unsigned long long)ss.get_no_gp_per_dim()[k]);
  std::printf("]}\n");
  return 0;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: driver WINNING_FILE < problem\n";
    return 2;
  }
  try {
    Problem p = read_problem(std::cin);
    if (p.m == 1 && p.dim == 1) return run<1, 1>(p, argv[1]);
    if (p.m == 1 && p.dim == 2) return run<2, 1>(p, argv[1]);
    if (p.m == 1 && p.dim == 3) return run<3, 1>(p, argv[1]);
    if (p.m == 2 && p.dim == 3) return run<3, 2>(p, argv[1]);
    std::cerr << "driver: dimensions (" << p.dim << ", " << p.m << ") not built in\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }
}
