"""Whitelist expressions: parse them, bound them, read them exactly.

The language is numbers (``3``, ``0.1``, ``1/3``, ``2e-3``, all read as
exact rationals), names (a trailing ``'`` is allowed: ``x'``), the
operators ``+ - * / ^`` (``**`` is accepted for ``^``, exponents are
integer constants), parentheses, and the functions ``abs``, ``max``,
``min``, ``sin``, ``cos``, ``exp``, ``log``, ``sqrt`` and ``tanh`` (enclosed
by `certify.check.interval`). Nothing else is accepted, and nothing is ever passed to
``eval``. An expression is a tree of tuples:

``("num", Fraction)``, ``("var", name)``, ``("neg", a)``,
``("add" | "sub" | "mul" | "div", a, b)``, ``("pow", a, int)`` and
``("call", name, (a, ...))``.
"""

from __future__ import annotations

import re
from fractions import Fraction

from .errors import SpecError
from .limits import LIMITS

__all__ = ["parse", "free_names", "affine", "guard", "Undefined", "MAX_TEXT",
           "MAX_DEPTH", "MAX_HEIGHT", "MAX_DEGREE"]

MAX_TEXT = LIMITS["expression_chars"]
MAX_DEPTH = LIMITS["expression_depth"]
MAX_HEIGHT = LIMITS["tree_height"]   # every walk recurses once per level
MAX_DIGITS = LIMITS["literal_digits"]
MAX_EXPONENT = LIMITS["exponent"]
MAX_DEGREE = LIMITS["degree"]   # the one degree bound, here and in every caller
_COEFF_BITS = (10 ** LIMITS["digits"]).bit_length()
FUNCTIONS = {"abs": 1, "max": None, "min": None, "sin": 1, "cos": 1, "exp": 1, "log": 1,
             "sqrt": 1, "tanh": 1}

_BINARY = {"+": "add", "-": "sub", "*": "mul", "/": "div"}
_TOKEN = re.compile(r"\s*(?:([0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]{1,3})?|\.[0-9]+(?:[eE][-+]?[0-9]{1,3})?)"
                    r"|([A-Za-z_][A-Za-z0-9_]*'?)|(\*\*|[-+*/^(),]))")


class Undefined(SpecError, ZeroDivisionError):
    """An expression with no value at the point or box given (division by 0)."""


def _tokens(text):
    pos, out = 0, []
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:   # (a match is never empty: each alternative takes a character)
            pos += len(text[pos:]) - len(text[pos:].lstrip())   # at the character, not the space
            raise SpecError(f"unexpected character {text[pos]!r} at position {pos} in "
                            f"expression {text!r}", fix="use numbers, names, + - * / ^ and the "
                            f"functions {', '.join(FUNCTIONS)}")
        kind, value = ("num", "name", "op")[m.lastindex - 1], m.group(m.lastindex)
        if kind == "num" and len(value) > MAX_DIGITS:
            raise SpecError(f"number literal longer than {MAX_DIGITS} characters",
                            value=value[:20] + "...")
        out.append((kind, Fraction(value) if kind == "num" else "^" if value == "**" else value))
        pos = m.end()
    return out + [("end", None)]


class _Parser:
    def __init__(self, text):
        self.text, self.toks, self.i = text, _tokens(text), 0

    def fail(self, what):
        raise SpecError(f"{what} in expression {self.text!r}",
                        fix="write e.g. '17/30*x + 3/20*w1 + 5*u'")

    def deep(self, depth):
        if depth > MAX_DEPTH:
            self.fail(f"nesting deeper than {MAX_DEPTH}")

    def peek(self):
        return self.toks[self.i]

    def take(self, op=None):
        tok = self.toks[self.i]
        if op is not None and tok != ("op", op):
            self.fail(f"expected {op!r}")
        self.i += 1
        return tok

    def expr(self, depth, ops="+-"):
        """Parse a sum of products (ops "+-") or a product of signed powers ("*/")."""
        self.deep(depth)   # a product's own check: its first operand checks one deeper
        node = self.expr(depth + 1, "*/") if ops == "+-" else self.unary(depth + 1)
        while self.peek()[0] == "op" and self.peek()[1] in ops:
            op = self.take()[1]
            right = self.expr(depth + 1, "*/") if ops == "+-" else self.unary(depth + 1)
            if op == "/" and node[0] == right[0] == "num" and right[1] != 0:
                node = ("num", node[1] / right[1])  # a rational literal p/q
            else:
                node = (_BINARY[op], node, right)
        return node

    def unary(self, depth):
        self.deep(depth)
        if self.peek() in (("op", "-"), ("op", "+")):
            sign = self.take()[1]
            return ("neg", self.unary(depth + 1)) if sign == "-" else self.unary(depth + 1)
        base = self.atom(depth + 2)   # a power: base ^ integer constant
        if self.peek() != ("op", "^"):
            return base
        self.take()
        if self.peek() == ("op", "-"):
            self.fail("negative exponents are not supported")
        kind, value = self.take()
        if kind != "num" or value.denominator != 1 or value > MAX_EXPONENT:
            self.fail(f"exponent must be an integer 0..{MAX_EXPONENT}")
        return ("pow", base, int(value))

    def atom(self, depth):
        self.deep(depth)
        kind, value = self.take()
        if kind == "num":
            return ("num", value)
        if (kind, value) == ("op", "("):
            node = self.expr(depth + 1)
            self.take(")")
            return node
        if kind != "name":
            self.fail("expected a number, a name or '('" if kind != "end" else "unexpected end")
        if self.peek() != ("op", "("):
            if value in FUNCTIONS:
                self.fail(f"function {value!r} needs arguments")
            return ("var", value)
        if value not in FUNCTIONS:
            self.fail(f"unknown function {value!r} (allowed: {', '.join(FUNCTIONS)})")
        args = []
        while not args or self.peek() == ("op", ","):
            self.take()   # the "(", then each ","
            args.append(self.expr(depth + 1))
        self.take(")")
        if FUNCTIONS[value] is not None and len(args) != FUNCTIONS[value]:
            self.fail(f"{value} takes {FUNCTIONS[value]} argument")
        return ("call", value, tuple(args))


def parse(text):
    """Parse whitelist expression text into a tuple tree.

    Parameters
    ----------
    text : str
        The expression, at most `MAX_TEXT` characters.

    Returns
    -------
    tuple
        The expression tree.

    Raises
    ------
    SpecError
        If the text is not in the language.
    """
    if not isinstance(text, str):
        raise SpecError("an expression must be a string", value=repr(text)[:40])
    if len(text) > MAX_TEXT:
        raise SpecError(f"expression longer than {MAX_TEXT} characters", value=text[:30] + "...")
    p = _Parser(text)
    node = p.expr(0)
    if p.peek()[0] != "end":
        p.fail(f"unexpected {str(p.peek()[1])!r}")
    if max(level for _, level in _walk(node)) > MAX_HEIGHT:
        p.fail(f"tree deeper than {MAX_HEIGHT} (split a long sum or product)")
    if why := guard(node):
        raise SpecError(f"expression too costly to expand ({why}) in expression {text!r}",
                        fix="use a lower power or fewer terms (docs/limits.md lists the limits)")
    return node


def _walk(node):
    """Yield every sub-tree of a tree with its level (the root's is 1), without recursing."""
    todo = [(node, 1)]
    while todo:
        node, level = todo.pop()
        yield node, level
        kids = node[2] if node[0] == "call" else node[1:]   # a number's value is no tree
        todo += [(a, level + 1) for a in kids if isinstance(a, tuple)]


def _cost(node):
    """Return (degree, numerator bits, denominator bits) of a tree.

    Upper bounds, over one common denominator, for the coefficients of
    the affine form `affine` builds and for the constants it multiplies.
    """
    kind = node[0]
    if kind == "num":
        return 0, node[1].numerator.bit_length(), node[1].denominator.bit_length()
    if kind == "var":
        return 1, 1, 0
    if kind == "neg":
        return _cost(node[1])
    if kind == "call":   # not expanded; its value is one of its arguments'
        return tuple(map(max, zip(*(_cost(a) for a in node[2]))))
    if kind == "pow":   # k products of the base, starting from 1
        d, h, b = _cost(node[1])
        return d * node[2], 1 + node[2] * (h + 1), node[2] * b
    (d1, h1, b1), (d2, h2, b2) = _cost(node[1]), _cost(node[2])
    if kind == "div":   # by p/q: times q/p
        h2, b2 = b2, h2
    if kind in ("add", "sub"):
        return max(d1, d2), max(h1 + b2, h2 + b1) + 1, b1 + b2
    return d1 + d2, h1 + h2 + 1, b1 + b2


def guard(node):
    """Bound the cost of working with a tree, before it starts.

    The one cost guard of certify: `parse` refuses what it rejects, and
    `affine` never computes past it. The degree bounds the size of every
    value `interval` (and the search side's exact evaluation) builds from bounded inputs. Linear in
    the tree.

    Parameters
    ----------
    node : tuple
        An expression tree.

    Returns
    -------
    str or None
        Why the work is refused, or None when it is bounded.
    """
    degree, h, b = _cost(node)
    if degree > MAX_DEGREE:
        return f"degree bound {degree} exceeds {MAX_DEGREE}"
    if max(h, b) > _COEFF_BITS:
        return (f"coefficients of up to {max(h, b) * 30103 // 100000} digits, more than "
                f"{LIMITS['digits']}")
    return None


def free_names(node):
    """Return the set of variable names in a tree."""
    return {t[1] for t, _ in _walk(node) if t[0] == "var"}


def _const(form):
    return form.get(None, 0) if isinstance(form, dict) and set(form) <= {None} else None


def _scale(form, k):
    if form is None or k == 0:
        return None if form is None else {}
    return form and {n: k * c for n, c in form.items()}


def _affine(node):
    """Return the form {name, or None for the constant: coefficient ≠ 0}.

    None if the tree is not a polynomial (``abs``, ``max``, ``min``, a
    division by a non-constant), False if it is one but not affine.
    """
    kind = node[0]
    if kind == "num":
        return {None: node[1]} if node[1] else {}
    if kind == "var":
        return {node[1]: Fraction(1)}
    if kind == "call":
        return None
    a = _affine(node[1])
    if kind == "neg":
        return _scale(a, -1)
    if kind == "pow":
        if a is None or node[2] == 1:
            return a
        c = _const(a)   # a^0 is 1 whatever a; else only a constant's power is affine
        return False if c is None and node[2] else _scale({None: Fraction(1)}, (c or 0) ** node[2])
    b = _affine(node[2])
    if a is None or b is None:
        return None
    if kind == "div":   # by a nonzero constant only
        return _scale(a, 1 / _const(b)) if _const(b) else None
    if kind == "mul":   # a zero factor makes the zero form, whatever the other
        ca, cb = _const(a), _const(b)
        return _scale(b, ca) if ca is not None else _scale(a, cb) if cb is not None else False
    if a is False or b is False:
        return False
    b = b if kind == "add" else _scale(b, -1)
    out = {n: a.get(n, 0) + b.get(n, 0) for n in {**a, **b}}
    return {n: c for n, c in out.items() if c}


def affine(node, names):
    """Return ``(coefficients, constant)`` if a tree is affine in names.

    One linear pass, no expansion: sums, differences and negations of
    affine trees, products with a constant factor, divisions by a
    nonzero constant and powers of constants are affine; a product with
    a zero constant factor is 0 (``0*x*x``). A nonlinear term that would
    cancel only after expansion (``x*y - y*x``) makes the tree not affine.

    Parameters
    ----------
    node : tuple
        An expression tree.
    names : sequence of str
        The variables it may depend on.

    Returns
    -------
    tuple or None
        ``({name: Fraction}, Fraction)``, or None if the tree is not
        affine (or mentions a name outside `names`, or `guard` refuses it).
    """
    form = None if guard(node) else _affine(node)
    if not isinstance(form, dict) or not set(form) <= set(names) | {None}:
        return None
    return {n: form.get(n, Fraction(0)) for n in names}, form.get(None, Fraction(0))
