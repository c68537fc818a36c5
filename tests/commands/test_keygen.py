"""certify keygen: it never overwrites a key."""


from tests.helpers import certify


def test_keygen_cli_refuses_to_overwrite(tmp_path):
    first = certify("keygen", tmp_path / "keys")
    assert first.returncode == 0 and (tmp_path / "keys/certify.key").exists()
    before = (tmp_path / "keys/certify.key").read_bytes()
    second = certify("keygen", tmp_path / "keys")
    assert second.returncode == 2 and "refusing to overwrite" in second.stderr
    assert (tmp_path / "keys/certify.key").read_bytes() == before
