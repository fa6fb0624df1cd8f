"""Per-pass wall timers: exclusive, so the per-rank wall columns add up to the timed time,
and in a run to the rank's total wall time."""
import time
from pathlib import Path

import numpy as np

from cosmo_spmhd.engine import PassTimers


def test_nested_passes_are_counted_once():
    timers = PassTimers()
    t0 = time.perf_counter()
    with timers("force"):
        time.sleep(0.01)
        with timers("induction"):
            time.sleep(0.01)
            with timers("ghosts"):
                time.sleep(0.1)
        with timers("gravity"):
            time.sleep(0.1)
    total = time.perf_counter() - t0
    assert set(timers) == {"force", "induction", "ghosts", "gravity"}
    assert abs(sum(timers.values()) - total) < 1e-3
    # Each entry holds its own sleep, not its children's (inclusive: >= 0.22 and >= 0.11).
    assert 0.01 <= timers["force"] < 0.1
    assert 0.01 <= timers["induction"] < 0.1
    assert timers["ghosts"] >= 0.1 and timers["gravity"] >= 0.1


def test_so_far_counts_the_open_timers_up_to_now():
    """A statistics line is written from inside its own timer: ``so_far`` includes the
    open timers' exclusive share, so the entries add up to ``elapsed()`` at any moment."""
    timers = PassTimers()
    with timers("setup"):
        time.sleep(0.02)
    with timers("statistics"):
        time.sleep(0.02)
        with timers("snapshots"):
            time.sleep(0.02)
            now = timers.so_far()
            total = timers.elapsed()
    assert set(now) == {"setup", "statistics", "snapshots"}
    assert now["statistics"] >= 0.02 and now["snapshots"] >= 0.02
    assert abs(sum(now.values()) - total) < 2e-3
    assert timers.so_far() == dict(timers)  # nothing open: the closed entries


# ---------------------------------------------------------------- the columns of a run
def _wall_columns(out):
    from cosmo_spmhd.io.statistics import read_statistics
    from cosmo_spmhd.summary import TIMED_PASSES

    rows = read_statistics(out / "statistics_ranks.txt")
    return rows, {p: np.asarray(rows[f"wall_{p}"], float) for p in TIMED_PASSES}


def _check_columns_cover_the_run(out, ran, idle):
    """Every row: the wall_ columns add up to the rank's total wall time (within 10 %, the
    run loop's own bookkeeping is untimed); every pass in ``ran`` reads > 0 at the end, the
    passes in ``idle`` read 0."""
    rows, cols = _wall_columns(out)
    total = np.asarray(rows["wall"], float)
    summed = sum(cols.values())
    assert np.all(total > 0)
    assert np.all(np.abs(summed - total) <= 0.1 * total), (summed, total)
    assert summed[-1] >= 0.9 * total[-1]
    for p in ran:
        assert cols[p][-1] > 0.0, p
    for p in idle:
        assert cols[p][-1] == 0.0, p


KINEMATIC = """
[Scheme]
hydro = "none"
mhd = "direct_induction"
velocity = "prescribed"
[MHD]
resistive_eta = 0.5
diffusion_integrator = "rkl2"
cleaning_integrator = "substeps"
[PrescribedVelocity]
flow = "roberts"
[TimeIntegration]
time_end = 0.3
[Snapshots]
delta_time = 0.15
[Statistics]
delta_time = 0.05
[InitialConditions]
particle_load = "lattice"
n_side = 8
magnetic_field = "beltrami"
"""


def test_wall_columns_of_a_kinematic_run_cover_every_pass(tmp_path):
    from cosmo_spmhd.config import load_scene_text
    from cosmo_spmhd.engine import Simulation

    Simulation(load_scene_text(KINEMATIC, name="timers-kinematic"), tmp_path / "out",
               log=lambda *a: None).run()
    _check_columns_cover_the_run(
        tmp_path / "out",
        ran=("setup", "drift", "neighbours", "density", "induction", "diffusion", "cleaning",
             "kick", "statistics", "snapshots"),
        idle=("gradient", "hydro_force", "gravity", "force"))


def test_wall_columns_of_a_cosmological_run_cover_every_pass(tmp_path):
    """2 x 8^3 gas and dark matter, SPHENIX, comoving MHD, PM gravity, z = 63 to 39: the
    SPHENIX passes (gradient, hydro force), the induction pass and gravity all count."""
    from cosmo_spmhd.config import load_scene
    from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
    from cosmo_spmhd.engine import Simulation
    from ics.cosmological import ICParameters, make_cosmological_ics
    from ics.ic_file import write_cosmological_initial_conditions

    root = Path(__file__).resolve().parents[2]
    ics = tmp_path / "ics.hdf5"
    write_cosmological_initial_conditions(
        ics, make_cosmological_ics(Cosmology(FLAMINGO), ICParameters(box=75.0, n=8, seed=3)))
    text = (root / "runs" / "cosmo" / "cosmo_2x16.toml").read_text()
    text = text.replace('file_name = "output/ics_2x16.hdf5"', f'file_name = "{ics}"')
    text = text.replace("a_end = 1.0", "a_end = 0.025").replace(
        "mesh_side_length = 16 ", "mesh_side_length = 8 ")
    scene_file = tmp_path / "scene.toml"
    scene_file.write_text(text)
    Simulation(load_scene(scene_file), tmp_path / "out", log=lambda *a: None).run()
    _check_columns_cover_the_run(
        tmp_path / "out",
        ran=("setup", "drift", "neighbours", "migration", "density", "gradient", "induction",
             "hydro_force", "gravity", "force", "kick", "statistics", "snapshots"),
        idle=("diffusion", "cleaning"))
