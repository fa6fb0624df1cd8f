"""Cosmological ICs: masses, gas temperature, seed field, comoving exponents.

Known answers: rho_crit,0 = 2.775e11 h^2 Msun / Mpc^3; the paper's gas particle masses,
8e10 Msun (2 x 64^3) and 1e10 Msun (2 x 128^3) in a 150 Mpc box (section 5.1);
u = k_B T / ((gamma - 1) mu m_p); a helical Beltrami wave has curl B = k B and
|B| = B0; eq. 39 has curl B = -k B; both have zero divergence.
"""
import math

import astropy.constants as const
import astropy.units as u
import numpy as np
import pytest

from cosmo_spmhd.cosmology.comoving import (a_exponents, cfl_timestep, gravity_timestep, physical_signal_speed,
                                  resistive_timestep)
from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
from cosmo_spmhd.mhd.fields import DIRECT_INDUCTION_FIELDS, INDUCTION_TERM_FIELDS
from cosmo_spmhd.particles import GAS_CORE_FIELDS
from cosmo_spmhd.cosmology.units import COSMO_UNITS
from ics.cosmological import (ICParameters, gas_temperature, make_cosmological_ics,
                              mean_molecular_weight)
from ics.magnetic_seed import beltrami_seed, beltrami_shape


@pytest.fixture(scope="module")
def cosmo():
    return Cosmology(FLAMINGO)


@pytest.fixture(scope="module")
def ics(cosmo):
    return make_cosmological_ics(cosmo, ICParameters(box=150.0, n=8, seed=2))


def test_masses(cosmo, ics):
    rho_crit = 2.77536627e11 * FLAMINGO.h ** 2 / 1e10  # 1e10 Msun / Mpc^3
    total = ics.dark_matter.mass.sum() + ics.gas.mass.sum()
    assert total == pytest.approx(0.306 * rho_crit * 150.0 ** 3, rel=1e-6)
    assert ics.gas.mass[0] / ics.dark_matter.mass[0] == pytest.approx(0.0486 / 0.2574, rel=1e-12)
    for n, m_paper in ((64, 8e10), (128, 1e10)):
        m_gas = 0.0486 * rho_crit * 1e10 * (150.0 / n) ** 3
        assert m_gas == pytest.approx(m_paper, rel=0.02)
    assert np.all((ics.gas.pos >= 0) & (ics.gas.pos < 150.0))
    assert len(np.unique(np.concatenate([ics.gas.ids, ics.dark_matter.ids]))) == 2 * 8 ** 3


def test_gas_temperature_and_energy(cosmo, ics):
    zd = 137.0 * (0.0486 * 0.681 ** 2 / 0.022) ** 0.4 - 1.0
    assert gas_temperature(63.0, 0.0486, 0.681) == pytest.approx(2.7255 * 64.0 ** 2 / (1.0 + zd), rel=1e-12)
    assert gas_temperature(300.0, 0.0486, 0.681) == pytest.approx(2.7255 * 301.0, rel=1e-12)
    assert ics.temperature == pytest.approx(80.70, abs=0.01)
    mu = mean_molecular_weight(0.76)
    u_phys = (const.k_B * ics.temperature * u.K / ((5.0 / 3.0 - 1.0) * mu * const.m_p)).to_value("km2/s2")
    # Stored comoving: u_c = a^(3 (gamma - 1)) u = a^2 u.
    assert ics.gas.internal_energy[0] == pytest.approx(u_phys * ics.a ** 2, rel=1e-12)
    with pytest.raises(ValueError, match="temperature"):
        make_cosmological_ics(cosmo, ICParameters(box=150.0, n=8, temperature=-5.0))


def curl_fd(f, pos, eps):
    """Central-difference curl of a field function at pos."""
    J = np.empty((pos.shape[0], 3, 3))
    for j in range(3):
        d = np.zeros(3)
        d[j] = eps
        J[:, :, j] = (f(pos + d) - f(pos - d)) / (2.0 * eps)
    return np.stack([J[:, 2, 1] - J[:, 1, 2], J[:, 0, 2] - J[:, 2, 0], J[:, 1, 0] - J[:, 0, 1]], axis=1), \
        J[:, 0, 0] + J[:, 1, 1] + J[:, 2, 2]


@pytest.mark.parametrize("kind, axis, sign", [("helical", 0, 1), ("helical", 1, 1), ("helical", 2, 1),
                                              ("eq39", 2, -1)])
def test_beltrami_seed(kind, axis, sign):
    L, n_waves, target = 150.0, 10, 1e-6
    pos = np.random.default_rng(3).uniform(0, L, (2000, 3))
    B = beltrami_seed(pos, L, n_waves, target, kind=kind, axis=axis)
    B_int = COSMO_UNITS.magnetic_field_from(target)
    assert np.sqrt(np.mean(np.sum(B * B, axis=1))) == pytest.approx(B_int, rel=1e-12)
    k = 2.0 * math.pi * n_waves / L
    f = lambda x: beltrami_shape(x, L, n_waves, kind=kind, axis=axis)
    curl, div = curl_fd(f, pos[:50], 1e-5)
    np.testing.assert_allclose(curl, sign * k * f(pos[:50]), atol=1e-6 * k)
    assert np.abs(div).max() < 1e-6 * k
    # n_waves periods across the box along the axis.
    shift = np.zeros(3)
    shift[axis] = L / n_waves
    np.testing.assert_allclose(f(pos[:50] + shift), f(pos[:50]), atol=1e-12)
    if kind == "helical":
        np.testing.assert_allclose(np.sum(B * B, axis=1), B_int ** 2, rtol=1e-12)


def test_seed_rejects_bad_input():
    pos = np.zeros((4, 3))
    with pytest.raises(ValueError, match="n_waves"):
        beltrami_seed(pos, 1.0, 0)
    with pytest.raises(ValueError, match="kind"):
        beltrami_seed(pos, 1.0, 1, kind="abc")
    with pytest.raises(ValueError, match="axis"):
        beltrami_seed(pos, 1.0, 1, kind="helical", axis=3)


def test_a_exponents_agree_with_declared_fields():
    table = a_exponents(5.0 / 3.0)
    assert table["InternalEnergies"] == pytest.approx(-2.0)
    assert table["Pressures"] == pytest.approx(-5.0)
    specs = {s.snapshot_name: s for s in GAS_CORE_FIELDS + DIRECT_INDUCTION_FIELDS + INDUCTION_TERM_FIELDS
             if s.snapshot_name}
    for name in ("Coordinates", "Velocities", "Masses", "ParticleIDs", "SmoothingLengths", "Densities",
                 "MagneticFluxDensities", "MagneticFluxDensitiesOverDensities", "MagneticDivergences",
                 "MagneticFluxCurl", "MagneticFluxDensityLaplacians"):
        assert specs[name].a_exponent == table[name], name


def test_comoving_timesteps():
    a, h_c = 0.1, 0.5
    # Physical h = a h_c; dt = C h / v.
    assert cfl_timestep(a, np.array([h_c, 2 * h_c]), np.array([10.0, 10.0]), 0.2) == pytest.approx(0.2 * a * h_c / 10.0)
    assert cfl_timestep(a, h_c, np.zeros(3)) == math.inf
    assert resistive_timestep(a, np.array([h_c]), 0.02, 0.1) == pytest.approx(0.1 * (a * h_c) ** 2 / 0.02)
    g_c = np.array([[3.0, 4.0, 0.0]])  # |grad Phi_c| = 5, physical |g| = 5 / a^2
    assert gravity_timestep(a, 0.01, g_c, 0.025) == pytest.approx(math.sqrt(2 * 0.025 * a * 0.01 / (5.0 / a ** 2)))


def test_physical_signal_speed_scalings():
    """c_s^2 = gamma (gamma - 1) u with u = a^-2 u_c (gamma = 5/3); v_A^2 = B^2 / (mu0 rho)
    with B = a^-2 B_c, rho = a^-3 rho_c, i.e. v_A ~ a^-1/2 at fixed comoving values."""
    g, u_c, rho_c, mu0 = 5.0 / 3.0, np.array([4.0]), np.array([2.0]), 3.0
    B_c = np.array([[0.0, 6.0, 0.0]])
    for a in (1.0, 0.1):
        cs2 = g * (g - 1.0) * u_c / a ** 2
        vA2 = (36.0 / a ** 4) / (mu0 * rho_c / a ** 3)
        assert physical_signal_speed(a, u_c, rho_c, B_c, mu0, g)[0] == pytest.approx(math.sqrt(cs2[0] + vA2[0]), rel=1e-14)
