"""check_files takes paths as str or pathlib.Path alike, on its error paths too."""

from pathlib import Path

import pytest

from certify.check.errors import CertifyError
from certify.check.verify import check_files


@pytest.mark.parametrize("as_path", [str, Path])
def test_a_bad_key_file_is_named_whether_given_as_str_or_path(tmp_path, as_path):
    pub, cert = tmp_path / "bad.pub", tmp_path / "c.cert"
    pub.write_bytes(b"not a key\n")
    cert.write_bytes(b"{}")
    with pytest.raises(CertifyError) as info:
        check_files(as_path(cert), as_path(pub))
    assert info.value.file == str(pub)
    assert str(pub) in str(info.value)
