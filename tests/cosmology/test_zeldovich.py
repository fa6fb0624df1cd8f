"""Zel'dovich pancake and 2LPT against analytic answers.

Known answers:
- one mode delta(q) = A cos(k q_x) (at D1 = 1): psi1 = -A sin(k q_x) / k along x, so
  x = q - D A sin(k q) / k and u = a H f D psi1; shell crossing at D A = 1;
- the second-order displacement of one plane wave is zero (its source
  sum_{i<j} phi_ii phi_jj - phi_ij^2 vanishes identically);
- two crossed waves A cos(k1 x) + B cos(k2 y): lap phi2 = A B cos(k1 x) cos(k2 y), so
  psi2 = A B / (k1^2 + k2^2) (k1 sin(k1 x) cos(k2 y), k2 cos(k1 x) sin(k2 y), 0);
- perpendicular waves in EdS: the k_x + k_y density mode carries F2 = 5/7 (2LPT) or 1/2
  (Zel'dovich), Eulerian perturbation theory;
- before shell crossing the 1D force is exact, dp/dt = (3/2) H0^2 Omega_m (x - q) / a,
  and the Zel'dovich solution is an exact trajectory: a leapfrog with the tabulated
  drift/kick factors from z = 63 must land on it (asked: within 1 % of the displacement).
"""
import math

import numpy as np
import pytest

from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology, CosmologyParameters
from ics.cosmological import ICParameters, lattice, make_cosmological_ics
from ics.gaussian_field import GridSpec, from_real_space
from ics.lpt import first_order_displacement, on_lattice, second_order_displacement

N, BOX = 16, 100.0
MODE = 1
K = 2.0 * math.pi * MODE / BOX


@pytest.fixture(scope="module")
def cosmo():
    return Cosmology(FLAMINGO)


def plane_wave(grid, A):
    q = lattice(grid.n, grid.box, 0.0).reshape(grid.n, grid.n, grid.n, 3)
    return from_real_space(grid, A * np.cos(K * q[..., 0])), q


def test_single_wave_has_no_second_order_displacement():
    grid = GridSpec(N, BOX)
    delta_k, _ = plane_wave(grid, 0.7)
    psi1 = [on_lattice(grid, c) for c in first_order_displacement(grid, delta_k)]
    psi2 = [on_lattice(grid, c) for c in second_order_displacement(grid, delta_k)]
    scale = max(np.abs(c).max() for c in psi1) ** 2 * K
    assert max(np.abs(c).max() for c in psi2) < 1e-14 * scale


def test_two_crossed_waves_second_order():
    grid = GridSpec(N, BOX)
    A, B, k1, k2 = 0.3, 0.5, 2.0 * math.pi / BOX, 2.0 * 2.0 * math.pi / BOX
    for shift in (0.0, 0.5):  # also on the offset (gas) lattice
        q = lattice(N, BOX, shift).reshape(N, N, N, 3)
        q0 = lattice(N, BOX, 0.0).reshape(N, N, N, 3)
        delta_k = from_real_space(grid, A * np.cos(k1 * q0[..., 0]) + B * np.cos(k2 * q0[..., 1]))
        psi2 = [on_lattice(grid, c, shift) for c in second_order_displacement(grid, delta_k)]
        x, y = q[..., 0], q[..., 1]
        c = A * B / (k1 * k1 + k2 * k2)
        expected = [c * k1 * np.sin(k1 * x) * np.cos(k2 * y), c * k2 * np.cos(k1 * x) * np.sin(k2 * y),
                    np.zeros_like(x)]
        for got, exp in zip(psi2, expected):
            assert np.abs(got - exp).max() < 1e-12 * c * k2


def pancake_ics(cosmo, a_cross, lpt_order, gas=False):
    """One mode whose shell crossing happens at a_cross."""
    grid = GridSpec(N, BOX)
    D_cross = float(cosmo.growth_factor(a_cross) / cosmo.growth_factor(1.0))
    A = 1.0 / D_cross
    delta_k, _ = plane_wave(grid, A)
    p = ICParameters(box=BOX, n=N, z_start=63.0, lpt_order=lpt_order, gas=gas, B_rms_comoving_uG=0.0)
    return make_cosmological_ics(cosmo, p, delta_k=delta_k), A


@pytest.mark.parametrize("order", [1, 2])
def test_pancake_ics_match_zeldovich(cosmo, order):
    ics, A = pancake_ics(cosmo, a_cross=0.5, lpt_order=order, gas=True)
    a = ics.a
    D = float(cosmo.growth_factor(a) / cosmo.growth_factor(1.0))
    aHf = a * float(cosmo.H(a)) * float(cosmo.growth_rate(a))
    for species, shift in ((ics.dark_matter, 0.0), (ics.gas, 0.5)):
        q = lattice(N, BOX, shift)
        psi = -A * np.sin(K * q[:, 0]) / K
        dx = (species.pos[:, 0] - q[:, 0] + 0.5 * BOX) % BOX - 0.5 * BOX
        assert np.abs(dx - D * psi).max() < 1e-10 * np.abs(D * psi).max()
        assert np.abs(species.vel[:, 0] - aHf * D * psi).max() < 1e-10 * np.abs(aHf * D * psi).max()
        assert np.abs(species.pos[:, 1:] - q[:, 1:]).max() < 1e-10 * BOX
        assert np.abs(species.vel[:, 1:]).max() < 1e-10 * np.abs(aHf * D * psi).max()


def test_pancake_leapfrog_follows_zeldovich(cosmo):
    a_cross = 0.5
    ics, A = pancake_ics(cosmo, a_cross, lpt_order=1)
    q = lattice(N, BOX, 0.0)[:, 0]
    a0 = ics.a
    x = q + (ics.dark_matter.pos[:, 0] - q + 0.5 * BOX) % BOX - 0.5 * BOX  # unwrapped
    p = a0 * ics.dark_matter.vel[:, 0]  # canonical momentum p = a u
    C = 1.5 * cosmo.H0 ** 2 * float(cosmo.astropy.Om0)
    a_end = 0.8 * a_cross  # D A = 0.8: displacement close to crossing
    n_steps = 400
    lna = np.linspace(math.log(a0), math.log(a_end), n_steps + 1)
    for i in range(n_steps):
        a_i, a_j = math.exp(lna[i]), math.exp(lna[i + 1])
        a_h = math.exp(0.5 * (lna[i] + lna[i + 1]))
        p += C * (x - q) * cosmo.kick_factor(a_i, a_h)
        x += p * cosmo.drift_factor(a_i, a_j)
        p += C * (x - q) * cosmo.kick_factor(a_h, a_j)
    D = float(cosmo.growth_factor(a_end) / cosmo.growth_factor(1.0))
    psi = -A * np.sin(K * q) / K
    disp_err = np.abs((x - q) - D * psi).max() / np.abs(D * psi).max()
    u_expected = a_end * float(cosmo.H(a_end) * cosmo.growth_rate(a_end)) * D * psi
    vel_err = np.abs(p / a_end - u_expected).max() / np.abs(u_expected).max()
    assert disp_err < 0.01
    assert vel_err < 0.01


@pytest.mark.parametrize("order, F2", [(1, 0.5), (2, 5.0 / 7.0)])
def test_second_order_density_of_crossed_waves(order, F2):
    """Eulerian perturbation theory: for perpendicular waves A cos(k x) + A cos(k y) in EdS,
    the mode k_x + k_y of delta is 2 F2 D^2 A^2 / 4 with F2 = 5/7 (exact second order);
    the Zel'dovich approximation has F2 = 1/2 (e.g. Bernardeau et al. 2002, section 2.4).
    The density mode is the exact Fourier sum over particles, (1/N_p) sum_p exp(-i k x_p)."""
    eds = Cosmology(CosmologyParameters(h=0.7, Omega_cdm=1.0, Omega_b=0.0, Omega_lambda=0.0),
                    radiation=False)
    grid = GridSpec(N, BOX)
    q0 = lattice(N, BOX, 0.0).reshape(N, N, N, 3)
    D = 1.0 / 64.0  # EdS: D = a at z = 63
    A = 2e-3 / D    # D A = 2e-3: higher orders enter at ~(D A)^2 ~ 1e-6 relative
    delta_k = from_real_space(grid, A * (np.cos(K * q0[..., 0]) + np.cos(K * q0[..., 1])))
    p = ICParameters(box=BOX, n=N, z_start=63.0, lpt_order=order, gas=False)
    x = make_cosmological_ics(eds, p, delta_k=delta_k).dark_matter.pos
    mode = np.mean(np.exp(-1j * K * (x[:, 0] + x[:, 1])))
    expected = 2.0 * F2 * (D * A) ** 2 / 4.0
    assert abs(mode.imag) < 1e-12
    assert mode.real == pytest.approx(expected, rel=1e-4)
