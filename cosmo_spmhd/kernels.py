"""SPH smoothing kernels in SWIFT's convention (Dehnen & Aly 2012, table 1).

A kernel is written W(r, h) = w(q) / H^3 with q = r / H and compact support
H = kernel_gamma * h, so that h is the quantity SWIFT stores as the smoothing
length and ``resolution_eta`` relates it to the mean inter-particle spacing,
h = eta (m / rho)^(1/3). The dimensionless w(q) is normalised to unit volume
integral in 3-D.

The numba functions take an integer kernel id so one compiled loop serves every
kernel: the branch is on a loop constant and costs nothing measurable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb

# LLVM flags of the pair loops: fused multiply-adds and reciprocals instead of divisions
# (8-10 % of the induction pass, results within 1e-13; nothing measurable in the density
# pass or the neighbour search, which keep the defaults). Not the full fastmath set:
# that assumes no NaN or inf and would remove the finiteness checks the loops rely on.
PAIR_LOOP_FASTMATH = {"contract", "arcp"}

CUBIC = 0
QUINTIC = 1
WENDLAND_C2 = 2

# H / h for each kernel in 3-D (Dehnen & Aly 2012, table 1; SWIFT kernel_hydro.h).
_GAMMA = {CUBIC: 1.825742, QUINTIC: 2.195775, WENDLAND_C2: 1.936492}
_NAMES = {"cubic_spline": CUBIC, "quintic_spline": QUINTIC, "wendland_c2": WENDLAND_C2}
_SWIFT_NAMES = {CUBIC: "Cubic spline (M4)", QUINTIC: "Quintic spline (M6)",
                WENDLAND_C2: "Wendland C2"}

_C_CUBIC = 8.0 / math.pi
_C_QUINTIC = 27.0 / (120.0 * math.pi)
_C_WC2 = 21.0 / (2.0 * math.pi)


@dataclass(frozen=True)
class Kernel:
    """A kernel choice resolved from its name: id for numba, gamma, names for output."""

    name: str
    kid: int
    gamma: float

    @classmethod
    def from_name(cls, name: str) -> "Kernel":
        if name not in _NAMES:
            raise ValueError(f"unknown kernel {name!r}; allowed: {sorted(_NAMES)}")
        kid = _NAMES[name]
        return cls(name=name, kid=kid, gamma=_GAMMA[kid])

    @property
    def swift_name(self) -> str:
        return _SWIFT_NAMES[self.kid]

    def neighbours(self, eta: float) -> float:
        """Expected neighbour number (4 pi / 3) (gamma eta)^3 for resolution eta."""
        return 4.0 * math.pi / 3.0 * (self.gamma * eta) ** 3


def kernel_names() -> list[str]:
    return sorted(_NAMES)


@nb.njit(inline="always", cache=True)
def w_dw(kid, q):
    """Dimensionless kernel w(q) and its derivative dw/dq for 0 <= q; zero for q >= 1."""
    if q >= 1.0:
        return 0.0, 0.0
    if kid == CUBIC:
        if q < 0.5:
            return _C_CUBIC * (1.0 - 6.0 * q * q + 6.0 * q * q * q), _C_CUBIC * (-12.0 * q + 18.0 * q * q)
        t = 1.0 - q
        return _C_CUBIC * 2.0 * t * t * t, _C_CUBIC * (-6.0 * t * t)
    if kid == QUINTIC:
        a = 1.0 - q
        a4 = a * a * a * a
        w = 243.0 * a4 * a
        dw = -1215.0 * a4
        if q < 2.0 / 3.0:
            b = 2.0 - 3.0 * q
            b4 = b * b * b * b
            w -= 6.0 * b4 * b
            dw += 90.0 * b4
        if q < 1.0 / 3.0:
            c = 1.0 - 3.0 * q
            c4 = c * c * c * c
            w += 15.0 * c4 * c
            dw -= 225.0 * c4
        return _C_QUINTIC * w, _C_QUINTIC * dw
    # Wendland C2
    a = 1.0 - q
    a3 = a * a * a
    return _C_WC2 * a3 * a * (1.0 + 4.0 * q), _C_WC2 * (-20.0 * q * a3)


@nb.njit(inline="always", cache=True)
def kernel_terms(kid, r, H):
    """W(r), dW/dr and dW/dH at support H, all as full dimensional values."""
    inv_H = 1.0 / H
    q = r * inv_H
    w, dw = w_dw(kid, q)
    inv_H3 = inv_H * inv_H * inv_H
    W = w * inv_H3
    dWdr = dw * inv_H3 * inv_H
    dWdH = -(3.0 * w + q * dw) * inv_H3 * inv_H
    return W, dWdr, dWdH


@nb.njit(cache=True)
def evaluate(kid, r, H, out_W, out_dWdr):
    """Vectorised W and dW/dr, for tests and analysis."""
    for k in range(r.shape[0]):
        W, dWdr, _ = kernel_terms(kid, r[k], H)
        out_W[k] = W
        out_dWdr[k] = dWdr
