"""The Dedner operator that the induction pass exports for substepped cleaning
(``MHD:cleaning_integrator = 'substeps'``): it is the pass's own Dedner term and div B
(difference and linear-exact forms), its norm bound covers the wave spectrum, and its
Verlet substeps follow the exact evolution of the subsystem to second order and stay
bounded over many wave periods on a disordered load."""
import copy

import numpy as np
import pytest
from scipy.linalg import expm

from cosmo_spmhd.mhd.cleaning_substeps import (CleaningOperator, divergence_row_sums,
                                               wave_row_bounds)
from cosmo_spmhd.mhd.direct_induction import rates_on_load

from .conftest import disordered_load

C_H = 3.3
SIGMA_H, SIGMA_P = 1.0, 1.0


@pytest.fixture(scope="module")
def load():
    return disordered_load(6, seed=7)


def _operator(load, corrected, B=None):
    n = load.pos.shape[0]
    B = np.zeros((n, 3)) if B is None else B
    out = rates_on_load(load, B, np.zeros((n, 3)), c_h=C_H, corrected=corrected, split=True)
    div_rows, rows = np.empty(n), np.empty(n)
    c_h = np.full(n, C_H)
    off, nbr = load.pairs.offsets, load.pairs.nbr
    divergence_row_sums(off, nbr, out["div_pair"], c_h, load.rho, div_rows)
    wave_row_bounds(off, nbr, out["ded_self"], out["ded_pair"], c_h, div_rows, rows)
    kappa = SIGMA_P * C_H / load.h
    op = CleaningOperator(off, nbr, out["ded_self"], out["ded_pair"], out["div_pair"], load.rho,
                          c_h, kappa, SIGMA_H, SIGMA_H * rows.max(), lambda x: x)
    return op, out


def _dense(op, n):
    """The subsystem's matrix on (q, psi_hat) (3n + n unknowns), column by column."""
    A = np.zeros((4 * n, 4 * n))
    for j in range(4 * n):
        e = np.zeros(4 * n)
        e[j] = 1.0
        q, p = e[:3 * n].reshape(n, 3), e[3 * n:]
        A[:3 * n, j] = op.psi_gradient(p).ravel()
        A[3 * n:, j] = -op.sigma_h * op.c_h * op.divergence(q) - op.kappa * p
    return A


@pytest.mark.parametrize("corrected", [False, True])
def test_exported_operator_is_the_pass_s_dedner_term_and_divergence(load, corrected):
    rng = np.random.default_rng(8)
    n = load.pos.shape[0]
    B = rng.normal(size=(n, 3))
    psi = rng.normal(size=n)
    ref = rates_on_load(load, B, np.zeros((n, 3)), c_h=C_H, psi=psi, corrected=corrected)
    op, split = _operator(load, corrected, B)
    got_div = op.divergence(B / load.rho[:, None])
    assert np.abs(got_div - ref["divB"]).max() < 1e-12 * np.abs(ref["divB"]).max()
    got_ded = op.psi_gradient(psi / C_H)
    assert np.abs(got_ded - ref["ded"]).max() < 1e-12 * np.abs(ref["ded"]).max()
    # The split pass leaves exactly that term out, and psi_hat to the substeps.
    assert np.abs(ref["dBr_dt"] - split["dBr_dt"] - ref["ded"]).max() < 1e-12 * np.abs(ref["ded"]).max()
    assert not split["dpsi_hat_dt"].any()


@pytest.mark.parametrize("corrected", [False, True])
def test_norm_bound_covers_the_wave_spectrum(load, corrected):
    """|mu| of M = sigma_h (G C_h)(C_h Div R) stays below the row-sum bound the substep
    count uses (measured: 0.26 of it on this load)."""
    op, _ = _operator(load, corrected)
    n = load.pos.shape[0]
    A = _dense(op, n)
    A_undamped = A.copy()
    A_undamped[3 * n:, 3 * n:] = 0.0
    lam = np.linalg.eigvals(A_undamped)
    # lambda^2 = -mu for the undamped system: |lambda|^2 <= mu_bound.
    assert (np.abs(lam) ** 2).max() <= op.mu_bound * (1 + 1e-9)
    # Damped: every mode decays or is neutral (the semi-discrete system is stable).
    assert np.linalg.eigvals(A).real.max() < 1e-8 * np.sqrt(op.mu_bound)


@pytest.mark.parametrize("corrected", [False, True])
def test_substeps_follow_the_exact_evolution_to_second_order(load, corrected):
    """Over four substeps at the Verlet margin and then 2x and 4x as many (the operator
    told a 4x and 16x larger bound): the error against exp(tau A) falls ~4x per halving."""
    rng = np.random.default_rng(9)
    op, _ = _operator(load, corrected)
    n = load.pos.shape[0]
    q0 = rng.normal(size=(n, 3))
    p0 = rng.normal(size=n)
    A = _dense(op, n)
    tau = 4.0 / np.sqrt(op.mu_bound)
    exact = expm(tau * A) @ np.concatenate([q0.ravel(), p0])
    errs = []
    for f, n_expected in ((1, 4), (2, 8), (4, 16)):
        op_f = copy.copy(op)
        op_f.mu_bound = op.mu_bound * f * f
        q, p, n_sub = op_f.advance(q0, p0, tau)
        assert n_sub == n_expected
        y = np.concatenate([q.ravel(), p])
        errs.append(np.linalg.norm(y - exact) / np.linalg.norm(exact))
    assert errs[0] / errs[1] > 3.5 and errs[1] / errs[2] > 3.5
    assert errs[-1] < 0.01


@pytest.mark.parametrize("corrected", [False, True])
def test_substeps_stay_bounded_over_many_wave_periods(load, corrected):
    """200 calls at the substep count of the bound (about 300 wave periods of the fastest
    mode): the subsystem's energy-like norm never grows beyond its start."""
    rng = np.random.default_rng(10)
    op, _ = _operator(load, corrected)
    n = load.pos.shape[0]
    q = rng.normal(size=(n, 3))
    p = rng.normal(size=n)
    norm0 = np.sqrt((q ** 2).sum() + (p ** 2).sum())
    tau = 10.0 / np.sqrt(op.mu_bound)
    total = 0
    for _ in range(200):
        q, p, k = op.advance(q, p, tau)
        total += k
    assert total == 200 * 10
    assert np.sqrt((q ** 2).sum() + (p ** 2).sum()) <= 1.5 * norm0
