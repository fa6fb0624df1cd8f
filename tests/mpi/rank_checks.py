"""Checks that run inside ``mpiexec -n N``; launched by ``test_ranks.py``.

Every check ends with a verdict all-reduced over the ranks, which every rank then
asserts, so one failing rank never leaves another waiting. Rank 0 prints one JSON
line with the measured numbers for the launching test.

    python -m tests.mpi.rank_checks compare SCENE.toml OUT REF_DIR [RESTART_SNAPSHOT]
    python -m tests.mpi.rank_checks decomposition
    python -m tests.mpi.rank_checks regrow SCENE.toml OUT
    python -m tests.mpi.rank_checks fail OUT
    python -m tests.mpi.rank_checks gravity SCENE.toml OUT REF_SNAPSHOT
"""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from cosmo_spmhd.parallel.comm import world

COMPARED = ("B", "rho", "h", "B_over_rho", "psi_hat", "pos", "dB_over_rho_dt", "divB")


def _verdict(comm, ok: bool, what: str) -> None:
    """Assert on every rank that every rank found ``ok``."""
    bad = comm.gather((comm.rank, what) if not ok else None)
    failed = [b for b in bad if b is not None]
    assert not failed, f"failed on ranks {failed}"


def _report(comm, **numbers) -> None:
    if comm.rank == 0:
        print("VERDICT " + json.dumps(numbers), flush=True)


def _max_rel(a: np.ndarray, b: np.ndarray) -> float:
    a = a.reshape(len(a), -1)
    b = b.reshape(len(b), -1)
    scale = np.maximum(np.abs(b).max(axis=0), 1e-300)
    return float((np.abs(a - b) / scale).max()) if a.size else 0.0


def _compare_store(comm, store, ref_path: str) -> tuple[float, bool]:
    """Max relative difference (to each field's largest value) and bitwise equality of
    this rank's particles against the reference snapshot, by particle ID, all ranks."""
    from cosmo_spmhd.io.snapshot import read_snapshot

    ref = read_snapshot(ref_path)
    rows = np.searchsorted(ref.fields["ids"], store.ids, sorter=np.argsort(ref.fields["ids"]))
    rows = np.argsort(ref.fields["ids"])[rows]
    ok_ids = bool(np.array_equal(ref.fields["ids"][rows], store.ids))
    _verdict(comm, ok_ids, "particle IDs missing from the reference")
    worst, same = 0.0, True
    for name in COMPARED:
        mine = store.arrays[name][:store.n]
        theirs = ref.fields[name][rows] if name in ref.fields else None
        if theirs is None or theirs.dtype != mine.dtype:
            continue  # fields stored as f4 are compared through the file check below
        worst = max(worst, _max_rel(mine, theirs))
        same = same and bool(np.array_equal(mine, theirs))
    return comm.max(worst), bool(comm.min(int(same)))


def _same_file_content(a: str, b: str) -> tuple[bool, list[str]]:
    """Every dataset equal after sorting by ParticleIDs; header equal but for the date."""
    import h5py

    diffs = []
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        ga, gb = fa["PartType0"], fb["PartType0"]
        ia, ib = np.argsort(ga["ParticleIDs"][:]), np.argsort(gb["ParticleIDs"][:])
        if sorted(ga) != sorted(gb):
            diffs.append(f"datasets {sorted(ga)} vs {sorted(gb)}")
        for name in ga:
            if name in gb and not np.array_equal(ga[name][:][ia], gb[name][:][ib]):
                diffs.append(name)
        for key, value in fa["Header"].attrs.items():
            if key != "Snapshot date" and not np.array_equal(value, fb["Header"].attrs.get(key)):
                diffs.append(f"Header:{key}")
    return not diffs, diffs


def _same_statistics(a: Path, b: Path) -> tuple[bool, list[str]]:
    from cosmo_spmhd.io.statistics import read_statistics

    ta, tb = read_statistics(a), read_statistics(b)
    diffs = [k for k in ta.keys() if k != "wall" and not np.array_equal(ta[k], tb[k])]
    return len(ta) == len(tb) and not diffs, diffs


def check_compare(scene_path: str, out: str, ref_dir: str, restart: str | None = None) -> None:
    from cosmo_spmhd.config import load_scene
    from cosmo_spmhd.engine import Simulation

    comm = world()
    scene = load_scene(scene_path)
    t0 = time.perf_counter()
    sim = Simulation(scene, out, comm=comm, log=lambda *a: None)
    sim.run()
    wall = time.perf_counter() - t0
    ref_dir = Path(ref_dir)
    snaps = sorted(p.name for p in ref_dir.glob("snapshot_*.hdf5"))
    worst, bitwise = _compare_store(comm, sim.store, str(ref_dir / snaps[-1]))
    n_ids = comm.sum(sim.store.n)
    ids = np.concatenate(comm.gather(sim.store.ids))
    ids_ok = bool(np.array_equal(np.sort(ids), np.arange(1, n_ids + 1)))
    files_ok, stats_ok, diffs = True, True, []
    if comm.rank == 0:
        for name in snaps:
            ok, d = _same_file_content(str(Path(out) / name), str(ref_dir / name))
            files_ok &= ok
            diffs += [f"{name}: {x}" for x in d]
        stats_ok, d = _same_statistics(Path(out) / "statistics.txt", ref_dir / "statistics.txt")
        diffs += [f"statistics: {x}" for x in d]
    files_ok, stats_ok = comm.bcast((files_ok, stats_ok))
    result = dict(ranks=comm.size, max_rel_diff=worst, bitwise=bitwise, files_identical=files_ok,
                  statistics_identical=stats_ok, diffs=comm.bcast(diffs), wall=wall,
                  migrated=sim.domain.migrated, rebalances=sim.domain.rebalances,
                  n_ghost=comm.gather(sim.domain.n_ghost), ids_conserved=ids_ok)
    if restart:
        # Continue the reference run from its snapshot on this many ranks.
        out_r = Path(out) / "restarted"
        sim_r = Simulation(scene, out_r, comm=comm, restart=restart, log=lambda *a: None)
        sim_r.run()
        result["restart_max_rel_diff"], result["restart_bitwise"] = _compare_store(
            comm, sim_r.store, str(ref_dir / snaps[-1]))
    _report(comm, **result)
    _verdict(comm, ids_ok, "the set of particle IDs changed")
    _verdict(comm, worst < 1e-10, f"max relative difference {worst:.3e}")


def _clumped_load(n: int, L: float, seed: int):
    """Positions crowded at the slab edges (x near 0 = L and L/2) and smoothing lengths
    varying by a factor of 20."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, L, (n, 3))
    k = n // 3
    pos[:k, 0] = np.mod(rng.normal(0.0, 0.05 * L, k), L)
    pos[k:2 * k, 0] = np.mod(rng.normal(0.5 * L, 0.05 * L, k), L)
    h = 0.01 * L * np.exp(rng.uniform(0.0, np.log(20.0), n))
    return pos, h


def check_decomposition() -> None:
    from cosmo_spmhd.neighbours import GridChoice, brute_force_pairs, build_pair_list
    from cosmo_spmhd.parallel.domain import SlabDomain
    from cosmo_spmhd.particles import GAS_CORE_FIELDS, ParticleStore

    comm = world()
    L = 1.0
    box = np.full(3, L)
    n, skin = 1200, 0.2
    pos, h = _clumped_load(n, L, seed=3)
    Hb = (1.0 + skin) * h  # build radii of the whole load (support = h here)
    lo, hi = n * comm.rank // comm.size, n * (comm.rank + 1) // comm.size

    def block():
        s = ParticleStore.allocate(hi - lo, GAS_CORE_FIELDS)
        s.pos, s.h, s.ids = pos[lo:hi], h[lo:hi], np.arange(lo + 1, hi + 1, dtype=np.uint64)
        s.mass = np.arange(lo + 1, hi + 1) * 1e-3  # a field that must travel with its particle
        return s

    # Ghosts against brute force, and the pair rows against the global N^2 search.
    d = SlabDomain(comm, box, rebalance_threshold=0.1)
    store = block()
    d.balance(store)
    store, _ = d.migrate(store)
    d.select_ghosts(store, (1.0 + skin) * store.h)
    mine = store.ids.astype(np.int64) - 1
    reach_r = comm.gather(float(((1.0 + skin) * store.h).max()))[comm.rank]
    others = np.setdiff1d(np.arange(n), mine)
    want = others[d.slabs.distance(pos[others, 0], comm.rank) < np.maximum(reach_r, Hb[others])]
    got = np.sort(d.ghost_ids().astype(np.int64) - 1)
    ghosts_ok = bool(np.array_equal(got, want))
    # The grid from the whole load (a correctly rounded mean, as the engine's exact sum
    # gives), so the slab build and the single-domain build below scan the same cells.
    grid = GridChoice(mean_Hb=math.fsum(Hb.tolist()) / n, max_Hb=float(Hb.max()))
    pl = build_pair_list(d.extend("pos", store.pos), d.extend("h", store.h), box, skin,
                         n_rows=store.n, ids=d.extend("ids", store.ids), grid=grid)
    whole = build_pair_list(pos, h, box, skin, ids=np.arange(1, n + 1, dtype=np.uint64), grid=grid)
    ids_all = d.extend("ids", store.ids).astype(np.int64) - 1
    ref = brute_force_pairs(pos, Hb, box)
    rows_ok, sorted_ok = True, True
    for i in range(store.n):
        row = ids_all[pl.nbr[pl.offsets[i]:pl.offsets[i + 1]]]
        rows_ok &= set(row.tolist()) == ref[mine[i]]
        # The order the passes sum in: the same sequence of IDs as on one domain.
        k = mine[i]
        sorted_ok &= bool(np.array_equal(row, whole.nbr[whole.offsets[k]:whole.offsets[k + 1]]))
    needed = sum(len(ref[i]) for i in mine)
    n_ghost = comm.gather(int(d.n_ghost))

    # Migration: shift every particle along x, round after round, and move them.
    d = SlabDomain(comm, box, rebalance_threshold=0.1)
    store = block()
    d.balance(store)
    store, _ = d.migrate(store)
    crossings = np.zeros(store.n, dtype=np.int64)
    rng = np.random.default_rng(11)
    shifts = rng.uniform(0.3 * L, 0.7 * L, 6)
    for s in shifts:
        store.pos[:, 0] = np.mod(store.pos[:, 0] + s, L)
        crossings += d.slabs.owner(store.pos[:, 0]) != comm.rank
        store, moved = d.migrate(store, {"crossings": crossings})
        crossings = moved["crossings"]
    all_ids = np.sort(np.concatenate(comm.gather(store.ids)).astype(np.int64))
    conserved = bool(np.array_equal(all_ids, np.arange(1, n + 1)))
    intact = bool(np.array_equal(store.mass, store.ids.astype(np.float64) * 1e-3)) and \
        bool(np.all(d.slabs.owner(store.pos[:, 0]) == comm.rank))
    every_crossed = bool(comm.min(int(np.all(crossings >= 1)))) if comm.size > 1 else True
    _report(comm, ranks=comm.size, ghosts=n_ghost, owned_before_migration=comm.gather(int(store.n)),
            ghosts_match_brute_force=bool(comm.min(int(ghosts_ok))),
            rows_match_brute_force=bool(comm.min(int(rows_ok))),
            rows_in_serial_order=bool(comm.min(int(sorted_ok))), pairs_checked=comm.sum(needed),
            ids_conserved=conserved, fields_travel=bool(comm.min(int(intact))),
            min_crossings=int(comm.min(int(crossings.min()) if store.n else 99)),
            h_ratio=float(h.max() / h.min()))
    _verdict(comm, ghosts_ok, "ghosts differ from the brute-force selection")
    _verdict(comm, rows_ok and sorted_ok, "pair rows differ from the N^2 search")
    _verdict(comm, conserved and intact and every_crossed, "migration lost or mixed particles")


def check_regrow(scene_path: str, out: str) -> None:
    """Smoothing lengths that must grow threefold in the density pass, far beyond the
    pair lists and ghost layers: the pass redoes the exchange with wider layers until h
    settles. The serial run of the same procedure (on every rank) is the answer."""
    from cosmo_spmhd.config import load_scene
    from cosmo_spmhd.engine import Simulation
    from cosmo_spmhd.parallel.comm import SerialComm

    comm = world()
    scene = load_scene(scene_path)

    def regrown(c, where):
        sim = Simulation(scene, where, comm=c, log=lambda *a: None)
        sim.store.h /= 3.0
        sim.rebuild()
        builds = sim.state.list_builds
        sim.density_pass()
        return sim, sim.state.list_builds - builds

    sim, redone = regrown(comm, Path(out) / f"ranks{comm.size}")
    ref, ref_redone = regrown(SerialComm(), Path(out) / f"serial{comm.rank}")
    order = np.argsort(ref.store.ids)
    rows = order[np.searchsorted(ref.store.ids, sim.store.ids, sorter=order)]
    same = all(np.array_equal(sim.store.arrays[k], ref.store.arrays[k][rows])
               for k in ("h", "rho", "omega", "n_ngb"))
    _report(comm, ranks=comm.size, redone=redone, serial_redone=ref_redone,
            bitwise=bool(comm.min(int(same))), n_ghost=comm.gather(sim.domain.n_ghost))
    _verdict(comm, redone > 0 and redone == ref_redone, f"{redone} rebuilds, serial {ref_redone}")
    _verdict(comm, same, "h, rho after regrowth differ from the serial run")


def check_fail(out: str) -> None:
    """Rank 1 raises inside its density pass; rank 0 goes on into collectives."""
    from cosmo_spmhd.config import load_scene_text
    from cosmo_spmhd.engine import Simulation
    from cosmo_spmhd.parallel.failure import abort_on_error

    comm = world()
    scene = load_scene_text(FAIL_SCENE, name="fail-scene")
    with abort_on_error(comm):
        sim = Simulation(scene, out, comm=comm, log=lambda *a: None)
        if comm.rank == 1:
            def broken(*args, **kwargs):
                raise RuntimeError("deliberate failure in the density pass of rank 1")
            sim.density_pass = broken  # rank 0 meanwhile waits in the density pass's reduction
        sim.run()


def check_gravity(scene_path: str, out: str, ref_snapshot: str) -> None:
    """Gas + dark matter under PM gravity: every particle's position, velocity and
    acceleration (gas: also its gravitational part) against the 1-rank run's final
    snapshot, by ID and particle type, as the largest difference relative to the field's
    largest value (positions: to the box)."""
    from cosmo_spmhd.config import load_scene
    from cosmo_spmhd.engine import Simulation
    from cosmo_spmhd.io.snapshot import read_snapshot

    comm = world()
    sim = Simulation(load_scene(scene_path), out, comm=comm, log=lambda *a: None)
    sim.run()
    worst = {}
    ids_ok = True
    counts = {}
    for part_type, store in sim.stores().items():
        counts[part_type] = comm.sum(store.n)
        ref = read_snapshot(ref_snapshot, part_type=part_type)
        order = np.argsort(ref.fields["ids"])
        rows = order[np.searchsorted(ref.fields["ids"], store.ids, sorter=order)]
        ids_ok = ids_ok and bool(np.array_equal(ref.fields["ids"][rows], store.ids))
        for name in ("pos", "vel", "accel"):
            mine, theirs = store.arrays[name][:store.n], ref.fields[name][rows]
            if name == "pos":
                d = np.abs(mine - theirs)
                d = np.minimum(d, sim.box - d) / sim.box
                rel = float(d.max()) if d.size else 0.0
            else:
                rel = _max_rel(mine, theirs)
            worst[f"{part_type}:{name}"] = comm.max(rel)
    _verdict(comm, ids_ok, "particle IDs missing from the reference")
    _report(comm, worst=worst, counts=counts, migrated=sim.domain.migrated,
            n_dm_per_rank=comm.gather(sim.dm.n), steps=sim.state.step)


FAIL_SCENE = """
[Scheme]
hydro = "none"
mhd = "direct_induction"
velocity = "prescribed"
[PrescribedVelocity]
flow = "roberts"
[TimeIntegration]
time_end = 5.0
[InitialConditions]
particle_load = "perturbed_lattice"
n_side = 8
magnetic_field = "beltrami"
"""


def main(argv: list[str]) -> int:
    what, args = argv[0], argv[1:]
    {"compare": check_compare, "decomposition": check_decomposition, "regrow": check_regrow,
     "fail": check_fail, "gravity": check_gravity}[what](*args)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
