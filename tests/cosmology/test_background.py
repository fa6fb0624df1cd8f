"""Background tables against direct adaptive quadrature, closed forms and astropy.

Expected answers: t(a) = int_0^a da' / (a' H), drift = int da / (a^3 H), kick =
int da / (a^2 H), hydro kick = int da a^(2 - 3 gamma) / H, each by scipy.integrate.quad
at epsrel 1e-13 (tolerance asked: 1e-8 relative); Einstein-de Sitter closed forms;
the LambdaCDM growth integral D = 5/2 Omega_m E int_0^a da' / (a' E)^3.
"""
import math

import pytest
from scipy import integrate

from cosmo_spmhd.cosmology.comoving import expansion_timestep
from cosmo_spmhd.cosmology.background import FLAMINGO, FLAMINGO_OMEGA_LAMBDA, Cosmology, CosmologyParameters

A_TEST = [1.0 / 64.0, 0.0371, 0.1, 0.33, 0.5, 0.9, 1.0]


def quad(f, lo, hi):
    val, _ = integrate.quad(f, lo, hi, epsabs=0.0, epsrel=1e-13, limit=500)
    return val


@pytest.fixture(scope="module")
def cosmologies():
    w0wa = CosmologyParameters(h=0.7, Omega_cdm=0.25, Omega_b=0.05, w0=-0.9, wa=0.2)
    return {
        "flamingo": Cosmology(FLAMINGO),
        "flamingo_norad": Cosmology(FLAMINGO, radiation=False),
        "w0wa": Cosmology(w0wa),
    }


@pytest.mark.parametrize("name", ["flamingo", "flamingo_norad", "w0wa"])
def test_time_and_factors_against_quad(cosmologies, name):
    c = cosmologies[name]
    H = lambda a: float(c.H(a))
    for a in A_TEST:
        t_ref = quad(lambda x: 1.0 / (x * H(x)), 0.0, a)
        assert c.time(a) == pytest.approx(t_ref, rel=1e-8)
        # a(t) inverts t(a): feed the quadrature time back in.
        assert c.scale_factor(t_ref) == pytest.approx(a, rel=1e-8)
    for a0, a1 in [(1.0 / 64.0, 1.0 / 11.0), (0.02, 0.021), (0.1, 1.0), (1.0 / 64.0, 1.0)]:
        assert c.drift_factor(a0, a1) == pytest.approx(
            quad(lambda x: 1.0 / (x ** 3 * H(x)), a0, a1), rel=1e-8)
        assert c.kick_factor(a0, a1) == pytest.approx(
            quad(lambda x: 1.0 / (x ** 2 * H(x)), a0, a1), rel=1e-8)
        g = 1.4
        assert c.hydro_kick_factor(a0, a1, g) == pytest.approx(
            quad(lambda x: x ** (2.0 - 3.0 * g) / H(x), a0, a1), rel=1e-8)


def test_age_matches_astropy(cosmologies):
    import astropy.units as u

    c = cosmologies["flamingo"]
    age = (c.astropy.age(0.0) / c.units.time).to_value(u.dimensionless_unscaled)
    assert c.time(1.0) == pytest.approx(age, rel=1e-8)


def test_einstein_de_sitter_closed_forms():
    eds = Cosmology(CosmologyParameters(h=0.7, Omega_cdm=1.0, Omega_b=0.0, Omega_lambda=0.0),
                    radiation=False)
    H0 = eds.H0
    assert H0 == pytest.approx(70.0, rel=1e-14)
    for a in [0.01, 0.2, 1.0]:
        assert eds.time(a) == pytest.approx(2.0 / (3.0 * H0) * a ** 1.5, rel=1e-10)
        assert eds.growth_factor(a) == pytest.approx(a, rel=1e-9)
        assert eds.growth_rate(a) == pytest.approx(1.0, rel=1e-9)
        assert eds.second_order_growth_factor(a) == pytest.approx(-3.0 / 7.0 * a * a, rel=1e-9)
        assert eds.second_order_growth_rate(a) == pytest.approx(2.0, rel=1e-9)
    a0, a1 = 0.02, 0.5
    assert eds.drift_factor(a0, a1) == pytest.approx(2.0 / H0 * (a0 ** -0.5 - a1 ** -0.5), rel=1e-10)
    assert eds.kick_factor(a0, a1) == pytest.approx(2.0 / H0 * (a1 ** 0.5 - a0 ** 0.5), rel=1e-10)


@pytest.mark.parametrize("Omega_lambda", [None, 0.6])  # flat, and open (Omega_k = 0.1)
def test_growth_against_lcdm_integral(Omega_lambda):
    p = CosmologyParameters(h=0.681, Omega_cdm=0.2574, Omega_b=0.0486, Omega_lambda=Omega_lambda)
    c = Cosmology(p, radiation=False)
    Om, Ol = p.Omega_m, c.astropy.Ode0
    Ok = 1.0 - Om - Ol
    E = lambda a: math.sqrt(Om / a ** 3 + Ok / a ** 2 + Ol)
    for a in A_TEST:
        I = quad(lambda x: 1.0 / (x * E(x)) ** 3, 0.0, a)
        D_ref = 2.5 * Om * E(a) * I
        assert c.growth_factor(a) == pytest.approx(D_ref, rel=1e-8)
        # f = dlnE/dlna + 1 / (a^2 E^3 I), differentiating the integral form.
        dlnE = -(3.0 * Om / a ** 3 + 2.0 * Ok / a ** 2) / (2.0 * E(a) ** 2)
        f_ref = dlnE + 1.0 / (a * a * E(a) ** 3 * I)
        assert c.growth_rate(a) == pytest.approx(f_ref, rel=1e-7)


def test_flamingo_preset():
    c = Cosmology(FLAMINGO)
    assert c.astropy.Ode0 == pytest.approx(FLAMINGO_OMEGA_LAMBDA, abs=2e-7)
    assert c.astropy.Om0 == pytest.approx(0.306, rel=1e-14)
    assert c.H0 == pytest.approx(68.1, rel=1e-13)
    attrs = c.swift_attributes(1.0 / 64.0, 1.0 / 64.0, 1.0)
    assert attrs["Redshift"] == pytest.approx(63.0)
    assert attrs["Omega_cdm"] == pytest.approx(0.2574, rel=1e-12)


def test_expansion_cap_is_exact(cosmologies):
    c = cosmologies["flamingo"]
    a = 0.05
    dt = expansion_timestep(c, a, max_dlna=0.02)
    assert math.log(c.scale_factor(c.time(a) + dt) / a) == pytest.approx(0.02, rel=1e-9)


def test_bad_input_names_the_parameter(cosmologies):
    c = cosmologies["flamingo"]
    with pytest.raises(ValueError, match="a ="):
        c.time(1e-5)
    with pytest.raises(ValueError, match="gamma"):
        c.hydro_kick_factor(0.1, 0.2, 1.0)
    with pytest.raises(ValueError, match="h ="):
        Cosmology(CosmologyParameters(h=-0.7, Omega_cdm=0.3, Omega_b=0.0))
    with pytest.raises(ValueError, match="max_dlna"):
        expansion_timestep(c, 0.1, 0.0)
