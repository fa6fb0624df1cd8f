"""The Ohmic operator that the induction pass exports for RKL2 super steps
(``MHD:diffusion_integrator = 'rkl2'``): it is the pass's own Ohmic term, it conserves the
flux where eq. 19 does, its Gershgorin bound covers its spectrum, and super steps of many
times the explicit limit follow the exact evolution of that operator."""
import numpy as np
import pytest
from scipy.linalg import expm

from cosmo_spmhd.mhd.direct_induction import rates_on_load
from cosmo_spmhd.mhd.super_step import OhmicOperator, gershgorin_rows

from .conftest import disordered_load


def _pass(load, B, eta, normalised):
    """One induction pass with v = 0, psi = 0; returns (Ohmic term of the rates, the term
    as the pass reports it, pair coefficients, the explicit pass's diff_rate)."""
    v = np.zeros_like(B)
    ref = rates_on_load(load, B, v, eta=eta, normalised_laplacian=normalised)
    split = rates_on_load(load, B, v, eta=eta, normalised_laplacian=normalised, split=True)
    return ref["dBr_dt"] - split["dBr_dt"], ref["ohm"], split["ohm_coef"], ref["diff_rate"]


@pytest.fixture(scope="module")
def load():
    return disordered_load(8, seed=3)


def _matrix(load, coef):
    """The operator on B/rho as a dense matrix (owned rows, one rank: no ghosts)."""
    n = load.pos.shape[0]
    A = np.zeros((n, n))
    off, nbr = load.pairs.offsets, load.pairs.nbr
    for a in range(n):
        for k in range(off[a], off[a + 1]):
            b = nbr[k]
            A[a, a] += coef[k] * load.rho[a]
            A[a, b] -= coef[k] * load.rho[b]
    return A


@pytest.mark.parametrize("normalised", [False, True])
def test_exported_operator_is_the_pass_s_ohmic_term(load, normalised):
    rng = np.random.default_rng(4)
    B = rng.normal(size=(load.pos.shape[0], 3))
    in_rates, t_ohm, coef, _ = _pass(load, B, 0.3, normalised)
    op = OhmicOperator(load.pairs.offsets, load.pairs.nbr, coef, load.rho, 0.0, lambda x: x)
    got = op.rate(B / load.rho[:, None])
    scale = np.abs(t_ohm).max()
    assert np.abs(got - t_ohm).max() < 1e-12 * scale
    # The rates without the term differ from those with it by exactly the term.
    assert np.abs(in_rates - t_ohm).max() < 1e-12 * scale


def test_plain_form_conserves_the_flux_through_super_steps(load):
    """sum_a m_a (B/rho)_a is conserved by eq. 19's plain form, pair by pair; every RKL2
    stage is a combination of such products, so the super step keeps it to round-off."""
    rng = np.random.default_rng(5)
    q = rng.normal(size=(load.pos.shape[0], 3))
    _, _, coef, _ = _pass(load, q * load.rho[:, None], 0.3, False)
    rows = np.empty(load.pos.shape[0])
    gershgorin_rows(load.pairs.offsets, load.pairs.nbr, coef, load.rho, rows)
    op = OhmicOperator(load.pairs.offsets, load.pairs.nbr, coef, load.rho, rows.max(),
                       lambda x: x)
    q1, stages = op.advance(q, 40.0 / rows.max())
    assert stages >= 8
    flux0 = (load.mass[:, None] * q).sum(axis=0)
    flux1 = (load.mass[:, None] * q1).sum(axis=0)
    assert np.abs(flux1 - flux0).max() < 1e-12 * (load.mass[:, None] * np.abs(q)).sum()


@pytest.mark.parametrize("normalised", [False, True])
def test_spectrum_is_real_non_positive_and_inside_the_bound(load, normalised):
    """The proof in super_step.py: the operator is similar to a symmetric negative
    semi-definite matrix, and its Gershgorin rows (which the pass also reports as
    diff_rate when the term is explicit) bound its decay rates."""
    B = np.ones((load.pos.shape[0], 3))
    _, _, coef, diff_rate = _pass(load, B, 0.3, normalised)
    rows = np.empty(load.pos.shape[0])
    gershgorin_rows(load.pairs.offsets, load.pairs.nbr, coef, load.rho, rows)
    A = _matrix(load, coef)
    ev = np.linalg.eigvals(A)
    assert np.abs(ev.imag).max() < 1e-9 * rows.max()
    assert ev.real.max() < 1e-9 * rows.max()
    assert -ev.real.min() <= rows.max() * (1 + 1e-12)
    # The explicit pass's diff_rate bound is the same row sum (artificial resistivity off).
    assert np.allclose(diff_rate, rows, rtol=1e-12)


def test_super_steps_follow_the_exact_evolution(load):
    """Steps of up to 20 times the explicit limit (dt lambda_max = 20 down to 2.5): RKL2 against exp(dt A) of the same operator
    on a smooth field. Halving the step divides the error by ~4 (second order), and the
    particle-scale noise stays bounded (no mode amplified)."""
    n = load.pos.shape[0]
    x = load.pos
    q = np.stack([np.sin(x[:, 2]), np.cos(x[:, 2]), np.zeros(n)], -1) / load.rho[:, None]
    q += 1e-3 * np.random.default_rng(6).normal(size=q.shape)  # particle noise
    _, _, coef, _ = _pass(load, q * load.rho[:, None], 0.3, True)
    rows = np.empty(n)
    gershgorin_rows(load.pairs.offsets, load.pairs.nbr, coef, load.rho, rows)
    lam = rows.max()
    A = _matrix(load, coef)
    T = 40.0 / lam
    exact = expm(T * A) @ q
    errs = []
    for n_steps in (2, 4, 8, 16):
        op = OhmicOperator(load.pairs.offsets, load.pairs.nbr, coef, load.rho, lam, lambda v: v)
        y = q
        for _ in range(n_steps):
            y, _ = op.advance(y, T / n_steps)
        errs.append(np.sqrt(((y - exact) ** 2).mean() / (exact ** 2).mean()))
        assert np.abs(y).max() <= np.abs(q).max() * (1 + 1e-9)
    # Measured: 0.49, 0.11, 0.020, 0.0057 (the field itself decays to 9 %).
    assert all(e0 / e1 > 3.0 for e0, e1 in zip(errs, errs[1:]))
    assert errs[-1] < 1e-2
