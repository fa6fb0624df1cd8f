"""The magnetic (Maxwell-stress) pair terms of the momentum equation (paper eq. 4, 7, 9).

One pair function serves both users: the induction pass, which reports the magnetic
acceleration as a diagnostic (metric R1), and the SPHENIX force pass, which drives the
momentum equation with it. For a pair (a, b), e = r_ab / r, F = dW/dr,

    a_a += -m_b [S_a q_a F_a + S_b q_b F_b] . e,     q = 1 / (Omega rho^2),
    S = (P + B^2 / (2 mu0)) I - B B / mu0                                       (eq. 4)

and the symmetric divergence sum

    D_a += m_b [q_a F_a B_a + q_b F_b B_b] . e,

where the tension (B B) part and D may carry other weights t_a, t_b than q_a, q_b. Why:
with beta = B / rho, E_B = sum_a m_a rho_a beta_a^2 / 2 changes as
dE_B/dt = sum_a m_a (rho_a beta_a . dbeta_a/dt + beta_a^2 drho_a/dt / 2). The SPH continuity
equation drho_a/dt = 1/Omega_a sum_b m_b v_ab . grad_a W_ab(h_a) fixes the isotropic part
(weight q). A stretching term dbeta_a/dt = -sum_b w_ab v_ab (B_a . grad_a W_ab(h_a)) then
makes dE_B/dt = -sum_a m_a v_a . a_a with the tension weight t_a = w_ab / m_b (and t_b
from the same pair seen from b): eq. 17 (w_ab = m_b q_a) gives t = q; the volume-weighted
term of MHD:volume_weighted_stretching (w_ab = m_b / (Omega_a rho_a rho_b)) gives
t_a = 1 / (Omega_a rho_a rho_b), t_b = 1 / (Omega_b rho_a rho_b), equal to q at uniform
density. (Without the Omega factors the pair is conjugate too, but at uniform density its
tension is Omega times eq. 17's: the Alfven wave then ran 2 % slow, order 0.64.)

from which the Borve et al. (2001) monopole correction M_a = -beta_a B_a D_a / mu0
removes the B (div B) part of the stress force that drives the tensile instability
(Price 2012, sec. 4.5; Price et al. 2018, eq. 171). The weight beta_a follows SWIFT's
direct-induction scheme: 1 for plasma beta <= 2, falling linearly to 0 at beta = 10.
"""
from __future__ import annotations

import numba as nb


@nb.njit(inline="always", cache=True)
def stress_pair(mb, qa, qb, rho_a, rho_b, volume_tension, Fa, Fb, ex, ey, ez, Pa, Pb,
                Bax, Bay, Baz, Bbx, Bby, Bbz, inv_mu0):
    """Acceleration of a from the stress of the pair and the pair's term of D_a; q weights
    the isotropic part, t the tension and D (t = q, or with ``volume_tension``
    t_a = q_a rho_a / rho_b, t_b = q_b rho_b / rho_a)."""
    if volume_tension:
        ta = qa * rho_a / rho_b
        tb = qb * rho_b / rho_a
    else:
        ta = qa
        tb = qb
    Ba2 = Bax * Bax + Bay * Bay + Baz * Baz
    Bb2 = Bbx * Bbx + Bby * Bby + Bbz * Bbz
    wa = qa * Fa
    wb = qb * Fb
    Bae = ta * Fa * (Bax * ex + Bay * ey + Baz * ez)
    Bbe = tb * Fb * (Bbx * ex + Bby * ey + Bbz * ez)
    iso = wa * (Pa + 0.5 * inv_mu0 * Ba2) + wb * (Pb + 0.5 * inv_mu0 * Bb2)
    ax = -mb * (iso * ex - inv_mu0 * (Bae * Bax + Bbe * Bbx))
    ay = -mb * (iso * ey - inv_mu0 * (Bae * Bay + Bbe * Bby))
    az = -mb * (iso * ez - inv_mu0 * (Bae * Baz + Bbe * Bbz))
    return ax, ay, az, mb * (Bae + Bbe)


@nb.njit(inline="always", cache=True)
def tensile_weight(P, B2, mu0):
    """Weight of the monopole correction: 1 at plasma beta <= 2, 0 at beta >= 10."""
    if B2 <= 0.0:
        return 0.0
    beta = 2.0 * mu0 * P / B2
    return min(1.0, max(0.0, 0.125 * (10.0 - beta)))
