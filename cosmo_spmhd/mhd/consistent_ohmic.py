"""The Taylor-corrected Ohmic operator (MHD:ohmic_operator = 'taylor_corrected') and its
fourth-order form ('taylor_fourth_order', at the end of this file).

Why: on the load a prescribed flow makes (a glass advected by Roberts flow I), the
Brookshaw Laplacian L_B f_a = n_a sum_b w_ab (f_b - f_a), w_ab = V_b (F_a + F_b) / r_ab
(F = -dW/dr, n_a the normalisation 3 / sum_b w_ab r_ab^2 / 2), keeps a first-order Taylor
term n_a (sum_b w_ab r_ba) . grad f that the disorder leaves non-zero: its pointwise error
on a smooth field is larger than the Laplacian itself and grows as 1/h. Its projection on
the smooth mode is small (one pass: 0.3-0.7 % low), but the operator couples the mode to
the particle-scale modes, which decay at rates ~ eta / h^2, and to second order in that
coupling the mode's own decay rate is raised by about
sum_p |c_mp|^2 / (eta k_p^2) ~ (eta k^2 / (k h))^2 / (eta / h^2) = eta k^2, independent
of h. Measured on the frozen advected loads with the k = 1 Beltrami mode
(runs/roberts_flow/ohmic_operator_check.py): the mode decays 8-9 % slower than the
operator's one-pass rate (9 % slower than eta k^2) at 16^3, 24^3 and 32^3 alike: the
growth-rate offset proportional to eta that does not fall with N.

This operator removes the first-order term with the linear-exact gradient and
normalises what is left on r^2 / 2:

    L f_a = n'_a sum_b w_ab (f_b - f_a - r_ba . G_a f),
    G_a f = M_a^-1 sum_b w'_ab (f_b - f_a) r_ba,   M_a = sum_b w'_ab r_ba r_ba^T,
    n'_a = 3 / sum_b w_ab (r_ab^2 / 2 - r_ba . M_a^-1 sum_c w'_ac (r_ac^2 / 2) r_ca),
    (that sum floored at RESPONSE_FLOOR sum_b w_ab r_ab^2 / 2, below)

with w'_ab = V_b F_a / r_ab, so that G is exact for linear fields and L exact for linear
fields and for |x|^2 (on a glass n'_a = n_a and the operator is the normalised Brookshaw
form). As a pair form, L f_a = sum_b kappa_ab (f_b - f_a) with
kappa_ab = n'_a w_ab - w'_ab (M_a^-1 g_a) . r_ba and g_a = n'_a sum_b w_ab r_ba, so the
explicit kick, the Gershgorin bound and the RKL2 stages (super_step.py) take it as they
take the Brookshaw coefficients.

Also tried on the same loads (docs/kinematic_results.md): a symmetric 3 x 3 tensor in
place of n'_a, exact for every quadratic: as accurate on the smooth mode but with a
growing mode (noise amplified) on the 24^3 load at t = 20; and the trace of a quadratic
least-squares fit: unstable already at 16^3.

What it gives up: kappa is not symmetric, so the flux of B/rho is not pair-conservative
and the Ohmic heating has no exact partner; the scene rules allow it only with a
prescribed flow (no energy equation). Its eigenvalues need not be real; measured on the
advected loads random fields decay at least as fast as under the Brookshaw form.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ..kernels import kernel_terms
from ..neighbours import min_image
# The linear-exact gradient's matrix inverse, with the same conditioning rule (a particle
# whose second-moment matrix is unsafe to invert falls back, here to the Brookshaw form).
from .direct_induction import inverse_sym3


# The normalisation n'_a = 3 / max(response, RESPONSE_FLOOR m2_a), m2_a = sum_b w_ab r_ab^2 / 2
# (the Brookshaw form's response to |x|^2 / 2, to which the Taylor form's is equal on a
# glass). Why: a particle at the edge of a clump has a lopsided neighbourhood whose large
# first moment leaves almost no response once the gradient term is removed, and 3 / response
# then makes that one row arbitrarily stiff. Through the fourth-order form's factor it sets
# the RKL2 stage count of the whole operator: on the 32^3 Roberts run's positions at
# t = 27.5 one row at response / m2 = 0.026 has 9.4x the next row's Gershgorin sum and
# raises the Collatz-Wielandt bound from 347 to 7915 (runs/roberts_flow/stiff_rows.py); on
# a 64^3 glass advected exactly to t = 9.1 a row at 0.041 raised it from 4.4e3 to 1.4e5, and
# the 64^3 run's stages went from ~25 to 2503 in one step. Below the floor the row stays
# exact for linear fields (the gradient term is scaled with n') and reads |x|^2 with the
# weight response / (RESPONSE_FLOOR m2) < 1. Rows below 0.25 on those loads: 1 of 32 768 and
# 2 of 262 144; 0.01 % of rows lie below 0.30-0.37.
RESPONSE_FLOOR = 0.25


@nb.njit(inline="always", cache=True)
def _separation(pos, box, a, b):
    """x_b - x_a, nearest image (comparisons, not a division and rint per axis: the same
    values except at half a box length, beyond every support, so for every pair of a list)."""
    return (min_image(pos[b, 0] - pos[a, 0], box[0]), min_image(pos[b, 1] - pos[a, 1], box[1]),
            min_image(pos[b, 2] - pos[a, 2], box[2]))


@nb.njit(inline="always", cache=True)
def _pair(kid, gamma, pos, mass, h, rho, box, a, b):
    """(dx, dy, dz) = x_b - x_a (nearest image), r, and the weights w = V_b (F_a + F_b) / r,
    w' = V_b F_a / r (F = -dW/dr); r = 0 or outside both supports gives zero weights."""
    dx, dy, dz = _separation(pos, box, a, b)
    r = np.sqrt(dx * dx + dy * dy + dz * dz)
    Ha = gamma * h[a]
    Hb = gamma * h[b]
    if r == 0.0 or (r >= Ha and r >= Hb):
        return dx, dy, dz, r, 0.0, 0.0
    Fa = 0.0
    if r < Ha:
        _, dWa, _ = kernel_terms(kid, r, Ha)
        Fa = -dWa
    Fb = 0.0
    if r < Hb:
        _, dWb, _ = kernel_terms(kid, r, Hb)
        Fb = -dWb
    V = mass[b] / rho[b]
    return dx, dy, dz, r, V * (Fa + Fb) / r, V * Fa / r


@nb.njit(parallel=True, cache=True)
def laplacian_coefficients(kid, gamma, pos, mass, h, rho, box, offsets, nbr, row_scale, kappa,
                           coef, fallback, response_floor=RESPONSE_FLOOR):
    """kappa (one entry per pair of the list): the operator's pair coefficients, with
    L f_a = sum_b kappa_ab (f_b - f_a) for the rows of the list, and coef = row_scale[a]
    kappa_ab, the coefficients of the term as the engine integrates it (for the Ohmic rate of
    B/rho, row_scale = -eta / rho_a); ``fallback[a]`` is 1 where
    the particle kept the normalised Brookshaw weights (singular M_a, or a normalisation
    that is not positive). Arrays other than ``kappa`` and ``fallback`` include the ghosts
    the list names. ``response_floor``: n'_a = 3 / max(response, response_floor m2_a), see
    RESPONSE_FLOOR."""
    n = offsets.shape[0] - 1
    for a in nb.prange(n):
        m00 = m01 = m02 = m11 = m12 = m22 = 0.0
        q0 = q1 = q2 = 0.0     # sum w' (r^2 / 2) r_ba: the gradient's error on |x|^2 / 2
        s0 = s1 = s2 = 0.0     # sum w r_ba: the first moment the Taylor term carries
        m2 = 0.0               # sum w r^2 / 2
        for k in range(offsets[a], offsets[a + 1]):
            dx, dy, dz, r, w, wp = _pair(kid, gamma, pos, mass, h, rho, box, a, nbr[k])
            # Kept for the second sweep below, which then evaluates no kernel.
            kappa[k] = w
            coef[k] = wp
            if w == 0.0:
                continue
            half_r2 = 0.5 * r * r
            m2 += w * half_r2
            m00 += wp * dx * dx
            m01 += wp * dx * dy
            m02 += wp * dx * dz
            m11 += wp * dy * dy
            m12 += wp * dy * dz
            m22 += wp * dz * dz
            q = wp * half_r2
            q0 += q * dx
            q1 += q * dy
            q2 += q * dz
            s0 += w * dx
            s1 += w * dy
            s2 += w * dz
        ok, i00, i01, i02, i11, i12, i22 = inverse_sym3(m00, m01, m02, m11, m12, m22)
        resp = 0.0
        if ok:
            e0 = i00 * q0 + i01 * q1 + i02 * q2
            e1 = i01 * q0 + i11 * q1 + i12 * q2
            e2 = i02 * q0 + i12 * q1 + i22 * q2
            resp = m2 - (s0 * e0 + s1 * e1 + s2 * e2)
            ok = resp > 0.0
        if not ok:
            fallback[a] = 1
            nrm = 3.0 / m2 if m2 > 0.0 else 0.0
            for k in range(offsets[a], offsets[a + 1]):
                kappa[k] = nrm * kappa[k]
                coef[k] = row_scale[a] * kappa[k]
            continue
        fallback[a] = 0
        nrm = 3.0 / max(resp, response_floor * m2)
        g0 = nrm * s0
        g1 = nrm * s1
        g2 = nrm * s2
        y0 = i00 * g0 + i01 * g1 + i02 * g2
        y1 = i01 * g0 + i11 * g1 + i12 * g2
        y2 = i02 * g0 + i12 * g1 + i22 * g2
        for k in range(offsets[a], offsets[a + 1]):
            dx, dy, dz = _separation(pos, box, a, nbr[k])
            kappa[k] = nrm * kappa[k] - coef[k] * (y0 * dx + y1 * dy + y2 * dz)
            coef[k] = row_scale[a] * kappa[k]


# The fourth-order form (MHD:ohmic_operator = 'taylor_fourth_order'). L above is exact for
# linear fields and |x|^2, so on a smooth field its leading error is the quartic term of the
# Taylor series, (1/24) sum_b kappa_ab (r_ba . grad)^4 f; over directions
# <(n . grad)^4> = (grad^2)^2 / 5, so L f = Lap f + q_a Lap^2 f + O(h^4) with
# q_a = sum_b kappa_ab r_ab^4 / 120. Lap^2 f is L(L f) to O(h^2), so
#
#     L4 f = L f - q_a L(L f)
#
# is O(h^4) on a smooth field (a deferred correction). Measured with the first-order shift
# of the Roberts eigenvalue at eta = 0.15 (runs/roberts_flow/mode_shift.py): the Ohmic
# term's shift falls from +0.0047 / +0.0022 / +0.0012 (16^3 / 24^3 / 32^3 glass; the h^2 of
# L) to +0.0002 / +0.0001 / +0.0000. For a decaying mode L has eigenvalue -lambda < 0 and
# L4 has -lambda - q lambda^2: more damped, never amplified, for the real spectrum L has
# (measured on 10^3 and 12^3 loads: |Im| / |Re| < 0.03); the cost is a stiffer operator
# (decay rates of the particle-scale modes up to twice those of L), which the stage count
# of RKL2 follows. The second product needs L f at the neighbours: under MPI a ghost
# exchange between the two products (the domain's, handed to the pass and to the RKL2
# operator as ``extend``).
QUARTIC_FACTOR = 1.0 / 120.0


@nb.njit(parallel=True, cache=True)
def quartic_moments(pos, box, offsets, nbr, kappa, out):
    """out[a] = QUARTIC_FACTOR sum_b kappa_ab r_ab^4 over row a of the pair list."""
    n = offsets.shape[0] - 1
    for a in nb.prange(n):
        s = 0.0
        for k in range(offsets[a], offsets[a + 1]):
            b = nbr[k]
            dx = min_image(pos[b, 0] - pos[a, 0], box[0])
            dy = min_image(pos[b, 1] - pos[a, 1], box[1])
            dz = min_image(pos[b, 2] - pos[a, 2], box[2])
            r2 = dx * dx + dy * dy + dz * dz
            s += kappa[k] * r2 * r2
        out[a] = QUARTIC_FACTOR * s


def fourth_order_bound_factor(quartic: np.ndarray, top: float, eta: float) -> np.ndarray:
    """Per row, the factor that turns the Gershgorin bound G_a of the Taylor operator (on
    B/rho, resistivity ``eta``) into one of its fourth-order form A - (q / eta) A^2, whose
    rows are bounded by G_a (1 + q_a max_b G_b / eta); ``top``: max_b G_b over every rank."""
    return 1.0 + quartic * (top / eta)
