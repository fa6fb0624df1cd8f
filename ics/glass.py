"""Glass-like uniform particle loads (paper section 3.1.2, footnote 2).

Footnote 2 of the paper obtains a glass "by starting with particles in a cubic
grid lattice with small perturbations ..., with no pressure gradients or
velocities and by letting particles move under numerical forces to a
configuration where the kinetic energy does not change any more". We do the
same with a damped, over-relaxed particle-shifting iteration:

* start: uniformly random (Poisson) positions, Generator(PCG64(seed)). The
  footnote starts from a perturbed lattice; we measured that a lattice start
  leaves memory: from one-particle-per-cell jitter (``perturbed_lattice`` with
  amplitude 1/2, which itself has no Bragg peaks) the relaxed 32^3 load has a
  structure factor S = 2.4-7.6 at the three lattice vectors G = 2 pi n_side / L
  against 0.7 in generic directions at the same |k| - the relaxation partly
  re-orders along the lattice axes. A Poisson start relaxes to the same density
  rms in the same number of iterations and carries no lattice information at all;
* step (heavy-ball / damped dynamics, all particles at once, gather form):

      v_a <- mu v_a - C h^2 <grad n>_a / n_mean,     |v_a| <= cap * spacing,
      x_a <- x_a + v_a   (wrapped into the box),

  with <grad n>_a = sum_b grad_a W(r_ab, h), the gradient of the SPH number
  density at fixed h = eta * spacing (spacing = L / n_side), i.e. each particle
  moves down the number-density gradient (the SPH <grad 1> of a uniform-mass
  load); it is the SPH pressure force of a gamma = 2 polytrope, so the iteration
  is gradient descent with momentum on the pair energy sum_ab W_ab;
  C = 0.5, mu = 0.8 and cap = 0.1 were chosen by measurement: C = 1 or 2
  without momentum oscillates and stalls at ~2.5e-2 rms, C = 0.5 without
  momentum reaches the same 3e-3 as with it but needs ~3x more iterations;
* stop: the rms relative fluctuation of the number density n_a (computed in the
  same pass) has not improved by more than ``tol`` = 1 % over the last ``window``
  = 25 iterations, or ``max_iter`` iterations; the best configuration seen is
  returned.

A version that instead descends the density *variance* sum_a (n_a - n_mean)^2
reaches a far lower rms (1e-4 at 16^3) but does so by re-crystallising towards
the starting lattice (structure factor at the lattice vectors ~100) with close
pairs (0.26 spacing), so it is not used.

Generation is done in the unit box and scaled by ``box``; results are cached as
``.npy`` (see ``ics.cache``) under ``<cache>/glass/``, keyed by n_side, kernel,
eta, seed and ``ALGORITHM_VERSION`` (the box only scales the unit glass, so one
entry serves every box size).
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numba as nb
import numpy as np

from cosmo_spmhd.kernels import Kernel, kernel_terms
from cosmo_spmhd.neighbours import build_pair_list, min_image
from cosmo_spmhd.particle_load import prepare_load

from . import cache as _cache
from .lattice import box_sides, check_n_side, random_positions, wrap

# 1: lattice start; 2: Poisson start, unsorted; 3: Poisson start in cell order
ALGORITHM_VERSION = 3

# Relaxation controls (measured; see module docstring).
STEP_COEF = 0.5        # C in dx = -C h^2 <grad n> / n_mean
MOMENTUM = 0.8         # mu, heavy-ball damping factor
CAP = 0.1              # largest displacement per iteration, in units of the spacing
SKIN = 0.3             # pair-list skin (fraction of the support)
TOL = 0.01             # stop when the best rms improved by less than this ...
WINDOW = 25            # ... over this many iterations
MAX_ITER = 1000


def _kernel(kernel) -> Kernel:
    return kernel if isinstance(kernel, Kernel) else Kernel.from_name(kernel)


@nb.njit(parallel=True, cache=True)
def _relax_step(kid, H, coef, cap, mu, pos, box, offsets, nbr, vel, new_pos, n_out):
    """One damped shifting step; writes only to particle a (vel, new_pos, n_out).

    n_out[a] = sum_b W(r_ab, H) (self included) at the positions *before* the step.
    """
    n = pos.shape[0]
    H2 = H * H
    W0, _, _ = kernel_terms(kid, 0.0, H)
    for a in nb.prange(n):
        xa = pos[a, 0]
        ya = pos[a, 1]
        za = pos[a, 2]
        na = W0
        gx = 0.0
        gy = 0.0
        gz = 0.0
        for k in range(offsets[a], offsets[a + 1]):
            b = nbr[k]
            # r_ab = r_a - r_b; grad_a W_ab = dW/dr r_ab / r
            dx = min_image(xa - pos[b, 0], box[0])
            dy = min_image(ya - pos[b, 1], box[1])
            dz = min_image(za - pos[b, 2], box[2])
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < H2:
                r = math.sqrt(r2)
                W, dWdr, _ = kernel_terms(kid, r, H)
                na += W
                if r > 0.0:
                    f = dWdr / r
                    gx += f * dx
                    gy += f * dy
                    gz += f * dz
        n_out[a] = na
        vx = mu * vel[a, 0] - coef * gx
        vy = mu * vel[a, 1] - coef * gy
        vz = mu * vel[a, 2] - coef * gz
        v = math.sqrt(vx * vx + vy * vy + vz * vz)
        if v > cap:
            s = cap / v
            vx *= s
            vy *= s
            vz *= s
        vel[a, 0] = vx
        vel[a, 1] = vy
        vel[a, 2] = vz
        x = xa + vx
        y = ya + vy
        z = za + vz
        # |v| <= cap < L, so one wrap suffices; guard the x == L rounding case.
        if x < 0.0:
            x += box[0]
        if x >= box[0]:
            x -= box[0]
        if y < 0.0:
            y += box[1]
        if y >= box[1]:
            y -= box[1]
        if z < 0.0:
            z += box[2]
        if z >= box[2]:
            z -= box[2]
        new_pos[a, 0] = x if x >= 0.0 else 0.0
        new_pos[a, 1] = y if y >= 0.0 else 0.0
        new_pos[a, 2] = z if z >= 0.0 else 0.0


def _rms(x: np.ndarray) -> float:
    m = x.mean()
    return float(np.sqrt(np.mean((x - m) ** 2)) / m)


def relax_glass(pos: np.ndarray, kernel="cubic_spline", eta: float = 1.2348, *,
                max_iter: int = MAX_ITER, tol: float = TOL, window: int = WINDOW,
                coef: float = STEP_COEF, momentum: float = MOMENTUM, cap: float = CAP,
                skin: float = SKIN) -> tuple[np.ndarray, dict]:
    """Relax positions in the unit box towards a uniform glass; returns (pos, info).

    ``info`` holds iterations, pair-list builds, the final and initial number
    density rms, the rms every 10 iterations and the wall time.
    """
    t0 = time.perf_counter()
    K = _kernel(kernel)
    box = np.ones(3)
    pos = np.ascontiguousarray(pos, dtype=np.float64).copy()
    n = pos.shape[0]
    spacing = n ** (-1.0 / 3.0)
    h = eta * spacing
    H = K.gamma * h
    H_arr = np.full(n, H)
    pl = build_pair_list(pos, H_arr, box, skin=skin)
    builds = 1
    vel = np.zeros_like(pos)
    new = np.empty_like(pos)
    n_dens = np.empty(n)
    step_coef = coef * h * h / n  # C h^2 / n_mean (n_mean = N in the unit box)
    best = np.inf
    best_pos = pos.copy()
    ref = np.inf
    since = 0
    history = []
    it = 0
    first = float('nan')
    for it in range(1, max_iter + 1):
        if not pl.valid(H_arr, pl.max_displacement(pos, box)):
            pl = build_pair_list(pos, H_arr, box, skin=skin)
            builds += 1
        _relax_step(K.kid, H, step_coef, cap * spacing, momentum, pos, box,
                    pl.offsets, pl.nbr, vel, new, n_dens)
        r = _rms(n_dens)  # of `pos`, before this step
        if it == 1:
            first = r
        if it % 10 == 1:
            history.append(r)
        if r < best:
            best = r
            best_pos[:] = pos
        if r < ref * (1.0 - tol):
            ref = r
            since = 0
        else:
            since += 1
            if since >= window:
                break
        pos, new = new, pos
    info = dict(iterations=it, builds=builds, n_rms_initial=first, n_rms=best,
                n_rms_every_10=history, seconds=time.perf_counter() - t0,
                converged=bool(since >= window))
    return best_pos, info


def glass_path(n_side: int, kernel="cubic_spline", eta: float = 1.2348, seed: int = 1) -> Path:
    K = _kernel(kernel)
    name = f"glass_n{int(n_side)}_{K.name}_eta{float(eta)!r}_seed{int(seed)}_v{ALGORITHM_VERSION}.npy"
    return _cache.cache_dir("glass") / name


def generate_glass(n_side: int, kernel="cubic_spline", eta: float = 1.2348,
                   seed: int = 1) -> tuple[np.ndarray, dict]:
    """Uncached unit-box glass of n_side^3 particles: (pos in [0,1)^3, info)."""
    n = check_n_side(n_side)
    start = random_positions(n ** 3, 1.0, seed)
    # Cell order (cells of ~2 spacings, x slowest): neighbours are then close in
    # memory during the relaxation, and the returned load keeps that locality.
    nc = max(1, n // 2)
    c = np.minimum((start * nc).astype(np.int64), nc - 1)
    start = start[np.argsort((c[:, 0] * nc + c[:, 1]) * nc + c[:, 2], kind="stable")]
    return relax_glass(start, kernel, eta)


def glass(n_side: int, box, *, kernel="cubic_spline", eta: float = 1.2348, seed: int = 1,
          cache: bool = True) -> np.ndarray:
    """A uniform glass-like load of n_side^3 particles in [0, L)^3, float64 (n^3, 3).

    The glass is made in the unit box and scaled by ``box`` (a scalar or three
    side lengths; a non-cubic box stretches the glass anisotropically). With ``cache`` the unit glass is read from / written to
    ``<cache>/glass/`` (see ``glass_path``).
    """
    n = check_n_side(n_side)
    b = box_sides(box)
    K = _kernel(kernel)
    path = glass_path(n, K, eta, seed)
    unit = None
    if cache:
        unit = _cache.load_array(path)
        if unit is not None and not (unit.shape == (n ** 3, 3) and unit.dtype == np.float64
                                     and np.all(unit >= 0.0) and np.all(unit < 1.0)):
            unit = None
    if unit is None:
        unit, info = generate_glass(n, K, eta, seed)
        if cache:
            meta = dict(n_side=n, kernel=K.name, eta=float(eta), seed=int(seed),
                        algorithm_version=ALGORITHM_VERSION, **info)
            _cache.save_array(path, unit, meta)
    return wrap(unit * b, b)


# ----------------------------------------------------------------------------
# SPH density and load-quality diagnostics
# ----------------------------------------------------------------------------

def sph_density(pos: np.ndarray, box, kernel="cubic_spline", eta: float = 1.2348):
    """SPH density of a load with h iterated to the target (see ``prepare_load``)."""
    return prepare_load(pos, box_sides(box), kernel=kernel, eta=eta, h_tolerance=1e-6, skin=0.2)


@nb.njit(parallel=True, cache=True)
def _grad_one(kid, gamma, pos, mass, rho, h, box, offsets, nbr, out):
    """<grad 1>_a = sum_b m_b / rho_b grad_a W_ab(h_a) (zero for an ideal load)."""
    n = pos.shape[0]
    for a in nb.prange(n):
        Ha = gamma * h[a]
        H2 = Ha * Ha
        gx = 0.0
        gy = 0.0
        gz = 0.0
        for k in range(offsets[a], offsets[a + 1]):
            b = nbr[k]
            dx = min_image(pos[a, 0] - pos[b, 0], box[0])
            dy = min_image(pos[a, 1] - pos[b, 1], box[1])
            dz = min_image(pos[a, 2] - pos[b, 2], box[2])
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < H2 and r2 > 0.0:
                r = math.sqrt(r2)
                _, dWdr, _ = kernel_terms(kid, r, Ha)
                f = mass[b] / rho[b] * dWdr / r
                gx += f * dx
                gy += f * dy
                gz += f * dz
        out[a, 0] = gx
        out[a, 1] = gy
        out[a, 2] = gz


def grad_one(pos, box, state, kernel="cubic_spline") -> np.ndarray:
    K = _kernel(kernel)
    out = np.empty((pos.shape[0], 3))
    _grad_one(K.kid, K.gamma, np.ascontiguousarray(pos, dtype=np.float64), state.mass,
              state.rho, state.h, box_sides(box), state.pairs.offsets, state.pairs.nbr, out)
    return out


def nearest_separation(pos, box) -> np.ndarray:
    """Distance from each particle to its nearest (periodic) neighbour."""
    from scipy.spatial import cKDTree

    b = box_sides(box)
    tree = cKDTree(pos, boxsize=b)
    d, _ = tree.query(pos, k=2)
    return d[:, 1]


def lattice_memory(pos, box, n_side: int) -> float:
    """max over the 3 axes of S(G) = |sum_a exp(i G x_a)|^2 / N at G = 2 pi n_side / L.

    N for the cubic lattice, ~1 for a Poisson load; a glass has S(G) = O(1).
    """
    b = box_sides(box)
    n = pos.shape[0]
    s = 0.0
    for d in range(3):
        ph = np.exp(2j * np.pi * n_side * pos[:, d] / b[d])
        s = max(s, float(np.abs(ph.sum()) ** 2 / n))
    return s


def load_quality(pos, box, kernel="cubic_spline", eta: float = 1.2348) -> dict:
    """Figures of merit of a uniform load (equal masses).

    rho_rms: rms of rho / <rho> - 1 with the SPH density (``density_pass``);
    rho_maxdev: max |rho / <rho> - 1|; min_sep, mean_sep: nearest-neighbour
    distances in units of the mean spacing (V/N)^(1/3); grad1_h: mean over
    particles of |<grad 1>_a| h_a; S_lattice: ``lattice_memory`` at the
    cubic-lattice vectors of n_side = round(N^(1/3)).
    """
    b = box_sides(box)
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    n = pos.shape[0]
    st = sph_density(pos, b, kernel, eta)
    dev = st.rho / st.rho.mean() - 1.0
    spacing = (b.prod() / n) ** (1.0 / 3.0)
    sep = nearest_separation(pos, b) / spacing
    g1 = grad_one(pos, b, st, kernel)
    n_side = int(round(n ** (1.0 / 3.0)))
    return dict(
        rho_rms=float(np.sqrt(np.mean(dev * dev))),
        rho_maxdev=float(np.abs(dev).max()),
        min_sep=float(sep.min()),
        mean_sep=float(sep.mean()),
        grad1_h=float(np.mean(np.sqrt((g1 * g1).sum(axis=1)) * st.h)),
        S_lattice=lattice_memory(pos, b, n_side),
    )
