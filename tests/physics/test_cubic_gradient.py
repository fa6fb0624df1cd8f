"""The cubic-fit velocity gradient of the stretching term (MHD:stretching_gradient =
'cubic_fit', mhd/cubic_gradient.py): exact for every cubic field on a disordered load
(the linear-exact gradient is not), an O(h^3) error on a smooth mode where the
linear-exact one is O(h^2) low, and, in the induction pass, the stretching term
(grad v) . B / rho it gives replacing the pass's own."""
import numpy as np
import pytest

from cosmo_spmhd.mhd.cubic_gradient import cubic_fit_gradient, stretching_rate
from cosmo_spmhd.mhd.direct_induction import rates_on_load

from .conftest import disordered_load


@pytest.fixture(scope="module")
def load():
    return disordered_load(10, seed=5)


def _fit(load, v):
    n = load.pos.shape[0]
    grad = np.zeros((n, 3, 3))
    fallback = np.zeros(n, dtype=np.int8)
    k = load.kernel
    cubic_fit_gradient(k.kid, k.gamma, load.pos, np.ascontiguousarray(v), load.h, load.box,
                       load.pairs.offsets, load.pairs.nbr, grad, fallback)
    return grad, fallback


def _local_cubic(load, centre):
    """A cubic field about ``centre`` (no wrap inside a support) and its gradient there."""
    d = load.pos - centre
    d -= load.box * np.rint(d / load.box)
    x, y, z = d.T
    v = np.stack([0.3 * x - y * y + 0.5 * x * y * z, x * x * x - 2 * z + y * z,
                  x * z * z + 0.7 * y * y * y - x], axis=1)
    return v


def test_exact_for_cubic_fields_on_a_disordered_load(load):
    # The field is a cubic in the separation from particle 0, so the fit at particle 0 is
    # exact: the gradient there is the linear part (0.3, -1, 0; 0, 0, -2; -1, 0, 0).
    v = _local_cubic(load, load.pos[0])
    grad, fallback = _fit(load, v)
    assert fallback[0] == 0
    exact = np.array([[0.3, 0.0, 0.0], [0.0, 0.0, -2.0], [-1.0, 0.0, 0.0]])
    assert np.max(np.abs(grad[0] - exact)) < 1e-9


def _mode(load, k):
    x, y, z = load.pos.T
    v = np.stack([np.sin(k * y), np.sin(k * z), np.sin(k * x)], axis=1)
    G = np.zeros((len(x), 3, 3))
    G[:, 0, 1] = k * np.cos(k * y)
    G[:, 1, 2] = k * np.cos(k * z)
    G[:, 2, 0] = k * np.cos(k * x)
    return v, G


def test_error_on_a_smooth_mode_falls_as_h_cubed_where_the_linear_exact_one_is_h_squared():
    errors = {}
    for n in (10, 16):
        load = disordered_load(n, seed=7)
        v, G = _mode(load, 1.0)
        grad, fallback = _fit(load, v)
        assert fallback.sum() == 0
        # The linear-exact gradient of the pass through its stretching term at B = e_j:
        # (grad v) . e_j / rho, column j of grad v.
        lin = np.zeros_like(G)
        for j in range(3):
            B = np.zeros_like(v)
            B[:, j] = 1.0
            out = rates_on_load(load, B, v, corrected=True)
            lin[:, :, j] = out["str"] * load.rho[:, None]
        errors[n] = [np.sqrt(np.sum((g - G) ** 2) / np.sum(G ** 2)) for g in (grad, lin)]
    cubic_ratio = errors[10][0] / errors[16][0]
    linear_ratio = errors[10][1] / errors[16][1]
    # h falls by 1.6: an O(h^3) error by 4.1, an O(h^2) one by 2.56.
    assert cubic_ratio > 3.3, errors  # measured 4.06 (0.0114 -> 0.0028); linear-exact 2.20
    assert errors[16][0] < 0.1 * errors[16][1], errors
    assert linear_ratio < cubic_ratio, errors


def test_the_pass_takes_the_given_stretching_term(load):
    v, _ = _mode(load, 1.0)
    rng = np.random.default_rng(2)
    B = rng.normal(size=v.shape)
    grad, _ = _fit(load, v)
    given = stretching_rate(grad, B, load.rho)
    given[3] = np.nan  # a fallback row keeps the pass's own term
    base = rates_on_load(load, B, v, corrected=True)
    out = rates_on_load(load, B, v, corrected=True, stretch_given=given)
    keep = np.ones(len(v), dtype=bool)
    keep[3] = False
    assert np.array_equal(out["str"][keep], given[keep])
    assert np.array_equal(out["str"][3], base["str"][3])
    assert np.allclose(out["dBr_dt"] - out["str"], base["dBr_dt"] - base["str"], rtol=0, atol=1e-12)
