"""The one table of limits on numbers and structure.

Both sides read these: the checker when it loads a certificate's
network, and ``certify design`` when it loads a spec (through the same
kernel loader), so design refuses exactly what check would, with the
same message. ``docs/limits.md`` documents every entry (a test keeps the
two in step).
"""

from __future__ import annotations

__all__ = ["LIMITS"]

LIMITS = {
    "classes": 256,             # subsystem classes of a network
    "variables": 32,            # states, inputs, internal inputs or outputs of a class
    "subnetworks": 256,         # infinite sub-networks
    "period": 256,              # period of a sub-network
    "offsets": 32,              # in-neighbours of a class, cell or node
    "offset": 10_000,           # |offset| of an in-neighbour, and |cell| of a link
    "exceptions": 256,          # exceptional cells of a sub-network
    "links": 1024,              # links between sub-networks
    "nodes": 4096,              # finite nodes
    "fold_cells": 100_000,      # cells the quotient fold visits, over all sub-networks
    "digits": 400,              # decimal digits of a numerator or denominator
    "expression_chars": 4000,   # characters of one expression
    "expression_depth": 64,     # nesting of parentheses and signs
    "tree_height": 200,         # height of an expression tree
    "literal_digits": 200,      # characters of one number literal
    "exponent": 16,             # largest integer power
    "degree": 64,               # polynomial degree an expression may reach
    "monomials": 100_000,       # monomial products an expansion may perform
    "value_bits": 1 << 17,      # bits of a number one gain evaluation may build
}
