"""The pair rows of an operator a pass exports, without the list's skin.

A pair list holds every pair within (1 + skin) of the supports, about twice the pairs in
them at the default skin 0.25; the pass writes zero coefficients for the rest. An RKL2
stage or a cleaning substep is one sparse product over these rows, and a step runs
dozens, so they read the compacted rows: the same nonzero terms in the same order, hence
bitwise the same sums. A pair is kept where any column of any of the given arrays is
nonzero.
"""
from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(inline="always", cache=True)
def _nonzero(k, x, y):
    for c in range(x.shape[1]):
        if x[k, c] != 0.0:
            return True
    for c in range(y.shape[1]):
        if y[k, c] != 0.0:
            return True
    return False


@nb.njit(parallel=True, cache=True)
def _row_counts(offsets, x, y, out):
    n = offsets.shape[0] - 1
    for a in nb.prange(n):
        c = 0
        for k in range(offsets[a], offsets[a + 1]):
            if _nonzero(k, x, y):
                c += 1
        out[a] = c


@nb.njit(parallel=True, cache=True)
def _gather(offsets, new_offsets, nbr, x, y, nbr2, x2, y2):
    n = offsets.shape[0] - 1
    for a in nb.prange(n):
        j = new_offsets[a]
        for k in range(offsets[a], offsets[a + 1]):
            if _nonzero(k, x, y):
                nbr2[j] = nbr[k]
                for c in range(x.shape[1]):
                    x2[j, c] = x[k, c]
                for c in range(y.shape[1]):
                    y2[j, c] = y[k, c]
                j += 1


def compact(offsets: np.ndarray, nbr: np.ndarray, x: np.ndarray, y: np.ndarray | None = None):
    """(offsets, nbr, x, y) on the pairs where a column of x or y is nonzero (x, y: one row
    or value per pair; y optional), each row's kept pairs in their order."""
    squeeze = x.ndim == 1
    x2d = x.reshape(x.shape[0], -1)
    y2d = np.zeros((x.shape[0], 0)) if y is None else y.reshape(y.shape[0], -1)
    n = offsets.shape[0] - 1
    counts = np.empty(n, dtype=np.int64)
    _row_counts(offsets, x2d, y2d, counts)
    new_offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=new_offsets[1:])
    m = int(new_offsets[-1])
    nbr2 = np.empty(m, dtype=nbr.dtype)
    x2 = np.empty((m, x2d.shape[1]))
    y2 = np.empty((m, y2d.shape[1]))
    _gather(offsets, new_offsets, nbr, x2d, y2d, nbr2, x2, y2)
    x2 = x2[:, 0] if squeeze else x2
    return (new_offsets, nbr2, x2) if y is None else (new_offsets, nbr2, x2, y2)
