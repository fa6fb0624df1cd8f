"""Comoving MHD of the engine in a homogeneously expanding box (gravity off), z = 63 -> 31
(runs/cosmo/expanding_box.toml, FLAMINGO background), against known answers:

- a uniform field: flux freezing with no peculiar flow keeps B_c = a^2 B constant, so B_c
  stays at its initial value to round-off and the physical field falls as a^-2; the
  adiabatic gas keeps u_c constant (u_th ~ a^-2, docs/comoving.md sec. 3). swiftsimio
  reads the snapshot's cosmology and converts B to microgauss with a^-2.
- a Beltrami field B_c = B0 (sin kz, cos kz, 0) (force-free: the gas stays at rest) with
  a constant physical eta decays as B_c = B_c0 exp(-eta k_c^2 int dt / a^2)
  (docs/comoving.md sec. 4: d ln B_c / dt = -eta k_c^2 / a^2). Measured rate / eta at
  8 and 16 particles per wavelength: 0.927, 0.981; second order, so the Richardson
  extrapolation 0.9995.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from cosmo_spmhd.config import load_scene
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.io.statistics import read_statistics
from ics.comoving_boxes import beltrami_field, expanding_box

SCENE = Path(__file__).resolve().parents[2] / "runs" / "cosmo" / "expanding_box.toml"
L = 10.0  # comoving Mpc
A0, A1 = 1.0 / 64.0, 1.0 / 32.0


def make_sim(tmp_path, n, B_of_cosmology, overrides=()):
    """Write the IC file with a field that needs the run's cosmology, then build the run."""
    from cosmo_spmhd.cosmology.step import ComovingIntegration

    ics = tmp_path / f"ics_{n}.hdf5"
    scene = load_scene(SCENE, overrides=[f"InitialConditions:file_name={ics}", *overrides])
    cosmo = ComovingIntegration.from_scene(scene).cosmology
    expanding_box(ics, cosmo, n, L, A0, B=B_of_cosmology(cosmo))
    return Simulation(scene, tmp_path / f"run_{n}", log=lambda *a, **k: None), cosmo


def test_uniform_field_keeps_its_comoving_value(tmp_path):
    swiftsimio = pytest.importorskip("swiftsimio")
    B_uG = np.array([1e-3, 5e-4, 0.0])
    sim, cosmo = make_sim(tmp_path, 8, lambda c: c.units.magnetic_field_from(B_uG))
    B0 = sim.store.B.copy()
    u0 = sim.store.u.copy()
    sim.run()
    s = sim.store
    assert math.exp(sim.state.time) == pytest.approx(A1, rel=1e-12)
    assert sim.state.step > 60  # the expansion cap dt_max = 0.01 in ln a
    B = s.B_over_rho * s.rho[:, None]
    assert np.abs(B - B0).max() <= 1e-13 * np.abs(B0).max()
    assert np.abs(s.u - u0).max() <= 1e-12 * u0.max()
    snap = sorted((tmp_path / "run_8").glob("snapshot_*.hdf5"))[-1]
    data = swiftsimio.load(str(snap))
    assert data.metadata.scale_factor == pytest.approx(A1, rel=1e-12)
    assert data.metadata.cosmology.Om0 == pytest.approx(0.306, rel=1e-12)
    Bs = data.gas.magnetic_flux_densities
    phys_uG = 1e10 * Bs.to_physical().to_value("T")  # 1 T = 1e4 G = 1e10 microgauss
    # swiftsimio goes through unyt's Msun and Gyr, astropy's differ by 7.6e-6 here.
    np.testing.assert_allclose(phys_uG, np.broadcast_to(B_uG / A1 ** 2, phys_uG.shape),
                               rtol=2e-5, atol=1e-9 * B_uG.max() / A1 ** 2)


def beltrami_rate(tmp_path, n, eta, k):
    sim, cosmo = make_sim(tmp_path, n, lambda c: (lambda p: beltrami_field(
        p, c.units.magnetic_field_from(1e-6), k)), overrides=[f"MHD:resistive_eta={eta}"])
    sim.run()
    stats = read_statistics(tmp_path / f"run_{n}" / "statistics.txt")
    a, B_rms = np.asarray(stats["a"]), np.asarray(stats["B_rms"])
    D = np.asarray(cosmo.drift_factor(a[0], a))
    # Measured decay rate in units of the expected eta k^2, at every statistics line.
    return -np.log(B_rms[1:] / B_rms[0]) / (eta * k * k * D[1:]), float(np.abs(sim.store.vel).max())


def test_beltrami_field_decays_at_the_comoving_rate(tmp_path):
    from cosmo_spmhd.cosmology.step import ComovingIntegration

    cosmo = ComovingIntegration.from_scene(load_scene(SCENE)).cosmology
    k = 2.0 * math.pi / L
    # eta such that the field halves over the run: 14.2 Mpc km/s = 4.4e30 cm^2/s.
    eta = math.log(2.0) / (k * k * float(cosmo.drift_factor(A0, A1)))
    r8, _ = beltrami_rate(tmp_path, 8, eta, k)
    r16, v_max = beltrami_rate(tmp_path, 16, eta, k)
    # The same rate at every a: the decay follows int dt / a^2, not t or ln a.
    assert np.ptp(r16) < 0.01
    assert abs(r16[-1] - 1.0) < 0.03
    assert r16[-1] - r8[-1] > 0.0  # the SPH Laplacian's error falls with resolution ...
    richardson = r16[-1] + (r16[-1] - r8[-1]) / 3.0  # ... at second order
    assert richardson == pytest.approx(1.0, abs=0.005)
    assert v_max < 1e-12  # force-free: no flow
