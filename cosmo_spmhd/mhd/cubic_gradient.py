"""The velocity gradient of the stretching term from a weighted cubic fit
(MHD:stretching_gradient = 'cubic_fit').

Why: the linear-exact gradient of the induction pass, grad f = D(f) C^-1, is exact for
linear fields, but its error on a smooth field is O(h^2) even on a symmetric
neighbourhood: it differentiates the kernel-smoothed field, so a mode of wavenumber k is
read (1 - c (k h)^2) too weak. Measured on Roberts flow I over the advected glass, the
stretching rate of the k = 1 mode comes out 5.7 % low at 16^3 and 2.6 % low at 24^3. Those
are the -0.0186 / -0.0104 that remain of the dynamo's growth-rate error at eta = 0.2 once
the Ohmic operator is Taylor-corrected (docs/kinematic_results.md). No operator exact
only for linear fields can remove it.

This estimator fits f_b - f_a = sum_alpha c_alpha phi_alpha(s), s = (x_b - x_a) / H_a, over
the particle's neighbours inside its support with weights W(r_ab, H_a). The basis phi
holds every monomial of degree 1 to 3 (19 of them), so the fit reproduces any cubic
exactly on any load with 19 well-placed neighbours. The gradient is c_1..3 / H_a, and its
error on a smooth field is O(h^3) (O(h^4) on symmetric neighbourhoods). A particle whose
normal matrix is too ill-conditioned (reciprocal condition estimate below 1e-12) keeps the
pass's linear-exact gradient (``fallback``).

The normal matrix is symmetric positive semi-definite, so after Jacobi scaling it is
factorised by Cholesky in place, and its condition is estimated from the factor: the
smallest eigenvalue by inverse iteration, the largest by power iteration (each iteration
two triangular solves or products, 2 x 19^2 operations). A dense SVD for the check and an
LU solve cost 40 of the 47 us per particle-step of a 24^3 Roberts run's induction pass; the
factor-based estimate and solve cost under 1 us. The estimates converge at the rate
(lambda_1 / lambda_2)^k, which is fast exactly where the check matters (one eigenvalue far
below the rest); a matrix that is singular to rounding fails the factorisation and falls
back as well.

Scope: the stretching term only, for prescribed flows (the scene rule). The velocity is
given, so no feedback makes the fit's noise grow, which is what made the fitted
Laplacians of the Ohmic term unstable (consistent_ohmic.py).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ..kernels import kernel_terms
from ..neighbours import min_image

N_BASIS = 19
# Below this reciprocal condition number of the (scaled) normal matrix the fit is not used.
MIN_RCOND = 1e-12


@nb.njit(inline="always", cache=True)
def _basis(sx, sy, sz, phi):
    phi[0] = sx
    phi[1] = sy
    phi[2] = sz
    phi[3] = sx * sx
    phi[4] = sy * sy
    phi[5] = sz * sz
    phi[6] = sx * sy
    phi[7] = sx * sz
    phi[8] = sy * sz
    phi[9] = sx * sx * sx
    phi[10] = sy * sy * sy
    phi[11] = sz * sz * sz
    phi[12] = sx * sx * sy
    phi[13] = sx * sx * sz
    phi[14] = sy * sy * sx
    phi[15] = sy * sy * sz
    phi[16] = sz * sz * sx
    phi[17] = sz * sz * sy
    phi[18] = sx * sy * sz


# Iterations of the eigenvalue estimates; fixed, so the result is deterministic.
N_ITERATIONS = 6


@nb.njit(inline="always", cache=True)
def _cholesky_in_place(M) -> bool:
    """Lower Cholesky factor of the symmetric M in its lower triangle; False if a pivot is
    not positive (M singular or indefinite to rounding)."""
    n = M.shape[0]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= M[j, k] * M[j, k]
        if not s > 0.0:
            return False
        piv = np.sqrt(s)
        M[j, j] = piv
        for i in range(j + 1, n):
            t = M[i, j]
            for k in range(j):
                t -= M[i, k] * M[j, k]
            M[i, j] = t / piv
    return True


@nb.njit(inline="always", cache=True)
def _solve_factored(L, R, col) -> None:
    """R[:, col] <- (L L^T)^-1 R[:, col] with the factor in L's lower triangle."""
    n = L.shape[0]
    for i in range(n):
        t = R[i, col]
        for k in range(i):
            t -= L[i, k] * R[k, col]
        R[i, col] = t / L[i, i]
    for i in range(n - 1, -1, -1):
        t = R[i, col]
        for k in range(i + 1, n):
            t -= L[k, i] * R[k, col]
        R[i, col] = t / L[i, i]


@nb.njit(inline="always", cache=True)
def _start_vector(x) -> None:
    """The fixed start of both iterations (deterministic, generic in direction)."""
    for i in range(x.shape[0]):
        x[i, 0] = np.cos(1.7 * i + 0.3)


@nb.njit(cache=True)
def _reciprocal_condition(L) -> float:
    """lambda_min / lambda_max of L L^T, estimated by inverse and power iteration from a
    fixed start vector with components along every eigenvector of a generic matrix."""
    n = L.shape[0]
    x = np.empty((n, 1))
    _start_vector(x)
    lam_min = 0.0
    for _ in range(N_ITERATIONS):
        norm = np.sqrt(np.sum(x[:, 0] ** 2))
        x[:, 0] /= norm
        _solve_factored(L, x, 0)
        lam_min = 1.0 / np.sqrt(np.sum(x[:, 0] ** 2))
    y = np.empty(n)
    _start_vector(x)
    lam_max = 0.0
    for _ in range(N_ITERATIONS):
        norm = np.sqrt(np.sum(x[:, 0] ** 2))
        x[:, 0] /= norm
        # y = L^T x, then x = L y
        for i in range(n):
            t = 0.0
            for k in range(i, n):
                t += L[k, i] * x[k, 0]
            y[i] = t
        for i in range(n):
            t = 0.0
            for k in range(i + 1):
                t += L[i, k] * y[k]
            x[i, 0] = t
        lam_max = np.sqrt(np.sum(x[:, 0] ** 2))
    return lam_min / lam_max if lam_max > 0.0 else 0.0


@nb.njit(parallel=True, cache=True)
def cubic_fit_gradient(kid, gamma, pos, f, h, box, offsets, nbr, grad, fallback):
    """grad[a, i, j] = d f_i / d x_j at every row a of the pair list (f: (n_all, 3), rows
    then ghosts); fallback[a] = 1 where the fit was not possible (grad left untouched)."""
    n = offsets.shape[0] - 1
    for a in nb.prange(n):
        Ha = gamma * h[a]
        M = np.zeros((N_BASIS, N_BASIS))
        R = np.zeros((N_BASIS, 3))
        phi = np.empty(N_BASIS)
        count = 0
        for k in range(offsets[a], offsets[a + 1]):
            b = nbr[k]
            dx = min_image(pos[b, 0] - pos[a, 0], box[0])
            dy = min_image(pos[b, 1] - pos[a, 1], box[1])
            dz = min_image(pos[b, 2] - pos[a, 2], box[2])
            r = np.sqrt(dx * dx + dy * dy + dz * dz)
            if r >= Ha or r == 0.0:
                continue
            W, _, _ = kernel_terms(kid, r, Ha)
            _basis(dx / Ha, dy / Ha, dz / Ha, phi)
            df0 = f[b, 0] - f[a, 0]
            df1 = f[b, 1] - f[a, 1]
            df2 = f[b, 2] - f[a, 2]
            for p in range(N_BASIS):
                wp = W * phi[p]
                for q in range(p, N_BASIS):
                    M[p, q] += wp * phi[q]
                R[p, 0] += wp * df0
                R[p, 1] += wp * df1
                R[p, 2] += wp * df2
            count += 1
        if count < N_BASIS:
            fallback[a] = 1
            continue
        for p in range(N_BASIS):
            for q in range(p):
                M[p, q] = M[q, p]
        # Jacobi scaling, then a conditioning check on the scaled matrix.
        d = np.empty(N_BASIS)
        for p in range(N_BASIS):
            d[p] = 1.0 / np.sqrt(M[p, p]) if M[p, p] > 0.0 else 0.0
        if np.any(d == 0.0):
            fallback[a] = 1
            continue
        for p in range(N_BASIS):
            for q in range(N_BASIS):
                M[p, q] *= d[p] * d[q]
            for c in range(3):
                R[p, c] *= d[p]
        if not _cholesky_in_place(M) or _reciprocal_condition(M) < MIN_RCOND:
            fallback[a] = 1
            continue
        for col in range(3):
            _solve_factored(M, R, col)
        for i in range(3):
            for j in range(3):
                grad[a, i, j] = R[j, i] * d[j] / Ha
        fallback[a] = 0


def stretching_rate(grad: np.ndarray, B: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """(grad v) . B_a / rho_a per row: the stretching term of d(B/rho)/dt."""
    n = grad.shape[0]
    return np.einsum("aij,aj->ai", grad, B[:n]) / rho[:n, None]
