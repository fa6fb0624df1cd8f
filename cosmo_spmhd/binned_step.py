"""The kick-drift-kick of an evolved-velocity scene on time bins (TimeBins:scheme = 'bins'),
SWIFT's order for one step of the hierarchy (docs/time_bins.md):

    start    particles whose step ended get their new bins (criteria, the hierarchy's rules,
             the limiter, which may wake neighbours); every step starting now gets its
             opening half-kick (v, u, B/rho, psi/c_h with the rates of its last force)
    drift    the next tick is the earliest step end; every particle drifts there with its
             kicked velocity (drift-all), and the particles still mid-step drift h and rho
             along their last div v (SWIFT's drift of inactive particles)
    predict  v, u, B/rho, psi/c_h of every particle at that tick (vel_pred, u_pred, ...)
    passes   density, gradient, induction and force over the active rows (the particles
             whose step ends now), every particle read as a neighbour with its predicted
             state; then the active particles' closing half-kicks and criteria

The passes are those of the global step (``evolved.evolved_forces``), run on an
``ActiveSet`` (active_set.py): copies of the active rows' fields followed by their partners', with the
pair list cut to those rows (``time_bins.gather_rows``). A row keeps its partners in list
order, so its sums are the ones a pass over the whole store makes, and with every particle
in one bin the step is the global step bitwise.

With gravity, the mesh force is kicked on the top step and the pair force on each
particle's own step, and dark matter takes bins of its own (binned_gravity.py). With
cosmology the time line is laid on ln a and every kick and drift takes the integrals of
its own interval (cosmology/bins.py; without cosmology ``time_bins.StaticFactors``).

On several ranks (docs/time_bins.md section 13) an ActiveSet's members are the owned
particles and the ghosts (``_extended``), the rows' values reach the ranks that hold them
as ghosts between passes (``_share_rows``), the limiter's wake-up goes back to the owners
(``_wake_everywhere``), and the time line and the counters are reduced over the ranks,
through the communicator only: the answer is the 1-rank one.
"""
from __future__ import annotations

import numpy as np

from . import binned_gravity as grav
from .errors import SimulationError
from .evolved import drift, drift_dark_matter
from .active_set import ActiveSet
from .particles import DARK_MATTER, GAS, ParticleStore
from .time_bins import (DEPTH, PREDICTED, TOP, bins_for_steps, hierarchy_bins,
                        max_partner_excess, min_partner_bins, wake_partners, woken_steps)
from .timestep import TimestepChoice, cfl_limit, steps_to_output

LIMITER = TimestepChoice.CODES["limiter"]
HIERARCHY = TimestepChoice.CODES["hierarchy"]
_NAMES = {code: name for name, code in TimestepChoice.CODES.items()}
def _kick(sim, store: ParticleStore, rows: np.ndarray, fh: np.ndarray, fg: np.ndarray) -> None:
    """v, u and the MHD variables of ``rows`` over their own interval, with the rates held:
    the global step's kick, particle by particle (u may at most halve, SPHENIX). ``fh``:
    the factor of the hydro and MHD rates (the time; D with cosmology), ``fg`` gravity's
    (the time; K with cosmology), one per row."""
    col = fh[:, None]
    for y, r in sim.mhd.evolved:
        Y = store.arrays[y]
        Y[rows] += (col if Y.ndim == 2 else fh) * store.arrays[r][rows]
    grav.add_velocity_kicks(sim, GAS, store, store.vel, rows, fh, fg)
    if sim.hydro.adiabatic:
        u = store.u[rows]
        store.u[rows] = np.maximum(u + fh * store.du_dt[rows], 0.5 * u)


def _offsets(sim, store: ParticleStore, ti: int):
    """(hydro, gravity) factors from the middle of each particle's step, where its kicked
    value sits, to tick ``ti``, and the mesh's from the middle of the top step."""
    tl = sim.bins
    begin = store.ti_end - (np.int64(1) << store.time_bin.astype(np.int64))
    fh, fg = sim.bin_factors.over(tl, begin + store.ti_end, 2 * ti)
    mesh = grav.mesh_factor(sim, TOP, 2 * ti) if sim.gravity is not None else 0.0
    return fh, fg, mesh


def _predicted(sim, store: ParticleStore, ti: int) -> dict:
    """Each kicked value plus its rate times the factor from the middle of the particle's
    step to tick ``ti`` (and the mesh force's from the middle of the top step): SWIFT's
    predicted values."""
    fh, fg, mesh = _offsets(sim, store, ti)
    col = fh[:, None]
    u = store.u
    vel = store.vel.copy()
    grav.add_velocity_kicks(sim, GAS, store, vel, np.arange(store.n), fh, fg)
    grav.add_mesh_kicks(sim, store, vel, mesh)
    out = {"vel": vel,
           "u": np.maximum(u + fh * store.du_dt, 0.5 * u) if sim.hydro.adiabatic else u.copy()}
    for y, r in sim.mhd.evolved:
        Y = store.arrays[y]
        out[y] = Y + (col if Y.ndim == 2 else fh) * store.arrays[r]
    return out


def _drift_densities(store: ParticleStore, rows: np.ndarray, dt: float) -> None:
    """h and rho of particles without a density pass now, drifted along their last
    dh/dt = h div v / 3 (SWIFT's hydro_predict_extra; the exponent capped as in
    ``density.predict_smoothing_lengths``). ``dt``: the drift's factor of the rates, D =
    int dt / a^2 with cosmology (dh/dt is a rate per unit tau there)."""
    if rows.size == 0:
        return
    h = store.h[rows]
    w = np.clip(store.dh_dt[rows] * dt / h, -0.25, 0.25)
    store.h[rows] = h * np.exp(w)
    store.rho[rows] = store.rho[rows] * np.exp(-3.0 * w)


def _ending(sim) -> np.ndarray:
    return np.flatnonzero(sim.store.ti_end == sim.bins.ti_current)


def record_wanted_steps(sim, rows: np.ndarray) -> None:
    """Each gas row's smallest criterion (CFL, the MHD limits, gravity's with P3M; in ln a
    with cosmology) into dt_wanted and its code into bin_reason; ties go to the criterion
    listed first, as in ``timestep.choose``. A step below TimeIntegration:dt_min stops the
    run with the particle."""
    s = sim.store
    sub = ParticleStore(n=len(rows), specs=s.specs,
                        arrays={k: s.arrays[k][rows] for k in ("h", "v_sig", "diff_rate", "c_h")})
    cands = {"cfl": cfl_limit(sub.h, sub.v_sig, sim.kernel.gamma, sim.cfl)}
    cands.update(sim.mhd.timestep_candidates(sub, sim.cfl))
    if grav.short_range(sim):
        cands["gravity"] = grav.gravity_limits(sim, GAS, s, rows)
    cands = grav.in_run_variable(sim, cands)
    names = list(cands)
    table = np.vstack([cands[k] for k in names]) if rows.size else np.empty((len(names), 0))
    k = np.argmin(table, axis=0)
    dt = table[k, np.arange(rows.size)]
    codes = np.array([TimestepChoice.CODES[n] for n in names], dtype=np.int8)[k]
    s.dt_wanted[rows] = dt
    s.bin_reason[rows] = codes
    low = dt < sim.dt_min
    if low.any():
        j = int(np.argmin(np.where(low, dt, np.inf)))
        i = int(rows[j])
        raise SimulationError(
            f"time step {dt[j]:.3e} below TimeIntegration:dt_min = {sim.dt_min:.3e} at step "
            f"{sim.state.step}, t = {sim.state.time:.6g}, set by {names[k[j]]} of particle id "
            f"{int(s.ids[i])}: {sim.describe_particle(i)}")


def _smallest_bin(sim) -> None:
    """state.dt and state.criterion: the step of the smallest bin of any particle type and
    what set it (the most demanding particle in it)."""
    tl = sim.bins
    c = tl.counters
    stores = sim.stores().values()
    comm = sim.comm
    c.bin_min = int(comm.min(min((int(st.time_bin.min()) for st in stores if st.n), default=DEPTH)))
    c.bin_max = int(comm.max(max((int(st.time_bin.max()) for st in stores if st.n), default=0)))
    best = (np.inf, -1)
    for st in stores:
        inside = st.time_bin == c.bin_min
        if inside.any():
            j = int(np.argmin(np.where(inside, st.dt_wanted, np.inf)))
            if best[1] < 0 or st.dt_wanted[j] < best[0]:
                best = (float(st.dt_wanted[j]), int(st.bin_reason[j]))
    # Over the ranks: the smallest step wanted in the smallest bin (a rank with no particle
    # there does not compete); equal steps on two ranks go to the smaller code.
    found = [(dt, code) for dt, code in comm.gather(best) if code >= 0]
    best = min(found) if found else (np.inf, -1)
    c.criterion = _NAMES.get(best[1], "")
    sim.state.dt = float(np.ldexp(tl.dt_top, c.bin_min - DEPTH))
    sim.state.criterion = c.criterion


def _start_top(sim) -> dict:
    """A new top step: its length (dt_max, with PM alone capped by gravity, shortened to
    land on the next output), every particle's ticks reset; returns per particle type the
    longest bin SWIFT's doubling rule allows (none at the first step)."""
    tl, st = sim.bins, sim.state
    stores = sim.stores()
    for s in stores.values():
        if not np.all(s.ti_end == tl.ti_current):
            raise RuntimeError("time bins: a particle's step outlasts its top step")
    last = {t: tl.steps(s.time_bin) for t, s in stores.items()} if st.step > 0 else None
    cap, _ = grav.mesh_cap(sim)
    tl.start_top(st.time, steps_to_output(st.time, sim.next_output_time(), min(sim.dt_max, cap)))
    longest = {}
    for t, s in stores.items():
        if last is not None:
            # SWIFT's rule holds across top steps too: a step at most doubles. A particle in
            # the top bin was held by the top step (shortened to land on an output), not by
            # its own criteria, and is free.
            longest[t] = np.where(s.time_bin == DEPTH, DEPTH, bins_for_steps(2.0 * last[t], tl.dt_top))
        s.ti_end[...] = 0
        s.ti_force[...] = 0
    return longest


def start_steps(sim) -> None:
    """New bins for the particles whose step ended, the limiter, the opening half-kicks
    (and at a top step's start the mesh's)."""
    tl = sim.bins
    new_top = tl.top_done
    longest = _start_top(sim) if new_top else {}
    c = tl.counters
    c.step_jump = c.step_woken = 0
    if sim.has_gas:
        _start_gas(sim, new_top, longest.get(GAS))
    if sim.dm is not None:
        grav.start_dark_matter(sim, longest.get(DARK_MATTER))
        dm = sim.dm
        grav.kick_starting(sim, DARK_MATTER, dm, np.flatnonzero(
            dm.ti_end - (np.int64(1) << dm.time_bin.astype(np.int64)) == tl.ti_current))
    if new_top:
        grav.top_mesh_kick(sim, closing=False)
    _smallest_bin(sim)


def _start_gas(sim, new_top: bool, longest) -> None:
    """start_steps for the gas: its bins, the limiter and its opening half-kicks."""
    s, tl, st = sim.store, sim.bins, sim.state
    rows = _ending(sim)
    n = rows.size
    wanted = bins_for_steps(s.dt_wanted[rows], tl.dt_top)
    if n and wanted.min() < 0:
        raise SimulationError(f"time step {float(s.dt_wanted[rows].min()):.3e} below the time line's "
                              f"tick {tl.tick:.3e} (dt_top 2^-{DEPTH}) at step {st.step}; "
                              "TimeIntegration:dt_min must be above it")
    reason = s.bin_reason[rows].copy()
    reason[wanted == DEPTH] = grav.top_bin_code(sim)
    if _one_bin(sim, new_top, wanted, longest, rows, reason):
        return
    # Rows, then their partners, ghosts included (with their bins before this step).
    act = ActiveSet(_extended(sim, ("h", "pos", "time_bin")), sim.pairs, rows,
                    names=("pos", "h", "time_bin"))
    support = act.support_rows(sim.kernel.gamma, sim.box)
    old = act.store.time_bin.astype(np.int64)
    delta = tl.max_delta
    if new_top:
        b = wanted if longest is None else np.minimum(wanted, longest[rows])
        reason[b < wanted] = HIERARCHY
    else:
        b, by_rule = hierarchy_bins(wanted, old[:n], tl.ti_current)
        reason[by_rule] = HIERARCHY
        cap = min_partner_bins(support.offsets, support.nbr, old) + delta
        reason[cap < b] = LIMITER
        b = np.minimum(b, cap)
    owned_old = s.time_bin.astype(np.int64)
    owned = owned_old.copy()
    owned[rows] = b
    bins = _wake_everywhere(sim, act, support, owned)
    reason[bins[:n] < b] = LIMITER
    c = tl.counters
    comm = sim.comm
    excess = int(max_partner_excess(support.offsets, support.nbr, bins)) if n else -127
    c.step_jump = int(comm.max(excess)) if comm.sum(n) else 0
    c.jump_max = max(c.jump_max, c.step_jump)
    s.time_bin[rows] = bins[:n]
    s.ti_end[rows] = tl.ti_current + (np.int64(1) << bins[:n])
    s.bin_reason[rows] = reason
    is_row = np.zeros(s.n, dtype=np.bool_)
    is_row[rows] = True
    woken = np.flatnonzero((owned < owned_old) & ~is_row)
    _wake(sim, woken, owned[woken])
    c.step_woken = int(comm.sum(int(woken.size)))
    c.woken += c.step_woken
    starting = np.flatnonzero(s.ti_end - (np.int64(1) << s.time_bin.astype(np.int64))
                              == tl.ti_current)
    length = np.int64(1) << s.time_bin[starting].astype(np.int64)
    fh, fg = sim.bin_factors.over(tl, 2 * tl.ti_current, 2 * tl.ti_current + length)
    _kick(sim, s, starting, fh, fg)


def _extended(sim, names=None, neighbours=None) -> ParticleStore:
    """The gas store followed by its ghosts (refreshed now) for the fields ``names`` (every
    field by default): what an ActiveSet gathers its members from, the pair list indexing
    owned particles and ghosts alike. ``neighbours``: the fields read at partners (default
    all of ``names``); the others keep the owned particles alone, which is all an ActiveSet
    copies of them. On one rank it is the store itself."""
    s, d = sim.store, sim.domain
    if sim.comm.size == 1:
        return s
    names = tuple(sorted(s.arrays if names is None else names))
    ext = names if neighbours is None else tuple(k for k in names if k in neighbours)
    d.refresh(s, ext)
    return ParticleStore(n=s.n + d.n_ghost, specs=dict(s.specs),
                         arrays={k: d.extend(k, s.arrays[k]) if k in ext else s.arrays[k]
                                 for k in names})


def _neighbour_fields(sim) -> frozenset:
    """The gas fields a pass of the step reads at a partner (the modules' declared ghost
    fields), and those the per-member updates before the passes read or write (equation of
    state, B, c_h and psi from the predicted state; the bins of ``_share_rows``). Only these
    are gathered for every member of an ActiveSet; the rest for its rows (docs/time_bins.md
    section 6)."""
    hydro, mhd = sim.hydro, sim.mhd
    declared = set(hydro.ghost_fields) | set(mhd.ghost_fields) | \
        set(mhd.resistivity_ghost_fields)
    for name in ("gradient_ghost_fields", "force_ghost_fields"):
        declared |= set(getattr(hydro, name, ()))
    per_member = {"pos", "h", "mass", "rho", "u", "vel", "P", "c_s", "B", "c_h", "psi",
                  "ti_end", "time_bin"} | {dst for _, dst in PREDICTED}
    return frozenset(declared | per_member)


def _wake_everywhere(sim, act: ActiveSet, support, owned: np.ndarray) -> np.ndarray:
    """The limiter's wake-up (``wake_partners``) over every rank: ``owned`` holds the
    proposed bins of the owned gas (the rows' new ones, the others' old ones) and is lowered
    in place; returns the final bins of ``act``'s members. A ghost lowered here lowers its
    owner's bin (``SlabDomain.lower_owned``); a lowered owner that is starting caps its own
    partners in turn at the next sweep, until no rank lowers anything. The fixed point is
    unique (every bin the least of its own and of the starting neighbours' bins + Delta,
    along chains of starting particles), so it is the one-rank answer."""
    d, comm = sim.domain, sim.comm
    n_own = sim.store.n
    members = act.members
    mine = members < n_own
    ghosts = members[~mine] - n_own
    while True:
        bins = d.ghost_values(owned)[members]
        wake_partners(support.offsets, support.nbr, bins, sim.bins.max_delta)
        owned[members[mine]] = bins[mine]
        if comm.size == 1:
            return bins
        lowered = np.full(d.n_ghost, np.iinfo(np.int64).max, dtype=np.int64)
        lowered[ghosts] = bins[~mine]
        if comm.sum(d.lower_owned(owned, lowered)) == 0:
            return bins


def _one_bin(sim, new_top: bool, wanted, longest, rows, reason) -> bool:
    """Every gas particle (of every rank) starting a step: if they all take one bin, the
    limiter has nothing to cap or wake and every neighbour's excess is 0, so its neighbour
    scan is skipped (the set-up of a run whose criteria all exceed the top step, and most
    of a coarse cosmological box). Sets the bins and kicks, and returns True, in that case;
    the decision is global, every rank takes the same path."""
    s, tl, comm = sim.store, sim.bins, sim.comm
    if not comm.min(int(rows.size == s.n)):
        return False
    if new_top:
        b = wanted if longest is None else np.minimum(wanted, longest[rows])
        by_rule = b < wanted
    else:
        b, by_rule = hierarchy_bins(wanted, s.time_bin[rows].astype(np.int64), tl.ti_current)
    big = np.iinfo(np.int64).max
    lo = int(comm.min(int(b.min()) if b.size else big))
    hi = int(comm.max(int(b.max()) if b.size else -1))
    oldest = int(comm.min(int(s.time_bin.min()) if s.n else big))
    if lo != hi or (not new_top and lo != oldest):
        return False
    reason[by_rule] = HIERARCHY
    c = tl.counters
    c.step_jump = 0
    s.time_bin[rows] = b
    s.ti_end[rows] = tl.ti_current + (np.int64(1) << b)
    s.bin_reason[rows] = reason
    length = np.int64(1) << b
    fh, fg = sim.bin_factors.over(tl, 2 * tl.ti_current, 2 * tl.ti_current + length)
    _kick(sim, s, rows, fh, fg)
    return True


def _wake(sim, idx: np.ndarray, new: np.ndarray) -> None:
    """Cut the steps of the mid-step particles ``idx`` to the bins ``new`` (SWIFT's
    timestep_limit_part): their opening half-kick is undone and replaced by the kicks of the
    shorter step since their start, with the rates of their last force. A new step that
    starts now is left to the regular opening half-kick. The mesh's kick belongs to the top
    step and stays; the bin is set first, so that a particle woken out of the top bin is
    moved with its own rates alone."""
    if idx.size == 0:
        return
    s, tl = sim.store, sim.bins
    old = s.time_bin[idx].astype(np.int64)
    begin, end, begin_old = woken_steps(s.ti_end[idx], old, new, tl.ti_current)
    now = begin == tl.ti_current
    target = np.where(now, 2 * tl.ti_current, begin + end)
    s.time_bin[idx] = new
    fh, fg = sim.bin_factors.over(tl, begin_old + s.ti_end[idx], target)
    _kick(sim, s, idx, fh, fg)
    s.ti_end[idx] = end
    s.bin_reason[idx] = LIMITER


def _active_density(sim, dmax: float) -> ActiveSet:
    """The density pass over the active rows; if some h outgrew the pair list it is rebuilt
    and the pass redone, as ``Simulation.density_pass`` does for the whole store."""
    near = _neighbour_fields(sim)
    for _ in range(4):
        s = sim.store
        rows = _ending(sim)
        act = ActiveSet(_extended(sim, neighbours=near), sim.pairs, rows, neighbours=near)
        limit = sim.pairs.support_limit(dmax)[rows]
        n_over = sim.comm.sum(sim.hydro.density(act.store, sim.box, act.pairs, limit))
        act.scatter(s, ("h", "rho", "omega", "n_ngb"))
        if n_over == 0:
            return act
        sim.rebuild()
        sim.state.list_builds += 1
        dmax = 0.0
    raise SimulationError(f"smoothing lengths kept outgrowing the neighbour list "
                          f"(step {sim.state.step}, {n_over} particles)")


def _share_rows(sim, act: ActiveSet) -> None:
    """Between two passes on several ranks: the rows' values so far go to the store and
    to the ranks holding them as ghosts, where they replace the copies of the members that
    are rows on their own rank (a ghost active there); a ghost inactive there keeps the
    values gathered at the step's start, as a partner that is no row does on one rank. So
    every member reads what it would read on one rank, where a partner that is a row is
    that row. Nothing to do on one rank."""
    if sim.comm.size == 1:
        return
    s, d = sim.store, sim.domain
    act.scatter(s)
    names = act.written_fields()
    d.refresh(s, names)
    k = np.flatnonzero((act.members >= s.n) & (act.store.ti_end == sim.bins.ti_current))
    ghost = act.members[k] - s.n
    for name in names:
        act.store.arrays[name][k] = d.ghost[name][ghost]


def _active_forces(sim, act: ActiveSet, dt_switch: np.ndarray, with_terms: bool) -> None:
    """``evolved.evolved_forces`` over the active rows of ``act`` (its comoving form,
    cosmology.step.comoving_forces, with cosmology); gravity follows apart."""
    a = sim.bin_factors.scale_factor(sim.bins)
    if sim.cosmology is None:
        _gas_passes(sim, act, dt_switch, with_terms)
        return
    from .cosmology.step import dedner_expansion_rate, modules_at

    with modules_at(sim, a):
        _gas_passes(sim, act, dt_switch, with_terms)
    n = act.n_rows
    act.store.dpsi_hat_dt[:n] += dedner_expansion_rate(sim, a, act.store.psi_hat_pred[:n])


def _gas_passes(sim, act: ActiveSet, dt_switch: np.ndarray, with_terms: bool) -> None:
    sub, hydro, mhd, timed = act.store, sim.hydro, sim.mhd, sim.timers
    hydro.equation_of_state(sub)
    mhd.derive(sub, sub.B_over_rho_pred, sub.psi_hat_pred, hydro.sound_speeds(sub))
    n = act.n_rows
    with timed("gradient"):
        rows = act.support_rows(sim.kernel.gamma, sim.box)
        curl_v, v_sig = hydro.gradient(sub, sim.box, rows)
    hydro.update_switches(act.row_store(), curl_v[:n], sub.c_h[:n], v_sig[:n], dt_switch)
    with timed("ghosts"):
        _share_rows(sim, act)
    with timed("induction"):
        mhd.force(sub, sim.box, rows, sub.psi_hat_pred, with_terms=with_terms)
    with timed("ghosts"):
        _share_rows(sim, act)
    with timed("hydro_force"):
        hydro.force(sub, sim.box, rows, mhd)


def binned_step(sim) -> None:
    """One step of the hierarchy: from the current tick to the earliest step end."""
    st, tl, timed = sim.state, sim.bins, sim.timers
    with timed("kick"):
        start_steps(sim)
    stores = sim.stores()
    # The earliest step end of any particle of any rank.
    ti_next = int(sim.comm.min(min((int(s.ti_end.min()) for s in stores.values() if s.n),
                                   default=TOP)))
    fd = float(sim.bin_factors.over(tl, 2 * tl.ti_current, 2 * ti_next)[0])
    dt = float(ti_next - tl.ti_current) * tl.tick  # in the run variable (ln a with cosmology)
    with timed("drift"):
        if sim.has_gas:
            s = sim.store
            drift(s.pos, s.vel, fd, sim.box)
            _drift_densities(s, np.flatnonzero(s.ti_end != ti_next), fd)
        if sim.dm is not None:
            drift_dark_matter(sim, fd)
    tl.ti_current = ti_next
    st.time = tl.time()
    st.step += 1
    rows = {}
    if sim.has_gas:
        # A step that ends dark matter alone runs no gas pass (the pair list is checked
        # against the build positions, so it is refreshed when a pass needs it).
        ending = bool(sim.comm.max(int(np.any(sim.store.ti_end == ti_next))))
        rows[GAS] = _gas_forces(sim, ti_next) if ending else np.empty(0, dtype=np.int64)
    if sim.dm is not None:
        rows[DARK_MATTER] = np.flatnonzero(sim.dm.ti_end == ti_next)
    if sim.gravity is not None:
        with timed("gravity"):
            grav.evaluate(sim, rows, ti_next == TOP)
    with timed("kick"):
        _end_steps(sim, rows)
    sim.write_timestep_line(dt)


def _gas_forces(sim, ti_next: int) -> np.ndarray:
    """Predicted state, density and the passes of the gas rows whose step ends at
    ``ti_next``; returns the rows (in the order of any rebuild)."""
    tl, timed = sim.bins, sim.timers
    s = sim.store
    with timed("kick"):
        predicted = _predicted(sim, s, ti_next)
        for src, dst in PREDICTED:
            s.arrays[dst][...] = predicted[src]
    _, dmax = sim.refresh_pair_list({})
    with timed("density"):
        act = _active_density(sim, dmax)
    with timed("ghosts"):
        _share_rows(sim, act)
    s = sim.store
    rows = act.rows
    output_due = sim.output_due()
    with timed("force"):
        dt_switch = sim.bin_factors.over(tl, 2 * s.ti_force[rows], 2 * ti_next)[0]
        _active_forces(sim, act, dt_switch, output_due)
        act.scatter(s)
    return rows


def _end_steps(sim, rows: dict) -> None:
    """The closing half-kicks of the particles whose step ends now (the mesh's too at a
    top step's end), their counters and their new criteria."""
    tl = sim.bins
    top_end = tl.ti_current == TOP
    if sim.has_gas:
        r = rows[GAS]
        length = np.int64(1) << sim.store.time_bin[r].astype(np.int64)
        fh, fg = sim.bin_factors.over(tl, 2 * tl.ti_current - length, 2 * tl.ti_current)
        _kick(sim, sim.store, r, fh, fg)
    if sim.dm is not None:
        grav.kick_ending(sim, DARK_MATTER, sim.dm, rows[DARK_MATTER])
    if top_end:
        grav.top_mesh_kick(sim, closing=True)
    c = tl.counters
    active = 0
    for t, s in sim.stores().items():
        s.ti_force[rows[t]] = tl.ti_current
        active += int(rows[t].size)
    c.active = int(sim.comm.sum(active))
    c.updates += c.active
    if sim.dm is not None:
        c.updates_dm += int(sim.comm.sum(int(rows[DARK_MATTER].size)))
    sim.check_finite()
    if sim.has_gas:
        record_wanted_steps(sim, rows[GAS])
    if sim.dm is not None:
        grav.record_dark_matter_steps(sim, rows[DARK_MATTER])


def synchronised_store(sim) -> ParticleStore:
    """The gas store with vel, u, B/rho and psi/c_h at the current time, for the statistics:
    a particle mid-step holds the kicked values of its step's middle."""
    s, tl = sim.store, sim.bins
    mid = s.ti_end != tl.ti_current
    if not mid.any():
        return s
    now = ParticleStore(n=s.n, specs=s.specs, arrays=dict(s.arrays))
    for name, values in _predicted(sim, s, tl.ti_current).items():
        now.arrays[name] = np.where(mid if values.ndim == 1 else mid[:, None], values,
                                    s.arrays[name])
    # B of a particle mid-step is that of its last pass; now it is rho (B/rho) with its rho drifted.
    now.arrays["B"] = np.where(mid[:, None], now.B_over_rho * s.rho[:, None], s.B)
    return now


def synchronised_dark_matter(sim) -> ParticleStore:
    """The dark-matter store with its velocities at the current time (statistics)."""
    dm, tl = sim.dm, sim.bins
    mid = dm.ti_end != tl.ti_current
    if not mid.any():
        return dm
    now = ParticleStore(n=dm.n, specs=dm.specs, arrays=dict(dm.arrays))
    now.arrays["vel"] = np.where(mid[:, None], grav.predicted_dark_matter(sim), dm.vel)
    return now


def first_wanted_steps(sim) -> None:
    """Every particle's criteria after the first force pass (the first ``start_steps`` bins
    them all); state.dt is the smallest (or the mesh's cap of the top step, with PM alone),
    for the log and the snapshot header."""
    best = (sim.dt_max, grav.top_bin_code(sim))
    for t, s in sim.stores().items():
        if t == GAS:
            record_wanted_steps(sim, np.arange(s.n))
        else:
            grav.record_dark_matter_steps(sim, np.arange(s.n))
        j = int(np.argmin(s.dt_wanted)) if s.n else -1
        if j >= 0 and s.dt_wanted[j] < best[0]:
            best = (float(s.dt_wanted[j]), int(s.bin_reason[j]))
    best = min(sim.comm.gather(best))  # every rank starts from (dt_max, its code)
    cap, _ = grav.mesh_cap(sim)
    if cap < best[0]:
        best = (cap, grav.GRAVITY)
    sim.state.dt, sim.state.criterion = best[0], _NAMES[best[1]]
