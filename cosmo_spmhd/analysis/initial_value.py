"""Exact continuation of a run's own field: from a snapshot on, what the induction equation
does to the same magnetic field.

A kinematic run started from a random seed spends a long time in its transient: the seed
projects on every mode, and at Rm = 20 in the ABC flow the leading (growing, +0.0046)
mode is overtaken for a long time by modes decaying at -0.05 and -0.07. Whether a
measured ln B_rms(t) has reached the eigenmode, and how much of its slope in a window is
numerical, cannot be read from the eigenvalue alone. Here the particle field of a
snapshot is projected on the Fourier-Galerkin basis of the spectral reference
(``cosmo_spmhd.reference_solver``) and evolved exactly, so the run and the exact evolution of the same
field can be put side by side over any window.

Projection: b_k = (1/V) sum_a V_a B_a exp(-i k . x_a) with V_a = m_a / rho_a, for the
modes of the reference's truncation; the part of b_k along k (the run's div B) is not
part of the solenoidal problem and is dropped (its share is returned). The mean field
b_0 is invariant but feeds the modes k = q of the velocity; it enters as a constant
source through one extra, constant unknown.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse

from ..reference_solver import (SQRT3, abc_default_nmax, abc_lattice, abc_operator,
                                abc_velocity, evolve_modes, fourier_coefficients,
                                solenoidal_basis)


@dataclass(frozen=True)
class Continuation:
    t: np.ndarray               # times (from the snapshot's time on)
    B_rms: np.ndarray           # exact B_rms(t) of the projected field
    projected_rms: float        # B_rms of the projected solenoidal field at t[0]
    particle_rms: float         # volume-weighted B_rms of the particles at t[0]
    longitudinal_fraction: float  # share of the Fourier power (|k| <= nmax) along k


def particle_fourier_coefficients(pos: np.ndarray, B: np.ndarray, volume: np.ndarray,
                                  lattice: np.ndarray, box: float) -> np.ndarray:
    """b_k (one row per lattice mode, complex (M, 3)) of the particle field in a cubic
    periodic box of side ``box``, with wavevectors 2 pi lattice / box."""
    kf = 2.0 * math.pi / box
    nmax = int(np.abs(lattice).max())
    span = np.arange(-nmax, nmax + 1)
    # exp(-i k.x) = product of per-axis phases, each tabulated once per particle.
    phase = [np.exp(-1j * kf * np.outer(span, pos[:, d])) for d in range(3)]
    w = volume[:, None] * B / box ** 3
    out = np.empty((lattice.shape[0], 3), dtype=complex)
    for kx in span:
        sel = np.nonzero(lattice[:, 0] == kx)[0]
        if sel.size == 0:
            continue
        px = phase[0][kx + nmax] * w.T                      # (3, N)
        e = phase[1][lattice[sel, 1] + nmax] * phase[2][lattice[sel, 2] + nmax]  # (S, N)
        out[sel] = e @ px.T
    return out


def abc_continuation(pos, B, volume, eta: float, t, box: float = 2.0 * math.pi,
                     A: float = 1 / SQRT3, Bc: float = 1 / SQRT3, C: float = 1 / SQRT3,
                     nmax: int | None = None) -> Continuation:
    """Exact B_rms(t) of the ABC flow (box 2 pi) started at t[0] from the particle field."""
    if not math.isclose(box, 2.0 * math.pi, rel_tol=1e-12):
        raise ValueError(f"box = {box!r}: the ABC reference is written for a 2 pi box")
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be an increasing 1-d array of at least two times")
    nmax = abc_default_nmax(math.sqrt(A * A + Bc * Bc + C * C) / eta) if nmax is None else nmax
    lattice = abc_lattice(nmax, "sphere")
    kphys = lattice.astype(float)
    bk = particle_fourier_coefficients(pos, B, volume, lattice, box)
    b0 = (volume[:, None] * B).sum(axis=0) / box ** 3
    e1, e2 = solenoidal_basis(kphys)
    khat = kphys / np.linalg.norm(kphys, axis=1)[:, None]
    longitudinal = np.abs(np.einsum("ij,ij->i", bk, khat)) ** 2
    total = (np.abs(bk) ** 2).sum(axis=1)
    n = lattice.shape[0]
    amp = np.zeros(2 * n + 1, dtype=complex)
    amp[0:2 * n:2] = np.einsum("ij,ij->i", bk, e1)
    amp[1:2 * n:2] = np.einsum("ij,ij->i", bk, e2)
    amp[-1] = 1.0
    L = abc_operator(eta, A, Bc, C, nmax=nmax, truncation="sphere")
    # The mean field drives the modes k = q: d b_q/dt gets i q x (v_q x b_0).
    ql, vq = fourier_coefficients(abc_velocity(A, Bc, C))
    index = {tuple(k): i for i, k in enumerate(lattice)}
    src = np.zeros(2 * n, dtype=complex)
    for q, v in zip(ql, vq):
        i = index.get(tuple(q))
        if i is None:
            continue
        f = 1j * np.cross(q.astype(float), np.cross(v, b0))
        src[2 * i] += np.dot(e1[i], f)
        src[2 * i + 1] += np.dot(e2[i], f)
    M = scipy.sparse.bmat([[L, scipy.sparse.csc_matrix(src[:, None])],
                           [None, scipy.sparse.csc_matrix((1, 1), dtype=complex)]]).tocsc()
    traj = evolve_modes(M, amp, t - t[0])
    power = np.sum(np.abs(traj[:, :-1]) ** 2, axis=1) + float(np.dot(b0, b0))
    projected = math.sqrt(float(np.sum(np.abs(amp[:-1]) ** 2) + np.dot(b0, b0)))
    particle = math.sqrt(float((volume * (B * B).sum(axis=1)).sum() / volume.sum()))
    return Continuation(t=t, B_rms=np.sqrt(power), projected_rms=projected,
                        particle_rms=particle,
                        longitudinal_fraction=float(longitudinal.sum() / total.sum()))
