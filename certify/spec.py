"""Read a network spec from TOML into the normalized model.

The TOML layout is the normalized JSON layout (``docs/spec.md``):
tables ``classes``, ``subnetworks``, ``nodes`` and an array ``links``.
Decimals are read exactly: TOML floats are handed over as their text,
so ``0.1`` is 1/10, never the nearest double.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from .check.errors import SpecError
from .check.network import load_network
from .check.rational import MAX_DIGITS
from .check.verify import read_file

__all__ = ["load_spec", "MAX_SPEC_BYTES"]

MAX_SPEC_BYTES = 1 << 20


def load_spec(path):
    """Load and validate a TOML network spec.

    Parameters
    ----------
    path : str or Path
        The spec file.

    Returns
    -------
    Network

    Raises
    ------
    SpecError
        If the file is missing, too large, not TOML, or not a valid network.
    """
    path = Path(path)
    # A regular file only, read with a byte limit: /dev/zero or a FIFO is refused.
    raw = read_file(path, MAX_SPEC_BYTES, error=SpecError)
    try:
        data = tomllib.loads(raw.decode("utf-8"), parse_float=str)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise SpecError(f"not valid TOML: {err}", file=str(path)) from None
    except RecursionError:   # tomllib recurses once per nested array or table
        raise SpecError("arrays or tables nested too deeply", file=str(path),
                        fix="a network spec needs only a few levels of nesting") from None
    except ValueError:       # int() refuses more than 4300 digits
        raise SpecError(f"integer with more than {MAX_DIGITS} digits", file=str(path)) from None
    _bounded_ints(data, str(path))
    return load_network(data, file=str(path))


def _bounded_ints(data, path):
    """Refuse an integer longer than a certificate may carry, as check does."""
    todo = [("", data)]
    while todo:
        key, item = todo.pop()
        if isinstance(item, dict):
            todo += ((f"{key}.{k}" if key else str(k), v) for k, v in item.items())
        elif isinstance(item, list):
            todo += ((f"{key}[{k}]", v) for k, v in enumerate(item))
        elif isinstance(item, int) and abs(item) >= 10 ** MAX_DIGITS:
            raise SpecError(f"integer with more than {MAX_DIGITS} digits", file=path, key=key,
                            fix=f"write at most {MAX_DIGITS} digits")
