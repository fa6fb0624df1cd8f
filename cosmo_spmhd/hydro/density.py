"""The density pass, common to every hydro flavour (paper eq. 8 and 10).

Each particle's smoothing length is iterated by Newton's method to the SWIFT
condition h = eta * n^(-1/3), with n = sum_j W(r_ij, h) the kernel-weighted
number density (SWIFT's ``resolution_eta``; for equal masses this is
h = eta (m / rho)^(1/3)). The pass returns rho = sum_j m_j W(r_ij, h_i)
(self term included) and the grad-h factor

    Omega_i = 1 + h_i / (3 rho_i) * d rho_i / d h_i,

which is what the paper prints as f_ab in eq. 10: the pair sums divide by it
(Price 2012, eq. 27-29; SWIFT stores its inverse as ``f``).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ..kernels import kernel_terms
from ..neighbours import min_image

# Newton iteration controls (SWIFT: SPH:h_tolerance 1e-4, max_ghost_iterations 30).
_MAX_ITER = 30


@nb.njit(parallel=True, cache=True)
def density_pass(kid, gamma, eta, h_tol, pos, mass, box, offsets, nbr, h, H_limit,
                 rho, omega, n_ngb, n_iter):
    """Iterate h to the target and compute rho and Omega for every particle.

    ``h`` is read as the initial guess and overwritten. ``H_limit`` is the largest
    support the pair list can serve for each particle; a particle that needs more
    stops with the h it wants (its rho is then not final) and is counted in the
    return value, so the caller rebuilds the list around the new h and calls again.

    Runs over the rows of the pair list (a rank's owned particles); partners j index
    ``pos`` and ``mass``, which also hold the ghosts.
    """
    n = offsets.shape[0] - 1
    eta3 = eta * eta * eta
    n_over = 0
    for i in nb.prange(n):
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        hi = h[i]
        h_lo = 0.0
        h_hi = np.inf
        it = 0
        over = 0
        while True:
            H = gamma * hi
            W0, _, dW0 = kernel_terms(kid, 0.0, H)
            num = W0
            dnum = dW0
            rhoi = mass[i] * W0
            drho = mass[i] * dW0
            H2 = H * H
            for k in range(offsets[i], offsets[i + 1]):
                j = nbr[k]
                dx = min_image(pos[j, 0] - xi, box[0])
                dy = min_image(pos[j, 1] - yi, box[1])
                dz = min_image(pos[j, 2] - zi, box[2])
                r2 = dx * dx + dy * dy + dz * dz
                if r2 < H2:
                    W, _, dWdH = kernel_terms(kid, np.sqrt(r2), H)
                    num += W
                    dnum += dWdH
                    rhoi += mass[j] * W
                    drho += mass[j] * dWdH
            # f(h) = n h^3 - eta^3 is monotonic in h; d/dh uses dW/dh = gamma dW/dH.
            h3 = hi * hi * hi
            f = num * h3 - eta3
            df = 3.0 * num * hi * hi + h3 * gamma * dnum
            it += 1
            if df > 0.0 and abs(f) < h_tol * hi * df:
                break  # the Newton step would be below tolerance: hi is the root
            if it >= _MAX_ITER:
                break
            if f > 0.0:
                h_hi = hi
            else:
                h_lo = hi
            h_new = hi - f / df if df > 0.0 else -1.0
            if not (h_lo < h_new < h_hi):
                h_new = 0.5 * (h_lo + h_hi) if h_hi < np.inf else 2.0 * hi
            h_new = min(max(h_new, 0.5 * hi), 2.0 * hi)
            if gamma * h_new >= H_limit[i]:
                # Keep the wanted h so that the caller's wider list can serve it.
                over = 1
                hi = h_new
                break
            hi = h_new
        h[i] = hi
        rho[i] = rhoi
        omega[i] = 1.0 + hi * drho * gamma / (3.0 * rhoi)
        n_ngb[i] = num * (4.0 * np.pi / 3.0) * (gamma * hi) ** 3
        n_iter[i] = it
        n_over += over
    return n_over


def predict_smoothing_lengths(h: np.ndarray, dh_dt: np.ndarray, dt: float) -> None:
    """Drift h with the continuity equation, dh/dt = (h / 3) div v, as SWIFT does in its
    drift. A guess for the Newton iteration only: it converges to the same tolerance from
    here, more often at the first evaluation. The exponent is capped: a guess, never a jump."""
    h *= np.exp(np.clip(dh_dt * dt / h, -0.25, 0.25))
