"""P3MSolver: periodic softened gravity as the PM mesh's long range plus a pair sum.

    a = a_PM[exp(-k^2 r_s^2)] + a_pairs(r < r_cut),   r_s = a_smooth * box / n_mesh,
    r_cut = r_cut_max * r_s                          (SWIFT's Gravity:a_smooth, r_cut_max)

The mesh (pm.py) carries the Gaussian-filtered force, the pair sum (short_range.py) its
complement and the softening (softening.py, split.py; docs/gravity_p3m.md). Every rank
calls the solver collectively with the particles of its mesh slab (``owned``, as for
PMSolver); the pair sum also reads the other ranks' particles within r_cut of the slab,
which parallel/gravity_ghosts.py fetches.

Order of the sums: the pair sum adds a particle's terms in the order of its input rows
(short_range.py), owned particles and ghosts merged by ``keys`` (np.lexsort order, e.g.
(ids, species)). With keys, the result of a particle does not depend on how the particles
are spread over the ranks or stored: 2 ranks give the pair sums of 1 rank bitwise.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..parallel.gravity_ghosts import gravity_ghosts
from ..parallel.slabs import Slabs
from .pm import PMSolver
from .short_range import ShortRangeSolver
from .softening import PLUMMER_EQUIVALENT
from .split import INV_SQRT_PI


class P3MSolver:
    """Softened periodic gravity on an n_mesh^3 mesh plus pairs, over a cube of side ``box``.

    a_smooth   r_s in mesh cells (SWIFT's default 1.25)
    r_cut_max  r_cut in units of r_s (Gravity:r_cut_max holds the default and why)
    the other arguments as for PMSolver (assignment, gradient, comm, x_bounds, workers)
    """

    def __init__(self, n_mesh: int, box: float, G: float, assignment: str, a_smooth: float,
                 r_cut_max: float, gradient: str, comm=None, x_bounds=None, workers: int = 1):
        if not (math.isfinite(a_smooth) and a_smooth > 0.0):
            raise ValueError(f"a_smooth={a_smooth!r}: must be a finite number > 0 (the pair sum "
                             f"needs a filtered mesh)")
        if not (math.isfinite(r_cut_max) and r_cut_max > 0.0):
            raise ValueError(f"r_cut_max={r_cut_max!r}: must be a finite number > 0")
        self.pm = PMSolver(n_mesh, box, G, assignment, smoothing_scale=a_smooth * box / n_mesh,
                           gradient=gradient, comm=comm, x_bounds=x_bounds, workers=workers)
        pm = self.pm
        self.short = ShortRangeSolver(pm.box, pm.G, pm.smoothing_scale,
                                      r_cut_max * pm.smoothing_scale)
        edges = pm.layout.x_bounds * pm.dx
        edges[-1] = pm.box  # n * (box / n) need not be box to the last bit
        self.slabs = Slabs(edges)
        # Wall time of the parts of the last accelerations() call, for benchmarks.
        self.last_timings: dict[str, float] = {}

    # The PMSolver attributes that callers (pair_force.py, the scheme) read.
    box = property(lambda self: self.pm.box)
    dx = property(lambda self: self.pm.dx)
    G = property(lambda self: self.pm.G)
    smoothing_scale = property(lambda self: self.pm.smoothing_scale)
    r_cut = property(lambda self: self.short.r_cut)
    comm = property(lambda self: self.pm.comm)

    def owned(self, pos) -> np.ndarray:
        return self.pm.owned(pos)

    def mesh_owner(self, pos) -> np.ndarray:
        return self.pm.mesh_owner(pos)

    def pair_sums(self, pos, mass, softening, keys=None, target=None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Pair-sum accelerations and potentials of the given (owned) particles; with
        ``target`` (a mask over them) of those alone, zero elsewhere: the sources are
        always every particle, and a target's sum is the same bits either way (the time
        bins evaluate only the particles whose step ends)."""
        pos = np.asarray(pos, dtype=np.float64)
        n = pos.shape[0]
        support = PLUMMER_EQUIVALENT * np.broadcast_to(
            np.asarray(softening, dtype=np.float64), (n,))
        mass = np.asarray(mass, dtype=np.float64)
        comm = self.comm
        if keys is None:
            if comm.size > 1:
                raise ValueError("keys: required on more than one rank, to merge the ghosts "
                                 "into a rank-independent order (e.g. (ids, species))")
            return self.short.evaluate(pos, mass, support, target)
        keys = [np.asarray(k) for k in keys]
        x = np.mod(pos[:, 0], self.box)
        # The margin covers the rounding between the mesh-plane test of ownership and
        # physical slab edges; a ghost beyond the cut only costs a distance test.
        reach = self.r_cut * (1.0 + 1e-9)
        ghosts = gravity_ghosts(comm, self.slabs, x, reach, [pos, mass, support, *keys])
        n_ghost = ghosts[0].shape[0]
        every = [np.concatenate([a, g]) for a, g in zip([pos, mass, support, *keys], ghosts)]
        # Ghosts are sources only.
        mask = np.zeros(n + n_ghost, dtype=np.bool_)
        mask[:n] = True if target is None else target
        order = np.lexsort(every[3:])
        acc, pot = self.short.evaluate(every[0][order], every[1][order], every[2][order],
                                       mask[order])
        back = np.empty_like(order)
        back[order] = np.arange(order.size)
        mine = back[:n]
        return acc[mine], pot[mine]

    def accelerations(self, pos, mass, softening, keys=None, pair_potential=None) -> np.ndarray:
        """Softened -grad phi at the particles, shape (N, 3) (collective). ``softening``:
        the Plummer-equivalent eps, a scalar or one per particle; ``keys``: sort keys of
        the particles (np.lexsort order), required on more than one rank. ``pair_potential``
        (N,), if given, receives the pair sum's potentials, which ``potential`` can take
        instead of summing the pairs again."""
        t0 = time.perf_counter()
        acc = self.pm.accelerations(pos, mass)
        t1 = time.perf_counter()
        pair_acc, pair_phi = self.pair_sums(pos, mass, softening, keys)
        acc += pair_acc
        if pair_potential is not None:
            pair_potential[...] = pair_phi
        self.last_timings = {"mesh": t1 - t0, "pairs": time.perf_counter() - t1,
                             "pair_interactions": float(self.short.last_pairs)}
        return acc

    def potential(self, pos, mass, softening, keys=None, pair_potential=None) -> np.ndarray:
        """phi at the particles (N,) without the particle's own mesh term (collective);
        ``pair_potential``: the pair sum's part for these very inputs, from a force
        evaluation (``accelerations``, ``pair_sums``), if the caller has it.

        The mesh potential at a particle holds its own filtered mass, -G m / (sqrt(pi) r_s)
        in the continuum (split.mesh_potential_over_u at 0); that term is removed, what
        stays of the particle's own images and the neutralising background is a constant
        per unit mass, so that 1/2 sum m phi changes as the pair energy does."""
        phi = self.pm.potential(pos, mass)
        phi += self.G * np.asarray(mass, dtype=np.float64) * (INV_SQRT_PI / self.smoothing_scale)
        phi += self.pair_sums(pos, mass, softening, keys)[1] if pair_potential is None \
            else pair_potential
        return phi
