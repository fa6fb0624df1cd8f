"""2-rank (and 1-rank) MPI runs inside the normal pytest call.

Each test launches ``mpiexec -n N python -m tests.mpi.rank_checks ...`` with a hard
timeout; inside, every rank asserts the all-reduced verdict of its checks (so a failed
check ends every rank), and rank 0 prints the measured numbers, which the test checks
again here. The known answers: the serial run of the same scene, made in this process
(bitwise equality per particle ID), the exact N^2 neighbour search (ghost layer), and
the set of particle IDs (migration).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosmo_spmhd.config import load_scene_text
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.parallel.comm import SerialComm

ROOT = Path(__file__).resolve().parents[2]
MPIEXEC = shutil.which("mpiexec", path=os.pathsep.join([str(Path(sys.executable).parent),
                                                         os.environ.get("PATH", "")]))
pytestmark = [pytest.mark.mpi,
              pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec next to the Python "
                                 "interpreter or on PATH (pip install mpich provides one)")]
TIMEOUT = 180  # seconds per launch; the runs take a few seconds

SCENE = """
[Scheme]
hydro = "none"
mhd = "direct_induction"
velocity = "prescribed"
[MHD]
resistive_eta = 0.1
corrected_gradients = true
[PrescribedVelocity]
flow = "{flow}"
[TimeIntegration]
time_end = {t_end}
[Snapshots]
delta_time = {snap_dt}
[Statistics]
delta_time = 0.05
[InitialConditions]
particle_load = "perturbed_lattice"
n_side = {n}
magnetic_field = "{field}"
"""


def _launch(n: int, *args: str, module: str = "tests.mpi.rank_checks"
            ) -> tuple[subprocess.CompletedProcess, dict | None, float]:
    env = dict(os.environ, NUMBA_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    t0 = time.perf_counter()
    proc = subprocess.run([MPIEXEC, "-n", str(n), sys.executable, "-m", module,
                           *args], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT)
    wall = time.perf_counter() - t0
    verdict = None
    for line in proc.stdout.splitlines():
        if line.startswith("VERDICT "):
            verdict = json.loads(line[len("VERDICT "):])
    return proc, verdict, wall


def _reference(tmp_path_factory, name: str, mhd: str = "", flow_keys: str = "",
               **fmt) -> tuple[Path, Path]:
    """The serial run of a scene (this process; it also warms numba's cache); ``mhd`` holds
    lines that replace the scene's resistivity, ``flow_keys`` lines added to its
    [PrescribedVelocity]."""
    d = tmp_path_factory.mktemp(name)
    text = SCENE.format(**fmt)
    if mhd:
        text = text.replace("resistive_eta = 0.1\n", mhd)
    if flow_keys:
        text = text.replace("[PrescribedVelocity]\n", "[PrescribedVelocity]\n" + flow_keys)
    (d / "scene.toml").write_text(text)
    Simulation(load_scene_text(text, name=str(d / "scene.toml")), d / "serial",
               comm=SerialComm(), log=lambda *a: None).run()
    return d / "scene.toml", d / "serial"


@pytest.fixture(scope="module")
def roberts(tmp_path_factory):
    return _reference(tmp_path_factory, "roberts", flow="roberts", field="beltrami", n=16,
                      t_end=1.0, snap_dt=0.5)


@pytest.fixture(scope="module")
def abc(tmp_path_factory):
    return _reference(tmp_path_factory, "abc", flow="abc", field="random_potential", n=12,
                      t_end=2.0, snap_dt=1.0)


@pytest.fixture(scope="module")
def abc_lagrangian(tmp_path_factory):
    return _reference(tmp_path_factory, "abc_lagrangian", flow="abc", field="random_potential",
                      n=12, t_end=2.0, snap_dt=1.0, flow_keys='density = "lagrangian"\n')


@pytest.fixture(scope="module")
def roberts_super_stepped(tmp_path_factory):
    return _reference(tmp_path_factory, "roberts_rkl2", n=12, t_end=0.5, snap_dt=0.25,
                      flow="roberts", field="beltrami",
                      mhd='resistive_eta = 3.0\ndiffusion_integrator = "rkl2"\n'
                          'cleaning_integrator = "substeps"\n')


@pytest.fixture(scope="module", params=["explicit", "rkl2"])
def roberts_fourth_order(tmp_path_factory, request):
    return _reference(tmp_path_factory, f"roberts_fourth_{request.param}", n=12, t_end=0.5,
                      snap_dt=0.25, flow="roberts", field="beltrami",
                      mhd='resistive_eta = 0.5\nohmic_operator = "taylor_fourth_order"\n'
                          'stretching_gradient = "cubic_fit"\n'
                          f'diffusion_integrator = "{request.param}"\n')


def _ok(proc, verdict):
    assert proc.returncode == 0 and verdict is not None, proc.stdout + proc.stderr


def test_two_ranks_reproduce_the_serial_run_bitwise(roberts):
    """Roberts flow, 16^3, 60 steps: every particle's B, rho, h, ... bitwise equal, the
    snapshot files equal after sorting by ParticleIDs, the statistics equal but for the
    wall clock; a restart on 2 ranks from the serial mid-run snapshot ends bitwise equal."""
    scene, ref = roberts
    out = scene.parent / "two"
    proc, v, wall = _launch(2, "compare", str(scene), str(out), str(ref),
                            str(ref / "snapshot_0001.hdf5"))
    _ok(proc, v)
    assert v["bitwise"] and v["max_rel_diff"] == 0.0
    assert v["files_identical"] and v["statistics_identical"], v["diffs"]
    assert v["restart_bitwise"]
    assert min(v["n_ghost"]) > 0
    # One row per rank and output next to the global statistics.
    from cosmo_spmhd.io.statistics import read_statistics

    per_rank = read_statistics(out / "statistics_ranks.txt")
    assert sorted(set(per_rank["rank"].tolist())) == [0, 1]
    assert per_rank["n_own"][-2:].sum() == 16 ** 3


def test_one_rank_under_mpi_is_the_serial_run(roberts):
    scene, ref = roberts
    proc, v, _ = _launch(1, "compare", str(scene), str(scene.parent / "one"), str(ref))
    _ok(proc, v)
    assert v["bitwise"] and v["files_identical"] and v["statistics_identical"], v["diffs"]
    assert v["n_ghost"] == [0]


def test_two_ranks_with_migration_and_a_random_seed_field(abc):
    """ABC flow (particles cross the slab edges) and the random-potential seed field
    (drawn per particle ID, its SPH curl reading ghosts)."""
    scene, ref = abc
    proc, v, _ = _launch(2, "compare", str(scene), str(scene.parent / "two"), str(ref))
    _ok(proc, v)
    assert v["migrated"] > 0 and v["ids_conserved"]
    assert v["bitwise"] and v["files_identical"] and v["statistics_identical"], v["diffs"]


def test_two_ranks_reproduce_the_serial_run_with_a_lagrangian_density(abc_lagrangian):
    """PrescribedVelocity:density = 'lagrangian': the held rho and h migrate with their
    particles and reach the ghosts from the store; bitwise the serial run, restart included."""
    scene, ref = abc_lagrangian
    proc, v, _ = _launch(2, "compare", str(scene), str(scene.parent / "two"), str(ref),
                         str(ref / "snapshot_0001.hdf5"))
    _ok(proc, v)
    assert v["migrated"] > 0 and v["ids_conserved"]
    assert v["bitwise"] and v["files_identical"] and v["statistics_identical"], v["diffs"]
    assert v["restart_bitwise"]


def test_two_ranks_reproduce_the_serial_run_with_super_stepped_diffusion(roberts_super_stepped):
    """RKL2 stages of the Ohmic term (eta = 3: several stages per step) and Verlet substeps
    of the cleaning, each refreshing the ghosts' B or psi: bitwise the serial run, restart
    included."""
    scene, ref = roberts_super_stepped
    from cosmo_spmhd.io.statistics import read_statistics

    stats = read_statistics(ref / "statistics.txt")
    assert stats["diffusion_stages"][-1] > 4 * stats["step"][-1]
    # two applications of the cleaning subsystem per step (engine.step), each >= 1 substep
    assert stats["cleaning_substeps"][-1] >= 2 * stats["step"][-1]
    proc, v, _ = _launch(2, "compare", str(scene), str(scene.parent / "two"), str(ref),
                         str(ref / "snapshot_0001.hdf5"))
    _ok(proc, v)
    assert v["bitwise"] and v["files_identical"] and v["statistics_identical"], v["diffs"]
    assert v["restart_bitwise"]


def test_two_ranks_reproduce_the_serial_run_with_the_fourth_order_ohmic_term(roberts_fourth_order):
    """MHD:ohmic_operator = 'taylor_fourth_order' (its second operator product reads L B at
    the ghosts, exchanged between the products, in the pass and in the RKL2 stages) and the
    cubic-fit stretching: bitwise the serial run, restart included."""
    scene, ref = roberts_fourth_order
    proc, v, _ = _launch(2, "compare", str(scene), str(scene.parent / "two"), str(ref),
                         str(ref / "snapshot_0001.hdf5"))
    _ok(proc, v)
    assert v["bitwise"] and v["files_identical"] and v["statistics_identical"], v["diffs"]
    assert v["restart_bitwise"]


def test_ghosts_and_migration_against_brute_force():
    """h varying 20-fold, particles crowded at both slab edges (periodic one included):
    ghosts equal the brute-force selection, every pair row equals the N^2 search by ID
    and lists its partners in the same order as a single-domain build; six rounds of shifts move every particle across an edge at least once and keep
    the set of IDs and each particle's fields."""
    proc, v, _ = _launch(2, "decomposition")
    _ok(proc, v)
    assert v["ghosts_match_brute_force"] and v["rows_match_brute_force"]
    assert v["rows_in_serial_order"] and v["h_ratio"] > 15
    assert v["ids_conserved"] and v["fields_travel"] and v["min_crossings"] >= 1


def test_smoothing_lengths_outgrowing_the_ghost_layer_widen_it(roberts):
    """h divided by 3 after the set-up: the density pass must triple it, beyond every
    list and ghost layer; the ranks rebuild together and end bitwise on the serial h, rho."""
    scene, _ = roberts
    proc, v, _ = _launch(2, "regrow", str(scene), str(scene.parent / "regrow"))
    _ok(proc, v)
    assert v["redone"] >= 1 and v["redone"] == v["serial_redone"] and v["bitwise"]


def test_the_cli_runs_under_mpiexec_and_swiftsimio_reads_its_snapshot(tmp_path):
    swiftsimio = pytest.importorskip("swiftsimio")
    env = dict(os.environ, NUMBA_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([MPIEXEC, "-n", "2", sys.executable, "-m", "cosmo_spmhd.cli", "run",
                           str(ROOT / "runs/roberts_flow/roberts_beltrami.toml"),
                           "--set", "InitialConditions:n_side=12",
                           "--set", "TimeIntegration:time_end=0.5", "--output-dir",
                           str(tmp_path)], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "1728 particles on 2 ranks" in proc.stdout
    snap = sorted(tmp_path.glob("snapshot_*.hdf5"))[-1]
    data = swiftsimio.load(str(snap))
    assert data.metadata.n_gas == 12 ** 3
    assert sorted(data.gas.particle_ids.value.tolist()) == list(range(1, 12 ** 3 + 1))


def test_a_failing_rank_ends_the_run_with_its_message(tmp_path):
    t0 = time.perf_counter()
    proc, v, wall = _launch(2, "fail", str(tmp_path / "fail"))
    assert proc.returncode != 0
    assert "deliberate failure in the density pass of rank 1" in proc.stdout + proc.stderr
    assert "[rank 1/2]" in proc.stdout + proc.stderr
    assert wall < 60, f"took {wall:.0f} s: a hang cut short by the abort?"


@pytest.fixture(scope="module")
def abc_eigenmode(tmp_path_factory):
    return _reference(tmp_path_factory, "abc_eigenmode", flow="abc", field="abc_eigenmode",
                      n=12, t_end=0.5, snap_dt=0.25)


def test_two_ranks_seed_the_same_eigenmode(abc_eigenmode):
    """The exact-eigenmode seed comes from an iterative eigensolver in every process: the
    ranks must sample one and the same mode (it is computed with a fixed start vector and
    phase, and broadcast), so the run is the serial one bit for bit."""
    scene, ref = abc_eigenmode
    proc, v, _ = _launch(2, "compare", str(scene), str(scene.parent / "two"), str(ref))
    _ok(proc, v)
    assert v["bitwise"] and v["files_identical"] and v["statistics_identical"], v["diffs"]
