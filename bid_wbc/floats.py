"""Small vectors as Python floats, for the per-tick arithmetic of the point-mass loop.

On 3-vectors numpy's per-call overhead dominates: one elementwise operation on a 3-vector costs
about as much as twenty operations on Python floats.  The hot paths (template, plant) therefore
take the entries out once and work on floats.  The values stay the same to the bit: numpy's
elementwise +, -, *, / and Python's float operators are the same IEEE double operations, so an
expression written per entry, in the same order of operations as the array expression, gives
the same numbers.  Sums over an array (np.sum, @, np.dot: BLAS, which may fuse multiply-adds
or reorder) are not elementwise and stay numpy calls.
"""
from __future__ import annotations

import numpy as np

_FLOAT64 = np.dtype(np.float64)


new_named_tuple = tuple.__new__
"""``new_named_tuple(Cls, (field, ...))``: the NamedTuple ``Cls(field, ...)`` built from all its
fields in order without its Python-level ``__new__`` (the loop's per-tick records)."""


def floats(vector) -> list[float]:
    """The entries of a small vector (a float64 array, or any sequence of numbers) as a list of
    Python floats."""
    if type(vector) is np.ndarray and vector.dtype is _FLOAT64:
        return vector.tolist()
    return [float(c) for c in vector]


try:
    from numpy._core.umath import clip
except ImportError:  # another numpy layout: its public function (the same ufunc, slower)
    clip = np.clip
"""``clip(a, low, high, out=None)``: numpy's clip ufunc, what ``np.clip`` of a float array with
both bounds given calls, without its Python-level wrappers (the same numbers)."""
