"""Errors that name the file, key, class, value, equation and fix.

Every error certify raises on bad input derives from `CertifyError`
(the search side's `certify.errors.DesignError` too).
The command line prints ``str(error)`` and exits, never a traceback.
"""

from __future__ import annotations

__all__ = ["CertifyError", "SpecError", "FormatError", "SHOWN"]

SHOWN = 40   # characters of an offending value a message shows


class CertifyError(Exception):
    """Root of certify's errors: a message with its context.

    Parameters
    ----------
    message : str
        What is wrong, in one sentence.
    file, key, cls, value, equation, fix : str, optional
        Where it is, which subsystem class, the offending value (`render`
        shows the first `SHOWN` characters of a string, a list or number
        whole), the paper equation it breaks, and what to change.
    """

    exit_code = 2

    def __init__(self, message, *, file=None, key=None, cls=None,
                 value=None, equation=None, fix=None):
        self.message, self.file, self.key, self.cls = message, file, key, cls
        self.value, self.equation, self.fix = value, equation, fix
        super().__init__(self.render())

    def in_file(self, file):
        """Return this error with the file named, if it names none yet."""
        if file and not self.file:
            self.file = str(file)
            self.args = (self.render(),)
        return self

    def render(self):
        """Return the one-paragraph message shown to the user."""
        where = [p for p in (self.file, self.key and f"key '{self.key}'",
                             self.cls and f"class {self.cls}") if p]
        text = (": ".join(where) + ": " if where else "") + self.message
        if self.value is not None:
            # Text (a repr, a line of a file) is cut here, for every caller;
            # a list or number is shown whole: its caller bounds it.
            shown = self.value[:SHOWN] if isinstance(self.value, str) else self.value
            text += f" (value: {shown})"
        if self.equation:
            text += f"; breaks {self.equation}"
        if self.fix:
            text += f". Fix: {self.fix}"
        return text


class SpecError(CertifyError, ValueError):
    """A network spec (TOML or normalized JSON) that cannot be used."""


class FormatError(CertifyError, ValueError):
    """A certificate or controller file that cannot be read."""
