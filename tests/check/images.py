"""The controller check's image of a cell under f, as the tests call it."""

from math import prod

from certify.check.controller import _Image


def ravel(grid, ks):
    """Return the cell index of grid coordinates, or None if outside the grid."""
    if not grid.holds([(k, k) for k in ks]):
        return None
    return sum((k - f) * prod(grid.count[:d]) for d, (k, f) in enumerate(zip(ks, grid.first)))


def image_of(cls, wbox):
    """Return the kernel's image of cells and input boxes under a class's f."""
    return _Image(cls.dynamics, cls.states + cls.inputs + cls.internal, wbox)


def image_box(cls, cell, u, wbox):
    """Return the kernel's image hull of a cell under f for one input."""
    return image_of(cls, wbox)(cell, [(v, v) for v in u])
