"""The trusted checker: standard library and ``cryptography`` only.

Nothing here imports numpy, sympy, networkx or cvxpy, uses floats, or
calls ``eval``. Every module is small enough to read in one sitting.
"""
