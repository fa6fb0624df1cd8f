"""The Taylor-corrected Ohmic operator (MHD:ohmic_operator = 'taylor_corrected',
mhd/consistent_ohmic.py): exact for linear fields and |x|^2 on any load, accurate
pointwise on a disordered one where the Brookshaw form is not, a mode that decays at the
operator's own rate (no noise-driven slow-down), a stable spectrum inside its Gershgorin
bound, and the same term in the explicit and the RKL2 integrators. Its fourth-order form
('taylor_fourth_order'): the smooth mode's diffusion error O(h^4) where L's is O(h^2), a
stable spectrum inside its own bound."""
import numpy as np
import pytest
from scipy.linalg import expm

from cosmo_spmhd.mhd.consistent_ohmic import (fourth_order_bound_factor, laplacian_coefficients,
                                              quartic_moments)
from cosmo_spmhd.mhd.direct_induction import rates_on_load
from cosmo_spmhd.mhd.super_step import collatz_wielandt_bound, gershgorin_rows, ohmic_rate
from ics.magnetic import beltrami

from .conftest import disordered_load


@pytest.fixture(scope="module")
def load():
    return disordered_load(8, seed=3)


def _kappa(load, *floor):
    off, nbr = load.pairs.offsets, load.pairs.nbr
    kappa = np.empty(nbr.shape[0])
    coef = np.empty(nbr.shape[0])
    fallback = np.empty(load.pos.shape[0], dtype=np.int8)
    k = load.kernel
    laplacian_coefficients(k.kid, k.gamma, load.pos, load.mass, load.h, load.rho, load.box,
                           off, nbr, np.ones(load.pos.shape[0]), kappa, coef, fallback, *floor)
    assert np.array_equal(coef, kappa)       # unit row scale
    return kappa, fallback


def _separations(load):
    off, nbr = load.pairs.offsets, load.pairs.nbr
    a = np.repeat(np.arange(load.pos.shape[0]), np.diff(off))
    dx = load.pos[nbr] - load.pos[a]
    dx -= load.box * np.rint(dx / load.box)
    return a, dx


def _matrix(load, kappa):
    """L as a dense matrix: (L f)_a = sum_b kappa_ab (f_b - f_a)."""
    n = load.pos.shape[0]
    A = np.zeros((n, n))
    a, _ = _separations(load)
    np.add.at(A, (a, load.pairs.nbr), kappa)
    A[np.arange(n), np.arange(n)] -= np.bincount(a, kappa, n)
    return A


def test_exact_for_linear_fields_and_r2(load):
    kappa, fallback = _kappa(load)
    assert fallback.sum() == 0
    a, dx = _separations(load)
    n = load.pos.shape[0]
    first = np.stack([np.bincount(a, kappa * dx[:, i], n) for i in range(3)], 1)
    second = np.bincount(a, kappa * 0.5 * (dx * dx).sum(1), n)
    scale = np.bincount(a, np.abs(kappa) * np.sqrt((dx * dx).sum(1)), n)
    assert np.abs(first).max() < 1e-11 * scale.max()
    assert np.abs(second - 3.0).max() < 1e-11


def test_response_floor_scales_only_the_lopsided_rows_and_keeps_them_linear_exact(load):
    """n'_a = 3 / max(response, floor m2_a): a row below the floor is its unfloored row times
    c_a = response / (floor m2_a) < 1 (kappa is linear in n'), still exact for linear fields,
    reading |x|^2 / 2 with weight c_a; every other row is bitwise the unfloored one. The
    default floor (0.25) touches no row of this load (response / m2 is 0.956-1.011 on it);
    0.98 is raised here only to floor some."""
    a, dx = _separations(load)
    n = load.pos.shape[0]
    free, _ = _kappa(load, 0.0)
    assert np.array_equal(_kappa(load)[0], free)
    kappa, _ = _kappa(load, 0.98)
    second = np.bincount(a, kappa * 0.5 * (dx * dx).sum(1), n) / 3.0
    floored = second < 1.0 - 1e-12
    assert 0 < floored.sum() < n // 2
    assert np.all(second > 0.0) and np.all(second < 1.0 + 1e-11)
    rows = floored[a]
    assert np.array_equal(kappa[~rows], free[~rows])
    np.testing.assert_allclose(kappa[rows], (second[a] * free)[rows], rtol=1e-10,
                               atol=1e-12 * np.abs(free).max())
    first = np.stack([np.bincount(a, kappa * dx[:, i], n) for i in range(3)], 1)
    scale = np.bincount(a, np.abs(kappa) * np.sqrt((dx * dx).sum(1)), n)
    assert np.abs(first).max() < 1e-11 * scale.max()


def test_pointwise_error_on_a_smooth_field_far_below_brookshaw(load):
    """On the disordered load the Brookshaw form's first-order Taylor term dominates its
    pointwise error; without it the error is the second-order remainder."""
    kappa, _ = _kappa(load)
    B = beltrami(load.pos, 1.0, 1.0)
    exact = -B                           # k = 1
    got = np.empty_like(B)
    ohmic_rate(load.pairs.offsets, load.pairs.nbr, -kappa, B, got)    # sum kappa (B_b - B_a)
    ref = rates_on_load(load, B, np.zeros_like(B), eta=1.0, normalised_laplacian=True)
    brook = ref["ohm"] * load.rho[:, None]           # eta lap B / rho, eta = 1
    err = np.sqrt(((got - exact) ** 2).sum() / (exact ** 2).sum())
    err_b = np.sqrt(((brook - exact) ** 2).sum() / (exact ** 2).sum())
    assert err_b > 0.2                   # measured 0.25 on this load (8 % density scatter)
    assert err < 0.4 * err_b             # measured 0.078


def test_mode_decays_at_the_operator_s_rate_without_noise_slow_down(load):
    """The Brookshaw operator couples the smooth mode to particle-scale noise, which slows
    the mode's decay below its one-pass rate (second-order perturbation); measured on the
    dense matrix exponential of each operator acting on b = B / rho."""
    kappa, _ = _kappa(load)
    rho, V = load.rho, load.volume
    Bm = beltrami(load.pos, 1.0, 1.0)
    norm = (V[:, None] * Bm * Bm).sum()

    def rates(A):
        Ab = np.diag(1.0 / rho) @ A @ np.diag(rho)
        one_pass = (V[:, None] * (A @ Bm) * Bm).sum() / norm
        T = 1.0
        b = expm(Ab * T) @ (Bm / rho[:, None])
        amp = (V[:, None] * (b * rho[:, None]) * Bm).sum() / norm
        return one_pass, np.log(amp) / T

    taylor_pass, taylor_rate = rates(_matrix(load, kappa))
    # The Brookshaw operator's matrix from the pass's pair coefficients.
    split = rates_on_load(load, np.zeros((load.pos.shape[0], 3)), np.zeros((load.pos.shape[0], 3)),
                          eta=1.0, normalised_laplacian=True, split=True)
    coef = split["ohm_coef"]                 # rate = sum_b c (B_a - B_b), c = -kappa / rho_a
    a, _ = _separations(load)
    brook_pass, brook_rate = rates(_matrix(load, -coef * rho[a]))
    brook_shift = brook_rate - brook_pass
    taylor_shift = taylor_rate - taylor_pass
    assert brook_shift > 0.007               # the slow-down: measured +0.0097 on this load
    assert abs(taylor_shift) < 0.15 * brook_shift   # measured +0.0008
    assert abs(taylor_rate + 1.0) < abs(brook_rate + 1.0)


def test_spectrum_stable_and_inside_the_gershgorin_bound(load):
    kappa, _ = _kappa(load)
    rho = load.rho
    a, _ = _separations(load)
    A = np.diag(1.0 / rho) @ _matrix(load, kappa) @ np.diag(rho)
    lam = np.linalg.eigvals(A)
    coef = -kappa / rho[a]
    rows = np.empty(rho.shape[0])
    gershgorin_rows(load.pairs.offsets, load.pairs.nbr, coef, rho, rows)
    assert lam.real.max() < 1e-9 * rows.max()
    assert np.abs(lam).max() <= rows.max() * (1 + 1e-12)


def _quartic(load, kappa):
    q = np.empty(load.pos.shape[0])
    quartic_moments(load.pos, load.box, load.pairs.offsets, load.pairs.nbr, kappa, q)
    return q


def _mode_diffusion_errors(load):
    """Relative error of the k = 1 Beltrami mode's diffusion rate (volume-weighted
    projection of the operator on the mode) under L and under L - q L(L)."""
    kappa, _ = _kappa(load)
    q = _quartic(load, kappa)
    off, nbr = load.pairs.offsets, load.pairs.nbr
    B = beltrami(load.pos, 1.0, 1.0)
    first = np.empty_like(B)
    ohmic_rate(off, nbr, -kappa, B, first)                 # L B
    second = np.empty_like(B)
    ohmic_rate(off, nbr, -kappa, first, second)            # L (L B)
    V = load.volume[:, None]
    norm = -(V * B * B).sum()                              # the exact -k^2 |B|^2, k = 1
    return ((V * first * B).sum() / norm - 1.0,
            (V * (first - q[:, None] * second) * B).sum() / norm - 1.0)


def test_fourth_order_form_diffuses_a_smooth_mode_with_an_h4_error(load):
    """L's error on the smooth mode is O(h^2): -5.6 % at 8^3 and -1.5 % at 16^3 on these
    loads (ratio 3.9); the deferred correction leaves -0.35 % and -0.015 % (ratio 23)."""
    coarse = _mode_diffusion_errors(load)
    fine = _mode_diffusion_errors(disordered_load(16, seed=3))
    for l2, l4 in (coarse, fine):
        assert l2 < 0.0
        assert abs(l4) < 0.1 * abs(l2)
    assert 3.0 < coarse[0] / fine[0] < 5.0
    assert abs(coarse[1] / fine[1]) > 10.0


def test_fourth_order_spectrum_stable_and_inside_its_bound(load):
    """A - (q / eta) A^2 with A the Taylor operator on b = B / rho: every decay rate >= 0,
    and |lambda| below the Gershgorin rows the explicit step and RKL2 use
    (``fourth_order_bound_factor``)."""
    kappa, _ = _kappa(load)
    q = _quartic(load, kappa)
    rho = load.rho
    a, _ = _separations(load)
    L = _matrix(load, kappa)
    A4 = np.diag(1.0 / rho) @ (L - q[:, None] * (L @ L)) @ np.diag(rho)
    lam = np.linalg.eigvals(A4)
    rows = np.empty(rho.shape[0])
    gershgorin_rows(load.pairs.offsets, load.pairs.nbr, -kappa / rho[a], rho, rows)
    bound = rows * fourth_order_bound_factor(q, float(rows.max()), 1.0)
    assert lam.real.max() < 1e-9 * bound.max()
    assert np.abs(lam).max() <= bound.max() * (1 + 1e-12)
    # stiffer than L, as the stage count of RKL2 must follow
    assert np.abs(lam).max() > np.abs(np.linalg.eigvals(np.diag(1.0 / rho) @ L @ np.diag(rho))).max()


# Measured on this 8^3 load: Collatz-Wielandt / |lambda| = 1.43 (Taylor) and 1.65
# (fourth-order), against Gershgorin / |lambda| = 1.65 and 1.99. On the Roberts-advected
# 24^3 load at t = 35 the fourth-order figures are 1.24 and 2.54 (148 and 301 against 119).
TIGHTNESS = {False: 1.5, True: 1.75}


@pytest.mark.parametrize("fourth_order", [False, True])
def test_collatz_wielandt_bound_covers_the_spectrum_and_is_tighter(load, fourth_order):
    """The stage count's bound (super_step.collatz_wielandt_bound): never below the largest
    |lambda| of the operator (dense eigenvalues), never above the Gershgorin-based one, and
    close to |lambda| where the Gershgorin rows of the fourth-order form are loose by the
    square of their spread."""
    kappa, _ = _kappa(load)
    q = _quartic(load, kappa)
    rho = load.rho
    a, _ = _separations(load)
    L = _matrix(load, kappa)
    coef = -kappa / rho[a]
    A = L - q[:, None] * (L @ L) if fourth_order else L
    lam = np.abs(np.linalg.eigvals(np.diag(1.0 / rho) @ A @ np.diag(rho))).max()
    rows = np.empty(rho.shape[0])
    gershgorin_rows(load.pairs.offsets, load.pairs.nbr, coef, rho, rows)
    if fourth_order:
        rows *= fourth_order_bound_factor(q, float(rows.max()), 1.0)
    cw = collatz_wielandt_bound(load.pairs.offsets, load.pairs.nbr, coef, rho, lambda x: x,
                                lambda x: x, q if fourth_order else None, 1.0)
    assert lam <= cw * (1 + 1e-12)
    assert cw < 0.9 * rows.max()
    assert cw < TIGHTNESS[fourth_order] * lam
