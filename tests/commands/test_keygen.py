"""certify keygen: it never overwrites a key."""


from tests.helpers import certify, fields, run_error


def test_keygen_cli_refuses_to_overwrite(tmp_path):
    first = certify("keygen", tmp_path / "keys")
    assert first.returncode == 0 and (tmp_path / "keys/certify.key").exists()
    before = (tmp_path / "keys/certify.key").read_bytes()
    second = certify("keygen", tmp_path / "keys")
    assert second.returncode == 2 and (tmp_path / "keys/certify.key").read_bytes() == before
    code, _, err, error = run_error("keygen", tmp_path / "keys")
    assert code == 2 and fields(error, "file", "key", "value") == {
        "kind": "CertifyError", "file": str(tmp_path / "keys/certify.key"), "key": None,
        "value": None}
    assert second.stderr == err == f"certify keygen: error: {error}\n"
    assert (tmp_path / "keys/certify.key").read_bytes() == before
