"""Time the worst input of each hardening family, as JSON.

Each case builds one hostile or careless input in a temporary directory
(a certificate, a controller, a spec, a FIFO), runs one ``certify``
command on it in a fresh process, and records the exit code, the wall
time and the process's peak resident memory. A case that
runs past ``--timeout`` seconds is killed and reported as timed out.

The peak is the child's own VmHWM at exit (``/proc/self/status``); the
rusage of a killed child, the fallback, also counts the memory of the
process that forked it. The goal for every case is an exit code of 0, 1 or 2 (never a traceback,
which exits 3), in under 2 s and 500 MB. Run::

    python benchmarks/bench_hostile.py [--timeout 60] [--only 1,3] [--big-mb 100]

The baseline in the same run is ``certify check`` of the good case-study
certificate, so the figures can be read against an ordinary check.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "road_traffic" / "network.toml"
SCOTS = ROOT / "tests" / "data" / "controllers" / "traffic_g1_odd_eta0.1.scs"
GOAL_S, GOAL_MB = 2.0, 500.0


def run(argv, timeout, stdin=subprocess.DEVNULL):
    """Run a command; return exit code, seconds, peak MB, timed out, stderr tail."""
    start = time.perf_counter()
    peak_file = tempfile.NamedTemporaryFile(delete=False)
    peak_file.close()
    argv = [peak_file.name if a == "PEAK" else a for a in argv]
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(argv, stdin=stdin, stdout=subprocess.DEVNULL, stderr=err,
                                cwd=ROOT, start_new_session=True)
        timed_out = False
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - start > timeout:
                os.killpg(proc.pid, signal.SIGKILL)
                pid, status, usage = os.wait4(proc.pid, 0)
                timed_out = True
                break
            time.sleep(0.005)
        seconds = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        tail = err.read()[-300:].decode("utf-8", "replace").strip().splitlines()
    peak_kb = usage.ru_maxrss          # an upper bound, if the child could not say
    with open(peak_file.name) as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                peak_kb = int(line.split()[1])
    os.unlink(peak_file.name)
    return {"exit": None if timed_out else proc.returncode, "seconds": round(seconds, 3),
            "peak_mb": round(peak_kb / 1024, 1), "timed_out": timed_out,
            "stderr": tail[-1][:200] if tail else ""}


# The child reports its own peak (VmHWM, from /proc) when it exits: the
# rusage of a child also counts the memory of the process that forked it.
_WRAP = ("import atexit, sys\n"
         "out = sys.argv.pop(1)\n"
         "def peak():\n"
         "    with open('/proc/self/status') as st, open(out, 'w') as fh:\n"
         "        fh.write(st.read())\n"
         "atexit.register(peak)\n"
         "sys.argv[0] = 'certify'\n"
         "from certify.cli import main\n"
         "sys.exit(main())\n")


def _plain(*args):
    """Return the argv of a setup command, not measured."""
    return [sys.executable, "-m", "certify", *map(str, args)]


def certify(*args):
    """Return the argv of one measured certify command."""
    return [sys.executable, "-c", _WRAP, "PEAK", *map(str, args)]


class Workspace:
    """A temporary directory with keys and a good certificate."""

    def __init__(self, path, timeout):
        self.dir = Path(path)
        self.timeout = timeout
        subprocess.run(_plain("keygen", self.dir / "keys"), check=True, cwd=ROOT,
                       capture_output=True)
        self.key, self.pub = self.dir / "keys" / "certify.key", self.dir / "keys" / "certify.pub"
        self.cert = self.dir / "good.cert"
        subprocess.run(_plain("design", SPEC, "--precision", "4/5", "--eta-x", "1/10",
                               "--key", self.key, "-o", self.cert), check=True, cwd=ROOT,
                       capture_output=True)
        self.ctrl = self.dir / "G1.odd.json"
        subprocess.run(_plain("synthesize", SPEC, "--cert", self.cert, "--cell", "G1:3",
                               "-o", self.ctrl), check=True, cwd=ROOT, capture_output=True)

    def file(self, name, data):
        """Write a file here and return its path."""
        path = self.dir / name
        path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))
        return path

    def stream(self, name, head, row, megabytes, tail):
        """Write head, rows ``row.format(i=i % 101)`` up to a size, and tail.

        Written in chunks, so that this process stays small and the
        child's peak memory is its own.
        """
        path = self.dir / name
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(head)
            size, i = len(head), 0
            step = max(1, 1_000_000 // len(row))     # about 1 MB a chunk
            while size < megabytes * 1_000_000:
                chunk = "".join(row.format(i=k % 101) for k in range(i, i + step))
                fh.write(chunk)
                size, i = size + len(chunk), i + step
            fh.write(tail)
        return path

    def payload(self):
        """Return the good certificate's payload."""
        env = json.loads(self.cert.read_bytes())
        return json.loads(base64.b64decode(env["payload"]))

    def signed(self, name, payload):
        """Sign a (possibly hostile) payload with the workspace key."""
        sys.path.insert(0, str(ROOT))
        from certify.check.envelope import canonical_json, sha256_hex
        from certify.signing import sign_with
        # The network hash is recomputed, so that only the edited content is wrong.
        payload["network_sha256"] = sha256_hex(canonical_json(payload["network"]))
        return self.file(name, sign_with(payload, self.key))

    def spec(self, name, edit):
        """Write an edited copy of the case-study spec."""
        return self.file(name, edit(SPEC.read_text(encoding="utf-8")))


def _class(name, inputs, dynamics, extra=""):
    ins = ", ".join(f'"{u}"' for u in inputs)
    inset = ", ".join(f"{u} = {{ set = [0, 1] }}" for u in inputs)
    rho_u = extra or "5*r"
    return f'''
[classes.{name}]
states = ["x"]
inputs = [{ins}]
internal = []
outputs = ["y"]
dynamics = {{ x = "{dynamics}" }}
output_map = {{ y = "x" }}
state_set = {{ x = [0, 50] }}
input_set = {{ {inset} }}
safe_set = {{ x = [5, 15] }}
lyapunov = "inf_norm"
gains = {{ psi_lower = "r", psi_upper = "r", kappa = "1/2*r", rho_w = "r", rho_u = "{rho_u}", gamma_hat = "r", ell = "r" }}

[nodes.{name}_node]
class = "{name}"
neighbours = []
safe_set = {{ x = [5, 15] }}
'''


def cases(ws, big):
    """Yield (family, case, argv or callable) for every hostile input."""
    pub, cert = ws.pub, ws.cert
    # 1. quadratic work before the signature check
    quotes = ws.file("quotes.cert", '{"payloadType": "' + '\\"' * 100_000)
    for cmd in (("check", quotes, "--pub", pub), ("show", quotes),
                ("check-controller", quotes, ws.ctrl, "--pub", pub)):
        yield 1, f"200 KB of escaped quotes: certify {cmd[0]}", certify(*cmd)
    limit = 4 << 20     # the certificate limit of docs/limits.md
    escapes = ws.file("escapes.cert", b'{"payloadType":"' + b'\\"' * (limit // 2 - 16))
    yield 1, "4 MiB (the limit) of escaped quotes: certify check", certify(
        "check", escapes, "--pub", pub)
    yield 1, "4 MiB (the limit) of bare quotes: certify check", certify(
        "check", ws.file("bare.cert", b'"' * limit), "--pub", pub)
    # 2. algebra without a cost guard
    inputs = ["u"] + [f"u{k}" for k in range(1, 12)]
    blowup = "(1/2)*x + 0*(x + " + " + ".join(inputs[1:]) + ")^16 + 5*u"
    spec = ws.file("blowup.toml", _class("big", inputs, blowup, extra="5*r"))
    yield 2, "0*(x + u1 + ... + u11)^16: certify design", certify(
        "design", spec, "--precision", "4/5")
    p = ws.payload()
    p["network"]["classes"]["odd"]["dynamics"]["x"] = \
        "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + 0*(x + w1 + w2 + u)^16"
    yield 2, "0*(x + w1 + w2 + u)^16 signed: certify check-controller", certify(
        "check-controller", ws.signed("blowup.cert", p), ws.ctrl, "--pub", pub)
    huge = ws.spec("huge_gain.toml", lambda t: t.replace(
        'gamma_hat = "r"', 'gamma_hat = "(10^199)^16*(10^199)^6*r/(10^199)^16/(10^199)^6"', 1))
    yield 2, "a gain constant of over 4,300 digits: certify design", certify(
        "design", huge, "--precision", "4/5")
    # 3. work proportional to what the certificate makes relevant; streamed reads
    claim = json.loads(ws.ctrl.read_text())
    claim["grid"]["count"] = [10_000_000]
    claim["winning"] = [[0, 9_999_999, [0]]]
    yield 3, "a 260-byte controller claiming 10^7 cells", certify(
        "check-controller", cert, ws.file("claim.json", json.dumps(claim)), "--pub", pub)
    yield 3, f"a {big} MB controller JSON", certify(
        "check-controller", cert, ws.stream("big.json", '{"winning":[', "[{i},{i},[0]],",
                                            big, "[0,0,[0]]]}"), "--pub", pub)
    head = SCOTS.read_text().split("#BEGIN:101 2")[0] + "#BEGIN:101 2\n"
    yield 3, f"a {big} MB SCOTS file", certify(
        "check-controller", cert, "--cell", "G1:3",
        ws.stream("big.scs", head, "{i} 0\n", big, "#END\n"), "--pub", pub)
    yield 3, "a controller JSON at its limit (8 MiB)", certify(
        "check-controller", cert, ws.stream("limit.json", '{"winning":[', "[{i},{i},[0]],",
                                            8.3, "[0,0,[0]]]}"), "--pub", pub)
    text = SCOTS.read_text()
    yield 3, "a SCOTS file of 256 MiB, mostly blank lines (the limit)", certify(
        "check-controller", cert, "--cell", "G1:3",
        ws.stream("blank.scs", text[:text.rindex("#END")], "\n" * 1000, 268.4,
                  text[text.rindex("#END"):]), "--pub", pub)
    yield 3, "certify design /dev/zero", certify("design", "/dev/zero", "--precision", "4/5")
    fifo = ws.dir / "fifo.cert"
    os.mkfifo(fifo)
    yield 3, "a FIFO as the certificate", certify("check", fifo, "--pub", pub)
    # 4. one table of limits for both sides
    far = ws.spec("far_cell.toml", lambda t: t.replace(
        'exceptions = { 2 = { class = "single", offsets = [-1] } }',
        'exceptions = { 2 = { class = "single", offsets = [-1] }, 9999999 = { class = "odd", '
        'offsets = [1, 2] } }', 1))
    yield 4, "an exceptional cell 9,999,999: certify design", certify(
        "design", far, "--precision", "4/5")
    yield 4, "--precision 1e999: certify design", certify(
        "design", SPEC, "--precision", "1e999")
    digits = ws.spec("digits.toml", lambda t: t.replace(
        "state_set = { x = [0, 50] }", "state_set = { x = [0, " + "9" * 5000 + "] }", 1))
    yield 4, "a 5,000-digit TOML integer: certify design", certify(
        "design", digits, "--precision", "4/5")
    # 5. unverified is not valid
    p = ws.payload()
    p["network"]["classes"]["odd"]["dynamics"]["x"] = "17/30*x + 3/20*w1 + 3/20*w2 + 5*u + x/0"
    yield 5, "dynamics x/0, signed: certify check", certify(
        "check", ws.signed("div0.cert", p), "--pub", pub)
    p = ws.payload()
    p["network"]["classes"]["odd"]["dynamics"]["x"] = "9/10*x + 3/20*w1 + 3/20*w2 + 5*u + 0*x*x"
    yield 5, "a false kappa hidden by + 0*x*x, signed: certify check", certify(
        "check", ws.signed("zero_xx.cert", p), "--pub", pub)
    p = ws.payload()
    for c in p["network"]["classes"].values():
        c["lyapunov"] = "abs(x - x')"
        c["gains"]["kappa"] = "1/10*r"
    yield 5, "false gains with V = abs(x - x'), signed: certify check", certify(
        "check", ws.signed("abs_v.cert", p), "--pub", pub)
    # 6. quotient names cannot collide
    collide = ws.spec("collide.toml", lambda t: t.replace("[classes.single]", "[classes.cell2]")
                      .replace('class = "single"', 'class = "cell2"'))
    yield 6, "a class named cell2: certify design", certify(
        "design", collide, "--precision", "4/5")
    # 7. ASCII digits only
    yield 7, "--precision with a Bengali digit", certify(
        "design", SPEC, "--precision", "\u09ea/5")
    # 8. SCOTS grids judged as written
    off = SCOTS.read_text().replace("#VECTOR:LOWER_LEFT\n#BEGIN:1\n5\n",
                                    "#VECTOR:LOWER_LEFT\n#BEGIN:1\n5.00000004\n")
    assert off != SCOTS.read_text()
    yield 8, "a SCOTS LOWER_LEFT 4e-8 off the grid", certify(
        "check-controller", cert, "--cell", "G1:3", ws.file("off.scs", off), "--pub", pub)
    # 9. errors name the right file and exit with the right code
    yield 9, "a private key given as --pub", certify("check", cert, "--pub", ws.key)
    yield 9, "--cell G1:0", certify("check-controller", cert, "--cell", "G1:0", SCOTS,
                                    "--pub", pub)
    yield 9, "--precision abc", certify("design", SPEC, "--precision", "abc")
    yield 9, "-o naming a directory", certify("design", SPEC, "--precision", "4/5",
                                              "--key", ws.key, "-o", ws.dir)


def main(argv=None):
    """Run every case and print the figures as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds per case")
    parser.add_argument("--only", help="comma-separated family numbers")
    parser.add_argument("--big-mb", type=int, default=100, help="size of the big files")
    args = parser.parse_args(argv)
    only = {int(f) for f in args.only.split(",")} if args.only else None
    with tempfile.TemporaryDirectory() as tmp:
        ws = Workspace(tmp, args.timeout)
        baseline = run(certify("check", ws.cert, "--pub", ws.pub), args.timeout)
        out = []
        for family, case, argv_ in cases(ws, args.big_mb):
            if only and family not in only:
                continue
            result = run(argv_, args.timeout)
            result.update(family=family, case=case,
                          goal_met=(result["exit"] in (0, 1, 2) and result["seconds"] < GOAL_S
                                    and result["peak_mb"] < GOAL_MB))
            out.append(result)
            print(f"family {family}: {case}: exit {result['exit']}, {result['seconds']} s, "
                  f"{result['peak_mb']} MB", file=sys.stderr)
    families = {}
    for r in out:
        f = families.setdefault(str(r["family"]), {"cases": 0, "worst_seconds": 0,
                                                   "worst_peak_mb": 0, "goal_met": True})
        f["cases"] += 1
        f["worst_seconds"] = max(f["worst_seconds"], r["seconds"])
        f["worst_peak_mb"] = max(f["worst_peak_mb"], r["peak_mb"])
        f["goal_met"] &= r["goal_met"]
    print(json.dumps({"goal": {"seconds": GOAL_S, "peak_mb": GOAL_MB},
                      "baseline_check": baseline, "families": families, "cases": out},
                     indent=1))


if __name__ == "__main__":
    main()
