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
factorised by Cholesky in place, and its condition is checked from the factor. First a
bound: lambda_min >= 1 / ||L^-1||_F^2 and lambda_max <= trace = 19 (one triangular inverse,
n^3 / 6 multiply-adds along contiguous rows). It clears all but a few particles in 10^4 of
an advected 32^3 glass (3 of 32 473); only those run the estimate: the smallest eigenvalue
by inverse iteration, the largest by power iteration (each iteration two triangular solves
or products, 2 x 19^2 operations). The estimates converge at the rate (lambda_1 /
lambda_2)^k, which is fast exactly where the check matters (one eigenvalue far below the
rest); a matrix that is singular to rounding fails the factorisation and falls back as well.
The estimate is never below the true ratio, and the bound never above it, so the bound
changes no particle's decision. Cost on the Roberts-advected 32^3 glass (t = 20): the
iterations on every particle (chains of dependent multiply-adds) were as costly as the
neighbour gather, the moment sums and the factorisation together; the fit now takes about
0.1 s per step on 2 threads, against 0.27 s with per-particle temporaries and the
iterations everywhere (and a dense SVD check and LU solve before that: 40 of the 47 us per
particle-step of a 24^3 Roberts run's induction pass).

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
def _basis_rows(P, count):
    """Rows 3-18 of P (the quadratic and cubic monomials) from rows 0-2 (s_x, s_y, s_z) over
    the first ``count`` neighbours: a loop free of branches and calls, which vectorises."""
    for j in range(count):
        sx = P[0, j]
        sy = P[1, j]
        sz = P[2, j]
        P[3, j] = sx * sx
        P[4, j] = sy * sy
        P[5, j] = sz * sz
        P[6, j] = sx * sy
        P[7, j] = sx * sz
        P[8, j] = sy * sz
        P[9, j] = sx * sx * sx
        P[10, j] = sy * sy * sy
        P[11, j] = sz * sz * sz
        P[12, j] = sx * sx * sy
        P[13, j] = sx * sx * sz
        P[14, j] = sy * sy * sx
        P[15, j] = sy * sy * sz
        P[16, j] = sz * sz * sx
        P[17, j] = sz * sz * sy
        P[18, j] = sx * sy * sz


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
def _solve_three(L, dinv, R) -> None:
    """R <- (L L^T)^-1 R for the three columns at once (independent chains of
    multiply-adds run side by side); L's strict lower triangle holds the factor, its strict
    upper triangle the factor's transpose, ``dinv`` 1 / L_ii."""
    n = L.shape[0]
    for i in range(n):
        t0 = R[i, 0]
        t1 = R[i, 1]
        t2 = R[i, 2]
        for k in range(i):
            lik = L[i, k]
            t0 -= lik * R[k, 0]
            t1 -= lik * R[k, 1]
            t2 -= lik * R[k, 2]
        R[i, 0] = t0 * dinv[i]
        R[i, 1] = t1 * dinv[i]
        R[i, 2] = t2 * dinv[i]
    for i in range(n - 1, -1, -1):
        t0 = R[i, 0]
        t1 = R[i, 1]
        t2 = R[i, 2]
        for k in range(i + 1, n):
            lki = L[i, k]
            t0 -= lki * R[k, 0]
            t1 -= lki * R[k, 1]
            t2 -= lki * R[k, 2]
        R[i, 0] = t0 * dinv[i]
        R[i, 1] = t1 * dinv[i]
        R[i, 2] = t2 * dinv[i]


@nb.njit(inline="always", cache=True)
def _reciprocal_condition(L, dinv, x, z, y) -> float:
    """lambda_min / lambda_max of L L^T, estimated by inverse iteration (on x) and power
    iteration (on z) from a fixed start vector with components along every eigenvector of
    a generic matrix; y is scratch; L as for ``_solve_three``. The two iterations are interleaved and the scratch is
    the caller's: each step is a chain of dependent multiply-adds, so running two chains
    side by side and allocating nothing per particle is what keeps the estimate cheap."""
    n = L.shape[0]
    for i in range(n):
        x[i] = np.cos(1.7 * i + 0.3)
        z[i] = x[i]
    lam_min = 0.0
    lam_max = 0.0
    for _ in range(N_ITERATIONS):
        sx = 0.0
        sz = 0.0
        for i in range(n):
            sx += x[i] * x[i]
            sz += z[i] * z[i]
        fx = 1.0 / np.sqrt(sx)
        fz = 1.0 / np.sqrt(sz)
        for i in range(n):
            x[i] *= fx
            z[i] *= fz
        # x <- (L L^T)^-1 x, forward half; y = L^T z
        for i in range(n):
            t = x[i]
            for k in range(i):
                t -= L[i, k] * x[k]
            x[i] = t * dinv[i]
            u = 0.0
            for k in range(i, n):
                u += L[i, k] * z[k]
            y[i] = u
        for i in range(n - 1, -1, -1):
            t = x[i]
            for k in range(i + 1, n):
                t -= L[i, k] * x[k]
            x[i] = t * dinv[i]
        sx = 0.0
        sz = 0.0
        for i in range(n):
            u = 0.0
            for k in range(i + 1):
                u += L[i, k] * y[k]
            z[i] = u
            sx += x[i] * x[i]
            sz += u * u
        lam_min = 1.0 / np.sqrt(sx)
        lam_max = np.sqrt(sz)
    return lam_min / lam_max if lam_max > 0.0 else 0.0


@nb.njit(inline="always", cache=True)
def _rcond_lower_bound(L, dinv, X) -> float:
    """A lower bound on lambda_min / lambda_max of L L^T (unit diagonal, so trace 19):
    lambda_min >= 1 / ||L^-1||_F^2 and lambda_max <= trace. ``X`` receives L^-1 (lower
    triangle, rows built as sums of earlier rows, so the inner loops run along contiguous
    rows). The estimate of ``_reciprocal_condition`` is never below the true ratio, which
    is never below this bound, so wherever the bound passes the check the estimate would
    pass it too: the iterations are needed only on the few particles it does not clear."""
    n = L.shape[0]
    total = 0.0
    for i in range(n):
        for j in range(i + 1):
            X[i, j] = 0.0
        X[i, i] = 1.0
        for k in range(i):
            lik = L[i, k]
            for j in range(k + 1):
                X[i, j] -= lik * X[k, j]
        row = 0.0
        for j in range(i + 1):
            X[i, j] *= dinv[i]
            row += X[i, j] * X[i, j]
        total += row
    return 1.0 / (total * n)


# Rows per block of the parallel loop: each block allocates its scratch once.
ROWS_PER_BLOCK = 128


# reassoc/contract only: the moment sums vectorise; NaN and infinity keep their meaning,
# so the conditioning checks below stay valid.
@nb.njit(parallel=True, cache=True, fastmath={"reassoc", "contract"})
def cubic_fit_gradient(kid, gamma, pos, f, h, box, offsets, nbr, grad, fallback):
    """grad[a, i, j] = d f_i / d x_j at every row a of the pair list (f: (n_all, 3), rows
    then ghosts); fallback[a] = 1 where the fit was not possible (grad left untouched)."""
    n = offsets.shape[0] - 1
    longest = 0
    for a in range(n):
        longest = max(longest, offsets[a + 1] - offsets[a])
    n_blocks = (n + ROWS_PER_BLOCK - 1) // ROWS_PER_BLOCK
    for blk in nb.prange(n_blocks):
        # The neighbours' basis values, weighted and not, one contiguous row per monomial:
        # the normal matrix is then 190 dot products over the neighbours.
        P = np.empty((N_BASIS, longest))
        WP = np.empty((N_BASIS, longest))
        DF = np.empty((3, longest))
        Wr = np.empty(longest)
        M = np.empty((N_BASIS, N_BASIS))
        X = np.empty((N_BASIS, N_BASIS))
        R = np.empty((N_BASIS, 3))
        d = np.empty(N_BASIS)
        dinv = np.empty(N_BASIS)
        x = np.empty(N_BASIS)
        y = np.empty(N_BASIS)
        z = np.empty(N_BASIS)
        for a in range(blk * ROWS_PER_BLOCK, min(n, (blk + 1) * ROWS_PER_BLOCK)):
            Ha = gamma * h[a]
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
                P[0, count] = dx / Ha
                P[1, count] = dy / Ha
                P[2, count] = dz / Ha
                Wr[count] = W
                DF[0, count] = f[b, 0] - f[a, 0]
                DF[1, count] = f[b, 1] - f[a, 1]
                DF[2, count] = f[b, 2] - f[a, 2]
                count += 1
            if count < N_BASIS:
                fallback[a] = 1
                continue
            # The basis after the gather, whose branch and kernel call keep it scalar.
            _basis_rows(P, count)
            for p in range(N_BASIS):
                for j in range(count):
                    WP[p, j] = Wr[j] * P[p, j]
            for p in range(N_BASIS):
                for q in range(p, N_BASIS):
                    s = 0.0
                    for j in range(count):
                        s += WP[p, j] * P[q, j]
                    M[p, q] = s
                    M[q, p] = s
                for c in range(3):
                    s = 0.0
                    for j in range(count):
                        s += WP[p, j] * DF[c, j]
                    R[p, c] = s
            # Jacobi scaling, then a conditioning check on the scaled matrix.
            singular = False
            for p in range(N_BASIS):
                if M[p, p] > 0.0:
                    d[p] = 1.0 / np.sqrt(M[p, p])
                else:
                    singular = True
            if singular:
                fallback[a] = 1
                continue
            for p in range(N_BASIS):
                for q in range(N_BASIS):
                    M[p, q] *= d[p] * d[q]
                for c in range(3):
                    R[p, c] *= d[p]
            if not _cholesky_in_place(M):
                fallback[a] = 1
                continue
            for p in range(N_BASIS):
                dinv[p] = 1.0 / M[p, p]
                # L^T in the upper triangle: the products with L^T then run along rows,
                # contiguous in memory, as those with L do.
                for q in range(p + 1, N_BASIS):
                    M[p, q] = M[q, p]
            if _rcond_lower_bound(M, dinv, X) < MIN_RCOND and \
                    _reciprocal_condition(M, dinv, x, z, y) < MIN_RCOND:
                fallback[a] = 1
                continue
            _solve_three(M, dinv, R)
            for i in range(3):
                for j in range(3):
                    grad[a, i, j] = R[j, i] * d[j] / Ha
            fallback[a] = 0


def stretching_rate(grad: np.ndarray, B: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """(grad v) . B_a / rho_a per row: the stretching term of d(B/rho)/dt."""
    n = grad.shape[0]
    return np.einsum("aij,aj->ai", grad, B[:n]) / rho[:n, None]
