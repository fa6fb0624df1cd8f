"""A run never loses data: faults injected into real runs (subprocesses for what kills a
process, in-process where a monkeypatch simulates the fault).

- SIGKILL in the middle of a snapshot write (kinematic on 1 rank, cosmological on 1 and
  2 ranks): every earlier snapshot is intact and equal to the uninterrupted run's, only a
  ``.tmp`` file is left, and a restart from the last complete snapshot ends bitwise equal
  to the uninterrupted run.
- SIGTERM / SIGINT (to one rank of two): a restart file, a message, exit status 75; the
  restart from it ends bitwise equal.
- ``Restarts:max_run_time``: the run stops with a restart file before the limit.
- A restart from a missing, truncated, corrupted or foreign file, or from another
  scene's snapshot: an error naming the file and what is wrong, before any work.
- An unwritable output directory or a full disk: an error naming the path, the earlier
  snapshots intact.
"""
from __future__ import annotations

import errno
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from cosmo_spmhd.config import load_scene
from cosmo_spmhd.engine import OutputError, Simulation, SimulationError
from cosmo_spmhd.io.snapshot import snapshot_step
from cosmo_spmhd.run_control import EXIT_RESTARTABLE

from .test_kinematic_run import BASE

ROOT = Path(__file__).resolve().parents[2]
MPIEXEC = shutil.which("mpiexec", path=os.pathsep.join([str(Path(sys.executable).parent),
                                                         os.environ.get("PATH", "")]))
TIMEOUT = 300
quiet = dict(log=lambda *a: None)


# ----------------------------------------------------------------------------- helpers

def _launch(scene: Path, out: Path, *, ranks: int = 1, fault: tuple = (), restart=None,
            sets: tuple = ()) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "tests.scenes.crash_worker", *fault, "--", "run", str(scene),
           "--output-dir", str(out), "--threads", "1"]
    if restart is not None:
        cmd += ["--restart", str(restart)]
    for s in sets:
        cmd += ["--set", s]
    if ranks > 1:
        if MPIEXEC is None:
            pytest.skip("no mpiexec next to the Python interpreter (pip install mpich)")
        cmd = [MPIEXEC, "-n", str(ranks)] + cmd
    env = dict(os.environ, NUMBA_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT)


def _ok(proc, rc=0):
    assert proc.returncode == rc, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"


def _particles(path: Path) -> dict:
    """Every particle dataset of a snapshot, rows ordered by ParticleIDs, and the time."""
    out = {}
    with h5py.File(path, "r") as f:
        out["Header/Time"] = np.asarray(f["Header"].attrs["Time"])
        out["Header/Step"] = np.asarray(f["Header"].attrs["Step"])
        for g in (k for k in f if k.startswith("PartType")):
            order = np.argsort(f[g]["ParticleIDs"][...], kind="stable")
            for name, d in f[g].items():
                out[f"{g}/{name}"] = d[...][order]
    return out


def _assert_bitwise(a: Path, b: Path) -> None:
    pa, pb = _particles(a), _particles(b)
    assert sorted(pa) == sorted(pb)
    differ = [k for k in pa if not np.array_equal(pa[k], pb[k], equal_nan=True)]
    assert not differ, f"{a.name} and {b.name} differ in {differ}"


def _snapshots(out: Path) -> list[Path]:
    return sorted(out.glob("snapshot_*.hdf5"))


def _kinematic_scene(path: Path, t_end=1.0, snap_dt=0.25, n=12) -> Path:
    path.write_text(BASE.format(eta=0.1, v0=1.0, w0=math.sqrt(2.0), t_end=t_end,
                                snap_dt=snap_dt, n=n))
    return path


@pytest.fixture(scope="module")
def kinematic(tmp_path_factory):
    """Roberts flow on a 12^3 lattice to t = 1, snapshots every 0.25: the scene and the
    uninterrupted run's output."""
    d = tmp_path_factory.mktemp("kinematic")
    scene = _kinematic_scene(d / "scene.toml")
    _ok(_launch(scene, d / "reference"))
    assert len(_snapshots(d / "reference")) == 5
    return scene, d / "reference"


@pytest.fixture(scope="module")
def cosmological(tmp_path_factory):
    """2 x 8^3 gas and dark matter, PM gravity, comoving MHD, z = 63 to 39, snapshots
    every factor 1.2 in a: the scene."""
    from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
    from ics.cosmological import ICParameters, make_cosmological_ics
    from ics.ic_file import write_cosmological_initial_conditions

    d = tmp_path_factory.mktemp("cosmological")
    ics = d / "ics.hdf5"
    write_cosmological_initial_conditions(
        ics, make_cosmological_ics(Cosmology(FLAMINGO), ICParameters(box=75.0, n=8, seed=3)))
    text = (ROOT / "runs" / "cosmo" / "cosmo_2x16.toml").read_text()
    for old, new in (('file_name = "output/ics_2x16.hdf5"', f'file_name = "{ics}"'),
                     ("a_end = 1.0", "a_end = 0.025"),
                     ("mesh_side_length = 16 ", "mesh_side_length = 8 "),
                     ("delta_time = 2.4120907566221092", "delta_time = 1.2")):
        assert old in text
        text = text.replace(old, new)
    scene = d / "scene.toml"
    scene.write_text(text)
    return scene


# ------------------------------------------------------------------ SIGKILL in a write

def _killed_and_restarted(scene: Path, reference: Path, d: Path, ranks: int, kill_at: int):
    killed = d / "killed"
    proc = _launch(scene, killed, ranks=ranks, fault=("--kill-in-snapshot", str(kill_at)))
    assert proc.returncode != 0, "the run was not killed"
    snaps = _snapshots(killed)
    # Snapshots before the killed one are complete and equal to the uninterrupted run's;
    # the one being written exists only as its temporary file.
    assert [s.name for s in snaps] == [f"snapshot_{i:04d}.hdf5" for i in range(kill_at)]
    for s in snaps:
        _assert_bitwise(s, reference / s.name)
    assert (killed / f"snapshot_{kill_at:04d}.hdf5.tmp").exists()
    _ok(_launch(scene, killed, ranks=ranks, restart=snaps[-1]))
    final = _snapshots(reference)[-1]
    _assert_bitwise(killed / final.name, final)
    return killed


def test_sigkill_in_a_kinematic_snapshot_write_loses_nothing(kinematic, tmp_path):
    scene, reference = kinematic
    out = _killed_and_restarted(scene, reference, tmp_path, ranks=1, kill_at=3)
    from cosmo_spmhd.io.statistics import read_statistics

    # The statistics continue the uninterrupted run's, row for row.
    a, b = read_statistics(reference / "statistics.txt"), read_statistics(out / "statistics.txt")
    assert np.array_equal(a["t"], b["t"]) and np.array_equal(a["B_rms"], b["B_rms"])


@pytest.mark.mpi
@pytest.mark.parametrize("ranks", [1, 2])
def test_sigkill_in_a_cosmological_snapshot_write_loses_nothing(cosmological, tmp_path, ranks):
    reference = tmp_path / "reference"
    _ok(_launch(cosmological, reference, ranks=ranks))
    assert len(_snapshots(reference)) == 4
    _killed_and_restarted(cosmological, reference, tmp_path, ranks=ranks, kill_at=2)


# ---------------------------------------------------------------- signals, time limit

def _stopped_and_restarted(scene, reference, out, proc, ranks=1):
    _ok(proc, EXIT_RESTARTABLE)
    restart = out / "restart.hdf5"
    assert restart.exists() and not list(out.glob("*.tmp"))
    assert "stopped" in proc.stdout + proc.stderr and f"--restart {restart}" in proc.stdout
    _ok(_launch(scene, out, ranks=ranks, restart=restart))
    final = _snapshots(reference)[-1]
    _assert_bitwise(out / final.name, final)


@pytest.mark.parametrize("name", ["TERM", "INT"])
def test_a_signal_stops_the_run_with_a_restart_file(kinematic, tmp_path, name):
    scene, reference = kinematic
    out = tmp_path / "run"
    proc = _launch(scene, out, fault=("--signal", name, "--at-step", "7"))
    assert snapshot_step(out / "restart.hdf5") == 7  # the step after which the signal came
    _stopped_and_restarted(scene, reference, out, proc)


@pytest.mark.mpi
def test_sigterm_to_one_rank_stops_both(cosmological, tmp_path):
    reference = tmp_path / "reference"
    _ok(_launch(cosmological, reference, ranks=2))
    out = tmp_path / "run"
    proc = _launch(cosmological, out, ranks=2, fault=("--signal", "TERM", "--at-step", "20",
                                                      "--on-rank", "1"))
    _stopped_and_restarted(cosmological, reference, out, proc, ranks=2)


def test_a_wall_clock_limit_stops_the_run_before_it(tmp_path):
    """A Roberts run that would take longer than the limit: it stops between steps, early
    enough that the restart file is written before the limit."""
    from cosmo_spmhd.config import load_scene_text

    limit_s = 6.0
    text = _kinematic_scene(tmp_path / "scene.toml", t_end=200.0, snap_dt=100.0).read_text()
    scene = load_scene_text(text, name="limit",
                            overrides=[f"Restarts:max_run_time={limit_s / 3600.0}"])
    sim = Simulation(scene, tmp_path / "run", **quiet)
    st = sim.run()
    elapsed = time.perf_counter() - sim.control.wall_start
    assert st.stopped == "Restarts:max_run_time reached"
    assert 0 < st.step and st.time < 200.0
    assert elapsed < limit_s
    assert Path(st.restart_file) == tmp_path / "run" / "restart.hdf5"
    assert snapshot_step(st.restart_file) == st.step


def test_restart_files_at_a_wall_clock_interval(tmp_path):
    from cosmo_spmhd.config import load_scene_text

    text = _kinematic_scene(tmp_path / "scene.toml", t_end=0.5, snap_dt=10.0).read_text()
    # An interval shorter than any step: a restart file after every step, and the run ends.
    sim = Simulation(load_scene_text(text, name="interval",
                                     overrides=["Restarts:delta_hours=1e-9"]),
                     tmp_path / "run", **quiet)
    st = sim.run()
    assert st.stopped == "" and st.time == pytest.approx(0.5)
    assert snapshot_step(tmp_path / "run" / "restart.hdf5") == st.step - 1  # the last one before the end


# ------------------------------------------------------------------ bad restart files

@pytest.fixture(scope="module")
def snapshot(kinematic):
    return kinematic[1] / "snapshot_0002.hdf5"


def _restart_error(kinematic, path, tmp_path):
    scene = load_scene(kinematic[0])
    out = tmp_path / "out"
    t0 = time.perf_counter()
    with pytest.raises(SimulationError) as err:
        Simulation(scene, out, restart=str(path), **quiet)
    assert time.perf_counter() - t0 < 5.0  # refused before any work
    assert str(path) in str(err.value)
    assert not list(out.glob("*.hdf5")) and not (out / "statistics.txt").exists()
    return str(err.value)


def test_restart_from_a_missing_file(kinematic, tmp_path):
    assert "does not exist" in _restart_error(kinematic, tmp_path / "nope.hdf5", tmp_path)


def test_restart_from_a_truncated_file(kinematic, snapshot, tmp_path):
    bad = tmp_path / "truncated.hdf5"
    data = snapshot.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    assert "truncated or corrupted" in _restart_error(kinematic, bad, tmp_path)


def test_restart_from_a_corrupted_file(kinematic, snapshot, tmp_path):
    bad = tmp_path / "corrupted.hdf5"
    data = bytearray(snapshot.read_bytes())
    data[:64] = os.urandom(64)  # the superblock
    bad.write_bytes(bytes(data))
    assert "truncated or corrupted" in _restart_error(kinematic, bad, tmp_path)


def test_restart_from_a_foreign_hdf5_file(kinematic, tmp_path):
    bad = tmp_path / "foreign.hdf5"
    with h5py.File(bad, "w") as f:
        f.create_group("Header").attrs["Time"] = 1.0
        f.create_dataset("PartType0/Coordinates", data=np.zeros((4, 3)))
    msg = _restart_error(kinematic, bad, tmp_path)
    assert "not a snapshot of this code" in msg and "Step" in msg


def test_restart_from_another_scenes_snapshot(kinematic, tmp_path):
    other = tmp_path / "other.toml"
    other.write_text(kinematic[0].read_text().replace("resistive_eta = 0.1", "resistive_eta = 0.2"))
    Simulation(load_scene(other), tmp_path / "other", **quiet).run()
    msg = _restart_error(kinematic, tmp_path / "other" / "snapshot_0001.hdf5", tmp_path)
    assert "another scene" in msg and "MHD:resistive_eta = 0.2 in the file, 0.1 in the scene" in msg


def test_a_restart_may_change_when_the_run_ends(kinematic, tmp_path):
    """TimeIntegration:time_end, the output cadence and the restart keys may change."""
    from cosmo_spmhd.config import load_scene_text

    scene = load_scene_text(kinematic[0].read_text(), name="longer",
                            overrides=["TimeIntegration:time_end=1.25", "Snapshots:delta_time=0.125"])
    st = Simulation(scene, tmp_path / "out", restart=str(kinematic[1] / "snapshot_0004.hdf5"),
                    **quiet).run()
    assert st.time == pytest.approx(1.25)


# --------------------------------------------------------------- output cannot be written

def test_an_unwritable_output_directory_is_refused_before_any_work(kinematic, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    with pytest.raises(OutputError, match=f"output directory {blocker / 'out'} is not writable"):
        Simulation(load_scene(kinematic[0]), blocker / "out", **quiet)
    if os.geteuid() != 0:  # root writes through permissions
        ro = tmp_path / "read_only"
        ro.mkdir(mode=0o500)
        with pytest.raises(OutputError, match="is not writable"):
            Simulation(load_scene(kinematic[0]), ro, **quiet)


def test_a_full_disk_stops_the_run_with_the_earlier_snapshots_intact(kinematic, tmp_path,
                                                                        monkeypatch):
    from cosmo_spmhd.io import snapshot

    original = snapshot.SnapshotWriter.write_slice

    def full_disk(self, *args, **kwargs):
        if self.path.endswith("_0002.hdf5"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(snapshot.SnapshotWriter, "write_slice", full_disk)
    out = tmp_path / "out"
    with pytest.raises(OutputError, match=r"snapshot .*snapshot_0002.hdf5 not written at step "
                                          r"\d+, t = 0.5: .*No space left on device"):
        Simulation(load_scene(kinematic[0]), out, **quiet).run()
    assert [s.name for s in _snapshots(out)] == ["snapshot_0000.hdf5", "snapshot_0001.hdf5"]
    assert not list(out.glob("*.tmp")) and not list(out.glob("crash_*"))
    for s in _snapshots(out):
        _assert_bitwise(s, kinematic[1] / s.name)


@pytest.mark.mpi
def test_sigterm_to_mpiexec_reaches_the_ranks(tmp_path):
    """A batch system signals the launcher: mpiexec forwards SIGTERM to the ranks, which
    write the restart file and stop with status 75, passed back through mpiexec."""
    if MPIEXEC is None:
        pytest.skip("no mpiexec next to the Python interpreter (pip install mpich)")
    scene = _kinematic_scene(tmp_path / "scene.toml", t_end=500.0, snap_dt=100.0, n=16)
    out = tmp_path / "run"
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    proc = subprocess.Popen([MPIEXEC, "-n", "2", sys.executable, "-m", "cosmo_spmhd.cli", "run",
                             str(scene), "--output-dir", str(out), "--threads", "1"],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    try:
        t0 = time.perf_counter()
        while not (out / "snapshot_0000.hdf5").exists():  # the step loop has begun
            assert proc.poll() is None and time.perf_counter() - t0 < TIMEOUT, proc.stdout.read()
            time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        stdout, _ = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == EXIT_RESTARTABLE, stdout
    assert "SIGTERM received" in stdout
    assert snapshot_step(out / "restart.hdf5") >= 0 and not list(out.glob("*.tmp"))
