"""The simulation driver: set-up from a scene, the step, outputs, restarts.

The step is SWIFT's kick-drift-kick with a global time step. For a kinematic
scene (hydro none, prescribed velocity) it is

    Y <- Y + dt/2 R                 (half kick of B/rho and psi/c_h with the old rates)
    x <- midpoint drift along v_f;  Y_pred = Y + dt/2 R
    density at the new positions  ->  B, c_h, psi from Y_pred
    induction pass                 ->  new rates R
    Y <- Y + dt/2 R                 (second half kick)

which for the linear induction equation is Heun's second-order method with one
force evaluation per step. With ``PrescribedVelocity:density = 'lagrangian'`` the density
pass runs at the start only: every particle keeps its rho and h (``hydro/none.py``). No
momentum or energy equation runs in these scenes.
Modules a scene does not enable are not constructed, so they cost nothing: an
evolved-velocity scene (hydro 'sphenix') takes its step from ``evolved.py``, and a
kinematic scene never imports the hydro force pass.

Every run, serial or under MPI, goes through the slab domain (``parallel/domain.py``):
the store holds a rank's owned particles, each pass reads them followed by ghosts
refreshed with the fields the pass declares, and particles migrate at every pair-list
build. On one rank there are no ghosts and nothing moves. Decisions that change what
is computed (list rebuilds, redone density passes, the time step, errors) are reduced
over ranks, so every rank takes them together and the result does not depend on the
number of ranks.
"""
from __future__ import annotations

import functools
import math
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .errors import OutputError, SimulationError  # noqa: F401 (part of the engine's API)
from .forcing import PrescribedFlow, drift_midpoint, flow_velocity
from .hydro.density import predict_smoothing_lengths
from .hydro.none import DensityOnly
from .kernels import Kernel
from .mhd.scheme import DirectInduction
from .neighbours import GridChoice, SupportRows, build_pair_list, spatial_order
from .parallel.comm import SerialComm, world
from .parallel.domain import SlabDomain
from .run_control import STOP_REASONS, STOP_SIGNAL, WRITE_RESTART, RunControl
from .particles import DARK_MATTER, DARK_MATTER_FIELDS, GAS, ParticleStore
from .summary import TIMESTEP_COLUMNS, GlobalSummary, bins_summary, dark_matter_summary, \
    rank_statistics_columns, rank_statistics_row, statistics_columns, timestep_row
from .timestep import TimestepChoice, cfl_limit, choose, steps_to_output


class PassTimers(dict):
    """Accumulated wall seconds per pass (set-up, density, induction, neighbours, drift,
    outputs, ...), from the moment the timers are made.

    Exclusive: a pass timed inside another (ghosts inside neighbours, induction inside the
    force step) is counted in its own entry only, so the entries add up to the time spent
    in timed code, and with every phase of a run timed, to ``elapsed()``."""

    def __init__(self):
        super().__init__()
        self.started = time.perf_counter()
        self._open = []  # per open timer: [name, start, seconds its closed nested timers took]

    @contextmanager
    def __call__(self, name: str):
        entry = [name, time.perf_counter(), 0.0]
        self._open.append(entry)
        try:
            yield
        finally:
            self._open.pop()
            took = time.perf_counter() - entry[1]
            self[name] = self.get(name, 0.0) + took - entry[2]
            if self._open:
                self._open[-1][2] += took

    def elapsed(self) -> float:
        """Wall seconds since the timers were made."""
        return time.perf_counter() - self.started

    def so_far(self) -> dict[str, float]:
        """The seconds per pass up to now, the open timers' share included (a statistics
        line is written from inside its own timer)."""
        now = time.perf_counter()
        out = dict(self)
        for k, (name, t0, inner) in enumerate(self._open):
            child = now - self._open[k + 1][1] if k + 1 < len(self._open) else 0.0
            out[name] = out.get(name, 0.0) + (now - t0) - inner - child
        return out


def timed_pass(name: str):
    """Decorator of a Simulation method: its calls count under ``name`` in ``self.timers``,
    wherever they are made from (set-up, step, output)."""
    def decorate(method):
        @functools.wraps(method)
        def timed(self, *args, **kwargs):
            with self.timers(name):
                return method(self, *args, **kwargs)
        return timed
    return decorate


# Largest growth of the magnetic energy in one step before a run is stopped as unstable.
RUNAWAY_GROWTH = 4.0



@dataclass
class RunState:
    time: float
    step: int = 0
    dt: float = 0.0
    criterion: str = ""
    next_statistics: float = 0.0
    next_snapshot: float = 0.0
    snapshot_count: int = 0
    list_builds: int = 0
    diffusion_stages: int = 0  # RKL2 products of the Ohmic operator (MHD:diffusion_integrator)
    cleaning_substeps: int = 0  # Verlet substeps of the Dedner terms (MHD:cleaning_integrator)
    wall_start: float = field(default_factory=time.perf_counter)
    # Why run() returned before time_end ('' when it reached it or max_steps), and the
    # restart file it wrote then.
    stopped: str = ""
    restart_file: str = ""


class Simulation:
    """One run of one scene; ``run()`` integrates to TimeIntegration:time_end."""

    def __init__(self, scene, output_dir: str | os.PathLike, *, restart: str | None = None,
                 log=print, comm=None, progress_every: float = 10.0):
        # Every wall second of the run from here on is in one of the timers (exclusive);
        # the set-up's work outside the passes it runs is "setup".
        self.timers = PassTimers()
        with self.timers("setup"):
            self.scene = scene
            self.comm = comm if comm is not None else world()
            self.log = log if self.comm.rank == 0 else (lambda *a, **k: None)
            self.output_dir = Path(output_dir)
            _check_writable(self.output_dir, self.comm.rank)
            self.progress_every = progress_every
            self.control = RunControl.from_scene(scene)
            scheme = scene["Scheme"]
            kinematic = (scheme.hydro, scheme.velocity) == ("none", "prescribed")
            evolved = (scheme.hydro, scheme.velocity) == ("sphenix", "evolved")
            # Dark matter alone under PM gravity: no gas, so no SPH pass of any kind.
            gravity_only = (scheme.hydro, scheme.mhd, scheme.velocity, scheme.gravity) == \
                ("none", "none", "evolved", "pm")
            if not (kinematic or evolved or gravity_only) or \
                    (scheme.mhd != "direct_induction" and not gravity_only):
                raise NotImplementedError(
                    f"Scheme hydro={scheme.hydro!r}, mhd={scheme.mhd!r}, "
                    f"velocity={scheme.velocity!r}: this version runs kinematic scenes (hydro "
                    "'none', velocity 'prescribed') and evolved scenes (hydro 'sphenix', velocity "
                    "'evolved'), both with mhd 'direct_induction' (for pure hydrodynamics keep mhd "
                    "'direct_induction' with B = 0), and gravity-only scenes (hydro 'none', mhd "
                    "'none', velocity 'evolved', gravity 'pm')")
            if (evolved or gravity_only) and scene["InitialConditions"].particle_load != "file":
                raise NotImplementedError(
                    "InitialConditions:particle_load = "
                    f"{scene['InitialConditions'].particle_load!r}: an evolved-velocity scene reads "
                    "its initial velocities, internal energies and B (and its dark matter) from an "
                    "IC file; allowed: 'file'")
            self.evolved = evolved
            self.has_gas = not gravity_only
            # TimeBins:scheme = 'bins': the time line of the hierarchy (time_bins.py); None:
            # one global step.
            self.bins = None
            if (evolved or gravity_only) and scene["TimeBins"].scheme == "bins":
                from .time_bins import TimeLine

                self.bins = TimeLine(max_delta=scene["TimeBins"].neighbour_max_delta_bin)
            self.kernel = self.hydro = self.mhd = self.flow = None
            # The Ohmic and Dedner operators of the last pass, when they are integrated apart
            # (MHD:diffusion_integrator = 'rkl2', MHD:cleaning_integrator = 'substeps'), and
            # its pairs with their unit Ohmic coefficients (MHD:resistivity = 'ow_adaptive').
            self._ohmic = self._cleaning = self._ohmic_unit = None
            if self.has_gas:
                sph = scene["SPH"]
                self.kernel = Kernel.from_name(sph.kernel)
                self.cfl = sph.CFL_condition
                self.skin = sph.neighbour_skin
                if evolved:
                    from .hydro.sphenix import Sphenix

                    self.hydro = Sphenix.from_scene(scene)
                else:
                    self.hydro = DensityOnly.from_scene(scene)
                self.mhd = DirectInduction.from_scene(scene, keep_terms=scheme.metrics)
                self.flow = None if evolved else _flow_from_scene(scene)
            # Built once the box is known (from the IC or restart file); None: not a module of
            # this scene, which then never imports gravity.
            self.gravity = None
            self.dm = None  # the dark-matter store, when the IC file has dark matter
            ti = scene["TimeIntegration"]
            # Scheme:cosmology: the run variable is ln a (cosmology/step.py); else the time.
            self.cosmology = None
            if scheme.cosmology:
                from .cosmology.step import ComovingIntegration

                try:
                    self.cosmology = ComovingIntegration.from_scene(scene)
                except ValueError as err:
                    raise SimulationError(f"{scene.path}: {err}") from None
            self.time_end = ti.time_end if self.cosmology is None else self.cosmology.time_end
            # The kick and drift factors of a step on the time bins' integer time line.
            self.bin_factors = None
            if self.bins is not None:
                if self.cosmology is None:
                    from .time_bins import StaticFactors

                    self.bin_factors = StaticFactors()
                else:
                    from .cosmology.bins import ComovingFactors

                    self.bin_factors = ComovingFactors(self.cosmology.cosmology)
            self.dt_max = ti.dt_max
            self.dt_min = ti.dt_min
            self._magnetic_energy = None  # of the last checked step (runaway check)
            self.max_steps = ti.max_steps
            ic = scene["InitialConditions"]
            self.box = np.full(3, float(ic.box_size))
            self.pairs = None
            self.domain = SlabDomain(self.comm, self.box,
                                     scene["DomainDecomposition"].rebalance_threshold)
            if restart is None:
                self.store = self._initial_conditions()
                self.state = RunState(time=ti.time_begin if self.cosmology is None
                                      else self.cosmology.time_begin)
                if self.cosmology is not None:
                    self._comoving_initial_conditions(self.cosmology.a_begin)
                self._build_gravity()
                self._prepare(first=True)
                self.state.next_statistics = self.state.time
                # A comoving run starts its snapshots at a_begin (Snapshots:time_first unused).
                self.state.next_snapshot = self.state.time if self.cosmology is not None else \
                    max(self.state.time, scene["Snapshots"].time_first)
            else:
                self._exact_momenta: set[int] = set()  # types whose file held CanonicalMomenta
                self.store, self.state = self._from_restart(restart)
                if self.cosmology is not None:
                    self.cosmology.to_canonical([st for t, st in self.stores().items()
                                                 if t not in self._exact_momenta],
                                                math.exp(self.state.time))
                self._build_gravity()
                self._prepare(first=False)
            self.summary = self.rank_summary = None
            if self.has_gas:
                self.summary = GlobalSummary(self.mhd.mu0, self.comm, metrics=self.mhd.keep_terms,
                                             hydro=self.hydro if self.evolved else None,
                                             eta_floor=None if self.mhd.adaptive is None
                                             else self.mhd.eta)
                self.rank_summary = GlobalSummary(self.mhd.mu0, SerialComm(),
                                                  metrics=self.mhd.keep_terms)
            self._metrics_step = -1
            self._open_statistics(restart_time=None if restart is None else self.state.time)

    # ------------------------------------------------------------------ set-up
    def _allocate(self, n: int) -> ParticleStore:
        specs = tuple(self.hydro.fields) + tuple(self.mhd.fields)
        if self.scene["Scheme"].gravity == "pm":
            from .gravity.scheme import GAS_GRAVITY_FIELDS

            specs += GAS_GRAVITY_FIELDS + self._binned_gravity_fields(gas=True)
        if self.bins is not None:
            from .time_bins import binned_field_specs

            specs = binned_field_specs(specs)
        return ParticleStore.allocate(n, specs)

    def _binned_gravity_fields(self, gas: bool) -> tuple:
        """With time bins, the mesh and pair parts of gravity apart (binned_gravity.py)."""
        if self.bins is None or self.scene["Scheme"].gravity != "pm":
            return ()
        from .gravity.scheme import binned_gravity_fields

        return binned_gravity_fields(self.scene["Gravity"].short_range == "p3m", gas,
                                     self.cosmology is not None)

    def _dark_matter_specs(self) -> tuple:
        if self.bins is None:
            return DARK_MATTER_FIELDS
        from .time_bins import binned_dark_matter_specs

        return binned_dark_matter_specs(DARK_MATTER_FIELDS + self._binned_gravity_fields(gas=False))

    def _build_gravity(self) -> None:
        if self.scene["Scheme"].gravity != "pm":
            return
        from .gravity.scheme import PMGravity

        try:
            self.gravity = PMGravity.from_scene(self.scene, self.box, self.comm)
        except ValueError as err:
            raise SimulationError(str(err)) from None
        if self.dm is not None:
            self.dm.softening = self.gravity.dm_softening

    @property
    def n_local(self) -> int:
        """Particles of every type owned by this rank."""
        return sum(st.n for st in self.stores().values())

    def stores(self) -> dict[int, ParticleStore]:
        """This rank's particle stores by SWIFT particle type (0 gas, 1 dark matter)."""
        out = {GAS: self.store} if self.has_gas else {}
        if self.dm is not None:
            out[DARK_MATTER] = self.dm
        return out

    def _initial_conditions(self) -> ParticleStore:
        from ics.lattice import cubic_lattice, perturbed_lattice

        ic = self.scene["InitialConditions"]
        if ic.particle_load == "file":
            return self._read_initial_conditions()
        L = float(ic.box_size)
        n_side = ic.n_side
        if ic.particle_load == "glass":
            from ics.glass import glass

            # Rank 0 makes (and caches) the glass; the others then read the cache.
            for turn in (0, 1):
                if (self.comm.rank == 0) == (turn == 0):
                    pos = glass(n_side, L, kernel=self.kernel.name, eta=self.hydro.eta,
                                seed=ic.seed)
                self.comm.barrier()
        elif ic.particle_load == "lattice":
            pos = cubic_lattice(n_side, L)
        elif ic.particle_load == "perturbed_lattice":
            pos = perturbed_lattice(n_side, L, ic.lattice_perturbation, ic.seed)
        n_total = pos.shape[0]
        # IDs in cell order: the passes sum every row in ID order (the same on any rank
        # count), and IDs that follow the cell-sorted memory order keep those reads local.
        pos = pos[spatial_order(pos, np.full(3, L), self.kernel.gamma * self.hydro.eta * L / n_side)]
        lo, hi = self._row_block(n_total)
        store = self._allocate(hi - lo)
        store.pos = pos[lo:hi]
        store.ids = np.arange(lo + 1, hi + 1, dtype=np.uint64)
        store.mass = ic.density * L ** 3 / n_total
        store.h = self.hydro.eta * L / n_side
        return self._distribute(store)

    def _comoving_initial_conditions(self, a: float) -> None:
        """The IC file's peculiar velocities to canonical momenta, after checking its masses
        against the [Cosmology] section."""
        try:
            self.cosmology.check_masses(self.stores(), self.comm, float(self.box[0]),
                                        f"InitialConditions:file_name = "
                                        f"{self.scene['InitialConditions'].file_name!r}")
        except ValueError as err:
            raise SimulationError(str(err)) from None
        self.cosmology.to_canonical(self.stores().values(), a)

    def _row_block(self, n_total: int) -> tuple[int, int]:
        """This rank's share of rows [lo, hi) of a particle set read or made whole."""
        r, p = self.comm.rank, self.comm.size
        return n_total * r // p, n_total * (r + 1) // p

    def _distribute(self, store: ParticleStore) -> ParticleStore:
        """Slabs for equal particle counts, and every particle to its slab's rank."""
        self.domain.balance(store)
        store, _ = self.domain.migrate(store)
        return store

    def _read_initial_conditions(self) -> ParticleStore:
        """The IC file: a snapshot of this code's layout (positions, velocities, masses, ids,
        smoothing lengths and, for evolved scenes, internal energies and B); the box is its
        /Header BoxSize, which may be non-cubic. Every rank reads a block of rows; a scene
        with gravity also reads the file's dark matter (/PartType1)."""
        name = Path(self.scene["InitialConditions"].file_name)
        if not name.is_absolute() and self.scene.path is not None and self.scene.path.parent.is_dir():
            name = self.scene.path.parent / name
        if not name.exists():
            raise SimulationError(f"InitialConditions:file_name = {str(name)!r}: no such file")
        try:
            store = self._read_gas_initial_conditions(name) if self.has_gas else None
            # After the gas, whose work sets the slabs the dark matter then joins.
            self._read_dark_matter(name, ("pos", "vel", "mass", "ids"),
                                   f"InitialConditions:file_name = {str(name)!r}")
        except (OSError, ValueError, KeyError) as err:
            # The reader names the dataset; this names the key that chose the file.
            raise SimulationError(f"InitialConditions:file_name = {str(name)!r}: {err}") from None
        return store

    def _read_gas_initial_conditions(self, name: Path) -> ParticleStore:
        from .io.snapshot import read_snapshot, snapshot_particle_count

        lo, hi = self._row_block(snapshot_particle_count(name))
        snap = read_snapshot(name, rows=slice(lo, hi), scene=self.scene)
        self._set_box(snap.box_size)
        store = self._allocate(hi - lo)
        needed = ("pos", "vel", "mass", "ids", "h") + (("u",) if self.evolved else ())
        for f in needed + ("B",):
            if f in snap.fields:
                store.arrays[f][...] = snap.fields[f]
            elif f in needed:
                raise SimulationError(f"InitialConditions:file_name = {str(name)!r} lacks the "
                                      f"field {f!r} (allowed files: snapshots of this code)")
        return self._distribute(store)

    def _read_dark_matter(self, path, needed, where: str, restart: bool = False,
                          edges=None) -> None:
        """This rank's block of the file's dark matter (/PartType1) into ``self.dm``, sent to
        the slabs; only a scene with gravity reads it. ``needed``: fields the file must hold.
        ``edges``: without gas, the slab edges the file recorded (a time-bin restart), taken
        instead of a balance when they are of this rank count."""
        from .io.snapshot import read_snapshot, snapshot_particle_count

        if self.scene["Scheme"].gravity != "pm":
            return
        n_total = snapshot_particle_count(path, DARK_MATTER)
        if n_total == 0:
            if not self.has_gas:
                raise SimulationError(f"{where} holds no dark matter (/PartType1), which a "
                                      "gravity-only scene needs")
            return
        lo, hi = self._row_block(n_total)
        snap = read_snapshot(path, rows=slice(lo, hi), part_type=DARK_MATTER, scene=self.scene)
        if not self.has_gas:
            self._set_box(snap.box_size)
        dm = ParticleStore.allocate(hi - lo, self._dark_matter_specs())
        for f in needed:
            if f not in snap.fields:
                raise SimulationError(f"{where} lacks the dark-matter field {f!r} "
                                      f"(/PartType1; allowed files: snapshots of this code)")
            dm.arrays[f][...] = snap.fields[f]
        if restart:
            self._restore_momenta(dm, snap, DARK_MATTER)
        if not self.has_gas and not self.domain.restore_slabs(edges):
            self.domain.balance(dm)  # else the gas sets the slabs
        self.dm, _ = self.domain.migrate(dm, rebalance=False)

    def _set_box(self, box) -> None:
        """A box read from a file (IC or restart), and the slab domain over it."""
        self.box = np.ascontiguousarray(box, dtype=np.float64)
        self.domain = SlabDomain(self.comm, self.box,
                                 self.scene["DomainDecomposition"].rebalance_threshold)

    def _initial_field(self) -> None:
        from ics.magnetic import equipartition_field, make_magnetic_field

        ic = self.scene["InitialConditions"]
        s = self.store
        if ic.particle_load == "file":
            # store.B holds the file's field (zero if it has none), permuted with the particles.
            self.mhd.set_initial_field(s, s.B.copy())
            return
        B_eq = equipartition_field(self.flow.v_rms(), ic.density, self.mhd.mu0)
        v = self.domain.view(s, ("pos", "mass", "rho", "h", "ids"))
        B = make_magnetic_field(ic.magnetic_field, v.pos, v.mass, v.rho, v.h, self.pairs,
                                self.kernel, self.box, k=ic.beltrami_k,
                                B_rms_target=ic.B_rms_over_B_eq * B_eq, seed=ic.seed,
                                n_own=s.n, ids=v.ids, comm=self.comm, eta=self.mhd.eta,
                                flow_coeffs=self.flow.coeffs)
        self.mhd.set_initial_field(s, B)

    def _prepare(self, first: bool) -> None:
        """Neighbours, density, (initial field,) velocities and the first force pass."""
        if not self.has_gas:
            self._prepare_gravity_only(first)
            return
        if self.bins is not None and not first:
            # A time-bin restart file holds every field of every particle, at full precision
            # (time_bins.binned_field_specs): a pass here would overwrite what inactive
            # particles carry from their last step.
            self.restore_pair_list()
            return
        self.rebuild()
        if first or not self.hydro.lagrangian:
            self.density_pass()
        if self.hydro.lagrangian:
            self.hydro.hold(self.store)
        if first:
            self._initial_field()
        if self.evolved:
            self._prepare_evolved(first)
            return
        s = self.store
        flow_velocity(self.flow.fid, self.flow.coeffs, s.pos, s.vel)
        self.mhd.derive(s, s.B_over_rho, s.psi_hat, self.hydro.sound_speeds(s))
        if first:
            self.induction_pass(s.psi_hat)
            self.check_finite()
        else:
            # Rates are restart state; only the diagnostics are refreshed, into scratch arrays.
            saved = (s.dB_over_rho_dt.copy(), s.dpsi_hat_dt.copy())
            self.induction_pass(s.psi_hat)
            s.dB_over_rho_dt, s.dpsi_hat_dt = saved
        if first or self.state.dt <= 0.0:
            self.choose_dt()

    @timed_pass("force")
    def _evolved_forces(self, B_over_rho, psi_hat) -> None:
        """The rates of the current state without a switch update (start, restart)."""
        if self.cosmology is not None:
            from .cosmology.step import comoving_forces

            comoving_forces(self, math.exp(self.state.time), B_over_rho, psi_hat, 0.0, True)
        else:
            from .evolved import evolved_forces

            evolved_forces(self, B_over_rho, psi_hat, 0.0, True)

    def _prepare_evolved(self, first: bool) -> None:
        s = self.store
        if first:
            self.hydro.set_initial_state(s)
            self._evolved_forces(s.B_over_rho, s.psi_hat)
            # No history at the start: the first step's d(div v)/dt is measured from here.
            s.div_v_previous = s.div_v
            self.check_finite()
        else:
            rates = [(s, r) for r in ("accel", "du_dt", "dB_over_rho_dt", "dpsi_hat_dt")]
            if self.dm is not None:
                rates.append((self.dm, "accel"))
            saved = [st.arrays[r].copy() for st, r in rates]
            self._evolved_forces(s.B_over_rho, s.psi_hat)
            for (st, r), v in zip(rates, saved):
                st.arrays[r][...] = v
        if first or self.state.dt <= 0.0:
            self.choose_dt()

    def _prepare_gravity_only(self, first: bool) -> None:
        """The dark matter's first accelerations (a restart keeps those of its file, the
        rates of the leapfrog)."""
        if first:
            self.gravity_pass()
            self.check_finite()
        if first or self.state.dt <= 0.0:
            self.choose_dt()

    # ------------------------------------------- passes and services of the step modules
    # The kinematic step below, evolved.py and cosmology/step.py build their steps from
    # these; each pass counts in its own timer wherever it runs.
    def scale_factor(self) -> float:
        """a of the current state (1 without cosmology): it sets the comoving softenings."""
        return 1.0 if self.cosmology is None else math.exp(self.state.time)

    @timed_pass("gravity")
    def gravity_pass(self) -> None:
        """PM (or P3M) accelerations of every particle of the run: added to the gas's rates
        (kept apart as grav_accel for its time step) and the dark matter's whole acceleration."""
        if self.bins is not None:
            # Mesh and pairs apart, every particle (the first pass of a time-bin run).
            from .binned_gravity import evaluate, every_row

            return evaluate(self, every_row(self), top_end=True)
        stores = self.stores()
        acc = self.gravity.accelerations(stores, self.scale_factor())
        for (part_type, st), a in zip(stores.items(), acc):
            if part_type == DARK_MATTER:
                st.accel = a
            else:
                st.grav_accel = a
                if self.cosmology is None:  # a comoving run kicks it with its own factor
                    st.accel += a

    def migrate_dark_matter(self) -> None:
        """Dark matter to its slab's rank after a drift (it has no pair list to keep, so it
        moves at every step); it re-balances the slabs only when there is no gas."""
        if self.dm is not None:
            with self.timers("migration"):
                self.dm, _ = self.domain.migrate(self.dm, rebalance=not self.has_gas)

    @timed_pass("neighbours")
    def rebuild(self, passengers: dict | None = None) -> dict:
        """Migrate particles to their slabs (re-balancing if due), sort them for locality,
        choose the ghosts and build the pair list. ``passengers`` (per-particle arrays
        outside the store) travel with their particles; returns them in the new order.
        The caller counts the build in ``state.list_builds``."""
        passengers = dict(passengers or {})
        old = self.pairs
        if old is not None and old.n_rows == self.store.n:
            passengers["_counts"] = old.counts()
        with self.timers("migration"):
            # Work per particle for the balance: its neighbour count when known.
            weights = passengers.get("_counts")
            self.store, passengers = self.domain.migrate(
                self.store, passengers, None if weights is None else weights + 1.0)
        s = self.store
        gamma = self.kernel.gamma
        H = gamma * s.h
        order = spatial_order(s.pos, self.box, float(H.max()) if s.n else float(self.box[0]))
        s.permute(order)
        passengers = {k: v[order] for k, v in passengers.items()}
        hint = passengers.pop("_counts", None)
        with self.timers("ghosts"):
            self.domain.select_ghosts(s, (1.0 + self.skin) * gamma * s.h)
        d = self.domain
        self.pairs = build_pair_list(d.extend("pos", s.pos), gamma * d.extend("h", s.h),
                                     self.box, self.skin, capacity_hint=hint, n_rows=s.n,
                                     ids=d.extend("ids", s.ids), grid=self._grid_choice())
        if self.bins is not None:
            # What the list was built from: a restart builds the same list (rows in the same
            # order) from it, as the run goes on with this one (``restore_pair_list``).
            s.pos_build = s.pos
            s.h_build = s.h
        return passengers

    @timed_pass("neighbours")
    def restore_pair_list(self) -> None:
        """The pair list of a time-bin restart: the uninterrupted run's last build again, from
        the positions and smoothing lengths it was built from (``pos_build``, ``h_build``),
        so that every later pass sums in the same order. A list built from the restart's own
        positions would hold the same pairs in another order wherever a particle has changed
        cell since, and the run would part from the uninterrupted one by round-off.

        On several ranks the store already holds what the build's migration left there
        (``_place_at_last_build``); the ghost layer is selected as that build selected it,
        by the build's positions and radii, and the list is built over owned particles and
        ghosts from their build coordinates, as ``rebuild`` built it from the then current
        ones."""
        s, d = self.store, self.domain
        gamma = self.kernel.gamma
        with self.timers("ghosts"):
            d.select_ghosts(s, (1.0 + self.skin) * gamma * s.h_build, x=s.pos_build[:, 0])
            d.refresh(s, ("pos_build", "h_build"))
        self.pairs = build_pair_list(d.extend("pos_build", s.pos_build),
                                     gamma * d.extend("h_build", s.h_build), self.box, self.skin,
                                     n_rows=s.n, ids=d.extend("ids", s.ids),
                                     grid=self._grid_choice(s.h_build))

    def _grid_choice(self, h: np.ndarray | None = None) -> GridChoice:
        """The cell grid of a build from the owned particles of all ranks, exactly: the
        same grid, hence the same row order, on any number of ranks. ``h``: the smoothing
        lengths of the build (default the store's)."""
        Hb = (self.kernel.gamma * (self.store.h if h is None else h)) * (1.0 + self.skin)
        comm = self.comm
        count = comm.sum(int(Hb.shape[0]))
        return GridChoice(mean_Hb=float(comm.exact_sum(Hb)) / count,
                          max_Hb=comm.max(float(Hb.max()) if Hb.shape[0] else 0.0))

    @timed_pass("density")
    def density_pass(self, dmax: float = 0.0, passengers: dict | None = None) -> dict:
        """The density pass (h, rho and what the hydro module derives from them) over the
        current pair list, whose particles may have moved by up to ``dmax`` since it was
        built; if some h outgrew the list it rebuilds and redoes the pass, on every rank.
        Returns ``passengers`` (as for ``rebuild``) in the order of any rebuild."""
        passengers = dict(passengers or {})
        for _ in range(4):
            s = self.store
            view = self.domain.view(s, self.hydro.ghost_fields)
            n_over = self.comm.sum(self.hydro.density(view, self.box, self.pairs,
                                                      self.pairs.support_limit(dmax)))
            if n_over == 0:
                return passengers
            # Some h outgrew the list (or the ghost layer): widen both around the new h
            # and redo the pass, on every rank.
            passengers = self.rebuild(passengers)
            self.state.list_builds += 1
            dmax = 0.0
        raise SimulationError(f"smoothing lengths kept outgrowing the neighbour list "
                              f"(step {self.state.step}, {n_over} particles)")

    @timed_pass("induction")
    def induction_pass(self, psi_hat: np.ndarray, with_terms: bool = True,
                       rows: SupportRows | None = None) -> None:
        """The MHD pass: rates of B/rho and psi_hat from the state the MHD module derived
        (``mhd.derive``) and ``psi_hat``; ``with_terms`` keeps the induction terms the
        metrics read. With the split integrators it also keeps the pass's Ohmic and Dedner
        operators for ``_split_terms``. ``rows``: the pairs inside a support now
        (``support_rows``), when an earlier pass of the step has them."""
        view = self.domain.view(self.store, self.mhd.ghost_fields)
        if rows is None:
            rows = self.support_rows(view)
        coef = ded = None
        n_pairs = rows.n_pairs
        if self.mhd.exports_ohmic_coefficients:
            coef = np.empty(n_pairs)
        if self.mhd.cleaning_substeps:
            ded = (np.empty((self.store.n, 3)), np.empty((n_pairs, 3)), np.empty((n_pairs, 3)))
        self.mhd.force(view, self.box, rows, psi_hat, with_terms=with_terms, ohm_coef=coef,
                       dedner_operator=ded, extend=self.domain.ghost_values)
        if self.mhd.adaptive is not None:
            # Unit-resistivity coefficients: what relax_resistivity applies a new eta to.
            self._ohmic_unit = (rows, coef)
        if self.mhd.super_step:
            self._ohmic = self._ohmic_operator(rows, coef, self.store.eta_ohm
                                               if self.mhd.adaptive is not None else None)
        if ded is not None:
            self._cleaning = self._cleaning_operator(rows, *ded)

    def support_rows(self, view) -> SupportRows:
        """The pair list cut to the pairs inside a support at the view's positions and
        smoothing lengths (ghosts included): what every pass after the density pass reads,
        and the rows of the operators the split integrators keep."""
        return self.pairs.in_support(view.pos, self.kernel.gamma * view.h, self.box)

    def _ohmic_operator(self, rows, coef: np.ndarray, eta: np.ndarray | None = None):
        """The Ohmic operator of the pass just run, with its global decay-rate bound; with a
        per-particle ``eta`` (owned rows) ``coef`` holds the unit-resistivity coefficients."""
        from .mhd.consistent_ohmic import fourth_order_bound_factor
        from .mhd.super_step import OhmicOperator, collatz_wielandt_bound, gershgorin_rows

        s, d = self.store, self.domain
        offsets, nbr = rows.offsets, rows.nbr
        if eta is not None:
            from .mhd.resistivity import mean_pair_coefficients

            unit, coef = coef, np.empty_like(coef)
            mean_pair_coefficients(offsets, nbr, unit, d.ghost_values(eta), coef)
        rows = np.empty(s.n)
        gershgorin_rows(offsets, nbr, coef, d.extend("rho", s.rho), rows)
        quartic = None
        if self.mhd.fourth_order_ohmic:
            quartic = s.ohm_quartic.copy()
            top = self.comm.max(float(rows.max()) if s.n else 0.0)
            rows *= fourth_order_bound_factor(quartic, top, self.mhd.eta)
        lam = self.comm.max(float(rows.max()) if s.n else 0.0)
        # Both bounds hold; the Gershgorin rows are the particle-wise one the explicit
        # criterion uses, the Collatz-Wielandt one is tighter on clumped loads.
        lam = min(lam, collatz_wielandt_bound(offsets, nbr, coef, s.rho, d.ghost_values,
                                              self.comm.max, quartic, self.mhd.eta))
        return OhmicOperator(offsets, nbr, coef, s.rho.copy(), lam, d.ghost_values,
                             quartic=quartic, eta=self.mhd.eta)

    def relax_resistivity(self, dt: float) -> None:
        """MHD:resistivity = 'ow_adaptive': eta_a after a step dt toward its target from the
        last pass (``resistivity.OWAdaptiveResistivity.relax``), at the end of the step, so
        that the next one uses it from its start. What the last pass derived from eta for the
        time step or the diffusion then follows the new eta: the Gershgorin rows of the
        explicit step (linear in eta, corrected by the change), or the RKL2 operator of the
        next step's first half. A restart from this point rebuilds the same operator."""
        ad = self.mhd.adaptive
        if ad is None:
            return
        from .mhd.resistivity import mean_pair_rows

        s, d = self.store, self.domain
        old = s.eta_ohm.copy()
        s.eta_ohm = ad.relax(old, s.ow_eta, s.h, s.v_sig, dt)
        rows, unit = self._ohmic_unit
        if self.mhd.super_step:
            self._ohmic = self._ohmic_operator(rows, unit, s.eta_ohm)
        else:
            change = np.empty(s.n)
            mean_pair_rows(rows.offsets, rows.nbr, unit, d.ghost_values(s.eta_ohm - old),
                           d.extend("rho", s.rho), change)
            s.diff_rate += change

    def _cleaning_operator(self, rows, ded_self, ded_pair, div_pair):
        """The Dedner operator of the pass just run, with its global bound on mu."""
        from .mhd.cleaning_substeps import (CleaningOperator, divergence_row_sums,
                                            wave_row_bounds)

        s, d, m = self.store, self.domain, self.mhd
        offsets, nbr = rows.offsets, rows.nbr
        div_rows, rows = np.empty(s.n), np.empty(s.n)
        c_h = d.extend("c_h", s.c_h)
        divergence_row_sums(offsets, nbr, div_pair, c_h, d.extend("rho", s.rho), div_rows)
        wave_row_bounds(offsets, nbr, ded_self, ded_pair, c_h, d.ghost_values(div_rows), rows)
        bound = m.sigma_h * self.comm.max(float(rows.max()) if s.n else 0.0)
        kappa = m.sigma_divv * s.divv + m.sigma_p * s.c_h / s.h
        return CleaningOperator(offsets, nbr, ded_self, ded_pair, div_pair, s.rho.copy(),
                                s.c_h.copy(), kappa, m.sigma_h, bound, d.ghost_values)

    def _split_terms(self, q: np.ndarray, psi_hat: np.ndarray, dt: float, first: bool
                     ) -> tuple[np.ndarray, np.ndarray]:
        """(B/rho, psi_hat) after the terms integrated apart (Ohmic by RKL2, Dedner by
        substeps) over ``dt`` with the last pass's operators: Ohmic then Dedner on the
        ``first`` half of a step, the reverse on the second, so the step is symmetric."""
        ohmic, cleaning = self._ohmic is not None, self._cleaning is not None
        if ohmic and first:
            q = self._ohmic_advance(q, dt)
        if cleaning:
            with self.timers("cleaning"):
                q, psi_hat, n_sub = self._cleaning.advance(q, psi_hat, dt)
            self.state.cleaning_substeps += n_sub
        if ohmic and not first:
            q = self._ohmic_advance(q, dt)
        return q, psi_hat

    def _ohmic_advance(self, q: np.ndarray, dt: float) -> np.ndarray:
        with self.timers("diffusion"):
            q, stages = self._ohmic.advance(q, dt)
        self.state.diffusion_stages += stages
        return q

    # ----------------------------------------------------------------- the step
    def step(self) -> None:
        if self.bins is not None:  # with or without gravity and cosmology
            from .binned_step import binned_step

            return binned_step(self)
        if self.cosmology is not None:
            from .cosmology.step import comoving_step

            return comoving_step(self)
        if self.evolved:
            from .evolved import evolved_step

            return evolved_step(self)
        if not self.has_gas:
            from .evolved import gravity_only_step

            return gravity_only_step(self)
        s = self.store
        st = self.state
        dt = st.dt
        half = 0.5 * dt
        predicted = {}
        split = self.mhd.super_step or self.mhd.cleaning_substeps
        timed = self.timers
        with timed("kick"):
            for y, r in self.mhd.evolved:
                Y, R = getattr(s, y), getattr(s, r)
                Y += half * R
                if not split:
                    predicted[y] = Y + half * R
            if split:
                # The terms integrated apart go between the two half kicks, as S(dt/2) with
                # the operators at the old positions, then S(dt/2) with the new ones:
                # y <- y + dt/2 R; y <- S_old(dt/2) y; drift and pass on
                # y_pred = S_old(dt/2) y + dt/2 R (an O(dt^2) estimate of the end state, so
                # the rates of the pass stay second order); y <- S_new(dt/2) y;
                # y <- y + dt/2 R_new. For the remaining terms this is the trapezoidal rule,
                # and the composition is symmetric, so the splitting is second order
                # (docs/equations.md). The second S_old(dt/2) of y_pred is its linear
                # extrapolation 2 S_old(dt/2) y - y, also O(dt^2): it saves a third of the
                # split terms' products, and on a stiff Ohmic mode (RKL2 factor r in
                # [0.30, 0.71]) it gives |2 r - 1| <= 0.41 where S would give r^2.
                # (The store assigns into its arrays: the prediction reads y before that.)
                q, p = self._split_terms(s.B_over_rho, s.psi_hat, half, True)
                predicted["B_over_rho"] = 2.0 * q - s.B_over_rho + half * s.dB_over_rho_dt
                predicted["psi_hat"] = 2.0 * p - s.psi_hat + half * s.dpsi_hat_dt
                s.B_over_rho, s.psi_hat = q, p
        with timed("drift"):
            drift_midpoint(self.flow.fid, self.flow.coeffs, s.pos, dt, self.box)
            self.pairs.note_flow_drift(dt, self.flow.gradient_bound())
            if not self.hydro.lagrangian:
                predict_smoothing_lengths(s.h, s.dh_dt, dt)
        st.time += dt
        st.step += 1
        predicted = self.neighbours_and_density(predicted)
        s = self.store
        with timed("drift"):
            flow_velocity(self.flow.fid, self.flow.coeffs, s.pos, s.vel)
        B_over_rho_pred, psi_hat_pred = (predicted[y] for y, _ in self.mhd.evolved)
        output_due = self.output_due()
        with timed("induction"):  # the pass and the MHD module's state derived for it
            self.mhd.derive(s, B_over_rho_pred, psi_hat_pred, self.hydro.sound_speeds(s))
            self.induction_pass(psi_hat_pred, with_terms=output_due)
        with timed("kick"):
            if split:
                s.B_over_rho, s.psi_hat = self._split_terms(s.B_over_rho, s.psi_hat, half, False)
            for y, r in ((getattr(s, y), getattr(s, r)) for y, r in self.mhd.evolved):
                y += half * r
            self.relax_resistivity(dt)
            self.check_finite()
            self.choose_dt()

    def neighbours_and_density(self, predicted: dict) -> dict:
        """After a drift: the pair list (rebuilt, with migration and re-sorting, if it no
        longer covers every support on some rank; the ``predicted`` arrays travel with
        their particles), then the density pass (none under a Lagrangian density, whose rho
        and h are held). Returns ``predicted`` in the new order."""
        predicted, dmax = self.refresh_pair_list(predicted)
        if self.hydro.lagrangian:
            return predicted
        return self.density_pass(dmax, predicted)

    def refresh_pair_list(self, predicted: dict) -> tuple[dict, float]:
        """The pair-list half of ``neighbours_and_density``: returns ``predicted`` in the
        order of any rebuild and the largest displacement since the list was built."""
        comm = self.comm
        with self.timers("neighbours"):
            dmax = comm.max(self.pairs.max_displacement(self.store.pos, self.box))
            # A step that ends at a snapshot builds its list there, as a restart from that
            # snapshot does: the continued and the restarted run then share every list
            # (and so every sum order) from that point on.
            if self._snapshot_due() or not comm.min(
                    int(self.pairs.valid(self.kernel.gamma * self.store.h, dmax))):
                predicted = self.rebuild(predicted)
                self.state.list_builds += 1
                dmax = 0.0
        return predicted, dmax

    def _snapshot_due(self) -> bool:
        st = self.state
        return st.time >= st.next_snapshot - 1e-9 * max(1.0, abs(st.time))

    def output_due(self) -> bool:
        """Whether the step just drifted to ends at an output (statistics, snapshot or the
        end): only then does the MHD pass keep the terms of the metrics, which cost a
        third of the pass."""
        st = self.state
        return st.time >= min(st.next_statistics, st.next_snapshot, self.time_end) - \
            1e-9 * max(1.0, abs(st.time))

    def choose_dt(self) -> None:
        """The next global step (``state.dt`` and ``state.criterion``) from every rank's
        particles: CFL and the MHD limits of the gas, gravity's, in ln a for a comoving run;
        raises SimulationError below TimeIntegration:dt_min. With time bins: every
        particle's own criteria (``binned_step.first_wanted_steps``)."""
        if self.bins is not None:
            from .binned_step import first_wanted_steps

            return first_wanted_steps(self)
        s = self.store
        cands = {}
        if self.has_gas:
            cands["cfl"] = cfl_limit(s.h, s.v_sig, self.kernel.gamma, self.cfl)
            cands.update(self.mhd.timestep_candidates(s, self.cfl))
        if self.gravity is not None:
            # Gas first, then dark matter: _limiting_particle reads the index that way.
            g = self.gravity
            gas_eps, dm_eps = g.gas_softening, g.dm_softening
            if self.cosmology is not None:
                gas_eps, dm_eps = self.cosmology.gravity_softenings(
                    math.exp(self.state.time), self.has_gas, self.dm is not None)
            limits = [g.timestep_limits(s.grav_accel, gas_eps)] if self.has_gas else []
            if self.dm is not None:
                limits.append(g.timestep_limits(self.dm.accel, dm_eps))
            cands["gravity"] = np.concatenate(limits)
        if self.cosmology is not None:
            cands = self.cosmology.to_ln_a(cands, self.state.time)
        choice = choose(cands, self.dt_max, self.comm)
        if self.cosmology is not None and choice.criterion == "dt_max":
            choice = TimestepChoice(choice.dt, "expansion", choice.particle)
        if choice.dt < self.dt_min:  # the same on every rank: dt is global
            i = choice.particle
            where = self._first_of_ranks(self._limiting_particle(i) if i >= 0 else "")
            raise SimulationError(
                f"time step {choice.dt:.3e} below TimeIntegration:dt_min = {self.dt_min:.3e} at "
                f"step {self.state.step}, t = {self.state.time:.6g}, set by {choice.criterion}"
                + where)
        self.state.dt = choice.dt
        self.state.criterion = choice.criterion

    def _limiting_particle(self, i: int) -> str:
        """The particle behind candidate index ``i`` (gas rows, then dark matter's)."""
        n_gas = self.store.n if self.has_gas else 0
        if i < n_gas:
            return f" of particle id {int(self.store.ids[i])}: {self._describe(i)}"
        return f" of dark-matter particle id {int(self.dm.ids[i - n_gas])}: " \
               f"{_describe_row(self.dm, i - n_gas)}"

    def _first_of_ranks(self, message: str) -> str:
        """The first non-empty ``message`` over the ranks (by rank), on every rank."""
        return next((m for m in self.comm.gather(message) if m), "")

    def check_finite(self) -> None:
        """Raise, on every rank together, if any rank holds a non-finite value."""
        checks = []
        if self.has_gas:
            names = ("B_over_rho", "psi_hat", "dB_over_rho_dt", "dpsi_hat_dt", "rho", "h")
            if self.evolved:
                names += ("vel", "accel", "u", "du_dt")
            checks.append((self.store, names, "", self._describe))
        if self.dm is not None:
            checks.append((self.dm, ("pos", "vel", "accel"), "dark-matter ",
                           lambda i: _describe_row(self.dm, i)))
        found = ""
        for s, names, kind, describe in checks:
            for name in names:
                arr = getattr(s, name)
                # One sum without temporaries: NaN or inf if any value is (or, harmlessly,
                # if finite values overflow it); only then the row-by-row scan.
                if np.isfinite(np.sum(arr)):
                    continue
                bad = ~np.isfinite(arr.reshape(s.n, -1)).all(axis=1)
                if bad.any():
                    i = int(np.argmax(bad))
                    found = (f"non-finite {kind}{name} at step {self.state.step}, "
                             f"t = {self.state.time:.6g}: {kind}particle id {int(s.ids[i])}: "
                             f"{describe(i)}")
                    break
            if found:
                break
        message = self._first_of_ranks(found)
        if message:
            raise SimulationError(message)
        if self.has_gas:
            self._check_runaway()

    def _check_runaway(self) -> None:
        """Raise, on every rank together, if the magnetic energy grew by more than
        RUNAWAY_GROWTH in one step. A step that respects its criteria changes it by a few
        per cent (dt |grad v| ~ 0.1 bounds stretching and compression); a factor of four is
        an unstable integration, whose field would otherwise stay finite for a long while
        (a 48^3 ABC run reached B_rms = 3e11 before its values overflowed)."""
        s = self.store
        q = s.B_over_rho
        e = self.comm.sum(float(np.einsum("a,ai,ai->", s.mass * s.rho, q, q)))
        previous, self._magnetic_energy = self._magnetic_energy, e
        if previous is None or previous <= 0.0 or e <= RUNAWAY_GROWTH * previous:
            return
        B2 = np.einsum("ai,ai->a", s.B, s.B)
        i = int(np.argmax(B2)) if s.n else -1
        local = (float(B2[i]) if i >= 0 else -1.0, self.comm.rank)
        top = max(self.comm.gather(local))
        where = (f"; largest |B| at particle id {int(s.ids[i])}: {self._describe(i)}, "
                 f"its diffusion-rate bound x dt = {s.diff_rate[i] * self.state.dt:.3g}"
                 if top == local and i >= 0 else "")
        raise SimulationError(
            f"magnetic energy grew by a factor {e / previous:.3g} in one step (limit "
            f"{RUNAWAY_GROWTH:g}) at step {self.state.step}, t = {self.state.time:.6g}, "
            f"dt = {self.state.dt:.3e} ({self.state.criterion}): the integration is unstable"
            + self._first_of_ranks(where))

    def _describe(self, i: int) -> str:
        return _describe_row(self.store, i, _GAS_DESCRIBED)

    def describe_particle(self, i: int) -> str:
        """The main fields of gas particle ``i``, for the error messages of the step modules."""
        return self._describe(i)

    # ------------------------------------------------------------------ running
    # run() is begin(), advance() until done, finish(); a driver that times or measures
    # the steps (benchmarks/) calls the same pieces, so it steps exactly as a run does.
    def run(self) -> RunState:
        """Integrate to TimeIntegration:time_end (or max_steps), logging progress. Between
        steps a signal, the wall-clock limit or the restart interval may write a restart
        file and end the run early (``state.stopped`` says why)."""
        st = self.state
        t_wall0 = time.perf_counter()
        t_sim0 = st.time
        last_log = -math.inf
        self.begin()
        with self.control.catching_signals():
            while not self.done:
                if self._stop_requested():
                    return st
                t_step = time.perf_counter()
                self.advance()
                now = time.perf_counter()
                self.control.note_work(now - t_step)
                if now - last_log >= self.progress_every:
                    last_log = now
                    rate = (st.time - t_sim0) / max(now - t_wall0, 1e-9)
                    eta_s = (self.time_end - st.time) / rate if rate > 0 else float("nan")
                    if self.cosmology is not None:
                        from .cosmology.step import log_line

                        self.log(log_line(self, now - t_wall0, eta_s))
                    else:
                        self.log(f"step {st.step:7d}  t {st.time:10.4f}  dt {st.dt:.3e} ({st.criterion})"
                                 f"  wall {now - t_wall0:8.1f} s  ETA {eta_s:8.1f} s")
        self.finish()
        return st

    def begin(self) -> None:
        """The outputs due before the first step (at the start or at a restart's time).
        Calling it again writes nothing: each output moves its next time past now."""
        self._write_outputs_due(*self._output_intervals())

    def advance(self) -> None:
        """One step of run(), after begin(): dt shortened so that the step lands on the next
        output, the step, then the outputs that fell due. A SimulationError from the step
        writes the state to a crash snapshot first and names it."""
        st = self.state
        if self._reached_end():
            # steps_to_output would give dt <= 0 here.
            raise RuntimeError(f"advance() at t = {st.time:.6g}: the run has reached "
                               f"time_end = {self.time_end:.6g}")
        if self.bins is None:
            # With time bins the top step lands on the outputs (binned_step.start_steps).
            st.dt = steps_to_output(st.time, self.next_output_time(), st.dt)
        try:
            self.step()
        except OutputError:
            raise
        except SimulationError as err:
            path = self.write_snapshot(crash=True)
            raise SimulationError(f"{err}; state written to {path}") from None
        self._write_outputs_due(*self._output_intervals())

    def next_output_time(self) -> float:
        """The time the next step may not pass: the next snapshot, the end, and with
        Statistics:exact_times the next statistics line."""
        st = self.state
        t_next = min(st.next_snapshot, self.time_end)
        if self.scene["Statistics"].exact_times:
            t_next = min(t_next, st.next_statistics)
        return t_next

    @property
    def done(self) -> bool:
        """Whether run() would stop stepping: time_end reached (within the end tolerance)
        or TimeIntegration:max_steps steps taken."""
        return self._reached_end() or bool(self.max_steps and self.state.step >= self.max_steps)

    def finish(self) -> None:
        """The end of run(): the final snapshot if time_end was reached and the snapshot
        cadence has not just written one at this time; the statistics files closed."""
        st = self.state
        last_cadence = st.next_snapshot - self._output_intervals()[1]
        if self._reached_end() and last_cadence < st.time - 1e-9 * max(1.0, abs(st.time)):
            self.write_snapshot()
        self._close_statistics()

    def _reached_end(self) -> bool:
        return self.state.time >= self.time_end - self._end_tolerance

    def _stop_requested(self) -> bool:
        """Between steps: a restart file if a signal, the wall-clock limit or the restart
        interval asks for one (decided over all ranks at once); True if the run must stop."""
        code = self.comm.max(self.control.poll())
        if code < WRITE_RESTART:
            return False
        path = self.write_snapshot(kind="restart")
        self.control.wrote_restart()
        if code == WRITE_RESTART:
            return False
        st = self.state
        reason = STOP_REASONS[code]
        if code == STOP_SIGNAL:
            reason = f"{self.control.signal_name or 'a signal'} received"
        st.stopped, st.restart_file = reason, str(path)
        self.log(f"stopped at step {st.step}, t = {st.time:.6g} ({reason}); state written to "
                 f"{path}; continue with --restart {path}")
        self._close_statistics()
        return True

    @property
    def _end_tolerance(self) -> float:
        # Relative to the end time, except for ln a, which is <= 0 and often ends at 0.
        return 1e-12 * (abs(self.time_end) if self.cosmology is None else 1.0)

    def _output_intervals(self) -> tuple[float, float]:
        """Statistics and snapshot intervals in the run variable (ln a in cosmology, where
        the scene gives ratios of scale factors, as SWIFT does)."""
        stats_dt, snap_dt = self.scene["Statistics"].delta_time, self.scene["Snapshots"].delta_time
        if self.cosmology is not None:
            return self.cosmology.output_interval(stats_dt), self.cosmology.output_interval(snap_dt)
        return stats_dt, snap_dt

    def _write_outputs_due(self, stats_dt: float, snap_dt: float) -> None:
        st = self.state
        tol = 1e-9 * max(1.0, abs(st.time))
        if st.time >= st.next_statistics - tol:
            self.write_statistics()
            st.next_statistics += stats_dt
            # Without exact times a step may pass several line times: one line for them.
            while st.next_statistics <= st.time + tol:
                st.next_statistics += stats_dt
        if st.time >= st.next_snapshot - tol:
            st.next_snapshot += snap_dt
            self.write_snapshot()

    # ------------------------------------------------------------------ outputs
    def _open_statistics(self, restart_time):
        """Rank 0 writes the global statistics and, in a second file, one row per rank."""
        from .io.statistics import StatisticsFile, statistics_columns as file_columns

        self.statistics = self.rank_statistics = self.timesteps = None
        if self.comm.rank != 0:
            return
        path = self.output_dir / self.scene["Statistics"].filename
        metrics = self.has_gas and self.mhd.keep_terms
        self.statistics = StatisticsFile(
            path, statistics_columns(metrics, self.evolved, gas=self.has_gas,
                                     dark_matter=self.dm is not None,
                                     cosmology=self.cosmology is not None,
                                     potential=self.gravity is not None
                                     and self.gravity.short_range,
                                     adaptive_resistivity=self.has_gas
                                     and self.mhd.adaptive is not None,
                                     time_bins=self.bins is not None),
            restart_time=restart_time)
        if self.bins is not None:
            # One line per step (SWIFT's timesteps file): the hierarchy changes at every step.
            self.timesteps = StatisticsFile(path.with_name("timesteps.txt"), TIMESTEP_COLUMNS,
                                            restart_time=restart_time)
        ranks_path = path.with_name(f"{path.stem}_ranks{path.suffix}")
        ranks_columns = rank_statistics_columns(metrics, gas=self.has_gas)
        if restart_time is not None and ranks_path.exists() and \
                [c.name for c in file_columns(ranks_path)] != [c[0] for c in ranks_columns]:
            # Written by an earlier version with other timers: its rows are kept aside, and
            # the restarted run starts a new file (the wall columns restart at 0 anyway).
            kept = ranks_path.with_name(f"{ranks_path.name}.before_restart")
            os.replace(ranks_path, kept)
            self.log(f"{ranks_path.name} has the columns of an earlier version: kept as "
                     f"{kept.name}, a new one started")
        self.rank_statistics = StatisticsFile(ranks_path, ranks_columns,
                                              restart_time=restart_time)

    def _close_statistics(self) -> None:
        for f in (self.statistics, self.rank_statistics, self.timesteps):
            if f is not None:
                f.close()

    def _update_metrics(self) -> None:
        """R0, R1, R2, OW for the current step, once, when an output needs them."""
        if self.has_gas and self.mhd.keep_terms and self._metrics_step != self.state.step:
            from .mhd.metrics import compute_metrics

            compute_metrics(self.store, self.mhd.mu0)
            self._metrics_step = self.state.step

    @timed_pass("statistics")
    def write_statistics(self) -> None:
        st = self.state
        self._update_metrics()
        gas = self.store
        if self.bins is not None and self.has_gas:
            from .binned_step import synchronised_store

            gas = synchronised_store(self)  # particles mid-step hold their step's middle
        row = self.summary.compute(gas) if self.has_gas else {}
        if self.bins is not None:
            row.update(bins_summary(self.bins.counters, dark_matter=self.dm is not None))
        if self.dm is not None:
            dm = self.dm
            if self.bins is not None:
                from .binned_step import synchronised_dark_matter

                dm = synchronised_dark_matter(self)
            row.update(dark_matter_summary(dm, self.comm))
        row.update(t=st.time, step=st.step, dt=st.dt,
                   dt_criterion=TimestepChoice.CODES.get(st.criterion, -1),
                   wall=time.perf_counter() - st.wall_start, list_builds=st.list_builds)
        if self.has_gas:
            row["diffusion_stages"] = st.diffusion_stages
            row["cleaning_substeps"] = st.cleaning_substeps
        if self.cosmology is not None:
            from .cosmology.step import statistics_fields

            row.update(statistics_fields(self))
        if self.gravity is not None and self.gravity.short_range:
            row["E_pot"] = self.gravity.potential_energy(self.stores(), self.scale_factor())
        mine = rank_statistics_row(self.rank_summary.compute(gas) if self.has_gas else {},
                                   self.comm.rank, self.n_local, self.domain.n_ghost,
                                   self.timers.so_far(), t=st.time, step=st.step,
                                   wall=self.timers.elapsed())
        rows = self.comm.gather(mine)
        if self.statistics is not None:
            self.statistics.write(row)
            for r in rows:
                self.rank_statistics.write(r)

    def write_timestep_line(self, dt: float) -> None:
        """One line of timesteps.txt (time bins): the step just taken, its active and woken
        particles and the hierarchy's extent."""
        if self.timesteps is None:
            return
        st = self.state
        self.timesteps.write(timestep_row(self.bins.counters, t=st.time, step=st.step, dt=dt,
                                          wall=time.perf_counter() - st.wall_start))

    def snapshot_path(self, index: int, crash: bool = False, kind: str = "snapshot") -> Path:
        """Where the snapshot ``index`` of the regular sequence goes (crash_NNNN for
        ``crash``), or, for ``kind = "restart"``, the one restart file."""
        if kind == "restart":
            return self.output_dir / f"{self.scene['Restarts'].basename}.hdf5"
        sn = self.scene["Snapshots"]
        d = self.output_dir / sn.subdir if sn.subdir else self.output_dir
        d.mkdir(parents=True, exist_ok=True)
        return d / f"{'crash' if crash else sn.basename}_{index:04d}.hdf5"

    @timed_pass("snapshots")
    def write_snapshot(self, crash: bool = False, kind: str = "snapshot") -> Path:
        """A snapshot of the current state. ``crash`` names it crash_NNNN (not a restart
        point of the regular sequence: the state may be the one that failed); ``kind =
        "restart"`` writes the restart file, outside the sequence, which a restart then
        continues. A write that fails raises OutputError; no partial file is left."""
        from .io.snapshot import SnapshotHeader, write_snapshot

        st = self.state
        self._update_metrics()
        restart = kind == "restart"
        path = self.snapshot_path(st.snapshot_count, crash, kind)
        units = self.scene["InternalUnitSystem"]
        timing = dict(time=st.time,
                      units={"U_M": units.UnitMass_in_cgs, "U_L": units.UnitLength_in_cgs,
                             "U_t": units.UnitLength_in_cgs / units.UnitVelocity_in_cgs,
                             "U_I": units.UnitCurrent_in_cgs, "U_T": units.UnitTemp_in_cgs})
        stores = self.stores()
        if self.cosmology is not None:
            # Cosmic time, a, z and /Cosmology; velocities written as peculiar ones.
            timing = self.cosmology.header_fields(st.time)
            stores = self.cosmology.peculiar_stores(stores, math.exp(st.time))
        header = SnapshotHeader(
            box_size=self.box, run_name=str(self.scene.path), code_version=__version__, **timing,
            parameters=self.scene.flatten(),
            hydro_scheme=self._hydro_scheme_attributes(),
            extra={"Step": st.step, "TimeStep": st.dt, "TimeStepCriterion": st.criterion,
                   "NextStatisticsTime": st.next_statistics,
                   "NextSnapshotTime": st.next_snapshot,
                   # A restart continues the sequence after the last snapshot written.
                   "SnapshotIndex": st.snapshot_count - 1 if restart else st.snapshot_count,
                   # Cost counters, so that a restarted run's statistics continue them.
                   "ListBuilds": st.list_builds, "DiffusionStages": st.diffusion_stages,
                   "CleaningSubsteps": st.cleaning_substeps},
        )
        if self.cosmology is not None:
            header.extra["RunVariable"] = st.time  # ln a, exactly, for a restart
        if self.bins is not None:
            header.extra.update(self.bins.header_fields())
            # The slabs of the last pair-list build: a restart on as many ranks puts every
            # particle back on the rank that owned it (``_place_at_last_build``).
            header.extra["DomainSlabEdges"] = np.asarray(self.domain.slabs.edges, dtype=np.float64)
        t0 = time.perf_counter()
        try:
            write_snapshot(path, stores, header, comm=self.comm)
        except OSError as err:
            raise OutputError(f"{'restart file' if restart else 'snapshot'} {path} not written at "
                              f"step {st.step}, t = {st.time:.6g}: {err}; the files written before "
                              f"are intact") from None
        self.control.note_work(time.perf_counter() - t0)
        if not (crash or restart):
            st.snapshot_count += 1
        return path

    def _hydro_scheme_attributes(self) -> dict:
        if not self.has_gas:
            return {"Scheme": "none (gravity only: dark matter under PM gravity)"}
        return {"Adiabatic index": self.scene["EoS"].adiabatic_index,
                "Scheme": ("SPHENIX (density-energy SPH, evolved velocity)" if self.evolved
                           else "none (density only, prescribed velocity)"),
                "MHD Scheme": "Direct induction (B/rho) with Dedner cleaning",
                "Kernel function": self.kernel.swift_name,
                "Kernel eta": self.hydro.eta, "Kernel gamma": self.kernel.gamma}

    def _from_restart(self, path: str):
        _check_restart_file(path, self.scene)
        try:
            return self._read_restart(path)
        except (OSError, ValueError, KeyError) as err:
            raise SimulationError(f"restart file {path} cannot be read ({type(err).__name__}: "
                                  f"{err}); is it truncated or corrupted?") from None

    def _restore_momenta(self, store: ParticleStore, snap, part_type: int) -> None:
        """A comoving run's snapshot holds the canonical momenta exactly (Velocities is
        p / a, which a restart cannot invert to the last bit): take them when present."""
        from .cosmology.step import CANONICAL_MOMENTA

        if self.cosmology is not None and CANONICAL_MOMENTA.name in snap.fields:
            store.arrays["vel"][...] = snap.fields[CANONICAL_MOMENTA.name]
            self._exact_momenta.add(part_type)

    def _place_at_last_build(self, store: ParticleStore, edges) -> ParticleStore:
        """The gas of a time-bin restart on the ranks that held it when the file was written.

        The gas migrates at pair-list builds only, by its positions then, which are
        ``pos_build``, onto the slabs of that build, which the file records (``edges``). So
        the slab of ``pos_build`` is the rank that wrote a particle, and the file holds each
        rank's rows in its store order, one rank after the other: every rank gets its rows
        back in that order (``SlabDomain.migrate``). A file of another rank count (or
        without edges) is balanced afresh on the build positions; any such placement holds
        a valid list, whose ghosts ``restore_pair_list`` selects by the same positions."""
        d = self.domain
        x = store.pos_build[:, 0]
        if not d.restore_slabs(edges):
            d.balance(store, x=x)
        store, _ = d.migrate(store, rebalance=False, x=x)
        return store

    def _read_restart(self, path: str):
        from .io.snapshot import read_snapshot, snapshot_particle_count

        # Any rank count: every rank reads a block of the file's rows, then the particles
        # go to their slabs.
        store = None
        if self.has_gas:
            lo, hi = self._row_block(snapshot_particle_count(path))
            snap = read_snapshot(path, rows=slice(lo, hi))
            self._set_box(snap.box_size)
            store = self._allocate(hi - lo)
            for spec in store.state_specs():
                if spec.name not in snap.fields:
                    raise SimulationError(f"restart file {path} lacks the state field "
                                          f"{spec.snapshot_name!r}")
                store.arrays[spec.name][...] = snap.fields[spec.name]
            self._restore_momenta(store, snap, GAS)
            store = self._distribute(store) if self.bins is None else \
                self._place_at_last_build(store, snap.header.get("DomainSlabEdges"))
        if store is None:
            snap = read_snapshot(path, rows=slice(0, 0), part_type=DARK_MATTER)
        hd = snap.header
        self._read_dark_matter(path, [s.name for s in self._dark_matter_specs() if s.state],
                               f"restart file {path}", restart=True,
                               edges=hd.get("DomainSlabEdges") if self.bins is not None else None)
        # RunVariable: ln a of a cosmological run (Time is then the cosmic time).
        state = RunState(time=float(hd.get("RunVariable", hd["Time"])), step=int(hd["Step"]),
                         dt=float(hd["TimeStep"]),
                         criterion=str(hd["TimeStepCriterion"]),
                         next_statistics=float(hd["NextStatisticsTime"]),
                         next_snapshot=float(hd["NextSnapshotTime"]),
                         snapshot_count=int(hd["SnapshotIndex"]) + 1,
                         list_builds=int(hd.get("ListBuilds", 0)),
                         diffusion_stages=int(hd.get("DiffusionStages", 0)),
                         cleaning_substeps=int(hd.get("CleaningSubsteps", 0)))
        if self.bins is not None:
            from .time_bins import TimeLine

            self.bins = TimeLine.from_header(hd, f"restart file {path}", self.bins.max_delta)
        return store, state


_GAS_DESCRIBED = ("pos", "vel", "h", "rho", "u", "P", "B", "B_over_rho", "psi_hat", "divB", "c_h")
_DARK_MATTER_DESCRIBED = ("pos", "vel", "accel")


# Scene keys a restart may change: when it ends, what it writes, how ranks share the box.
_RESTART_MAY_CHANGE = ("TimeIntegration:time_end", "TimeIntegration:max_steps", "Snapshots:",
                       "Statistics:", "Restarts:", "GrowthRate:", "DomainDecomposition:")
# Header attributes every snapshot of this code carries for a restart.
_RESTART_HEADER = ("Step", "TimeStep", "TimeStepCriterion", "NextStatisticsTime",
                   "NextSnapshotTime", "SnapshotIndex")


def _check_restart_file(path: str, scene) -> None:
    """Refuse, before any work, a restart file that is missing, not HDF5 (truncated,
    corrupted), not written by this code, or written by a run of another scene."""
    import h5py

    p = Path(path)
    if not p.is_file():
        raise SimulationError(f"restart file {path} does not exist")
    try:
        with h5py.File(p, "r") as f:
            header = dict(f["Header"].attrs) if "Header" in f else {}
            params = dict(f["Parameters"].attrs) if "Parameters" in f else None
    except OSError as err:
        raise SimulationError(f"restart file {path} is not a readable HDF5 file ({err}); it may "
                              f"be truncated or corrupted: restart from an earlier snapshot") from None
    missing = [k for k in _RESTART_HEADER if k not in header]
    if missing or params is None:
        what = f"/Header lacks {', '.join(missing)}" if missing else "it has no /Parameters group"
        raise SimulationError(f"restart file {path} is not a snapshot of this code ({what}); "
                              f"allowed: snapshots and restart files written by cosmo-spmhd")
    ours = scene.flatten()
    differ = []
    for key, value in sorted(params.items()):
        if key not in ours or key.startswith(_RESTART_MAY_CHANGE):
            continue
        theirs = value.decode() if isinstance(value, bytes) else str(value)
        if theirs != ours[key]:
            differ.append(f"{key} = {theirs} in the file, {ours[key]} in the scene")
    if differ:
        raise SimulationError(f"restart file {path} was written by a run of another scene: "
                              + "; ".join(differ) + ". A restart may change only "
                              + ", ".join(f"[{k[:-1]}]" if k.endswith(":") else k
                                          for k in _RESTART_MAY_CHANGE))


def _check_writable(directory: Path, rank: int) -> None:
    """Create ``directory`` and prove a file can be written there, before any work."""
    probe = directory / f".write_test_{rank}_{os.getpid()}"
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with open(probe, "wb") as fh:
            fh.write(b"0")
        probe.unlink()
    except OSError as err:
        raise OutputError(f"output directory {directory} is not writable: {err.strerror or err}") \
            from None


def _describe_row(store: ParticleStore, i: int, names=_DARK_MATTER_DESCRIBED) -> str:
    """The fields ``names`` (those the store has) of particle ``i``, for error messages."""
    parts = []
    for name in names:
        if name in store.arrays:
            parts.append(f"{name}={np.array2string(np.atleast_1d(store.arrays[name][i]), precision=5)}")
    return ", ".join(parts)


def _flow_from_scene(scene) -> PrescribedFlow:
    pv = scene["PrescribedVelocity"]
    if pv.flow == "roberts":
        return PrescribedFlow.roberts(pv.v0, pv.w0, pv.k0)
    return PrescribedFlow.abc(pv.A, pv.B, pv.C, pv.k0)
