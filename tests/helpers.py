"""Shared test helpers: paths, the certificate builder and its keys.

Every test module takes these from here rather than loading
``tests/data/certificates/build.py`` itself, so that the builder of
signed certificates and the fixed test keys are defined once.
"""

import importlib.util
import io
import json
import os
import subprocess
import sys
from contextlib import contextmanager, redirect_stderr, redirect_stdout
from functools import lru_cache
from pathlib import Path

import pytest

from certify.check.controller import read_controller
from certify.check.errors import CertifyError, FormatError
from certify.check import envelope
from certify.cli import main

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
CERTS = DATA / "certificates"
CONTROLLERS = DATA / "controllers"
GOOD_CERT = CERTS / "good.cert"
SCOTS = CONTROLLERS / "traffic_g1_odd_eta0.1.scs"


def _load_builder():
    """Load the certificate builder as module ``certbuild``, once."""
    spec = importlib.util.spec_from_file_location("certbuild", CERTS / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


build = _load_builder()
SIGNER_PUB = build.public_pem("signer")


@lru_cache(maxsize=None)
def example_verdict(example, *args):
    """Design ``examples/EXAMPLE/network.toml`` by the API, sign it, check it."""
    from certify import api
    from certify.check import verify
    from certify.spec import load_spec
    payload = api.design(load_spec(ROOT / "examples" / example / "network.toml"), *args).payload()
    return verify.check_certificate(build.sign(payload), SIGNER_PUB)


def signed(edit):
    """Sign the case-study payload after `edit` changed its network."""
    p = build.case_study_payload()
    edit(p["network"])
    p["network_sha256"] = build.network_sha256(p["network"])
    return build.sign(p)


def refusal(data, **kwargs):
    """Return the FormatError that ``envelope.read_json`` raises."""
    with pytest.raises(FormatError) as info:
        envelope.read_json(data, **kwargs)
    return info.value


SCOTS_TEXT = SCOTS.read_text()


@contextmanager
def _debug():
    """Let a bug raise (CERTIFY_DEBUG) instead of exiting 3."""
    old = os.environ.get("CERTIFY_DEBUG")
    os.environ["CERTIFY_DEBUG"] = "1"
    try:
        yield
    finally:
        if old is None:
            del os.environ["CERTIFY_DEBUG"]
        else:
            os.environ["CERTIFY_DEBUG"] = old


def run(*argv, seconds=60):
    """Run ``certify ARGV`` in-process: (exit code, stdout, stderr), never a traceback."""
    from tests.test_fuzz_spec import no_hang
    out, err = io.StringIO(), io.StringIO()
    with _debug(), no_hang(seconds), redirect_stdout(out), redirect_stderr(err):
        code = main([str(a) for a in argv])
    assert code in (0, 1, 2), (code, err.getvalue()[-400:])
    assert "Traceback" not in out.getvalue() + err.getvalue()
    return code, out.getvalue(), err.getvalue()


def _good_json():
    """The SCOTS controller for G1.odd in certify's JSON format."""
    from certify.synthesis.controller_file import certify_text
    from certify.synthesis.safety import LocalController
    local = LocalController.from_check(read_controller(SCOTS.read_bytes()), "G1.odd")
    return certify_text(local, ["x"], ["u"]).replace('"class":null', '"class":"odd"')


GOOD_JSON = _good_json()


# 200 KB of an unterminated string of \" (issue 10, family 1).
HOSTILE = b'{"payloadType":"' + b'\\"' * 100_000


def _controller(**edits):
    """The good JSON controller with top-level keys replaced."""
    data = json.loads(GOOD_JSON)
    data.update(edits)
    return data


def _lower_left(text):
    """The SCOTS sample with its first lower-left corner written as `text`."""
    return SCOTS_TEXT.replace("#VECTOR:LOWER_LEFT\n#BEGIN:1\n5\n",
                              f"#VECTOR:LOWER_LEFT\n#BEGIN:1\n{text}\n")


def refused(fn, *args, error=CertifyError, **kwargs):
    """Call fn, which must raise `error`; return the error."""
    with pytest.raises(error) as info:
        fn(*args, **kwargs)
    return info.value


def fields(err, *names):
    """Return the error's class name and the named fields, as a dict.

    Tests assert on these (kind, file, key, cls, value, equation) rather
    than on words of the message; tests/check/test_wording.py pins the words.
    """
    return {"kind": type(err).__name__, **{n: getattr(err, n) for n in names}}


@contextmanager
def shown_errors():
    """Collect every CertifyError rendered in the block, in order."""
    seen, render = [], CertifyError.render

    def recording(self):
        seen.append(self)
        return render(self)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(CertifyError, "render", recording)
        yield seen


def run_error(*argv, seconds=60):
    """Run ``certify ARGV`` in process: (code, stdout, stderr, error).

    `error` is the last CertifyError whose text the command printed
    (None if it printed none), so a test can assert on its fields and
    that the output shows it whole.
    """
    with shown_errors() as seen:
        code, out, err = run(*argv, seconds=seconds)
    printed = [e for e in seen if CertifyError.render(e) in out + err]
    return code, out, err, printed[-1] if printed else None


SEARCH_STACK = ("numpy", "sympy", "networkx", "cvxpy", "scipy", "clarabel")


def certify(*args, flags=()):
    """Run ``python -m certify ARGS`` in a subprocess, never a traceback."""
    proc = subprocess.run([sys.executable, *flags, "-m", "certify", *map(str, args)],
                          capture_output=True, text=True, encoding="utf-8", cwd=ROOT,
                          env={**os.environ, "PYTHONIOENCODING": "utf-8"}, timeout=60)
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc
