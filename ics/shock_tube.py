"""Particle loads for 1-D Riemann problems in a thin periodic 3-D box.

The tube is periodic in x with two mirrored interfaces: the left state fills
[0, L_x/2), the right state [L_x/2, L_x), so the Riemann problem at x = L_x/2 and its
mirror image at x = 0 (= L_x) evolve independently until their waves meet. Each
state is a cubic lattice with equal particle masses, its spacing set by its density;
the y and z extent is a common multiple of both spacings, so the lattices tile the
periodic cross-section. A density ratio must therefore be a perfect cube (8 for Sod
and Brio-Wu: spacings d and 2d).

``particle_load = "glass"`` tiles periodic glass cubes (ics.glass) of the
cross-section's side along x instead of lattices. Use it for anything that expands
or compresses along x: a cubic lattice stretched along one axis leaves the kernel
one lattice plane on either side, and its SPH density is then biased (measured:
+25 % after a two-fold 1-D expansion, uncorrectable by resolution because the
plane spacing over h is fixed by the compression, not by the particle number).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TubeLoad:
    pos: np.ndarray
    mass: float
    box: np.ndarray
    left: np.ndarray  # True for particles of the left state

    @property
    def n(self) -> int:
        return self.pos.shape[0]


def _lattice(nx, ny, nz, d, x0):
    ix, iy, iz = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    return np.stack([x0 + (ix.ravel() + 0.5) * d, (iy.ravel() + 0.5) * d,
                     (iz.ravel() + 0.5) * d], axis=1)


def _glass_slab(n_cross: int, W: float, length: float, x0: float, seed: int):
    from .glass import glass

    cube = glass(n_cross, W, seed=seed)
    copies = int(round(length / W))
    return np.concatenate([cube + np.array([x0 + c * W, 0.0, 0.0]) for c in range(copies)])


def two_state_tube(n_left: int, rho_left: float, rho_right: float, *, half_length: float = 1.0,
                   cross_cells: int = 6, particle_load: str = "lattice", seed: int = 1) -> TubeLoad:
    """``n_left`` particle spacings per ``half_length`` in the left state; ``cross_cells``
    right-state spacings across y and z (6 keeps the largest support with the default
    pair-list skin below half the cross-section). A glass load needs half_length to be
    a whole number of cross-sections (n_left a multiple of cross_cells times the
    spacing ratio)."""
    ratio = (rho_left / rho_right) ** (1.0 / 3.0)
    k = int(round(ratio))
    if abs(ratio - k) > 1e-9 or k < 1:
        raise ValueError(f"density ratio {rho_left / rho_right!r} is not a perfect cube of an "
                         "integer: the two lattices cannot tile a common cross-section")
    if n_left % k:
        raise ValueError(f"n_left = {n_left} must be a multiple of the spacing ratio {k}")
    d = half_length / n_left
    dR = k * d
    W = cross_cells * dR
    if particle_load == "glass":
        if n_left % (cross_cells * k):
            raise ValueError(f"a glass tube needs n_left = {n_left} to be a multiple of cross_cells "
                             f"times the spacing ratio, {cross_cells * k}")
        left = _glass_slab(cross_cells * k, W, half_length, 0.0, seed)
        right = _glass_slab(cross_cells, W, half_length, half_length, seed + 1)
    elif particle_load == "lattice":
        left = _lattice(n_left, cross_cells * k, cross_cells * k, d, 0.0)
        right = _lattice(n_left // k, cross_cells, cross_cells, dR, half_length)
    else:
        raise ValueError(f"particle_load {particle_load!r}: allowed 'lattice', 'glass'")
    pos = np.concatenate([left, right])
    mass = rho_left * d ** 3
    return TubeLoad(pos=np.ascontiguousarray(pos), mass=mass,
                    box=np.array([2.0 * half_length, W, W]),
                    left=np.arange(pos.shape[0]) < left.shape[0])


def load_density(pos: np.ndarray, mass: np.ndarray, box: np.ndarray, h_guess: np.ndarray,
                 kernel: str = "cubic_spline", eta: float = 1.2348):
    """SPH density and converged h of a load with per-particle h guesses."""
    from cosmo_spmhd.hydro.density import density_pass
    from cosmo_spmhd.kernels import Kernel
    from cosmo_spmhd.neighbours import build_pair_list

    K = Kernel.from_name(kernel)
    pos = np.ascontiguousarray(pos)
    h = np.array(h_guess, dtype=np.float64)
    n = pos.shape[0]
    rho, omega, n_ngb = np.empty(n), np.empty(n), np.empty(n)
    it = np.empty(n, dtype=np.int64)
    for _ in range(6):
        pairs = build_pair_list(pos, K.gamma * h, box, 0.25)
        if density_pass(K.kid, K.gamma, eta, 1e-6, pos, mass, box, pairs.offsets, pairs.nbr,
                        h, pairs.Hb, rho, omega, n_ngb, it) == 0:
            return rho, h
    raise RuntimeError("smoothing lengths did not settle inside the pair list")


@dataclass(frozen=True)
class TubeState:
    rho: float
    P: float
    v: tuple = (0.0, 0.0, 0.0)
    B: tuple = (0.0, 0.0, 0.0)


def _interface_distance(x: np.ndarray, length: float) -> np.ndarray:
    """Signed distance from the nearer interface (x = length/2 or its mirror x = 0 = length),
    positive in the right state."""
    half = 0.5 * length
    return np.where(x >= half, np.minimum(x - half, length - x), -np.minimum(half - x, x))


def write_tube_ics(path, n_left: int, left: TubeState, right: TubeState, gamma: float, *,
                   particle_load: str = "glass", cross_cells: int = 6, kernel: str = "cubic_spline",
                   eta: float = 1.2348, seed: int = 1, calibrate_mass: bool = True,
                   field_width: float = 0.0, equal_spacing: bool = False,
                   balance_pressure: bool = False, mu0: float = 1.0) -> TubeLoad:
    """IC file of a two-state tube. u is set from the state pressure and each particle's
    SPH density, so that P is exactly piecewise constant at t = 0: with u from the state
    density instead, the particles next to the interface start with a pressure error of
    up to a factor 2 (their SPH density mixes both states).

    ``field_width`` w > 0 replaces the jump of B at both interfaces by the profile
    B_left + (B_right - B_left) (1 + tanh(d / w)) / 2, d the signed distance from the
    nearer interface (positive in the right state); density and pressure keep their
    jumps. Why: a field reversal one particle wide is a current sheet that the
    artificial resistivity dissipates in the first steps, and the heat goes mostly into
    the entropy of the lighter gas (runs/mhd_tests/README.md, Brio-Wu).

    With ``balance_pressure`` (and w > 0) the thermal pressure inside the smoothed zone
    takes up what the magnetic pressure loses there, P + B^2 / (2 mu0) keeping each
    state's value: a reversal smoothed through B_t = 0 otherwise starts with a
    magnetic-pressure well of depth B_t^2 / (2 mu0), whose collapse sends pulses into
    both states.

    With ``calibrate_mass`` each state's particle mass is scaled so that the mean SPH
    density of its particles away from the interfaces equals the state density: the
    kernel sum over a glass underestimates its mass density by a fixed fraction (measured
    -0.44 % for the 12^3 glass with the cubic spline at eta = 1.2348), which no resolution
    removes and which was the largest single part of the Sod L1 error at n = 96.

    With ``equal_spacing`` both states share one load of n_left spacings per half-length
    and the density jump is carried by the particle masses: any density ratio, not only
    the cube of an integer (the isolated slow shock of runs/mhd_tests/slow_shock.py)."""
    from .ic_file import write_initial_conditions

    if field_width < 0.0:
        raise ValueError(f"field_width = {field_width}: must be >= 0 (0 for a jump)")
    if equal_spacing:
        t = two_state_tube(n_left, 1.0, 1.0, cross_cells=cross_cells,
                           particle_load=particle_load, seed=seed)
        mass = np.where(t.left, left.rho, right.rho) * t.mass
        spacing = np.full(t.n, t.mass ** (1 / 3))
    else:
        t = two_state_tube(n_left, left.rho, right.rho, cross_cells=cross_cells,
                           particle_load=particle_load, seed=seed)
        mass = np.full(t.n, t.mass)
        spacing = np.where(t.left, (t.mass / left.rho) ** (1 / 3), (t.mass / right.rho) ** (1 / 3))
    rho, h = load_density(t.pos, mass, t.box, eta * spacing, kernel, eta)
    d = _interface_distance(t.pos[:, 0], float(t.box[0]))
    if calibrate_mass:
        from cosmo_spmhd.kernels import Kernel

        # Two supports of the coarser state clear both interfaces (x = half and x = 0).
        margin = 2.0 * Kernel.from_name(kernel).gamma * float(h.max())
        far = np.abs(d) > margin
        for side, state in ((t.left, left), (~t.left, right)):
            sel = side & far
            if not sel.any():
                raise ValueError(f"tube of n_left = {n_left}: no particle of a state lies two "
                                 "supports from the interfaces; raise n_left")
            mass[side] *= state.rho / rho[sel].mean()
        rho, h = load_density(t.pos, mass, t.box, h, kernel, eta)
    side = t.left[:, None]
    P = np.where(t.left, left.P, right.P)
    u = P / ((gamma - 1.0) * rho)
    vel = np.where(side, np.asarray(left.v, float), np.asarray(right.v, float))
    if field_width > 0.0:
        frac = 0.5 * (1.0 + np.tanh(d / field_width))[:, None]
        B = np.asarray(left.B, float) + (np.asarray(right.B, float) - np.asarray(left.B, float)) * frac
        if balance_pressure:
            B_state = np.where(side, np.asarray(left.B, float), np.asarray(right.B, float))
            P = P + 0.5 * ((B_state ** 2).sum(axis=1) - (B ** 2).sum(axis=1)) / mu0
            u = P / ((gamma - 1.0) * rho)
    else:
        B = np.where(side, np.asarray(left.B, float), np.asarray(right.B, float))
    write_initial_conditions(path, t.box, t.pos, vel, mass, u, B=B, h=h, eta=eta)
    return t
