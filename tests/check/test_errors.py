"""CertifyError: every field rendered, in order, and the exit codes."""

import pytest

from certify.check.errors import CertifyError, FormatError, SpecError
from certify.errors import DesignError


# ------------------------------------------------------------------ errors

def test_an_error_renders_every_field_in_order():
    err = SpecError("gain too large", file="net.toml", key="gains.kappa", cls="odd",
                    value="2*r", equation="(19)", fix="lower kappa")
    assert err.render() == ("net.toml: key 'gains.kappa': class odd: gain too large "
                            "(value: 2*r); breaks (19). Fix: lower kappa")
    assert str(err) == err.render() and err.args == (err.render(),)
    assert (err.message, err.file, err.key, err.cls, err.value, err.equation, err.fix) == (
        "gain too large", "net.toml", "gains.kappa", "odd", "2*r", "(19)", "lower kappa")


def test_an_error_without_context_is_its_message():
    err = FormatError("bad")
    assert str(err) == "bad"
    assert (err.file, err.key, err.cls, err.value, err.equation, err.fix) == (None,) * 6


@pytest.mark.parametrize("kwargs, text", [
    ({"key": "k"}, "key 'k': m"),
    ({"cls": "C"}, "class C: m"),
    ({"file": "f"}, "f: m"),
    ({"value": 0}, "m (value: 0)"),          # a falsy value is still shown
    ({"value": ""}, "m (value: )"),
    ({"equation": "(8)"}, "m; breaks (8)"),
    ({"fix": "do"}, "m. Fix: do"),
    ({"key": "k", "cls": "C"}, "key 'k': class C: m"),
])
def test_each_field_renders_alone(kwargs, text):
    assert str(CertifyError("m", **kwargs)) == text


def test_in_file_names_the_file_once():
    err = SpecError("m", key="k")
    assert err.in_file("a.toml") is err
    assert err.file == "a.toml" and str(err) == "a.toml: key 'k': m"
    assert err.in_file("b.toml") is err
    assert err.file == "a.toml" and str(err) == "a.toml: key 'k': m"
    plain = SpecError("m")
    assert plain.in_file(None) is plain and plain.file is None and str(plain) == "m"
    assert plain.in_file("") is plain and plain.file is None and str(plain) == "m"


def test_error_classes_and_exit_codes():
    assert [c.exit_code for c in (CertifyError, SpecError, FormatError, DesignError)] == [2, 2, 2, 1]
    assert all(issubclass(c, ValueError) for c in (SpecError, FormatError, DesignError))
