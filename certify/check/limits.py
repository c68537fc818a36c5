"""The one table of limits on numbers and structure.

Both sides read these: the checker when it loads a certificate's
network, and ``certify design`` when it loads a spec (through the same
kernel loader), so design refuses exactly what check would, with the
same message. ``docs/limits.md`` documents every entry (a test keeps the
two in step).
"""

from __future__ import annotations

__all__ = ["LIMITS"]

# docs/limits.md says what each one bounds.
LIMITS = {
    # the network: classes, names per class, sub-networks, their period, in-neighbours,
    # |offset| (and |cell| of a link), exceptional cells, links, finite nodes, fold
    "classes": 256, "variables": 32, "subnetworks": 256, "period": 256, "offsets": 32,
    "offset": 10_000, "exceptions": 256, "links": 1024, "nodes": 4096, "fold_cells": 100_000,
    # CSV tables (nodes, edges, per-node parameters): bytes and data rows of one table
    "table_bytes": 1 << 28, "table_rows": 8_000_000,
    # numbers: digits of a numerator or denominator, anywhere
    "digits": 400,
    # expressions: text, nesting, tree height, literal, power, degree
    "expression_chars": 4000, "expression_depth": 64, "tree_height": 200,
    "literal_digits": 200, "exponent": 16, "degree": 64,
    # a quadratic V: states, inputs or internal inputs (2^(n-1) vertices each)
    "quadratic_dim": 16,
    # interval proofs of (16)-(18): sub-boxes of a cover, Taylor terms, bits of a rounded bound
    "sub_boxes": 4096, "taylor_terms": 60, "enclosure_bits": 64,
}
