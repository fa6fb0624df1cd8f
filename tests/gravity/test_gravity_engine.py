"""PM gravity in the engine: dark matter and gas under self-gravity, against known answers.

- A cold uniform lattice feels no force (every particle is a centre of symmetry of the
  periodic load) and stays put.
- Total momentum of a random dark-matter load is conserved to round-off (the mesh force is
  a sum of equal and opposite pair terms: same weights for assignment and interpolation,
  odd gradient operator).
- A plane wave grows at the linear (here exact, below shell crossing) rate
  sqrt(4 pi G rho) for dark matter alone, and at the two-fluid rate for gas with dark
  matter (runs/gravity/plane_wave.py).
- The time step of a gravity-limited run is min sqrt(2 eta eps / |a|), logged as 'gravity'.
- Restarts continue bitwise; snapshots with gas and dark matter load in swiftsimio.
- Scene validation names file, section, key, value and what is allowed; modules a scene
  does not enable are not built (a kinematic scene never imports gravity).
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosmo_spmhd.config import SceneError, load_scene_text
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.io.snapshot import read_snapshot
from cosmo_spmhd.io.statistics import read_statistics
from cosmo_spmhd.particles import DARK_MATTER, GAS
from ics.ic_file import write_dark_matter_initial_conditions
from ics.lattice import cubic_lattice

from ..scenes.run_scripts import load_script

ROOT = Path(__file__).resolve().parents[2]
plane_wave = load_script("plane_wave", family="gravity")

DM_ONLY = """
[Scheme]
hydro = "none"
mhd = "none"
velocity = "evolved"
gravity = "pm"
[PhysicalConstants]
G = 1.0
[Gravity]
mesh_side_length = {mesh}
max_physical_DM_softening = 0.02
[TimeIntegration]
time_end = {t_end}
dt_max = {dt_max}
[Snapshots]
delta_time = {snap_dt}
[Statistics]
delta_time = {stats_dt}
[InitialConditions]
particle_load = "file"
file_name = "{ics}"
"""


def _quiet(*args, **kwargs):
    pass


def _dm_run(tmp_path, pos, vel, mass, *, mesh=16, t_end=1.0, dt_max=0.01, snap_dt=0.5,
            stats_dt=0.05, run=True):
    ics = tmp_path / "ics.hdf5"
    write_dark_matter_initial_conditions(ics, 1.0, pos, vel, mass)
    text = DM_ONLY.format(mesh=mesh, t_end=t_end, dt_max=dt_max, snap_dt=snap_dt,
                          stats_dt=stats_dt, ics=ics)
    sim = Simulation(load_scene_text(text, name=str(tmp_path / "scene.toml")), tmp_path / "out",
                     log=_quiet)
    if run:
        sim.run()
    return sim


def _by_id(store):
    order = np.argsort(store.ids)
    return {k: v[order] for k, v in store.arrays.items()}


def test_cold_uniform_lattice_feels_no_force_and_stays_put(tmp_path):
    """8^3 lattice on a 16^3 mesh, 100 steps: the force is round-off, 1e-12 of the force a
    one-spacing displacement would feel (4 pi G rho dx), and nothing moves."""
    q = cubic_lattice(8, 1.0)
    sim = _dm_run(tmp_path, q, 0.0, 1.0 / len(q), t_end=1.0, dt_max=0.01)
    assert sim.state.step == 100
    dm = _by_id(sim.dm)
    scale = 4.0 * math.pi * 1.0 * (1.0 / 8)
    assert np.abs(dm["accel"]).max() < 1e-12 * scale
    assert np.abs(dm["pos"] - q).max() < 1e-13


def test_random_dark_matter_load_conserves_momentum(tmp_path):
    """1000 random particles with random velocities (zero total momentum), 200 KDK steps
    through close encounters on a 16^3 mesh: |sum m v| stays at round-off of sum m |v|."""
    rng = np.random.default_rng(3)
    n = 1000
    pos = rng.random((n, 3))
    vel = 0.05 * rng.standard_normal((n, 3))
    vel -= vel.mean(axis=0)
    sim = _dm_run(tmp_path, pos, vel, 1.0 / n, t_end=2.0, dt_max=0.01, stats_dt=0.1)
    assert sim.state.step >= 200
    stats = read_statistics(tmp_path / "out" / "statistics.txt")
    mom = np.column_stack([stats["mom_dm_x"], stats["mom_dm_y"], stats["mom_dm_z"]])
    scale = float((sim.dm.mass * np.linalg.norm(sim.dm.vel, axis=1)).sum())
    moved = np.linalg.norm(sim.dm.vel - _by_id_vel(vel, sim.dm.ids), axis=1).max()
    assert moved > 0.1  # gravity did change the velocities
    assert np.abs(mom).max() < 1e-14 * scale, np.abs(mom).max() / scale


def _by_id_vel(vel, ids):
    return vel[ids.astype(np.int64) - 1]


def test_dark_matter_plane_wave_grows_at_the_jeans_rate(tmp_path):
    """16^3 cold dark matter, 32^3 mesh, to t = 1 (growth x 35): rate within 1 % of
    sqrt(4 pi G rho) (measured -0.15 %: the a_smooth = 0.5 filter's -0.5 % and the mesh's
    partial resolution of the point lattice, runs/gravity/README.md)."""
    r = plane_wave.dark_matter_growth(tmp_path, log=_quiet)
    assert r["expected"] == pytest.approx(math.sqrt(4.0 * math.pi))
    assert abs(r["measured"] / r["expected"] - 1.0) < 0.01, r["measured"]
    assert r["dm"][-1] / r["dm"][0] > 30.0


@pytest.fixture(scope="module")
def gas_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("gas_dm")
    return out, plane_wave.gas_dark_matter_growth(out, log=_quiet)


def test_gas_and_dark_matter_plane_wave_grows_at_the_two_fluid_rate(gas_run):
    """12^3 gas (SPHENIX, B = 0, 20 % of the mass, c_s^2 k^2 = 1 % of 4 pi G rho) and 12^3
    dark matter on a 24^3 mesh: both grow at the two-fluid rate, dark matter within 2 %
    (measured -0.5 %) and gas within 3 % (measured -1.1 %, its pressure and viscosity on
    a 12^3 lattice)."""
    _, r = gas_run
    assert r["sim"].dm is not None and r["sim"].store.n == 12 ** 3
    assert abs(r["measured"] / r["expected"] - 1.0) < 0.02, r["measured"]
    assert abs(r["measured_gas"] / r["expected"] - 1.0) < 0.03, r["measured_gas"]


def test_two_fluid_rate_limits():
    """Cold gas: the rate of the whole density; no dark matter: the gas's Jeans rate
    sqrt(4 pi G rho - c_s^2 k^2)."""
    s, ratio = plane_wave.two_fluid_rate(1.0, 0.8, 0.2, 0.0)
    assert s == pytest.approx(math.sqrt(4.0 * math.pi)) and ratio == pytest.approx(1.0)
    s, _ = plane_wave.two_fluid_rate(1.0, 0.0, 1.0, 2.0)
    assert s == pytest.approx(math.sqrt(4.0 * math.pi - 2.0))


def test_gravity_sets_the_time_step(tmp_path):
    """A growing plane wave with dt_max = 1: dt is min_i sqrt(2 eta eps / |a_i|), computed
    here from the stored accelerations, and the statistics log criterion 6 (gravity)."""
    q = cubic_lattice(8, 1.0)
    psi = 1e-3 * np.sin(2 * math.pi * q[:, 0])
    pos = q.copy()
    pos[:, 0] += psi
    sim = _dm_run(tmp_path, pos, 0.0, 1.0 / len(q), t_end=0.5, dt_max=1.0, snap_dt=0.5,
                  stats_dt=0.5, run=False)
    a = np.linalg.norm(sim.dm.accel, axis=1)
    assert sim.state.criterion == "gravity"
    assert sim.state.dt == pytest.approx(np.sqrt(2 * 0.025 * 0.02 / a.max()), rel=1e-12)
    sim.run()
    stats = read_statistics(tmp_path / "out" / "statistics.txt")
    assert (stats["dt_criterion"] == 6).all()


def test_gas_and_dark_matter_restart_is_bitwise_and_swiftsimio_reads_it(gas_run, tmp_path):
    """The plane-wave gas + dark-matter run restarted from its snapshot at t = 0.8 ends with
    every field of both types bitwise equal by ID; swiftsimio loads gas and dark matter."""
    swiftsimio = pytest.importorskip("swiftsimio")
    out, r = gas_run
    sim = r["sim"]
    scene = plane_wave.load_scene(plane_wave.GAS_SCENE, overrides=[
        f"InitialConditions:file_name={out / 'plane_wave_gas_ics.hdf5'}"])
    again = Simulation(scene, tmp_path / "restart", log=_quiet,
                       restart=str(out / "gas" / "snapshot_0008.hdf5"))
    assert again.state.time == pytest.approx(0.8)
    again.run()
    for a, b in ((sim.store, again.store), (sim.dm, again.dm)):
        a, b = _by_id(a), _by_id(b)
        for name in ("pos", "vel", "accel"):
            assert np.array_equal(a[name], b[name]), name
    data = swiftsimio.load(str(tmp_path / "restart" / "snapshot_0010.hdf5"))
    assert data.metadata.n_gas == 12 ** 3 and data.metadata.n_dark_matter == 12 ** 3
    dm_ids = np.sort(data.dark_matter.particle_ids.value)
    assert dm_ids[0] == 12 ** 3 + 1 and dm_ids[-1] == 2 * 12 ** 3
    assert str(data.dark_matter.velocities.units) == "cm/s"
    assert np.allclose(data.dark_matter.softenings.value, 0.02)
    snap = read_snapshot(tmp_path / "restart" / "snapshot_0010.hdf5", part_type=DARK_MATTER)
    assert snap.fields["vel"].dtype == np.float64  # evolved state: double precision


def test_a_scene_without_dark_matter_reads_no_part_type_1(tmp_path):
    """Gravity off: the IC file's dark matter is not read (and costs nothing)."""
    ics = tmp_path / "ics.hdf5"
    plane_wave.gas_dark_matter_ics(ics, 8, 1.0, 1.0, 5.0 / 3.0)
    text = (ROOT / "runs/gravity/gas_dark_matter_box.toml").read_text().replace(
        'gravity = "pm"', 'gravity = "none"')
    text = text[:text.index("[Gravity]")] + text[text.index("[TimeIntegration]"):]
    sim = Simulation(load_scene_text(text.replace("output/plane_wave_gas_ics.hdf5", str(ics)),
                                     name=str(tmp_path / "s.toml")), tmp_path / "out", log=_quiet)
    assert sim.dm is None and sim.gravity is None and "grav_accel" not in sim.store.arrays
    assert sim.n_local == 8 ** 3
    assert read_snapshot(ics, part_type=DARK_MATTER).n == 8 ** 3
    assert read_snapshot(ics, part_type=GAS).n == 8 ** 3


def test_a_kinematic_scene_never_imports_gravity():
    from tests.unit.test_layout import modules_imported_by_a_run

    assert modules_imported_by_a_run(
        ["InitialConditions:n_side=6", 'InitialConditions:particle_load="lattice"'],
        "cosmo_spmhd.gravity", run=False) == []


GAS_DM = (ROOT / "runs/gravity/gas_dark_matter_box.toml").read_text()


@pytest.mark.parametrize("change, kind, parts", [
    (("mesh_side_length = 24", "mesh_side_length = 24\nmesh_size = 24"), "unknown_key",
     ("[Gravity] mesh_size = 24", "unknown key", "mesh_side_length")),
    (("mesh_side_length = 24", "mesh_side_length = 2"), "range",
     ("[Gravity] mesh_side_length = 2", "out of range", "int in [4, 2048]")),
    (("mesh_side_length = 24", "mesh_side_length = 25"), "check",
     ("[Gravity] mesh_side_length = 25", "must be even")),
    (("a_smooth = 0.5", "a_smooth = -1.0"), "range",
     ("[Gravity] a_smooth = -1.0", "float in [0, 4]")),
    (("max_physical_baryon_softening = 0.02\n", ""), "check",
     ("[Gravity] max_physical_baryon_softening = 0.0", "required (> 0) when the scene has gas")),
    (('gravity = "pm"', 'gravity = "none"'), "disabled_section",
     ("[Gravity]", "only allowed when Scheme:gravity == 'pm'", "Scheme:gravity = 'none'")),
])
def test_gravity_section_validation_names_file_section_key_value(change, kind, parts):
    text = GAS_DM.replace(*change)
    with pytest.raises(SceneError) as info:
        load_scene_text(text, name="gas_dark_matter_box.toml")
    issue = next(i for i in info.value.issues if i.kind == kind)
    for part in ("gas_dark_matter_box.toml",) + parts:
        assert part in str(issue), (part, str(issue))


def test_gravity_needs_an_evolved_velocity():
    with pytest.raises(SceneError) as info:
        load_scene_text("[Scheme]\ngravity = 'pm'\n[Gravity]\nmesh_side_length = 8\n"
                        "max_physical_DM_softening = 0.1\n[TimeIntegration]\ntime_end = 1.0\n",
                        name="k.toml")
    assert "Scheme:gravity = 'pm' requires Scheme:velocity = 'evolved'" in str(info.value)
