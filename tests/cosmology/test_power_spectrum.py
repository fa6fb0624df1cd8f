"""Linear power spectrum: EH98 limits, sigma_8 against direct integrals.

Known answers: T(k -> 0) = 1; EH98's own approximate sound horizon (their eq. 26) is
within 2 % of the exact eq. 6 (stated in EH98 section 4); sigma(R) by the library's
fixed Simpson rule equals the adaptive scipy.integrate.quad integral of
k^2 P(k) W^2(kR) / (2 pi^2) (asked: 1 %); the discrete mode sum over a periodic grid,
sum_k P(k) W^2(kR) / V, is the same integral (1 %).
"""
import math

import numpy as np
import pytest
from scipy import integrate

from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology, CosmologyParameters
from ics.gaussian_field import GridSpec
from ics.power_spectrum import LinearPowerSpectrum, tophat_window


@pytest.fixture(scope="module")
def cosmo():
    return Cosmology(FLAMINGO)


def sigma_by_quad(P, R):
    f = lambda lnk: (math.exp(lnk) ** 3 * float(P(math.exp(lnk))) * float(tophat_window(math.exp(lnk) * R)) ** 2
                     / (2.0 * math.pi ** 2))
    val, _ = integrate.quad(f, math.log(1e-6), math.log(200.0 / R), epsabs=0.0, epsrel=1e-10,
                            limit=2000)
    return math.sqrt(val)


def test_transfer_function_limits(cosmo):
    P = LinearPowerSpectrum(cosmo)
    assert float(P.eh.transfer_function(1e-5)) == pytest.approx(1.0, abs=1e-3)
    assert float(P.eh.transfer_function_no_wiggle(1e-5)) == pytest.approx(1.0, abs=1e-3)
    om, ob = P.eh.omhh, P.eh.omhh * P.eh.f_baryon
    s_fit = 44.5 * math.log(9.83 / om) / math.sqrt(1.0 + 10.0 * ob ** 0.75)
    assert P.eh.sound_horizon == pytest.approx(s_fit, rel=0.02)
    # The wiggles oscillate about the no-wiggle shape.
    k = np.linspace(0.02, 0.4, 2000)
    ratio = P.eh.transfer_function(k) / P.eh.transfer_function_no_wiggle(k)
    assert abs(ratio.mean() - 1.0) < 0.01
    assert 0.02 < ratio.max() - 1.0 < 0.1


def test_sigma8_from_A_s_against_quad(cosmo):
    P = LinearPowerSpectrum(cosmo, normalisation="A_s")
    R8 = 8.0 / FLAMINGO.h
    assert P.sigma_8 == pytest.approx(sigma_by_quad(P, R8), rel=1e-6)
    # Schaye et al. (2023) quote sigma_8 = 0.807 for FLAMINGO with a 0.06 eV neutrino; ours
    # treats it as cold (about +2 % in sigma_8) and EH98 is a few-per-cent fit.
    assert P.sigma_8 == pytest.approx(0.807, rel=0.04)
    # Growth scaling: sigma at z = 63 is sigma_8 D(1/64) / D(1).
    a = 1.0 / 64.0
    assert P.sigma(R8, a) == pytest.approx(
        P.sigma_8 * float(cosmo.growth_factor(a) / cosmo.growth_factor(1.0)), rel=1e-12)


def test_sigma8_normalisation():
    p = CosmologyParameters(h=0.7, Omega_cdm=0.25, Omega_b=0.05, n_s=0.96, sigma_8=0.8)
    P = LinearPowerSpectrum(Cosmology(p), normalisation="sigma_8", wiggles=False)
    assert sigma_by_quad(P, 8.0 / 0.7) == pytest.approx(0.8, rel=1e-6)


def test_sigma8_as_grid_mode_sum(cosmo):
    P = LinearPowerSpectrum(cosmo)
    grid = GridSpec(128, 600.0)  # k_f = 0.0105 /Mpc, k_Nyq = 0.67 /Mpc
    k = np.sqrt(grid.k_squared())
    R8 = 8.0 / FLAMINGO.h
    weight = np.full(k.shape, 2.0)
    weight[:, :, 0] = weight[:, :, -1] = 1.0
    var = np.sum(weight * P(k) * tophat_window(k * R8) ** 2) / grid.box ** 3
    assert math.sqrt(var) == pytest.approx(P.sigma_8, rel=0.01)


def test_bad_normalisation(cosmo):
    with pytest.raises(ValueError, match="normalisation"):
        LinearPowerSpectrum(cosmo, normalisation="amplitude")
    with pytest.raises(ValueError, match="sigma_8"):
        LinearPowerSpectrum(cosmo, normalisation="sigma_8")
