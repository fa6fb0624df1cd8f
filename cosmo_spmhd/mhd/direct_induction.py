"""Direct-induction SPMHD: the induction pass (paper eq. 12-19).

Evolved variables per particle: B/rho and the Dedner scalar over its speed,
psi_hat = psi / c_h. One gather loop over the pair list computes, for particle a,

  div B_a   = 1/(Omega_a rho_a) sum_b m_b (B_b - B_a) . grad_a W_ab(h_a)          (eq. 15)
  curl B_a  = 1/(Omega_a rho_a) sum_b m_b (B_a - B_b) x grad_a W_ab(h_a)
  div v_a   = 1/(Omega_a rho_a) sum_b m_b (v_b - v_a) . grad_a W_ab(h_a)
  <grad 1>_a = sum_b m_b / rho_b grad_a W_ab(h_a)                                 (eq. 36)

and the four source terms of d(B/rho)_a/dt (eq. 16):

  stretching  -1/(Omega_a rho_a^2) sum_b m_b (v_a - v_b) (B_a . grad_a W_ab(h_a))    (eq. 17,
              with the neighbour mass m_b that the printed equation drops; Price et al. 2018)
              or, with MHD:volume_weighted_stretching, -1/(Omega_a rho_a) sum_b (m_b/rho_b)
              (v_a - v_b) (B_a . grad_a W_ab(h_a)): summed with m_a over a density jump the first
              does not telescope to the flux through it (runs/mhd_tests/slow_shock.md), the
              second nearly does; at uniform density the two are the same
  Dedner      -sum_b m_b [psi_a/(Omega_a rho_a^2) grad_a W_ab(h_a)
                          + psi_b/(Omega_b rho_b^2) grad_a W_ab(h_b)]                  (eq. 18)
  Ohmic       eta sum_b m_b (B_a - B_b)/(rho_a rho_b) [F_ab(h_a) + F_ab(h_b)] / r_ab   (eq. 19,
              kernel gradient averaged over h_a and h_b so that sum_a m_a (B/rho)_a is
              conserved to round-off)
  artificial  (alpha_B / 2) sum_b m_b v_sig,B (B_a - B_b) [F_ab(h_a)/(Omega_a rho_a^2)
  resistivity                    + F_ab(h_b)/(Omega_b rho_b^2)],  v_sig,B = |v_ab x r_hat_ab|
              (Price et al. 2018, eq. 182-183 written for B/rho)

with F = dW/dr and grad_a W_ab(h) = F(r_ab, h) r_hat_ab. The Dedner scalar obeys
(eq. 13, Tricco, Price & Bate 2016)

  d psi_hat / dt = -sigma_h c_h div B - sigma_divv psi_hat div v - sigma_p psi_hat c_h / h.

The same loop returns the largest pair signal speed, c_a + c_b - beta min(0, v_ab . r_hat),
for the time step. Everything is written to index a only, so the prange is race-free.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ..kernels import kernel_terms, PAIR_LOOP_FASTMATH
from ..neighbours import min_image
from .forces import stress_pair
from .resistivity import (coefficient_resistivity, neighbour_sums, ohmic_active, ohmic_rate,
                          ohmic_row, store_ow_resistivity)

# Signal-speed weight of approaching pairs (SPHENIX beta_visc = 3).
BETA_SIGNAL = 3.0
# Arrays of no rows: outputs the pass does not write (the t_* terms without metrics;
# ``ohm_coef`` / ``ded_*`` when the Ohmic / Dedner operator is not exported).
EMPTY1 = np.zeros(0)
EMPTY3 = np.zeros((0, 3))


@nb.njit(inline="always", cache=True)
def inverse_sym3(c00, c01, c02, c11, c12, c22):
    """Inverse of a symmetric 3x3 matrix by cofactors, and whether it is safe to use:
    invertible with a Frobenius condition number below 1e3."""
    A = c11 * c22 - c12 * c12
    Bc = c02 * c12 - c01 * c22
    Cc = c01 * c12 - c02 * c11
    det = c00 * A + c01 * Bc + c02 * Cc
    if det == 0.0 or not np.isfinite(det):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    inv = 1.0 / det
    i00 = A * inv
    i01 = Bc * inv
    i02 = Cc * inv
    i11 = (c00 * c22 - c02 * c02) * inv
    i12 = (c01 * c02 - c00 * c12) * inv
    i22 = (c00 * c11 - c01 * c01) * inv
    fro = c00 * c00 + c11 * c11 + c22 * c22 + 2.0 * (c01 * c01 + c02 * c02 + c12 * c12)
    fro_i = i00 * i00 + i11 * i11 + i22 * i22 + 2.0 * (i01 * i01 + i02 * i02 + i12 * i12)
    return fro * fro_i < 1e6, i00, i01, i02, i11, i12, i22


@nb.njit(parallel=True, cache=True, fastmath=PAIR_LOOP_FASTMATH)
def induction_pass(kid, gamma, pos, vel, mass, h, rho, omega, B, psi, c_h, psi_hat, box,
                   offsets, nbr, eta, alpha_B, sigma_h, sigma_divv, sigma_p, corrected,
                   dBr_dt, dpsi_hat_dt, divB, curlB, divv, dh_dt, grad1, v_sig, diff_rate,
                   t_str, t_ded, t_ohm, t_ar, mu0, f_mag, lapB, omega_floor,
                   normalised_laplacian, volume_stretch, ohm_coef, ohmic_in_rate,
                   ded_self, ded_pair, div_pair, dedner_in_rate, ow_eta, stretch_given):
    """One gather pass; the t_* term arrays, f_mag and lapB are written only when they
    have n rows (the metrics are on).

    ``eta`` is the Ohmic resistivity: a float (MHD:resistivity = 'constant'), or one value per
    particle the pair list names (owned rows, then ghosts), which the Ohmic term uses as
    eta_ab = (eta_a + eta_b) / 2 (``resistivity.py``; a separate compiled specialisation, so
    the constant path does none of its work). With per-particle values ``ohm_coef`` receives
    the coefficients of unit resistivity, and ``ow_eta`` (n rows) the resistivity W_a at which
    the particle's overwinding trigger would be 1 (OW = W / eta for a uniform eta).

    ``ohm_coef``, when it has one entry per pair of the list, receives the Ohmic term's
    pair coefficients c_ab, with which the term reads sum_b c_ab (B_a - B_b) (zero for a
    pair outside both supports): the operator that ``super_step`` integrates. With
    ``ohmic_in_rate`` false the Ohmic term is left out of dBr_dt and of ``diff_rate``
    (it is then integrated apart, by ``super_step``); t_ohm and lapB still hold it.

    ``ded_self`` (n rows), ``ded_pair`` and ``div_pair`` (one row per pair), when they have
    those sizes, receive the Dedner wave operator of the pass, with which
    d(B/rho)_a/dt|Dedner = ded_self_a psi_a + sum_b ded_pair_ab psi_b and
    div B_a = sum_b div_pair_ab . (B_b - B_a) (the div B the pass reports, difference form
    or linear-exact). With ``dedner_in_rate`` false the Dedner terms are left out of dBr_dt,
    dpsi_hat_dt is 0 (psi_hat is then integrated apart, by ``cleaning_substeps``) and the
    signal speed holds the flow's part alone: c_h no longer limits the step.

    f_mag is the magnetic part of the momentum equation (eq. 9 with the Maxwell stress
    S = (B^2/2 I - B B)/mu0 of eq. 4) plus the Borve et al. (2001) monopole correction
    M_a = -B_a/mu0 sum_b m_b [B_a/(Omega_a rho_a^2) + B_b/(Omega_b rho_b^2)] . grad_a W,
    computed here as a diagnostic (R1, eq. 34). lapB is the SPH (Brookshaw) Laplacian of
    B that the Ohmic term scales: Omega_Ohm = eta lapB / rho_a (used by OW, eq. 52).

    With ``corrected``, the velocity and field gradients behind the stretching term and
    the reported div B, curl B and div v are made exact for linear fields by the particle's
    second-moment matrix (Bonet & Lok 1999; Price 2012, sec. 2.4):
    grad f = D(f) C^-1 with D(f) = sum_b m_b (f_a - f_b) (x) grad_a W_ab and
    C = sum_b m_b r_ab (x) grad_a W_ab. Where C is too ill-conditioned to invert
    safely (condition number above 1e3) the particle falls back to the standard form.
    The Dedner grad psi keeps the symmetric form: a linear-exact grad psi (not conjugate
    to the divergence) made cleaning unstable within two time units (measured).

    ``diff_rate`` receives a bound on the largest decay rate of the explicit diffusion
    operators (Ohmic and artificial resistivity) that the particle's row can contribute:
    the Gershgorin row sum |A_aa| + sum_b |A_ab| of their matrix acting on B/rho. Every
    eigenvalue of the operator is at most its largest row sum, so a step dt below
    0.9 / max(diff_rate) keeps the kick-drift-kick stable (it needs dt |lambda| < 1,
    docs/equations.md) on any particle arrangement; h^2 / eta alone does not.

    ``dh_dt`` receives the smoothing-length rate of the continuity equation, the guess of
    the next density pass (``hydro.density.predict_smoothing_lengths``).

    ``stretch_given``, when it has n rows, holds a stretching term computed apart
    (MHD:stretching_gradient = 'cubic_fit', cubic_gradient.py) that replaces the pass's
    own in the rates, the terms and OW at every row where it is not NaN.

    Runs over the rows of the pair list (a rank's owned particles); the per-particle
    inputs read at b (pos, vel, mass, h, rho, omega, B, psi) also hold the ghosts.
    """
    n = offsets.shape[0] - 1
    keep_terms = t_str.shape[0] == n
    store_coef = ohm_coef.shape[0] == nbr.shape[0] and nbr.shape[0] > 0
    store_ded = ded_pair.shape[0] == nbr.shape[0] and nbr.shape[0] > 0
    c_wave = 1.0 if dedner_in_rate else 0.0
    given = stretch_given.shape[0] == n
    with_ohmic = ohmic_active(eta) or keep_terms
    for a in nb.prange(n):
        # Second-moment matrix C (symmetric) and the difference tensors of v and B.
        c00 = c01 = c02 = c11 = c12 = c22 = 0.0
        v00 = v01 = v02 = v10 = v11 = v12 = v20 = v21 = v22 = 0.0
        b00 = b01 = b02 = b10 = b11 = b12 = b20 = b21 = b22 = 0.0
        xa = pos[a, 0]
        ya = pos[a, 1]
        za = pos[a, 2]
        Ha = gamma * h[a]
        Ha2 = Ha * Ha
        rho_a = rho[a]
        om_a = max(omega[a], omega_floor)
        Bax = B[a, 0]
        Bay = B[a, 1]
        Baz = B[a, 2]
        vax = vel[a, 0]
        vay = vel[a, 1]
        vaz = vel[a, 2]
        pa = psi[a] / (om_a * rho_a * rho_a)
        ca = c_h[a]
        div_b = 0.0
        div_v = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        g1x = 0.0
        g1y = 0.0
        g1z = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        dx_ = 0.0
        dy_ = 0.0
        dz_ = 0.0
        ox = 0.0
        oy = 0.0
        oz = 0.0
        arx = 0.0
        ary = 0.0
        arz = 0.0
        vs = 2.0 * ca * c_wave
        # Magnetic force, symmetric divergence for the monopole term, Laplacian of B.
        qa = 1.0 / (om_a * rho_a * rho_a)
        fx = 0.0
        fy = 0.0
        fz = 0.0
        dsym = 0.0
        lx = 0.0
        ly = 0.0
        lz = 0.0
        m2 = 0.0
        row_ohm = 0.0
        # Neighbour-resistivity sums of a per-particle eta (unused, and compiled away, else).
        kx = 0.0
        ky = 0.0
        kz = 0.0
        krow = 0.0
        row_ar = 0.0
        psx = 0.0
        psy = 0.0
        psz = 0.0
        for k in range(offsets[a], offsets[a + 1]):
            b = nbr[k]
            # r_ab = r_a - r_b, the direction grad_a W_ab points along (times F < 0).
            rx = -min_image(pos[b, 0] - xa, box[0])
            ry = -min_image(pos[b, 1] - ya, box[1])
            rz = -min_image(pos[b, 2] - za, box[2])
            r2 = rx * rx + ry * ry + rz * rz
            Hb = gamma * h[b]
            if store_coef:
                ohm_coef[k] = 0.0
            if store_ded:
                for i in range(3):
                    ded_pair[k, i] = 0.0
                    div_pair[k, i] = 0.0
            if r2 >= Ha2 and r2 >= Hb * Hb:
                continue
            r = np.sqrt(r2)
            inv_r = 1.0 / r
            ex = rx * inv_r
            ey = ry * inv_r
            ez = rz * inv_r
            mb = mass[b]
            rho_b = rho[b]
            dBx = Bax - B[b, 0]
            dBy = Bay - B[b, 1]
            dBz = Baz - B[b, 2]
            dvx = vax - vel[b, 0]
            dvy = vay - vel[b, 1]
            dvz = vaz - vel[b, 2]
            Fa = 0.0
            if r2 < Ha2:
                _, Fa, _ = kernel_terms(kid, r, Ha)
                gx = Fa * ex
                gy = Fa * ey
                gz = Fa * ez
                # Gather (h_a) sums, normalised after the loop.
                div_b -= mb * (dBx * gx + dBy * gy + dBz * gz)
                div_v -= mb * (dvx * gx + dvy * gy + dvz * gz)
                cx += mb * (dBy * gz - dBz * gy)
                cy += mb * (dBz * gx - dBx * gz)
                cz += mb * (dBx * gy - dBy * gx)
                wv = mb / rho_b
                g1x += wv * gx
                g1y += wv * gy
                g1z += wv * gz
                Bg = mb * (Bax * gx + Bay * gy + Baz * gz)
                if volume_stretch:
                    # Neighbour volume m_b / rho_b; after the common 1 / (Omega_a rho_a^2)
                    # below the term is 1/(Omega_a rho_a) sum_b V_b (v_b - v_a)(B_a . grad_a W).
                    Bg *= rho_a / rho_b
                sx -= dvx * Bg
                sy -= dvy * Bg
                sz -= dvz * Bg
                if corrected:
                    w = mb * Fa * inv_r
                    wx = w * rx
                    wy = w * ry
                    wz = w * rz
                    c00 += wx * rx
                    c01 += wx * ry
                    c02 += wx * rz
                    c11 += wy * ry
                    c12 += wy * rz
                    c22 += wz * rz
                    v00 += dvx * wx
                    v01 += dvx * wy
                    v02 += dvx * wz
                    v10 += dvy * wx
                    v11 += dvy * wy
                    v12 += dvy * wz
                    v20 += dvz * wx
                    v21 += dvz * wy
                    v22 += dvz * wz
                    b00 += dBx * wx
                    b01 += dBx * wy
                    b02 += dBx * wz
                    b10 += dBy * wx
                    b11 += dBy * wy
                    b12 += dBy * wz
                    b20 += dBz * wx
                    b21 += dBz * wy
                    b22 += dBz * wz
                dx_ -= mb * pa * gx
                dy_ -= mb * pa * gy
                dz_ -= mb * pa * gz
                if store_ded:
                    psx += mb * gx
                    psy += mb * gy
                    psz += mb * gz
                    # m_b grad_a W: the divergence weight before its normalisation below.
                    div_pair[k, 0] = mb * gx
                    div_pair[k, 1] = mb * gy
                    div_pair[k, 2] = mb * gz
            Fb = 0.0
            if r2 < Hb * Hb:
                _, Fb, _ = kernel_terms(kid, r, Hb)
                om_b = max(omega[b], omega_floor)
                pb = psi[b] / (om_b * rho_b * rho_b)
                dx_ -= mb * pb * Fb * ex
                dy_ -= mb * pb * Fb * ey
                dz_ -= mb * pb * Fb * ez
                if store_ded:
                    wb = -mb * Fb / (om_b * rho_b * rho_b)
                    ded_pair[k, 0] = wb * ex
                    ded_pair[k, 1] = wb * ey
                    ded_pair[k, 2] = wb * ez
            if keep_terms:
                # The same pair function drives the momentum equation in hydro/sphenix.py.
                qb = 1.0 / (max(omega[b], omega_floor) * rho_b * rho_b)
                ax, ay, az, ds = stress_pair(mb, qa, qb, rho_a, rho_b, volume_stretch, Fa, Fb,
                                             ex, ey, ez, 0.0, 0.0, Bax, Bay, Baz,
                                             B[b, 0], B[b, 1], B[b, 2], 1.0)
                fx += ax
                fy += ay
                fz += az
                dsym += ds
            if with_ohmic:
                wl = mb / rho_b * (Fa + Fb) * inv_r
                lx += wl * dBx
                ly += wl * dBy
                lz += wl * dBz
                m2 -= 0.5 * wl * r2
                if store_coef:
                    ohm_coef[k] = wl
                # Row a of the operator on B/rho: -|wl| on a's own B/rho, |wl| rho_b / rho_a
                # on b's (times eta and the normalisation after the loop).
                rw = 1.0 + rho_b / rho_a
                row_ohm -= wl * rw
                kx, ky, kz, krow = neighbour_sums(eta, b, wl, dBx, dBy, dBz, rw, kx, ky, kz, krow)
            if alpha_B != 0.0:
                crx = dvy * ez - dvz * ey
                cry = dvz * ex - dvx * ez
                crz = dvx * ey - dvy * ex
                vsb = np.sqrt(crx * crx + cry * cry + crz * crz)
                wa = 0.5 * alpha_B * mb * vsb * (Fa / (om_a * rho_a * rho_a)
                                                 + Fb / (max(omega[b], omega_floor) * rho_b * rho_b))
                arx += wa * dBx
                ary += wa * dBy
                arz += wa * dBz
                row_ar -= wa * (rho_a + rho_b)
            mu = dvx * ex + dvy * ey + dvz * ez
            vsig_ab = c_wave * (ca + c_h[b]) - (BETA_SIGNAL * mu if mu < 0.0 else 0.0)
            if vsig_ab > vs:
                vs = vsig_ab
        inv = 1.0 / (om_a * rho_a)
        divB[a] = div_b * inv
        divv[a] = div_v * inv
        # The difference-form div v, not the corrected one: it is the rate at which the
        # density sum changes (Omega rho div v), so it predicts the next h (dh/dt = h div v/3).
        dh_dt[a] = h[a] * divv[a] / 3.0
        curlB[a, 0] = cx * inv
        curlB[a, 1] = cy * inv
        curlB[a, 2] = cz * inv
        ok = False
        if corrected:
            ok, i00, i01, i02, i11, i12, i22 = inverse_sym3(c00, c01, c02, c11, c12, c22)
        if ok:
            # grad v = D(v) C^-1 and grad B = D(B) C^-1, entry (i, j) = d f_i / d x_j.
            g00 = v00 * i00 + v01 * i01 + v02 * i02
            g11 = v10 * i01 + v11 * i11 + v12 * i12
            g22 = v20 * i02 + v21 * i12 + v22 * i22
            divv[a] = g00 + g11 + g22
            B00 = b00 * i00 + b01 * i01 + b02 * i02
            B01 = b00 * i01 + b01 * i11 + b02 * i12
            B02 = b00 * i02 + b01 * i12 + b02 * i22
            B10 = b10 * i00 + b11 * i01 + b12 * i02
            B11 = b10 * i01 + b11 * i11 + b12 * i12
            B12 = b10 * i02 + b11 * i12 + b12 * i22
            B20 = b20 * i00 + b21 * i01 + b22 * i02
            B21 = b20 * i01 + b21 * i11 + b22 * i12
            B22 = b20 * i02 + b21 * i12 + b22 * i22
            divB[a] = B00 + B11 + B22
            curlB[a, 0] = B21 - B12
            curlB[a, 1] = B02 - B20
            curlB[a, 2] = B10 - B01
            # (grad v) . B_a = D(v) (C^-1 B_a); the sums are rescaled so that after the
            # common 1/(Omega rho^2) factor below they equal (grad v) . B_a / rho_a.
            y0 = i00 * Bax + i01 * Bay + i02 * Baz
            y1 = i01 * Bax + i11 * Bay + i12 * Baz
            y2 = i02 * Bax + i12 * Bay + i22 * Baz
            f = om_a * rho_a
            sx = f * (v00 * y0 + v01 * y1 + v02 * y2)
            sy = f * (v10 * y0 + v11 * y1 + v12 * y2)
            sz = f * (v20 * y0 + v21 * y1 + v22 * y2)
            if store_ded:
                # div B = sum_b (B_a - B_b) . C^-1 (m_b grad_a W): weight -C^-1 (m_b grad_a W).
                for k in range(offsets[a], offsets[a + 1]):
                    w0 = div_pair[k, 0]
                    w1 = div_pair[k, 1]
                    w2 = div_pair[k, 2]
                    div_pair[k, 0] = -(i00 * w0 + i01 * w1 + i02 * w2)
                    div_pair[k, 1] = -(i01 * w0 + i11 * w1 + i12 * w2)
                    div_pair[k, 2] = -(i02 * w0 + i12 * w1 + i22 * w2)
        elif store_ded:
            for k in range(offsets[a], offsets[a + 1]):
                for i in range(3):
                    div_pair[k, i] *= inv
        if store_ded:
            # The psi_a part of the Dedner term per unit psi_a.
            ded_self[a, 0] = -qa * psx
            ded_self[a, 1] = -qa * psy
            ded_self[a, 2] = -qa * psz
        grad1[a, 0] = g1x
        grad1[a, 1] = g1y
        grad1[a, 2] = g1z
        inv2 = inv / rho_a
        sx *= inv2
        sy *= inv2
        sz *= inv2
        if given and not np.isnan(stretch_given[a, 0]):
            sx = stretch_given[a, 0]
            sy = stretch_given[a, 1]
            sz = stretch_given[a, 2]
        nrm = 1.0
        if normalised_laplacian and m2 > 0.0:
            # The Brookshaw sum of r^2/2 about the particle is 3 in the continuum; dividing by
            # its particle value restores the Laplacian's normalisation when the neighbour
            # volumes m_b / rho_b are biased (disordered loads overestimate rho).
            nrm = 3.0 / m2
            lx *= nrm
            ly *= nrm
            lz *= nrm
        ox, oy, oz = ohmic_rate(eta, a, nrm, rho_a, lx, ly, lz, kx, ky, kz)
        if store_coef:
            scale = coefficient_resistivity(eta) * nrm / rho_a
            for k in range(offsets[a], offsets[a + 1]):
                ohm_coef[k] *= scale
        # Each term enters the rates unless it is integrated apart.
        rx_ = sx + arx
        ry_ = sy + ary
        rz_ = sz + arz
        diff_rate[a] = row_ar
        if ohmic_in_rate:
            diff_rate[a] += ohmic_row(eta, a, nrm, row_ohm, krow)
            rx_ += ox
            ry_ += oy
            rz_ += oz
        if dedner_in_rate:
            rx_ += dx_
            ry_ += dy_
            rz_ += dz_
        dBr_dt[a, 0] = rx_
        dBr_dt[a, 1] = ry_
        dBr_dt[a, 2] = rz_
        # With corrected gradients the Dedner source is the linear-exact div B: on disordered
        # particles the difference form reads discretisation error of a solenoidal field as
        # divergence, and cleaning it away damps the field itself (measured in the notes).
        dpsi_hat_dt[a] = c_wave * (-sigma_h * ca * divB[a] - sigma_divv * psi_hat[a] * divv[a]
                                   - sigma_p * psi_hat[a] * ca / h[a])
        v_sig[a] = vs
        store_ow_resistivity(eta, ow_eta, a, sx + dx_, sy + dy_, sz + dz_, lx, ly, lz,
                             Bax, Bay, Baz, rho_a, h[a])
        if keep_terms:
            t_str[a, 0] = sx
            t_str[a, 1] = sy
            t_str[a, 2] = sz
            t_ded[a, 0] = dx_
            t_ded[a, 1] = dy_
            t_ded[a, 2] = dz_
            t_ohm[a, 0] = ox
            t_ohm[a, 1] = oy
            t_ohm[a, 2] = oz
            t_ar[a, 0] = arx
            t_ar[a, 1] = ary
            t_ar[a, 2] = arz
            fx -= Bax * dsym
            fy -= Bay * dsym
            fz -= Baz * dsym
            f_mag[a, 0] = fx / mu0
            f_mag[a, 1] = fy / mu0
            f_mag[a, 2] = fz / mu0
            lapB[a, 0] = lx
            lapB[a, 1] = ly
            lapB[a, 2] = lz


def rates_on_load(load, B, v, *, eta=0.0, psi=None, c_h=1.0, psi_hat=None, alpha_B=0.0,
                  sigma_h=1.0, sigma_divv=0.5, sigma_p=1.0, corrected=False, mu0=1.0,
                  omega_floor=0.0, normalised_laplacian=False, split=False, stretch_given=None) -> dict:
    """Every output of one induction pass over a prepared load (``particle_load.prepare_load``)
    for the field ``B`` and velocities ``v``, metric terms included, as a dict of arrays:
    the physics tests and the diagnostics under runs/ evaluate the scheme's operators with it.
    With ``split`` the Ohmic and Dedner terms are left out of the rates and their operators
    are returned instead (``ohm_coef``, ``ded_self``, ``ded_pair``, ``div_pair``). ``eta`` may
    be one resistivity per particle (MHD:resistivity = 'ow_adaptive'); the output then also
    holds ``ow_eta`` and the unit-resistivity pair coefficients ``ohm_coef``.
    ``stretch_given``: a stretching term computed apart, as the pass takes it."""
    n = load.pos.shape[0]
    per_particle = np.ndim(eta) > 0
    if per_particle:
        eta = np.ascontiguousarray(eta, dtype=np.float64)
    psi = np.zeros(n) if psi is None else psi
    psi_hat = psi / c_h if psi_hat is None else psi_hat
    out = {k: np.zeros((n, 3)) for k in ("dBr_dt", "curlB", "grad1", "str", "ded", "ohm", "ar",
                                          "f_mag", "lapB")}
    out.update({k: np.zeros(n) for k in ("dpsi_hat_dt", "divB", "divv", "dh_dt", "v_sig",
                                       "diff_rate")})
    n_pairs = load.pairs.nbr.shape[0]
    if split:
        out.update(ohm_coef=np.zeros(n_pairs), ded_self=np.zeros((n, 3)),
                   ded_pair=np.zeros((n_pairs, 3)), div_pair=np.zeros((n_pairs, 3)))
        operators = (out["ohm_coef"], False, out["ded_self"], out["ded_pair"], out["div_pair"],
                     False)
    else:
        ohm_coef = EMPTY1
        if per_particle:
            ohm_coef = out["ohm_coef"] = np.zeros(n_pairs)
        operators = (ohm_coef, True, EMPTY3, EMPTY3, EMPTY3, True)
    if per_particle:
        out["ow_eta"] = np.zeros(n)
    k = load.kernel
    induction_pass(k.kid, k.gamma, load.pos, np.ascontiguousarray(v), load.mass, load.h, load.rho,
                   load.omega, np.ascontiguousarray(B), psi, np.full(n, c_h), psi_hat, load.box,
                   load.pairs.offsets, load.pairs.nbr, eta, alpha_B, sigma_h, sigma_divv, sigma_p, corrected,
                   out["dBr_dt"], out["dpsi_hat_dt"], out["divB"], out["curlB"], out["divv"], out["dh_dt"],
                   out["grad1"], out["v_sig"], out["diff_rate"], out["str"], out["ded"], out["ohm"], out["ar"],
                   mu0, out["f_mag"], out["lapB"], omega_floor, normalised_laplacian, False,
                   *operators, out.get("ow_eta", EMPTY1),
                   EMPTY3 if stretch_given is None else np.ascontiguousarray(stretch_given))
    return out
