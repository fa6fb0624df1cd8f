"""Which term of the scheme shifts a kinematic eigenvalue, from one induction pass.

A run's growth-rate error accumulates over hours of steps; to first order it is already in
one pass. Let L be the exact induction operator with the eigenmode v (L v = lam v) and the
adjoint mode w (L^H w = conj(lam) w, normalised to <w, v> = 1: ``abc_leading_mode`` and
``roberts_leading_mode`` with ``adjoint=True``). The scheme on a particle load is an operator
L_s = L + dL, and its eigenvalue near lam is

    lam_s = lam + <w, dL v> / <w, v> + O(dL^2).

The induction operator is far from normal, so the adjoint weight matters: projecting dL v on
v itself (the rate of the mode's energy) gives another, wrong, number (for the ABC mode at
Rm = 16 on the 32^3 glass: +0.009 against the runs' -0.003). Here v is sampled at the
particles, the pass's Lagrangian rates of B (stretching with the compression term, Ohmic
term) are taken for its real and imaginary parts, the exact ones at the same particles (the
stretching (B . grad) v by central differences of the flow along B, the Laplacian from the
mode's coefficients), and <w, dL v> is the particle quadrature sum_a V_a conj(w_a) . (dL v)_a.
Particles follow the flow exactly, so the advection terms are the same on both sides. The
Dedner term is zero (psi = 0): what the cleaning does over a run is not in these numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EigenvalueShift:
    """First-order shift of the eigenvalue (complex: real part the growth rate, imaginary
    part the angular frequency) from each term of the scheme."""
    stretching: complex
    ohmic: complex

    @property
    def total(self) -> complex:
        return self.stretching + self.ohmic


def first_order_shift(w: np.ndarray, dLv: np.ndarray, v: np.ndarray, weight: np.ndarray) -> complex:
    """<w, dL v> / <w, v> with the quadrature weights ``weight`` (per row of the (n, 3) fields)."""
    num = np.sum(weight[:, None] * np.conj(w) * dLv)
    den = np.sum(weight[:, None] * np.conj(w) * v)
    return complex(num / den)


def _exact_stretching(flow, pos: np.ndarray, B: np.ndarray, box: float, step: float = 1e-5):
    """(B . grad) v at the particles by a central difference of the flow along B."""
    norm = np.linalg.norm(B, axis=1)
    e = B / np.where(norm > 0, norm, 1.0)[:, None]
    up = flow.velocities(np.mod(pos + step * e, box))
    down = flow.velocities(np.mod(pos - step * e, box))
    return (up - down) / (2.0 * step) * norm[:, None]


def eigenvalue_shift(load, flow, lattice: np.ndarray, b: np.ndarray, w: np.ndarray, eta: float, *,
                     corrected: bool = True, normalised_laplacian: bool = True,
                     omega_floor: float = 0.0) -> EigenvalueShift:
    """The scheme's first-order eigenvalue shift on ``load`` (a prepared load in a cubic box)
    for the mode b with adjoint w on ``lattice`` (integer wavevectors of the box)."""
    from ics.magnetic import fourier_field
    from ..mhd.direct_induction import rates_on_load

    box = float(np.atleast_1d(load.box)[0])
    pos, rho = load.pos, load.rho
    k2 = (np.asarray(lattice, dtype=float) ** 2).sum(axis=1) * (2.0 * math.pi / box) ** 2
    vel = flow.velocities(pos)
    d_str = np.zeros((pos.shape[0], 3), dtype=complex)
    d_ohm = np.zeros_like(d_str)
    v = np.zeros_like(d_str)
    for part, coef in ((1.0, b), (1j, -1j * b)):
        B = fourier_field(pos, lattice, coef, box)  # Re v, then Im v
        v += part * B
        r = rates_on_load(load, B, vel, eta=eta, corrected=corrected, sigma_h=0.0, sigma_p=0.0,
                          sigma_divv=0.0, normalised_laplacian=normalised_laplacian,
                          omega_floor=omega_floor)
        # Lagrangian rates of B from those of B/rho: dB/dt = rho d(B/rho)/dt - B div v.
        scheme_str = rho[:, None] * r["str"] - B * r["divv"][:, None]
        d_str += part * (scheme_str - _exact_stretching(flow, pos, B, box))
        exact_ohm = eta * fourier_field(pos, lattice, -k2[:, None] * coef, box)
        d_ohm += part * (rho[:, None] * r["ohm"] - exact_ohm)
    V = load.mass / rho
    wf = fourier_field(pos, lattice, w, box) + 1j * fourier_field(pos, lattice, -1j * w, box)
    return EigenvalueShift(stretching=first_order_shift(wf, d_str, v, V),
                           ohmic=first_order_shift(wf, d_ohm, v, V))
