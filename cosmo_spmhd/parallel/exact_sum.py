"""Correctly rounded sums that do not depend on the order of the terms.

Every global sum of the code (statistics, energies, the rms of the initial field)
must come out bitwise the same on any number of ranks, and a floating-point sum
depends on the order of its terms. Here each term x = M 2^(e-53) (M an integer
below 2^53, from frexp) is split into two integer halves, M = hi 2^26 + lo, and
the halves are binned by exponent. Every bin is then a sum of integers small
enough to be held exactly in a float64 (up to 2^26 terms per bin), so bins can be
added in any order, across particles and across ranks, without rounding. The
final value is formed once from the bins with Python integers and rounded once,
so the result is the correctly rounded exact sum.

``binned`` makes the bins of local terms; the communicator adds bins over ranks
(exactly, being integers) and ``from_bins`` turns them into floats.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numba as nb
import numpy as np

_HALF = float(2 ** 26)
_MANTISSA = 53
# Terms per bin below which every bin sum is an exactly representable integer.
MAX_TERMS = 2 ** 26


def exponent_range(columns: np.ndarray) -> tuple[int, int]:
    """Smallest and largest frexp exponent of the finite nonzero terms ((0, -1) if none)."""
    return _exponent_range(_as_columns(columns))


def binned(columns: np.ndarray, e_lo: int, e_hi: int) -> np.ndarray:
    """Exact integer bins of each column of ``columns`` (n, k) for exponents e_lo..e_hi.

    Returns an array (k, 2, nbin + 1): [:, 0] the hi halves, [:, 1] the lo halves, by
    exponent; the last slot of [:, 0] is the plain sum of the non-finite terms.
    """
    columns = _as_columns(columns)
    n, k = columns.shape
    if n > MAX_TERMS:
        raise ValueError(f"exact sum of {n} terms per rank: at most {MAX_TERMS} are exact")
    nbin = max(e_hi - e_lo + 1, 0)
    out = np.zeros((k, 2, nbin + 1))
    _bin_terms(columns, e_lo, nbin, out)
    return out


def _as_columns(columns) -> np.ndarray:
    columns = np.asarray(columns, dtype=np.float64)
    return columns[:, None] if columns.ndim == 1 else columns


# One compiled pass per call: the statistics sum a dozen columns at every output, and the
# array form (frexp, ldexp, floor and two bincounts per column) cost a quarter of a 32^3
# step per output. Bin sums are exact integers, so neither the loop order nor the split
# into blocks of rows (one per thread, added at the end) changes them.
_ROWS_PER_BLOCK = 16384


@nb.njit(parallel=True, cache=True)
def _exponent_range(columns):
    n, k = columns.shape
    n_blocks = max(1, (n + _ROWS_PER_BLOCK - 1) // _ROWS_PER_BLOCK)
    los = np.full(n_blocks, 1 << 30)
    his = np.full(n_blocks, -(1 << 30))
    for blk in nb.prange(n_blocks):
        lo = 1 << 30
        hi = -(1 << 30)
        for i in range(blk * _ROWS_PER_BLOCK, min(n, (blk + 1) * _ROWS_PER_BLOCK)):
            for c in range(k):
                x = columns[i, c]
                if x != 0.0 and np.isfinite(x):
                    e = math.frexp(x)[1]
                    lo = min(lo, e)
                    hi = max(hi, e)
        los[blk] = lo
        his[blk] = hi
    lo = los.min()
    hi = his.max()
    if hi < lo:
        return 0, -1
    return lo, hi


@nb.njit(parallel=True, cache=True)
def _bin_terms(columns, e_lo, nbin, out):
    n, k = columns.shape
    scale = 2.0 ** _MANTISSA
    n_blocks = max(1, (n + _ROWS_PER_BLOCK - 1) // _ROWS_PER_BLOCK)
    parts = np.zeros((n_blocks, k, 2, nbin + 1))
    for blk in nb.prange(n_blocks):
        part = parts[blk]
        for i in range(blk * _ROWS_PER_BLOCK, min(n, (blk + 1) * _ROWS_PER_BLOCK)):
            for c in range(k):
                x = columns[i, c]
                if not np.isfinite(x):
                    part[c, 0, nbin] += x  # inf - inf is nan, as it should be
                elif x != 0.0:
                    m, e = math.frexp(x)
                    M = m * scale
                    hi = math.floor(M / _HALF)
                    part[c, 0, e - e_lo] += hi
                    part[c, 1, e - e_lo] += M - hi * _HALF
    for blk in range(n_blocks):
        out += parts[blk]


def from_bins(bins: np.ndarray, e_lo: int) -> np.ndarray:
    """The correctly rounded value of each column's bins (see ``binned``)."""
    k, _, nb1 = bins.shape
    nbin = nb1 - 1
    out = np.empty(k)
    for c in range(k):
        special = bins[c, 0, nbin]
        if special != 0.0:  # nan compares unequal too
            out[c] = special  # an inf or nan term decides the sum
            continue
        total = 0
        for b in range(nbin):
            hi = int(bins[c, 0, b])
            lo = int(bins[c, 1, b])
            if hi or lo:
                total += (hi * (1 << 26) + lo) << b
        out[c] = _scaled(total, e_lo - _MANTISSA)
    return out


def _scaled(total: int, shift: int) -> float:
    """total * 2**shift rounded once to the nearest float64."""
    if total == 0:
        return 0.0
    try:
        if shift >= 0:
            return float(total << shift)
        # float(Fraction) rounds exactly once, also into the subnormal range.
        return float(Fraction(total, 1 << -shift))
    except OverflowError:
        return math.copysign(math.inf, total)


def local_exact_sum(columns: np.ndarray) -> np.ndarray:
    """Correctly rounded sum of each column, on one process."""
    e_lo, e_hi = exponent_range(np.asarray(columns, dtype=np.float64))
    return from_bins(binned(columns, e_lo, e_hi), e_lo)
