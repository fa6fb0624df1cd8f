"""Sweep files: validation names every problem before any run; the grid expands as declared."""
import pytest

from cosmo_spmhd.sweep import SweepError, load_sweep

SCENE = "../../runs/roberts_flow/roberts_beltrami.toml"


def _write(tmp_path, text):
    from pathlib import Path

    scene = (Path(__file__).parent / SCENE).resolve()
    p = tmp_path / "sweep.toml"
    p.write_text(text.replace("SCENE", str(scene)))
    return p


GOOD = """
[Sweep]
scene = "SCENE"
output = "out"
report = "rep"
error = "growth_rate"
set = ["MHD:resistive_eta=0.15"]
[Grid]
"InitialConditions:n_side" = [16, 24]
"SPH:CFL_condition" = [0.1, 0.2]
"""


def test_grid_is_the_cartesian_product(tmp_path):
    sw = load_sweep(_write(tmp_path, GOOD))
    runs = sw.runs()
    assert [r.name for r in runs] == ["n_side16_CFL_condition0.1", "n_side16_CFL_condition0.2",
                                      "n_side24_CFL_condition0.1", "n_side24_CFL_condition0.2"]
    assert runs[3].overrides == ["MHD:resistive_eta=0.15", "InitialConditions:n_side=24",
                                 "SPH:CFL_condition=0.2"]
    assert all(r.ranks == 1 for r in runs)
    assert sw.output == (tmp_path / "out").resolve()


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.replace('error = "growth_rate"', 'error = "speed"'), ["error", "speed", "divergence"]),
    (lambda t: t.replace("[Grid]", "colour = 3\n[Grid]"), ["colour", "unknown key"]),
    (lambda t: t.replace('report = "rep"\n', ""), ["report", "missing"]),
    (lambda t: t + "ranks = [0]\n", ["ranks", "positive"]),
    (lambda t: t + '"n_side" = [8]\n', ["n_side", "Section:key"]),
    (lambda t: t + '"SPH:CFL_condition2" = []\n', ["non-empty"]),
    (lambda t: t.replace("[16, 24]", "[16, -3]"), ["n_side24_CFL".replace("24", "-3"), "n_side"]),
])
def test_bad_sweep_files_are_refused_with_the_key_and_value(tmp_path, edit, words):
    with pytest.raises(SweepError) as err:
        load_sweep(_write(tmp_path, edit(GOOD)))
    for w in words:
        assert w in str(err.value)


def test_critical_rm_convergence_recovers_a_power_law(tmp_path):
    """Rm_crit(N) = Rm (1 + c N^-0.75) at four resolutions: the fitted slope of the deviation
    from the exact value is -0.75 (zero standard error), and the table lists every N."""
    from cosmo_spmhd.analysis.work_precision import N_SIDE, critical_rm_convergence

    rm_exact = 5.5218
    crit = [({N_SIDE: n}, n ** 3, rm_exact * (1.0 + 3.0 * (n ** 3) ** -0.75)) for n in (16, 24, 32, 48)]
    lines = critical_rm_convergence(crit, rm_exact, tmp_path)
    text = "\n".join(lines)
    assert "deviation from exact ~ N^-0.750 +/- 0.000 over 4 resolutions" in text
    assert "deviation from the highest resolution" in text
    for n in (16, 24, 32, 48):
        assert f"| {n}^3 |" in text
    assert (tmp_path / "critical_rm.png").exists()


def test_a_run_held_by_a_live_sweep_is_skipped_and_an_abandoned_lock_taken_over(tmp_path):
    """Two sweeps reaching one run directory must not both write its snapshots."""
    import os
    import socket
    import subprocess
    import sys
    import time

    from cosmo_spmhd import sweep as sw

    out = tmp_path / "run"
    out.mkdir()
    lock = out / sw.LOCK
    host = socket.gethostname()
    parent = os.getppid()  # alive for the whole test
    lock.write_text(f"{parent} {host}\n")
    logged = []
    run = sw.Run("run", tmp_path / "no_scene.toml")
    assert sw.execute(run, tmp_path, log=logged.append) == out
    assert "skipped: another sweep is running it" in logged[0] and not (out / "run.log").exists()
    assert lock.read_text().split()[0] == str(parent)  # not taken, not removed

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    lock.write_text(f"{dead.pid} {host}\n")
    assert sw._take_lock(out) and lock.read_text().split()[0] == str(os.getpid())

    # Another machine's lock: held while its run writes, abandoned once silent.
    lock.write_text("1 some-other-host\n")
    assert not sw._take_lock(out)
    old = time.time() - 2 * sw.STALE_LOCK_SECONDS
    os.utime(lock, (old, old))
    assert sw._take_lock(out)


def test_status_lists_every_run_state(tmp_path):
    import os
    import socket

    from cosmo_spmhd.analysis.work_precision import sweep_status

    sw = load_sweep(_write(tmp_path, GOOD))
    dirs = [r.output(sw.output) for r in sw.runs()]
    for d in dirs[:3]:
        d.mkdir(parents=True)
    (dirs[0] / "DONE").write_text("12.0\n")
    (dirs[1] / "RUNNING").write_text(f"{os.getpid()} {socket.gethostname()}\n")
    (dirs[1] / "run.log").write_text("step     10  t     0.5000  dt 1.0e-02 (cfl)  wall  3.0 s  ETA  9.0 s\n")
    (dirs[2] / "run.log").write_text("x\n")
    (dirs[2] / "snapshot_0001.hdf5").write_text("")
    lines = sweep_status(sw)
    assert lines[0] == "n_side16_CFL_condition0.1: done"
    assert lines[1].startswith(f"n_side16_CFL_condition0.2: running (sweep pid {os.getpid()})")
    assert lines[1].endswith("| step 10 t 0.5000 dt 1.0e-02 (cfl) wall 3.0 s ETA 9.0 s")
    assert lines[2] == "n_side24_CFL_condition0.1: interrupted (restarts from snapshot_0001.hdf5)"
    assert lines[3] == "n_side24_CFL_condition0.2: waiting"


def test_a_stopped_run_continues_from_its_restart_file_when_it_is_the_latest(tmp_path):
    """A run stopped by a signal or Restarts:max_run_time (exit 75) left restart.hdf5 after
    its last snapshot: the next sweep call restarts from whichever is later."""
    import h5py

    from cosmo_spmhd.sweep import last_restart_point

    def write(name, step):
        with h5py.File(tmp_path / name, "w") as f:
            f.create_group("Header").attrs["Step"] = [step]

    assert last_restart_point(tmp_path) is None
    write("snapshot_0000.hdf5", 0)
    write("snapshot_0001.hdf5", 40)
    write("restart.hdf5", 57)
    assert last_restart_point(tmp_path).name == "restart.hdf5"
    write("snapshot_0002.hdf5", 80)  # a snapshot written after that restart file
    assert last_restart_point(tmp_path).name == "snapshot_0002.hdf5"


def test_sweep_progress_counts_runs_and_estimates_the_time_left(tmp_path):
    from cosmo_spmhd.sweep import Run, SweepProgress

    runs = [Run(f"r{i}", tmp_path / "scene.toml") for i in range(4)]
    (runs[0].output(tmp_path)).mkdir(parents=True)
    (runs[0].output(tmp_path) / "DONE").write_text("1\n")
    lines = []
    p = SweepProgress(runs, tmp_path, workers=2, log=lines.append)
    p.log("start")
    p.run_done(3600.0)
    p.log("next")
    # One run of an hour done in this call, two left on two workers: about an hour.
    assert lines == ["[1/4 runs done] start", "[2/4 runs done, about 1.00 h left] next"]
