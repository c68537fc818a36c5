"""An unreachable ``--scheduler`` fails in seconds with exit 2 (issue 14)."""

import socket
import time

import pytest

from certify.check.errors import CertifyError
from certify.synthesis.distributed import PROBE_SECONDS, _reachable
from tests.helpers import CERTS, GOOD_CERT, run

pytest.importorskip("distributed")
PUB = CERTS / "signer.pub"


def _closed_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()   # nothing listens there now: a connect is refused at once
    return port


def test_a_refused_port_fails_at_once_with_exit_2_naming_the_address(tmp_path):
    address = f"tcp://127.0.0.1:{_closed_port()}"
    start = time.monotonic()
    code, out, err = run("synthesize", GOOD_CERT, "--pub", PUB, "--out", tmp_path / "s",
                         "--scheduler", address)
    assert time.monotonic() - start < 10   # Dask's own connect waited 30 s, then exit 1
    assert code == 2 and out == ""
    assert f"cannot reach the Dask scheduler at {address}" in err
    assert "start a scheduler there" in err and "omit --scheduler" in err
    assert not (tmp_path / "s" / "manifest.json").exists()


def test_an_unroutable_host_fails_within_the_probe_time():
    # 192.0.2.0/24 is TEST-NET-1 (RFC 5737): never routed, so the connect hangs
    start = time.monotonic()
    with pytest.raises(CertifyError) as err:
        _reachable("tcp://192.0.2.1:8786", 1)
    assert time.monotonic() - start < 1 + 2
    assert err.value.key == "--scheduler" and err.value.value == "tcp://192.0.2.1:8786"
    assert err.value.exit_code == 2
    assert "192.0.2.1:8786" in err.value.message
    assert PROBE_SECONDS <= 5


@pytest.mark.parametrize("address, why", [("tcp://:8786", "no host"),
                                          ("tcp://host:99999", "not an address")])
def test_a_malformed_address_is_refused_before_any_connect(address, why):
    with pytest.raises(CertifyError, match=why):
        _reachable(address, 1)


def test_a_listening_port_passes_the_probe():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    try:
        _reachable(f"tcp://127.0.0.1:{s.getsockname()[1]}", 1)   # no error
        _reachable("inproc://anything", 1)                      # left to Dask
    finally:
        s.close()
