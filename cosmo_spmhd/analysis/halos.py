"""Haloes of a periodic particle load: friends-of-friends groups, spherical-overdensity
masses and half-mass concentrations, and the expectations a halo catalogue is judged by
(the Sheth-Tormen mass function, the NFW profile in Fourier space).

Why a cosmological code needs them: at k > 0.2 / Mpc the z = 0 matter power is the
one-halo term, sum over haloes of M^2 |u(k|M)|^2 / (rho_m^2 V). In a box of 100-150 Mpc
that sum is carried by a handful of the rarest, most massive haloes, so a single box's
P(k) there scatters by tens of per cent around the ensemble mean (runs/cosmo/
halo_sampling.py). The catalogue tells a wrong force (haloes too few, too light or too
puffy) from a box that happens to hold few clusters.

Conventions: lengths in the caller's units (comoving), masses in the caller's units;
M_Delta is the mass inside the sphere, about the shrinking-sphere centre, whose mean
density is Delta times ``rho_ref`` (e.g. 200 times the mean matter density).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import cKDTree
from scipy.special import sici

__all__ = ["fof_groups", "Halo", "spherical_overdensity_haloes", "nfw_enclosed",
           "concentration_from_half_mass", "nfw_fourier", "sheth_tormen_multiplicity",
           "sheth_tormen_dndlnM"]

# Sheth & Tormen (1999, MNRAS 308, 119), eq. 10: A normalises the multiplicity to unit
# mass fraction; q = 0.707, p = 0.3; delta_c the spherical-collapse threshold in EdS.
ST_A, ST_Q, ST_P = 0.3222, 0.707, 0.3
DELTA_C = 1.686


def fof_groups(pos: np.ndarray, box: float, linking_length: float) -> tuple[np.ndarray, np.ndarray]:
    """Friends-of-friends groups of a periodic cube: (label per particle, size per label).

    Two particles closer than ``linking_length`` (usually b = 0.2 mean spacings) are in
    the same group; labels are 0..n_groups-1, sizes = np.bincount(labels)."""
    pos = np.mod(np.asarray(pos, dtype=np.float64), box)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"pos: shape {pos.shape}, expected (N, 3)")
    if not (math.isfinite(linking_length) and 0.0 < linking_length < 0.5 * box):
        raise ValueError(f"linking_length={linking_length!r}: must be finite, > 0 and < box / 2")
    n = pos.shape[0]
    # The tree's periodic wrap needs coordinates strictly below the box side.
    pos[pos >= box] = 0.0
    pairs = cKDTree(pos, boxsize=box).query_pairs(linking_length, output_type="ndarray")
    graph = sparse.coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])),
                              shape=(n, n))
    _, labels = csgraph.connected_components(graph, directed=False)
    return labels, np.bincount(labels)


@dataclass(frozen=True)
class Halo:
    centre: np.ndarray   # shrinking-sphere centre
    mass: float          # M_Delta
    radius: float        # R_Delta
    n_inside: int        # particles inside R_Delta
    half_mass_radius: float


def _wrap(d: np.ndarray, box: float) -> np.ndarray:
    return d - np.round(d / box) * box


def _shrinking_sphere(tree, pos, box, start, r0, n_stop=30, shrink=0.9):
    c = start.copy()
    r = r0
    while True:
        idx = tree.query_ball_point(c, r)
        if len(idx) < n_stop:
            return c
        c = np.mod(c + _wrap(pos[idx] - c, box).mean(axis=0), box)
        r *= shrink


def spherical_overdensity_haloes(pos, mass, box: float, labels, sizes, rho_ref: float,
                                 delta: float = 200.0, n_min: int = 100,
                                 search_radius: float | None = None) -> list[Halo]:
    """M_Delta, R_Delta and the half-mass radius of every FoF group with >= ``n_min``
    members, largest first. ``mass``: per particle (equal masses assumed for the
    half-mass count) or a scalar; ``search_radius``: the largest R_Delta looked for
    (default box / 10)."""
    pos = np.mod(np.asarray(pos, dtype=np.float64), box)
    pos[pos >= box] = 0.0
    m = float(np.mean(mass))
    rmax = box / 10.0 if search_radius is None else float(search_radius)
    tree = cKDTree(pos, boxsize=box)
    out = []
    members = np.argsort(labels, kind="stable")
    starts = np.concatenate([[0], np.cumsum(sizes)])
    for g in np.argsort(sizes)[::-1]:
        if sizes[g] < n_min:
            break
        mine = pos[members[starts[g]:starts[g + 1]]]
        com = np.mod(mine[0] + _wrap(mine - mine[0], box).mean(axis=0), box)
        extent = float(np.sqrt((_wrap(mine - com, box) ** 2).sum(axis=1).max()))
        c = _shrinking_sphere(tree, pos, box, com, max(extent, 1e-12))
        d = _wrap(pos[tree.query_ball_point(c, rmax)] - c, box)
        r = np.sort(np.sqrt((d * d).sum(axis=1)))
        enclosed = m * np.arange(1, r.size + 1)
        with np.errstate(divide="ignore"):
            dens = enclosed / (4.0 / 3.0 * math.pi * r ** 3)
        above = np.nonzero(dens >= delta * rho_ref)[0]
        if above.size == 0:
            continue
        n_in = int(above[-1]) + 1
        out.append(Halo(c, m * n_in, float(r[n_in - 1]), n_in, float(r[(n_in - 1) // 2])))
    return out


def nfw_enclosed(y):
    """m(y) = ln(1 + y) - y / (1 + y): NFW mass inside y scale radii, in 4 pi rho_s r_s^3."""
    y = np.asarray(y, dtype=np.float64)
    return np.log1p(y) - y / (1.0 + y)


def concentration_from_half_mass(x_half: float) -> float:
    """The NFW concentration c = R_Delta / r_s whose half-mass radius is ``x_half`` R_Delta.
    x_half falls from 1/sqrt(2) (c -> 0, the r^-1 cusp alone) to 0 (c -> infinity); the
    search covers c in [0.01, 1000]."""
    def half(c):
        return float(nfw_enclosed(c * x_half) / nfw_enclosed(c)) - 0.5
    lo, hi = 0.01, 1000.0
    if half(lo) > 0.0 or half(hi) < 0.0:
        raise ValueError(f"x_half={x_half!r}: no NFW concentration in [{lo}, {hi}] has it")
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if half(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def nfw_fourier(k, radius: float, concentration: float):
    """u(k): Fourier transform of the NFW profile truncated at ``radius``, normalised to its
    mass (u -> 1 as k -> 0); Cooray & Sheth (2002, Phys. Rep. 372, 1), eq. 81."""
    k = np.asarray(k, dtype=np.float64)
    c = float(concentration)
    x = k * radius / c
    x = np.where(x > 0.0, x, 1e-12)
    si1, ci1 = sici((1.0 + c) * x)
    si0, ci0 = sici(x)
    u = (np.sin(x) * (si1 - si0) - np.sin(c * x) / ((1.0 + c) * x)
         + np.cos(x) * (ci1 - ci0)) / nfw_enclosed(c)
    return np.where(k > 0.0, u, 1.0)


def sheth_tormen_multiplicity(nu):
    """f(nu) with dn/dln M = (rho_m / M) f(nu) |dln nu / dln M|, nu = delta_c / sigma(M);
    int f dln nu = 1 (all mass in haloes)."""
    nu = np.asarray(nu, dtype=np.float64)
    qn2 = ST_Q * nu * nu
    return ST_A * math.sqrt(2.0 * ST_Q / math.pi) * nu * (1.0 + qn2 ** -ST_P) * np.exp(-0.5 * qn2)


def sheth_tormen_dndlnM(M, sigma_of_M, rho_m: float, dlnM: float = 0.01):
    """Sheth-Tormen haloes per unit volume per unit ln M at masses ``M``; ``sigma_of_M`` maps
    one mass to the linear rms overdensity in the top hat holding it (at the snapshot's a)."""
    M = np.atleast_1d(np.asarray(M, dtype=np.float64))
    s = np.array([sigma_of_M(m) for m in M])
    s_up = np.array([sigma_of_M(m * math.exp(dlnM)) for m in M])
    dlnsigma = np.abs(np.log(s_up / s)) / dlnM
    return rho_m / M * sheth_tormen_multiplicity(DELTA_C / s) * dlnsigma
