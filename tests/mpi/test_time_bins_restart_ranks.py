"""Restarts of time-bin runs (TimeBins:scheme = 'bins', docs/time_bins.md sections 7 and 13)
on several ranks: a 2-rank run writes a restart file in the middle of the hierarchy
(``mpiexec -n 2 python -m tests.mpi.bins_checks --write-mid``: the first step from the
fifth on that ends inside a top step with particles mid-step, as in
tests/scenes/test_time_bins.py's restart test, after a pair-list build of the run) and runs
on to its end. The slabs are re-balanced at every build (``REBALANCE``), so the file's
edges are not the count balance of any positions. The file is then continued

- on 2 ranks (``--restart``): the uninterrupted 2-rank run bit for bit, rank by rank: each
  rank's pair list at the restart (rows, partners by ID in list order, build radii) and its
  ghost layer (IDs in the layer's order) are those of the uninterrupted run at that step,
  each rank's store at the end holds the same particles in the same order with every field
  equal, every snapshot the restart wrote equals the uninterrupted run's (every dataset and
  attribute but the date), and so does every line of statistics.txt and timesteps.txt after
  the restart's step but the wall clock. Sedov (gas) and gas with dark matter under P3M:
  the mesh and the pairs sum in (type, ID) order on the mesh slabs, which depend on the
  positions alone, so gravity is restored bitwise too; and dark matter alone under P3M,
  whose slabs move at every drift;
- on 1 rank (Sedov, in this process): the 2-rank run's end by particle ID, bitwise (the gas
  sums every pair in ID order on any rank count), and its timesteps.txt; statistics.txt too
  but for the gas's energies and momenta, which the summary sums in memory order, another
  on 1 rank than on 2: to 1e-13 of their scale (measured: up to 2e-16 in the momenta, whose
  scale is 0.6, one unit in the last place of E_kin and E_therm).
"""
from __future__ import annotations

import time

import h5py
import numpy as np
import pytest

from cosmo_spmhd.config import load_scene
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.parallel.comm import SerialComm

from ..scenes.gravity_loads import write_clump_ics
from .bins_checks import MID_FILE
from .test_ranks import ROOT, _launch, _ok, pytestmark  # noqa: F401  (mpi marks, mpiexec)
from .test_time_bins_ranks import MHD_TESTS, _rank_fields

# Re-balance the slabs at every pair-list build (on the neighbour counts), so that the edges
# of the restart file's last build are none a balance of its positions would give: only the
# recorded ones put every particle back where it was.
REBALANCE = "DomainDecomposition:rebalance_threshold=1e-6"
CASES = {
    "sedov": (MHD_TESTS / "sedov.toml",
              [REBALANCE, "TimeBins:scheme=bins", "TimeIntegration:time_end=0.01",
               "Statistics:delta_time=0.0025", "Snapshots:delta_time=0.005"]),
    # tests/scenes/test_time_bins.py's gravity restart case: gas and dark matter under P3M
    # on spread bins.
    "gravity": (ROOT / "runs" / "gravity" / "gas_dark_matter_box.toml",
                [REBALANCE, "TimeBins:scheme=bins", "TimeIntegration:time_end=0.02",
                 "Statistics:delta_time=0.005", "Snapshots:delta_time=0.01",
                 "Gravity:mesh_side_length=16", "Gravity:short_range=p3m",
                 "Gravity:a_smooth=1.25", "Gravity:gradient=spectral",
                 "Gravity:max_physical_DM_softening=0.002",
                 "Gravity:max_physical_baryon_softening=0.002"]),
    # tests/mpi/test_time_bins_ranks.py's dark matter alone (bins 48 to 50): the slabs are
    # its own, re-balanced at the migration of every drift.
    "dark_matter": (ROOT / "runs" / "gravity" / "dark_matter_box.toml",
                    [REBALANCE, "TimeBins:scheme=bins", "TimeIntegration:time_end=0.05",
                     "Statistics:delta_time=0.025", "Snapshots:delta_time=0.025",
                     "Gravity:mesh_side_length=16", "Gravity:short_range=p3m",
                     "Gravity:a_smooth=1.25", "Gravity:gradient=spectral",
                     "Gravity:max_physical_DM_softening=0.002"]),
}


# Columns of statistics.txt that are plain sums over the store in memory order.
MEMORY_ORDER_SUMS = ("E_kin", "E_therm", "E_mag_full", "E_tot")


def _rows(path) -> list[list[str]]:
    """The lines of a statistics file as written, without the wall-clock column."""
    from cosmo_spmhd.io.statistics import statistics_columns

    keep = [c.index - 1 for c in statistics_columns(path) if c.name != "wall"]
    return [[line.split()[j] for j in keep] for line in path.read_text().splitlines()
            if line.strip() and not line.startswith("#")]


def _after(rows: list[list[str]], step: int) -> list[list[str]]:
    return [r for r in rows if int(float(r[1])) > step]  # column 2: step


def _contents(path) -> dict:
    """Every dataset and every attribute of an HDF5 file but the snapshot's date."""
    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = obj[()]
        for k, v in obj.attrs.items():
            if k != "Snapshot date":
                out[f"{name}@{k}"] = v

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return out


def _equal(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each case's uninterrupted 2-rank run, with its restart file, made on first use."""
    made = {}

    def get(case):
        if case not in made:
            d = tmp_path_factory.mktemp(case)
            if case == "sedov":
                from ics.sedov import write_sedov_ics

                # 16^3: the smallest glass whose ghost layers are thinner than the slabs,
                # so that the layer the restart selects is a choice, not everything.
                write_sedov_ics(d / "ics.hdf5", 16, E=1.0, rho0=1.0, particle_load="glass")
            elif case == "gravity":
                write_clump_ics(d / "ics.hdf5")
            else:
                from ics.ic_file import write_dark_matter_initial_conditions

                rng = np.random.default_rng(6)
                pos = (0.5 + 0.1 * rng.standard_normal((2000, 3))) % 1.0
                write_dark_matter_initial_conditions(d / "ics.hdf5", 1.0, pos,
                                                     0.05 * rng.standard_normal((2000, 3)),
                                                     1.0 / 2000)
            scene, overrides = CASES[case]
            overrides = overrides + [f"InitialConditions:file_name={d / 'ics.hdf5'}"]
            proc, v, wall = _launch(2, "--write-mid", str(scene), str(d / "run"), *overrides,
                                    module="tests.mpi.bins_checks")
            _ok(proc, v)
            assert v["restart_step"] >= 5 and (d / "run" / MID_FILE).exists()
            made[case] = dict(scene=scene, overrides=overrides, run=d / "run", verdict=v,
                              wall=wall, at=v["restart_step"])
        return made[case]

    return get


@pytest.mark.parametrize("case", ["sedov", "gravity", "dark_matter"])
def test_restart_on_two_ranks_continues_the_two_rank_run_bitwise(case, runs, tmp_path):
    r = runs(case)
    run, again, at = r["run"], tmp_path / "again", r["at"]
    proc, v, wall = _launch(2, "--restart", str(run / MID_FILE), str(r["scene"]), str(again),
                            *r["overrides"], module="tests.mpi.bins_checks")
    _ok(proc, v)
    u = r["verdict"]
    print({k: u[k] for k in ("steps", "counters", "migrated", "n_ghost", "n_gas", "n_dm",
                             "restart_step", "restart_edges", "edges")}, f"wall {r['wall']:.1f} s / {wall:.1f} s")
    # The file was written mid-hierarchy on spread bins; the slabs moved at the builds before
    # it and after it, and the restart moved them the same way.
    assert u["counters"]["bin_min"] < u["counters"]["bin_max"]
    assert u["restart_edges"][1] != 0.5 and u["edges"] != u["restart_edges"]
    assert v["edges"] == u["edges"]
    assert v["steps"] == u["steps"] and v["list_builds"] == u["list_builds"]
    assert v["counters"] == u["counters"]
    assert v["n_gas"] == u["n_gas"] and v["n_dm"] == u["n_dm"] and v["n_ghost"] == u["n_ghost"]
    gas = case != "dark_matter"  # dark matter alone has no pair list, no ghost layer
    for rank in range(2):
        # At the restart's step; at the end.
        for what in ("layer", "particles") if gas else ("particles",):
            a = np.load(run / f"{what}_{rank}.npz")
            b = np.load(again / f"{what}_{rank}.npz")
            assert set(a.files) == set(b.files)
            assert [k for k in a.files if not _equal(a[k], b[k])] == [], (what, rank)
        if gas:
            n_ghost = np.load(run / f"layer_{rank}.npz")["ghost_ids"].size
            print(f"rank {rank}: {n_ghost} ghosts at the restart")
            assert n_ghost > 0
            if case == "sedov":
                assert n_ghost < np.load(run / f"layer_{1 - rank}.npz")["row_ids"].size
    written = sorted(p.name for p in again.glob("*.hdf5"))
    assert written and written[-1] == sorted(p.name for p in run.glob("snapshot_*.hdf5"))[-1]
    for name in written:
        a, b = _contents(run / name), _contents(again / name)
        assert set(a) == set(b) and [k for k in a if not _equal(a[k], b[k])] == [], name
    for name in ("statistics.txt", "timesteps.txt"):
        rows = _rows(again / name)
        assert rows and rows == _after(_rows(run / name), at), name


def test_two_rank_restart_file_continues_on_one_rank(runs, tmp_path):
    """The Sedov file of the 2-rank run on 1 rank: its end by particle ID, bitwise."""
    r = runs("sedov")
    t0 = time.perf_counter()
    one = Simulation(load_scene(r["scene"], overrides=r["overrides"]), tmp_path / "one",
                     restart=str(r["run"] / MID_FILE), comm=SerialComm(), log=lambda *a: None)
    one.run()
    wall = time.perf_counter() - t0
    ref = _rank_fields(r["run"], 2)
    order = np.argsort(one.store.ids, kind="stable")
    got = {k: a[order] for k, a in one.store.arrays.items()}
    print(f"steps {one.state.step}, wall {wall:.1f} s")
    assert set(got) == set(ref)
    assert [k for k in ref if not _equal(got[k], ref[k])] == []
    assert one.state.step == r["verdict"]["steps"]
    assert one.state.list_builds == r["verdict"]["list_builds"]
    assert _rows(tmp_path / "one" / "timesteps.txt") == \
        _after(_rows(r["run"] / "timesteps.txt"), r["at"])
    # statistics.txt: bitwise but in the gas's energies and momenta, which the summary sums
    # in memory order (summary.GlobalSummary.energies), not exactly; the store's order is
    # not the 2-rank run's on 1 rank, so they agree to round-off.
    from cosmo_spmhd.io.statistics import statistics_columns

    names = [c.name for c in statistics_columns(tmp_path / "one" / "statistics.txt")
             if c.name != "wall"]
    got = _rows(tmp_path / "one" / "statistics.txt")
    want = _after(_rows(r["run"] / "statistics.txt"), r["at"])
    assert got and len(got) == len(want)
    for a, b in zip(got, want):
        row = dict(zip(names, b))
        # The momentum's scale: sum m |v| <= sqrt(2 M E_kin), M = 1 in the unit box at rho 1.
        scale = {k: abs(float(row[k])) for k in MEMORY_ORDER_SUMS}
        scale.update({k: np.sqrt(2.0 * float(row["E_kin"])) for k in ("mom_x", "mom_y", "mom_z")})
        for name, x, y in zip(names, a, b):
            if name in scale:
                assert abs(float(x) - float(y)) <= 1e-13 * scale[name], (name, x, y)
            else:
                assert x == y, (name, x, y)
