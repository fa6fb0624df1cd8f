"""Gravity flavour ``pm`` as the engine sees it: the [Gravity] parameters resolved once,
the solver over the run's box (PM alone, or P3M with Gravity:short_range = 'p3m'), and the
hooks of the step.

``accelerations`` takes every particle store of the rank (gas, dark matter) at once, so
one mesh (and one pair sum) holds the mass of all of them, and returns -grad phi for each
(the Newtonian equation of motion dv/dt = a; a comoving run scales this acceleration by a
power of the scale factor, which is why it is kept apart from the hydro rates). Only this
class and the exchanges in parallel/ know that the particles' slabs and the mesh's differ.

The short range is a key of [Gravity] rather than a flavour of Scheme:gravity: it changes
neither the particles, the step nor the outputs' layout (only adds E_pot), and the other
[Gravity] keys keep their meaning, as in SWIFT, whose gravity is always mesh + short range.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..parallel.mesh_exchange import MeshExchange
from ..particles import DARK_MATTER, GAS, FieldSpec
from .p3m import P3MSolver
from .pm import PMSolver
from .softening import SpeciesSoftening
from .timestep import gravity_timestep

# The gas's gravitational part of its acceleration, kept for the time-step criterion
# (its total acceleration, hydro + magnetic + gravity, is the hydro module's "accel").
GAS_GRAVITY_FIELDS = (
    FieldSpec("grav_accel", "f8", 3, (0, 1, -2, 0, 0), -2.0, "GravAccelerations",
              "Gravitational accelerations (PM) at the last force evaluation", output_dtype="f4"),
)

# With time bins (TimeBins:scheme = 'bins', docs/time_bins.md) the mesh force is kicked on
# the top step and the pair force on each particle's own step, so the two parts are kept
# apart (restart state: a particle mid-step is kicked with what its last evaluation gave).
_MESH = FieldSpec("grav_mesh", "f8", 3, (0, 1, -2, 0, 0), -2.0, "GravMeshAccelerations",
                  "Long-range (mesh) part of the gravitational acceleration, from the last top-step "
                  "end (time bins)", state=True)
_SHORT = FieldSpec("grav_short", "f8", 3, (0, 1, -2, 0, 0), -2.0, "GravShortRangeAccelerations",
                   "Short-range (P3M pair) part of the gravitational acceleration at the particle's "
                   "last force evaluation (time bins)", state=True)
# A static run's gas accel holds hydro + gravity (as on the global step); a particle off the
# top bin is kicked with hydro + pairs on its own step, so the hydro part is kept too.
_HYDRO = FieldSpec("accel_hydro", "f8", 3, (0, 1, -2, 0, 0), -3.0, "HydroAccelerations",
                   "Hydrodynamic and magnetic part of the acceleration at the last force "
                   "evaluation (time bins without cosmology)", state=True)


def binned_gravity_fields(short_range: bool, gas: bool, cosmology: bool) -> tuple[FieldSpec, ...]:
    """The gravity fields a time-bin run adds to the gas (``gas``) or dark-matter store."""
    out = (_MESH,) + ((_SHORT,) if short_range else ())
    if gas and not cosmology:
        out += (_HYDRO,)
    return out


@dataclass
class PMGravity:
    solver: PMSolver | P3MSolver
    comm: object  # the run's communicator (parallel.comm), for the mesh exchange
    eta: float
    softenings: dict  # SWIFT particle type -> SpeciesSoftening
    # The pair potentials of the last force evaluation that had every particle as a target,
    # with the inputs they were summed from (``_keep_pair_potential``): the statistics'
    # E_pot at an output, where the step has just evaluated every particle, takes them
    # instead of the whole pair sum again (3.9 of the 5.3 s of E_pot on a clustered
    # 2 x 64^3 load; its values are the same bits).
    _pair_phi: tuple | None = field(default=None, repr=False)

    @classmethod
    def from_scene(cls, scene, box: np.ndarray, comm) -> "PMGravity":
        g = scene["Gravity"]
        box = np.asarray(box, dtype=np.float64)
        if not np.all(box == box[0]):
            raise ValueError(f"InitialConditions: box {box.tolist()} is not cubic; Scheme:gravity "
                             f"= 'pm' needs a cubic periodic box (allowed: equal sides)")
        n = g.mesh_side_length
        G = scene["PhysicalConstants"].G
        if g.short_range == "p3m":
            solver = P3MSolver(n, float(box[0]), G, g.assignment, g.a_smooth, g.r_cut_max,
                               g.gradient, comm=comm)
        else:
            solver = PMSolver(n, float(box[0]), G, g.assignment,
                              smoothing_scale=g.a_smooth * float(box[0]) / n, gradient=g.gradient,
                              comm=comm)
        # Without cosmology SWIFT reads the max_physical values alone (a = 1, comoving unset).
        comoving = scene["Scheme"].cosmology
        softenings = {
            DARK_MATTER: SpeciesSoftening(g.comoving_DM_softening if comoving else 0.0,
                                          g.max_physical_DM_softening),
            GAS: SpeciesSoftening(g.comoving_baryon_softening if comoving else 0.0,
                                  g.max_physical_baryon_softening)}
        return cls(solver, comm, g.eta, softenings)

    @property
    def short_range(self) -> bool:
        """Whether the solver sums the pairs below the mesh scale (P3M)."""
        return isinstance(self.solver, P3MSolver)

    @property
    def dm_softening(self) -> float:
        """The dark matter's softening without cosmology (its Softenings field)."""
        return self.softenings[DARK_MATTER].at(1.0)

    @property
    def gas_softening(self) -> float:
        return self.softenings[GAS].at(1.0)

    def _on_mesh_slabs(self, stores: dict, a: float, masks: dict | None = None):
        """Every particle of ``stores`` (type -> store) on the rank that owns its mesh
        planes, in (type, ID) order: (exchange, order, pos, mass, softening, keys, mask);
        ``masks`` (type -> bool per particle) travel along, mask is None without them."""
        sets = list(stores.items())
        pos = np.concatenate([st.pos for _, st in sets])
        mass = np.concatenate([st.mass for _, st in sets])
        kind = np.concatenate([np.full(st.n, t, dtype=np.uint64) for t, st in sets])
        ids = np.concatenate([st.ids for _, st in sets])
        eps = np.concatenate([np.full(st.n, self.softenings[t].at(a)) for t, st in sets])
        exchange = MeshExchange(self.comm, self.solver.mesh_owner(pos))
        extra = () if masks is None else (np.concatenate([masks[t] for t, _ in sets]),)
        pos, mass, ids, kind, eps, *extra = exchange.send(pos, mass, ids, kind, eps, *extra)
        order = np.lexsort((ids, kind))
        mask = extra[0][order] if extra else None
        return exchange, order, pos[order], mass[order], eps[order], (ids[order], kind[order]), mask

    @staticmethod
    def _per_store(exchange, order, values, stores: dict) -> list[np.ndarray]:
        """Results in (type, ID) order back to the particles' ranks, one array per store."""
        out = np.empty_like(values)
        out[order] = values
        out = exchange.back(out)
        return np.split(out, np.cumsum([st.n for st in stores.values()])[:-1])

    def accelerations(self, stores: dict, a: float = 1.0) -> list[np.ndarray]:
        """-grad phi for each store of ``stores`` (SWIFT type -> store: gas, dark matter), in
        the dict's order (collective over the ranks); ``a`` sets comoving softenings.

        The mesh sums the masses, and the pair sum the pairs, in the order of (type,
        particle ID), not of memory: the stores are re-sorted at pair-list builds and
        migrations, and a restart re-sorts them afresh, so a memory-order sum would change
        the round-off of every force with the history of the run."""
        exchange, order, pos, mass, eps, keys, _ = self._on_mesh_slabs(stores, a)
        if self.short_range:
            phi = np.empty(pos.shape[0])
            acc = self.solver.accelerations(pos, mass, eps, keys, pair_potential=phi)
            self._keep_pair_potential(pos, mass, eps, keys, phi)
        else:
            acc = self.solver.accelerations(pos, mass)
        return self._per_store(exchange, order, acc, stores)

    def mesh_accelerations(self, stores: dict, a: float = 1.0) -> list[np.ndarray]:
        """The mesh part of ``accelerations`` alone (PM: all of it), per store. Plus
        ``short_accelerations`` it is ``accelerations`` bit for bit: the solver adds the
        pairs to the mesh force in the same order."""
        exchange, order, pos, mass, _, _, _ = self._on_mesh_slabs(stores, a)
        pm = self.solver.pm if self.short_range else self.solver
        return self._per_store(exchange, order, pm.accelerations(pos, mass), stores)

    def short_accelerations(self, stores: dict, targets: dict, a: float = 1.0) -> list[np.ndarray]:
        """The pair part (P3M) of the acceleration of the particles marked in ``targets``
        (type -> bool per particle), zero for the others; every particle is a source."""
        if not self.short_range:
            raise ValueError("short_accelerations: needs Gravity:short_range = 'p3m'")
        exchange, order, pos, mass, eps, keys, mask = self._on_mesh_slabs(stores, a, targets)
        acc, phi = self.solver.pair_sums(pos, mass, eps, keys, target=mask)
        # A target's sum is the same bits with or without the mask, so with every particle
        # a target the potentials are those of an unmasked sum.
        self._keep_pair_potential(pos, mass, eps, keys, phi if mask.all() else None)
        return self._per_store(exchange, order, acc, stores)

    def _keep_pair_potential(self, pos, mass, eps, keys, phi) -> None:
        # The inputs are this call's own arrays (``_on_mesh_slabs`` gathers them afresh and
        # the solver reads them only): kept by reference, no copy on the force's path.
        self._pair_phi = None if phi is None else (pos, mass, eps, tuple(keys), phi)

    def _kept_pair_potential(self, pos, mass, eps, keys):
        """The kept pair potentials if they were summed from these inputs on every rank
        (collective: the ranks take the same path, since the pair sum exchanges ghosts)."""
        kept = self._pair_phi
        same = kept is not None and all(
            np.array_equal(x, y) for x, y in zip(kept[:3], (pos, mass, eps))) and all(
            np.array_equal(x, y) for x, y in zip(kept[3], keys))
        return kept[4] if self.comm.min(int(same)) else None

    def potential_energy(self, stores: dict, a: float = 1.0) -> float:
        """1/2 sum m phi over every particle of every rank (collective; an exact sum, so the
        same on any rank count), phi without each particle's own mesh term
        (P3MSolver.potential). In a comoving run phi is the comoving potential Phi_c."""
        if not self.short_range:
            raise ValueError("potential_energy: needs Gravity:short_range = 'p3m' (the PM-only "
                             "potential is softened at the mesh scale)")
        _, _, pos, mass, eps, keys, _ = self._on_mesh_slabs(stores, a)
        phi = self.solver.potential(pos, mass, eps, keys,
                                    pair_potential=self._kept_pair_potential(pos, mass, eps, keys))
        return 0.5 * float(self.comm.exact_sum(mass * phi))

    def timestep_limits(self, acc: np.ndarray, softening: float) -> np.ndarray:
        return gravity_timestep(acc, softening, self.eta)
