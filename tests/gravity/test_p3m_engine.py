"""P3M gravity in the engine (Gravity:short_range = 'p3m'), against known answers.

- A near-equilibrium Plummer sphere of dark matter conserves E_kin + E_pot (the new E_pot
  statistics column) to the leapfrog's accuracy and its momentum to round-off.
- The gravity time step is SWIFT's sqrt(2 eta eps / |a|) with the Plummer-equivalent
  softening eps of the force.
- A restart continues bitwise.
- Softenings follow SWIFT: comoving until a * eps_comoving reaches max_physical.
- The [Gravity] cross-checks name key, value and what is allowed.
"""
from __future__ import annotations

import numpy as np
import pytest

from cosmo_spmhd.config import SceneError, load_scene_text
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.gravity.softening import SpeciesSoftening, comoving_softening
from cosmo_spmhd.io.statistics import read_statistics
from ics.ic_file import write_dark_matter_initial_conditions

from .test_p3m_forces import plummer_sphere

SCENE = """
[Scheme]
hydro = "none"
mhd = "none"
velocity = "evolved"
gravity = "pm"
[Gravity]
mesh_side_length = 16
max_physical_DM_softening = 0.002
short_range = "p3m"
a_smooth = 1.25
gradient = "spectral"
[TimeIntegration]
time_end = 0.05
dt_max = 0.01
[Snapshots]
delta_time = {snap_dt}
[Statistics]
delta_time = 0.005
[InitialConditions]
particle_load = "file"
file_name = "{ics}"
"""


def _plummer_run(tmp_path, run=True, snap_dt=10.0, restart=None) -> Simulation:
    """500 particles, G M = 1, b = 0.05 in the unit box, Gaussian velocities of the
    isotropic Plummer dispersion sigma^2 = G M / (6 sqrt(r^2 + b^2)) (the isotropic Jeans
    equation of the Plummer sphere), no net momentum."""
    rng = np.random.default_rng(3)
    n, b = 500, 0.05
    pos = plummer_sphere(n, b, 0.3, rng)
    r = np.linalg.norm(pos - 0.5, axis=1)
    vel = np.sqrt(1.0 / (6.0 * np.sqrt(r * r + b * b)))[:, None] * rng.standard_normal((n, 3))
    vel -= vel.mean(axis=0)
    write_dark_matter_initial_conditions(tmp_path / "ics.hdf5", 1.0, pos, vel, 1.0 / n)
    scene = load_scene_text(SCENE.format(ics=tmp_path / "ics.hdf5", snap_dt=snap_dt),
                            name=str(tmp_path / "s.toml"))
    out = tmp_path / ("out" if restart is None else "restarted")
    sim = Simulation(scene, out, log=lambda *a, **k: None, restart=restart)
    if run:
        sim.run()
    return sim


def test_plummer_sphere_conserves_energy_and_momentum(tmp_path):
    """About 110 KDK steps: |E - E_0| below 1e-3 of |E_pot| (measured 2.5e-4) and
    |sum m v| below 1e-14 of sum m |v| (measured 2.8e-17)."""
    sim = _plummer_run(tmp_path)
    assert sim.state.step > 100
    st = read_statistics(tmp_path / "out" / "statistics.txt")
    energy = st["E_kin_dm"] + st["E_pot"]
    assert np.all(st["E_pot"] < 0.0) and st["E_kin_dm"][-1] > 0.0
    assert np.abs(energy - energy[0]).max() < 1e-3 * abs(st["E_pot"][0])
    mom = np.column_stack([st["mom_dm_x"], st["mom_dm_y"], st["mom_dm_z"]])
    scale = float((sim.dm.mass * np.linalg.norm(sim.dm.vel, axis=1)).sum())
    assert np.abs(mom).max() < 1e-14 * scale


def test_restart_continues_bitwise(tmp_path):
    """Restarted from its snapshot at t = 0.025, the run ends with the same positions,
    velocities and accelerations by ID, bit for bit: the pair sums run in ID order, not in
    the memory order a restart re-sorts."""
    sim = _plummer_run(tmp_path, snap_dt=0.025)
    again = _plummer_run(tmp_path, snap_dt=0.025,
                         restart=str(tmp_path / "out" / "snapshot_0001.hdf5"))
    assert again.state.step == sim.state.step
    a, b = (np.argsort(s.dm.ids) for s in (sim, again))
    for name in ("pos", "vel", "accel"):
        assert np.array_equal(getattr(sim.dm, name)[a], getattr(again.dm, name)[b]), name


def test_statistics_potential_reuses_the_step_pair_sum_bitwise(tmp_path):
    """E_pot at an output takes the pair potentials of the step's own force evaluation
    (the same inputs, so the same bits as a fresh pair sum); once a particle has moved the
    kept values no longer apply and the pair sum runs again."""
    sim = _plummer_run(tmp_path, run=False)
    sim.begin()
    sim.advance()
    g, stores, a = sim.gravity, sim.stores(), sim.scale_factor()
    assert g._pair_phi is not None
    kept = g.potential_energy(stores, a)
    g._pair_phi = None
    assert kept == g.potential_energy(stores, a)
    sim.advance()
    sim.dm.pos[0, 0] += 1e-3
    moved = g.potential_energy(stores, a)
    g._pair_phi = None
    assert moved == g.potential_energy(stores, a) and moved != kept


def test_gravity_time_step_uses_the_force_softening(tmp_path):
    sim = _plummer_run(tmp_path, run=False)
    a = np.linalg.norm(sim.dm.accel, axis=1)
    assert sim.state.criterion == "gravity"
    assert sim.state.dt == pytest.approx(np.sqrt(2.0 * 0.025 * 0.002 / a).min(), rel=1e-12)


def test_softenings_are_comoving_until_the_physical_cap():
    """FLAMINGO-like: eps_c = 0.04, eps_max = 0.01: comoving 0.04 while a < 0.25, then
    0.01 / a; physical a eps_c, then 0.01; without a comoving value, max_physical."""
    dm = SpeciesSoftening(0.04, 0.01)
    assert dm.at(0.1) == 0.04 and dm.physical(0.1) == pytest.approx(0.004, rel=1e-15)
    assert dm.at(0.5) == 0.02 and dm.physical(0.5) == 0.01
    assert SpeciesSoftening(0.0, 0.01).at(1.0) == 0.01
    with pytest.raises(ValueError, match="a=0.0: the scale factor must be a finite number > 0"):
        comoving_softening(0.04, 0.01, 0.0)


@pytest.mark.parametrize("edit, key, message", [
    (("a_smooth = 1.25", "a_smooth = 0.5"), "[Gravity] a_smooth = 0.5",
     "allowed: float in [1, 4], SWIFT's 1.25"),
    (('gradient = "spectral"', 'gradient = "fd4"'), "[Gravity] gradient = 'fd4'",
     "allowed: 'spectral'"),
    (("a_smooth = 1.25", "a_smooth = 1.25\nr_cut_max = 7.0"), "[Gravity] r_cut_max = 7.0",
     "allowed: r_cut_max < 6.4"),
    (('short_range = "p3m"', 'short_range = "tree"'), "[Gravity] short_range = 'tree'",
     "'none', 'p3m'"),
])
def test_p3m_scene_errors_name_key_value_and_what_is_allowed(edit, key, message):
    text = SCENE.format(ics="ics.hdf5", snap_dt=10.0).replace(*edit)
    with pytest.raises(SceneError) as info:
        load_scene_text(text, name="s.toml")
    assert key in str(info.value) and message in str(info.value), str(info.value)
