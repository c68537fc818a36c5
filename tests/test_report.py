"""certify report (HTML, LaTeX), check-controller DIR and trajectories."""

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import pytest

from certify.cli import main
from certify.report import SECTIONS
from tests.helpers import fields, run_error

ROOT = Path(__file__).parent.parent
CASE = ROOT / "examples" / "road_traffic" / "network.toml"
DATA = ROOT / "tests" / "data" / "certificates"
CERT, PUB = DATA / "good.cert", DATA / "signer.pub"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    assert main(["synthesize", str(CASE), "--cert", str(CERT), "--out", str(d / "ctrl")]) == 0
    assert main(["simulate", str(CASE), "--cert", str(CERT), "--controllers", str(d / "ctrl"),
                 "--cells", "6", "--steps", "20", "--seed", "2", "--json",
                 "--trajectories", str(d / "traj.json")]) == 0
    assert main(["report", str(CERT), "--pub", str(PUB), "--controllers", str(d / "ctrl"),
                 "--simulation", str(d / "traj.json"), "-o", str(d / "report.html")]) == 0
    return d


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.sections, self.images, self.svgs, self.scripts, self.text = {}, [], 0, 0, []
        self.current = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.current = a["id"]
            self.sections[self.current] = []
        elif tag == "img":
            self.images.append((self.current, a.get("src", "")))
        elif tag == "svg":
            self.svgs += 1
        elif tag == "script":
            self.scripts += 1
        for k in ("src", "href", "xlink:href"):   # nothing fetched from the network
            assert not (a.get(k) or "").startswith(("http:", "https:", "//")), a[k]

    def handle_data(self, data):
        if self.current:
            self.sections[self.current].append(data)


def _parse(path):
    page = _Page()
    page.feed(path.read_text())
    return page, {k: " ".join(v) for k, v in page.sections.items()}


def test_the_report_has_every_section_and_image(run):
    page, text = _parse(run / "report.html")
    assert list(page.sections) == list(SECTIONS)
    assert page.scripts == 0 and page.svgs >= 1
    assert "VALID" in text["verdict"] and "INVALID" not in text["verdict"]
    sha = json.loads((run / "ctrl" / "G1.odd.json").read_text())["payload_sha256"]
    assert sha in text["verdict"]
    # 16 winning-domain (one per quotient node) figures and the simulation, all inline PNG.
    where = [s for s, src in page.images if src.startswith("data:image/png;base64,")]
    assert where.count("controllers") == 16 and where.count("simulation") == 1
    assert len(where) == len(page.images)
    assert "9/13" in text["graph"] and "9/13" in text["parameters"]
    assert "1/150" in text["obligations"]          # (19): 8/75 - 1/10 at eta_x = 1/10
    assert text["controllers"].count("SAFE") == 16
    assert " ".join(text["simulation"].split()).startswith("Simulation 24 cells, 20 steps, seed 2: 0 safety")


def test_the_simulate_trajectory_file(run):
    doc = json.loads((run / "traj.json").read_text())
    assert doc["format"] == "certify-trajectories/1" and doc["steps"] == 20
    assert len(doc["cells"]) == 24 and len(doc["states"]) == 21 and len(doc["inputs"]) == 20
    assert doc["cells"][0] == {"label": "G1:1", "node": "G1:1", "subnet": "G1",
                               "states": ["x"], "inputs": ["u"], "safe_set": [[5.0, 15.0]]}
    assert doc["violations"] == [] and all(len(s) == 24 for s in doc["states"])


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed: the screenshot "
                    "test is skipped (the HTML is still parsed by the other tests)")
def test_chromium_renders_a_non_blank_page(run, tmp_path):
    shot = tmp_path / "shot.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                        "--disable-quic", "--no-first-run", "--disable-background-networking",
                        "--disable-component-update", "--disable-sync",
                        f"--user-data-dir={profile}", "--window-size=1200,3000",
                        f"--screenshot={shot}", (run / "report.html").as_uri()],
                       capture_output=True, timeout=120, cwd=tmp_path)
    assert shot.exists()
    import matplotlib.image
    img = matplotlib.image.imread(shot)
    assert img.shape[0] > 1000
    # Not blank: many pixels far from white, and many distinct colours.
    dark = (img[..., :3].mean(axis=2) < 0.6).mean()
    colours = len({tuple(p) for p in (img[::7, ::7, :3] * 255).astype(int).reshape(-1, 3)})
    assert dark > 0.005 and colours > 50, (dark, colours)


def test_an_invalid_certificate_still_gets_a_report(tmp_path, capsys):
    out = tmp_path / "bad.html"
    assert main(["report", str(DATA / "lambda_too_small.cert"), "--pub", str(DATA / "liar.pub"),
                 "-o", str(out)]) == 1
    page, text = _parse(out)
    assert "INVALID" in text["verdict"] and "small_gain" in text["verdict"]
    assert list(page.sections) == list(SECTIONS)
    out2 = tmp_path / "tampered.html"
    assert main(["report", str(DATA / "tampered.cert"), "--pub", str(PUB), "-o", str(out2)]) == 1
    _, text = _parse(out2)
    assert "signature does not verify" in text["verdict"]
    assert "Not shown" in text["parameters"]


def test_unreadable_input_exits_2(tmp_path):
    assert main(["report", str(DATA / "not_json.cert"), "--pub", str(PUB),
                 "-o", str(tmp_path / "r.html")]) == 2
    bad = tmp_path / "t.json"
    bad.write_text('{"format": "nope"}')
    code, _, _, shown = run_error("report", str(CERT), "--pub", str(PUB), "--simulation",
                                  str(bad), "-o", str(tmp_path / "r.html"))
    assert code == 2 and fields(shown, "file", "key", "value") == {
        "kind": "FormatError", "file": str(bad), "key": "format", "value": "'nope'"}


def test_tex_has_the_parameter_table_and_obligations(tmp_path):
    out = tmp_path / "r.tex"
    assert main(["report", str(CERT), "--pub", str(PUB), "--format", "tex", "-o", str(out)]) == 0
    tex = out.read_text()
    assert tex.count(r"\begin{tabular}") == 3 == tex.count(r"\end{tabular}")
    assert r"G1.odd & $4/5$ & $4/5$ & $1/10$ & $0$ &  \\" in tex
    assert r"(19) & quantization & G1.even & 16 & $1/150$ \\" in tex, [ln for ln in tex.splitlines() if "quantization" in ln]
    assert r"\varepsilon = 4/5" in tex


def test_check_controller_on_a_directory(run, tmp_path, capsys):
    capsys.readouterr()
    assert main(["check-controller", str(CERT), str(run / "ctrl"), "--pub", str(PUB)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 17 and out[-1].startswith("16 of 16 controllers SAFE")
    bad = tmp_path / "ctrl"
    shutil.copytree(run / "ctrl", bad)
    data = json.loads((bad / "G3.odd.json").read_text())
    data["winning"] = [[0, 150, [0, 1]]]
    (bad / "G3.odd.json").write_text(json.dumps(data))
    # The store's manifest no longer matches the file: refused before any check.
    code, out, _, shown = run_error("check-controller", str(CERT), str(bad), "--pub", str(PUB),
                                    "--json")
    assert code == 2 and json.loads(out)["error"] == str(shown)
    assert (shown.file, shown.key) == (str(bad / "G3.odd.json"), "nodes.G3.odd.sha256")   # node
    manifest = json.loads((bad / "manifest.json").read_text())
    digest = hashlib.sha256((bad / "G3.odd.json").read_bytes()).hexdigest()
    manifest["files"]["G3.odd.json"]["sha256"] = digest
    for entry in manifest["nodes"].values():
        if entry["file"] == "G3.odd.json":
            entry["sha256"] = digest
    (bad / "manifest.json").write_text(json.dumps(manifest))
    assert main(["check-controller", str(CERT), str(bad), "--pub", str(PUB), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    # G4.odd shares G3.odd's file in the store, and the kernel checks it for both.
    assert doc["unsafe"] == 2 and [r["node"] for r in doc["controllers"] if not r["safe"]] == [
        "G3.odd", "G4.odd"]
    # Single files still go through the kernel's own command.
    assert main(["check-controller", str(CERT), str(run / "ctrl" / "G1.odd.json"),
                 "--pub", str(PUB)]) == 0
    assert capsys.readouterr().out.startswith("SAFE: 99 winning cells")


def test_no_progress_bar_when_piped(run, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([str(Path(os.sys.executable)), "-m", "certify", "check-controller",
                           str(CERT), str(run / "ctrl"), "--pub", str(PUB)],
                          capture_output=True, text=True, env=env)
    assert proc.returncode == 0 and proc.stderr == ""


def _large(n):
    """A synthetic ring quotient of n nodes with a verdict from the kernel."""
    from certify.check.network import Edge, Node, Quotient
    from certify.check.obligations import discharge
    from certify.check.verify import Verdict
    from certify.spec import load_spec

    cls = load_spec(CASE).quotient().nodes["G1:2"].cls   # one internal input: a ring
    names = [f"n{k:06d}" for k in range(n)]
    nodes = {m: Node(m, cls, cls.safe_set) for m in names}
    # One ring, so one SCC: the kernel reads small_gain entries pairwise (see the report).
    edges = tuple(Edge(names[k], names[k - 1], 0) for k in range(n))
    q = Quotient(nodes, edges)
    # Node k's eta_x shrinks with k % 97, so the tightest nodes are those with k % 97 == 0.
    classes = {m: {"varpi": "4/5", "vartheta": "4/5", "eta_x": f"1/{10 + (k % 97)}",
                   "eta_x_max": "8/75", "eta_u": "0",
                   "phi": {names[k - 1]: "0"}} for k, m in enumerate(names)}
    payload = {"precision": "4/5", "epsilon": "4/5", "parameters": classes,
               "small_gain": [{"scc": names, "lambda": "9/13", "sigma": dict.fromkeys(names, "1")}]}
    obs = discharge(payload, q)
    return q, Verdict(all(o.holds is not False for o in obs), obs, payload, "ab" * 32, ())


def test_a_report_of_1e5_nodes_summarizes_under_10_mb(tmp_path):
    from certify.report import TIGHTEST, ReportInput, render_html, render_tex

    q, verdict = _large(100_000)
    assert verdict.valid and sum(verdict.counts.values()) > 300_000
    inp = ReportInput("synthetic.cert", verdict, "cd" * 32, q, version="test")
    text = render_html(inp)
    assert len(text.encode()) < 10 << 20
    path = tmp_path / "big.html"
    path.write_text(text)
    page, sections = _parse(path)
    assert list(page.sections) == list(SECTIONS)
    assert "100000 nodes" in sections["graph"] and "too large to draw" in sections["graph"]
    assert f"The {TIGHTEST} nodes with the smallest slack" in sections["parameters"]
    rows = [line for line in text.split("<tr>") if line.startswith("<td>n0")]
    tight = [r[4:11] for r in rows][:TIGHTEST]
    assert tight[:3] == ["n000000", "n000097", "n000194"]   # slack 8/75 - 1/10, smallest first
    tex = render_tex(inp)
    assert tex.count(r"\\") < 3 * TIGHTEST + 40 and "n000097" in tex


def test_the_optimality_section_states_the_optimum_and_the_gap(tmp_path, capsys):
    # At η^x = 1/10, (19) with ϑ = ϖ reads 1/10 <= (13/30 - 9/30)·ϖ, so the
    # smallest class-uniform precision is ϖ = 3/4, which Algorithm 1 also reaches.
    assert main(["keygen", str(tmp_path / "keys")]) == 0
    cert = tmp_path / "opt.cert"
    assert main(["design", str(CASE), "--optimize", "precision", "--eta-x", "1/10",
                 "--key", str(tmp_path / "keys" / "certify.key"), "-o", str(cert)]) == 0
    out = tmp_path / "opt.html"
    assert main(["report", str(cert), "--pub", str(tmp_path / "keys" / "certify.pub"),
                 "-o", str(out)]) == 0
    capsys.readouterr()
    page, text = _parse(out)
    assert list(page.sections) == list(SECTIONS)
    section = " ".join(text["optimality"].split())
    assert "no class-uniform design has ϖ < 3/4" in section
    assert "Algorithm 1 gives 3/4" in section and "the optimum is 3/4" in section
    assert "optimality:bound True" in section and "optimality:dual True" in section
    # The plain report of an Algorithm 1 certificate has no such claim.
    plain = tmp_path / "plain.html"
    assert main(["report", str(CERT), "--pub", str(PUB), "-o", str(plain)]) == 0
    assert "no optimality claim" in " ".join(_parse(plain)[1]["optimality"].split())
