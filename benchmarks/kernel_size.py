"""Count the trusted kernel's lines of code, per module, as JSON.

A line of code is a line that holds a token other than a comment or a
docstring: `tokenize` gives the tokens and the lines each one spans,
`ast` tells which string literals are docstrings (the first statement
of a module, class or function). Blank lines, comments and docstrings
do not count; a line with code and a trailing comment does.

Usage: ``python benchmarks/kernel_size.py [PACKAGE_DIR]`` (default
``certify/check``). Prints ``{"total": N, "budget": 1800, "modules":
{...}}``.
"""

from __future__ import annotations

import ast
import io
import json
import sys
import tokenize
from pathlib import Path

BUDGET = 1800
_SKIP = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT,
         tokenize.DEDENT, tokenize.ENCODING, tokenize.ENDMARKER}


def _docstring_lines(tree):
    """Return the line numbers covered by docstrings."""
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef,
                             ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                lines.update(range(first.lineno, first.end_lineno + 1))
    return lines


def count(source):
    """Return the lines of code in Python source text.

    Parameters
    ----------
    source : str
        The text of one module.

    Returns
    -------
    int
    """
    docs = _docstring_lines(ast.parse(source))
    code = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in _SKIP:
            continue
        spanned = set(range(tok.start[0], tok.end[0] + 1))
        if tok.type == tokenize.STRING and spanned <= docs:
            continue
        code |= spanned
    return len(code)


def main(argv=None):
    """Print the per-module counts of a package directory as JSON."""
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0]) if argv else Path(__file__).resolve().parent.parent / "certify" / "check"
    modules = {p.relative_to(root).as_posix(): count(p.read_text(encoding="utf-8"))
               for p in sorted(root.rglob("*.py"))}
    print(json.dumps({"total": sum(modules.values()), "budget": BUDGET,
                      "modules": modules}, indent=1))


if __name__ == "__main__":
    main()
