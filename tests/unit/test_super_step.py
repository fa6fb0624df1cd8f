"""RKL2 super time stepping (Meyer, Balsara & Aslam 2012): the stability polynomial of the
recursion in ``mhd/super_step.py`` against the properties the method is built on."""
import numpy as np
import pytest

from cosmo_spmhd.mhd.super_step import STAGE_MARGIN, rkl2_amplification, rkl2_stages


@pytest.mark.parametrize("s", [2, 3, 4, 7, 12, 25])
def test_amplification_is_bounded_on_the_stability_interval(s):
    """|R_s(z)| <= 1 for y' = -lambda y with 0 <= z = lambda dt <= (s^2 + s - 2) / 2 (the
    method's stated interval), and it is exceeded just beyond it for the larger s."""
    z_max = 0.5 * (s * s + s - 2)
    z = np.linspace(0.0, z_max, 20001)
    assert np.abs(rkl2_amplification(s, z)).max() <= 1.0 + 1e-12
    if s >= 4:
        assert np.abs(rkl2_amplification(s, np.linspace(z_max, 1.1 * z_max, 101))).max() > 1.0


@pytest.mark.parametrize("s", [2, 5, 16])
def test_second_order_accuracy(s):
    """Local error of one step against exp(-z): O(z^3), so halving z divides it by 8."""
    z = np.array([2e-2, 1e-2, 5e-3])
    err = np.abs(rkl2_amplification(s, z) - np.exp(-z))
    assert err[0] / err[1] == pytest.approx(8.0, rel=0.02)
    assert err[1] / err[2] == pytest.approx(8.0, rel=0.02)


@pytest.mark.parametrize("z", [0.0, 0.5, 1.8, 1.81, 10.0, 31.0, 1e3, 1e5])
def test_stage_count_is_the_fewest_that_cover_the_step(z):
    s = rkl2_stages(z)
    assert s >= 2
    assert z <= STAGE_MARGIN * 0.5 * (s * s + s - 2)
    if s > 2:
        assert z > STAGE_MARGIN * 0.5 * ((s - 1) ** 2 + (s - 1) - 2)
