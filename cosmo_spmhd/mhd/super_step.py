"""Runge-Kutta-Legendre super time stepping of the Ohmic term (RKL2).

Meyer, Balsara & Aslam (2012, MNRAS 422, 2102; 2014, J. Comput. Phys. 257, 594). For
y' = L y with the eigenvalues of L real and in [-lambda_max, 0], the s-stage RKL2 step

    Y_0 = y^n,   Y_1 = Y_0 + mu~_1 dt L Y_0,
    Y_j = mu_j Y_{j-1} + nu_j Y_{j-2} + (1 - mu_j - nu_j) Y_0 + mu~_j dt L Y_{j-1}
          + gamma~_j dt L Y_0                                   (j = 2 .. s),
    y^{n+1} = Y_s,

with b_0 = b_1 = b_2 = 1/3, b_j = (j^2 + j - 2) / (2 j (j + 1)), a_j = 1 - b_j,
w_1 = 4 / (s^2 + s - 2), mu~_1 = b_1 w_1 and, for j >= 2, mu_j = (2j - 1)/j b_j / b_{j-1},
nu_j = -(j - 1)/j b_j / b_{j-2}, mu~_j = w_1 mu_j, gamma~_j = -a_{j-1} mu~_j, is second-order
accurate and stable for dt lambda_max <= (s^2 + s - 2) / 2: s stages cover a step (s^2 + s - 2)/4
times the forward-Euler limit 2 / lambda_max, so the stages grow like the square root of the
stiffness instead of linearly.

Why it applies to the Ohmic term of eq. 19 on any particle arrangement. Written for
q = B/rho, the term is dq_a/dt = sum_b c_ab (B_a - B_b) with B = rho q and
c_ab = eta_ab n_a m_b (F_a + F_b) / (rho_a rho_b r_ab) <= 0 (n_a the normalised-Laplacian factor,
1 for the plain form; eta_ab = eta, or (eta_a + eta_b) / 2 with MHD:resistivity = 'ow_adaptive',
symmetric either way). Then m_a dq_a / dt / n_a = sum_b S_ab (B_a - B_b) with S symmetric
and non-positive, so the operator is M^-1 N (S-Laplacian) R with diagonal positive M, N, R;
D = diag(sqrt(m rho / n)) makes D L D^-1 symmetric and negative semi-definite. Its
eigenvalues are therefore real and non-positive, and the largest Gershgorin row sum
sum_b |c_ab| (rho_a + rho_b) bounds lambda_max. The stage count follows from a bound of that
kind, so the step is stable on clumped and sheared loads as on the glass, the property the
explicit criterion of ``scheme.DirectInduction.timestep_candidates`` has. The engine takes
the smaller of the Gershgorin bound and the Collatz-Wielandt bound of the operator's
entrywise absolute value (``collatz_wielandt_bound``), which is as rigorous and, on the
loads a prescribed flow clumps, about half of it for the fourth-order form.

The coefficients c_ab come from the induction pass (``direct_induction.induction_pass``,
output ``ohm_coef``, aligned with the pair list), so a stage costs one sparse product over
the pair list and, under MPI, one ghost refresh of B; the positions, densities and pair
list are those of the pass that made them. No diffusion stage reads a kernel.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

# Fraction of the RKL2 stability interval a step may use: the bound on lambda_max is
# already an upper bound; the margin covers the round-off of the stage recursion.
STAGE_MARGIN = 0.9


def rkl2_stages(z_max: float) -> int:
    """Fewest stages s >= 2 with z_max = dt lambda_max <= STAGE_MARGIN (s^2 + s - 2) / 2."""
    if not z_max > 0.0:
        return 2
    # s^2 + s - 2 >= 2 z / margin  <=>  s >= sqrt(9/4 + 2 z / margin) - 1/2
    s = math.ceil(math.sqrt(2.25 + 2.0 * z_max / STAGE_MARGIN) - 0.5 - 1e-12)
    return max(2, int(s))


def rkl2_coefficients(s: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """mu, nu, mu~, gamma~ for stages 0..s (entries of unused stages are 0)."""
    if s < 2:
        raise ValueError(f"RKL2 needs at least 2 stages, got {s}")
    b = np.empty(s + 1)
    b[:3] = 1.0 / 3.0
    for j in range(3, s + 1):
        b[j] = (j * j + j - 2.0) / (2.0 * j * (j + 1.0))
    a = 1.0 - b
    w1 = 4.0 / (s * s + s - 2.0)
    mu = np.zeros(s + 1)
    nu = np.zeros(s + 1)
    mu_t = np.zeros(s + 1)
    gamma_t = np.zeros(s + 1)
    mu_t[1] = b[1] * w1
    for j in range(2, s + 1):
        mu[j] = (2.0 * j - 1.0) / j * b[j] / b[j - 1]
        nu[j] = -(j - 1.0) / j * b[j] / b[j - 2]
        mu_t[j] = w1 * mu[j]
        gamma_t[j] = -a[j - 1] * mu_t[j]
    return mu, nu, mu_t, gamma_t


def rkl2_amplification(s: int, z: np.ndarray) -> np.ndarray:
    """The factor one RKL2 step multiplies a mode y' = -lambda y by, at z = lambda dt."""
    mu, nu, mu_t, gamma_t = rkl2_coefficients(s)
    z = np.asarray(z, dtype=np.float64)
    y0 = np.ones_like(z)
    y_prev2, y_prev = y0, y0 - mu_t[1] * z * y0
    for j in range(2, s + 1):
        y = (mu[j] * y_prev + nu[j] * y_prev2 + (1.0 - mu[j] - nu[j]) * y0
             - mu_t[j] * z * y_prev - gamma_t[j] * z * y0)
        y_prev2, y_prev = y_prev, y
    return y_prev


@nb.njit(parallel=True, cache=True)
def ohmic_rate(offsets, nbr, coef, B, out):
    """out_a = sum_b c_ab (B_a - B_b) over row a of the pair list; B includes the ghosts."""
    n = offsets.shape[0] - 1
    for a in nb.prange(n):
        sx = 0.0
        sy = 0.0
        sz = 0.0
        Bx = B[a, 0]
        By = B[a, 1]
        Bz = B[a, 2]
        for k in range(offsets[a], offsets[a + 1]):
            c = coef[k]
            b = nbr[k]
            sx += c * (Bx - B[b, 0])
            sy += c * (By - B[b, 1])
            sz += c * (Bz - B[b, 2])
        out[a, 0] = sx
        out[a, 1] = sy
        out[a, 2] = sz


@nb.njit(parallel=True, cache=True)
def gershgorin_rows(offsets, nbr, coef, rho, out):
    """out_a = sum_b |c_ab| (rho_a + rho_b): row a's Gershgorin bound on the operator's
    decay rates (rho includes the ghosts)."""
    n = offsets.shape[0] - 1
    for a in nb.prange(n):
        s = 0.0
        ra = rho[a]
        for k in range(offsets[a], offsets[a + 1]):
            s += abs(coef[k]) * (ra + rho[nbr[k]])
        out[a] = s


@nb.njit(parallel=True, cache=True)
def abs_rate(offsets, nbr, coef, z, out):
    """out_a = |sum_b c_ab| z_a + sum_b |c_ab| z_b: the operator of ``ohmic_rate`` with every
    matrix entry replaced by its absolute value, applied to z >= 0 (z includes the ghosts)."""
    n = offsets.shape[0] - 1
    for a in nb.prange(n):
        diag = 0.0
        off = 0.0
        for k in range(offsets[a], offsets[a + 1]):
            c = coef[k]
            diag += c
            off += abs(c) * z[nbr[k]]
        out[a] = abs(diag) * z[a] + off


# Power iterations of |A| before its Collatz-Wielandt bound is read; fixed, so every rank and
# a restart take the same stage counts. Measured on the Roberts-advected 24^3 load at t = 35
# (fourth-order operator): the bound is 228 with x = 1, 153 after 2 iterations, 147.7 after 5
# and 147.57 at convergence, against 301 from the Gershgorin rows and a power-iteration
# |lambda| of 119.
CW_ITERATIONS = 4
# Floor of the iterate relative to its maximum: any positive x gives a valid bound, and the
# floor keeps rows without neighbours from dividing by zero.
CW_FLOOR = 1e-6


def collatz_wielandt_bound(offsets, nbr, coef, rho, extend, comm_max, quartic=None,
                           eta: float = 0.0) -> float:
    """An upper bound on the decay rates of the Ohmic operator on B/rho (every rank's rows;
    ``comm_max`` reduces a float over ranks, ``extend`` appends the ghosts' values).

    Why: the stage count follows from the bound, and the largest Gershgorin row (the largest
    row sum of |A|) is set by the few particles in the tightest clumps; for the fourth-order
    form it enters squared (rows G_a (1 + q_a max G / eta)). For the matrix N = |A| +
    Q |C| R |A| (entrywise absolute values; A q = C(rho q), R = rho / eta, Q = diag(|q|); with
    ``quartic`` None, N = |A|) every eigenvalue of the operator satisfies |lambda| <= rho(N),
    and for any x > 0, rho(N) <= max_a (N x)_a / x_a (Collatz-Wielandt). A few power
    iterations of N make x close to its Perron vector and the bound close to rho(N); it is
    rigorous for every x, so the RKL2 step keeps its guarantee with fewer stages."""
    n = offsets.shape[0] - 1
    y = np.empty(n)
    second = np.empty(n)

    def apply(x):
        abs_rate(offsets, nbr, coef, extend(rho[:n] * x), y)
        if quartic is None:
            return y.copy()
        abs_rate(offsets, nbr, coef, extend(rho[:n] / eta * y), second)
        return y + np.abs(quartic[:n]) * second

    x = np.ones(n)
    for _ in range(CW_ITERATIONS):
        nx = apply(x)
        top = comm_max(float(nx.max()) if n else 0.0)
        if not top > 0.0:
            return 0.0
        x = np.maximum(nx / top, CW_FLOOR)
    nx = apply(x)
    return comm_max(float((nx / x).max()) if n else 0.0)


def pair_rate(offsets, nbr, coef, B, rho, quartic=None, eta: float = 0.0, extend=None):
    """The Ohmic rate of B/rho, sum_b c_ab (B_a - B_b) (``ohmic_rate``) for the owned rows;
    with ``quartic`` (the Taylor operator's coefficients c_ab = -eta kappa_ab / rho_a) its
    fourth-order form, that minus q_a (eta / rho_a) L(L B), L B = rho_a rate_a / eta. The
    second product reads L B at every row the list names: ``extend`` refreshes the ghosts'
    (under MPI); without it the list must name owned rows only."""
    n = offsets.shape[0] - 1
    out = np.empty((n, 3))
    ohmic_rate(offsets, nbr, coef, B, out)
    if quartic is None:
        return out
    lap = out * (rho[:n, None] / eta)
    if extend is not None:
        lap = extend(lap)
    elif B.shape[0] != n:
        raise ValueError("the fourth-order Ohmic term needs L B at ghost rows: pass their "
                         "exchange (extend), or run on one rank")
    second = np.empty((n, 3))
    ohmic_rate(offsets, nbr, coef, np.ascontiguousarray(lap), second)
    out -= quartic[:n, None] * second
    return out


class OhmicOperator:
    """The Ohmic operator of one induction pass, frozen with its positions and pair list.

    ``extend(B_owned)`` returns B of the owned rows followed by the ghosts' (a ghost
    exchange under MPI, the array itself on one rank); ``lambda_max`` is the global bound
    on the decay rates (the same on every rank, so every rank takes the same stages).
    With ``quartic`` (q_a per owned row, and the constant ``eta``) the operator is the
    fourth-order Taylor form (consistent_ohmic.py): rate - q_a (eta / rho_a) L(L B), two
    products and two ghost refreshes per stage."""

    def __init__(self, offsets, nbr, coef, rho, lambda_max: float, extend, quartic=None,
                 eta: float = 0.0):
        self.offsets = offsets
        self.nbr = nbr
        self.coef = coef
        self.rho = rho  # owned rows
        self.lambda_max = float(lambda_max)
        self.extend = extend
        self.quartic = quartic
        self.eta = float(eta)

    def rate(self, q: np.ndarray) -> np.ndarray:
        """d(B/rho)/dt of the Ohmic term for B/rho = q (owned rows)."""
        return pair_rate(self.offsets, self.nbr, self.coef, self.extend(q * self.rho[:, None]),
                         self.rho, self.quartic, self.eta, self.extend)

    def advance(self, q: np.ndarray, dt: float) -> tuple[np.ndarray, int]:
        """q after an RKL2 step of length dt, and the number of stages (operator products)."""
        s = rkl2_stages(dt * self.lambda_max)
        mu, nu, mu_t, gamma_t = rkl2_coefficients(s)
        y0 = q
        L0 = self.rate(y0)
        y_prev2 = y0
        y_prev = y0 + (mu_t[1] * dt) * L0
        for j in range(2, s + 1):
            y = np.empty_like(y0)
            rkl2_stage(mu[j], nu[j], mu_t[j] * dt, gamma_t[j] * dt, y_prev, y_prev2, y0,
                       self.rate(y_prev), L0, y)
            y_prev2, y_prev = y_prev, y
        return y_prev, s


@nb.njit(parallel=True, cache=True)
def rkl2_stage(mu, nu, mu_dt, gamma_dt, y_prev, y_prev2, y0, L_prev, L0, out):
    """One RKL2 stage, Y_j = mu Y_{j-1} + nu Y_{j-2} + (1 - mu - nu) Y_0 + mu~ dt L Y_{j-1}
    + gamma~ dt L Y_0, in one sweep (the array expression made five temporaries per stage);
    the terms are added in the same order, so the sum is the same to the bit."""
    c0 = 1.0 - mu - nu
    for a in nb.prange(out.shape[0]):
        for i in range(out.shape[1]):
            out[a, i] = (mu * y_prev[a, i] + nu * y_prev2[a, i] + c0 * y0[a, i]
                         + mu_dt * L_prev[a, i] + gamma_dt * L0[a, i])
