"""Shared helpers for the physics tests: run the induction pass on a prepared load."""
import numpy as np
import pytest

from cosmo_spmhd.mhd.direct_induction import induction_pass


def induction_rates(load, B, v, *, eta=0.0, psi=None, c_h=1.0, psi_hat=None, alpha_B=0.0,
                    sigma_h=1.0, sigma_divv=0.5, sigma_p=1.0, corrected=False, mu0=1.0,
                    omega_floor=0.0, normalised_laplacian=False):
    n = load.pos.shape[0]
    psi = np.zeros(n) if psi is None else psi
    psi_hat = psi / c_h if psi_hat is None else psi_hat
    out = {k: np.zeros((n, 3)) for k in ("dBr_dt", "curlB", "grad1", "str", "ded", "ohm", "ar",
                                          "f_mag", "lapB")}
    out.update({k: np.zeros(n) for k in ("dpsi_hat_dt", "divB", "divv", "dh_dt", "v_sig",
                                       "diff_rate")})
    k = load.kernel
    induction_pass(k.kid, k.gamma, load.pos, np.ascontiguousarray(v), load.mass, load.h, load.rho,
                   load.omega, np.ascontiguousarray(B), psi, np.full(n, c_h), psi_hat, load.box,
                   load.pairs.offsets, load.pairs.nbr, eta, alpha_B, sigma_h, sigma_divv, sigma_p, corrected,
                   out["dBr_dt"], out["dpsi_hat_dt"], out["divB"], out["curlB"], out["divv"], out["dh_dt"],
                   out["grad1"], out["v_sig"], out["diff_rate"], out["str"], out["ded"], out["ohm"], out["ar"],
                   mu0, out["f_mag"], out["lapB"], omega_floor, normalised_laplacian)
    return out


def rel_rms(a, b):
    return float(np.sqrt(((a - b) ** 2).sum(axis=-1).mean() / (b ** 2).sum(axis=-1).mean()))


@pytest.fixture
def rates():
    return induction_rates
