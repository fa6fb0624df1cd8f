"""The rate figures of a growth sweep's report (paper Fig. 2, 3, 9): the exact curve is cached
and reused, and the edges of the ABC dynamo windows and the mode change are read off the
measured rates by interpolation and set against the reference's."""
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cosmo_spmhd.analysis import rate_curves
from cosmo_spmhd.analysis import reference as ref
from cosmo_spmhd.analysis.rate_curves import ETA

ROBERTS = SimpleNamespace(flow="roberts", v0=1.0, w0=2 ** 0.5, k0=1.0)
ABC = SimpleNamespace(flow="abc", A=3 ** -0.5, B=3 ** -0.5, C=3 ** -0.5)


def _sweep(etas, extra=None):
    grid = {ETA: etas, **(extra or {})}
    return SimpleNamespace(grid=grid, path=Path("sweep.toml"))


def test_reference_curve_is_exact_and_reused_from_its_cache(tmp_path, monkeypatch):
    cache = tmp_path / "reference_curve.csv"
    curve = rate_curves.reference_curve(ROBERTS, 0.1, 0.2, cache)
    assert curve.shape == (rate_curves.CURVE_POINTS, 3)
    assert np.isclose(curve[0, 1], 0.10049, atol=1e-5)  # gamma(0.1), test_reference's value
    assert np.isclose(curve[-1, 1], -0.02296, atol=1e-5)
    # A second call with the same flow and range reads the file: the solver is not called.
    monkeypatch.setattr(rate_curves, "exact_rate", lambda pv, eta: pytest.fail("recomputed"))
    np.testing.assert_array_equal(rate_curves.reference_curve(ROBERTS, 0.1, 0.2, cache), curve)
    # Another range is recomputed; a range spanning decades is sampled logarithmically.
    monkeypatch.setattr(rate_curves, "exact_rate", lambda pv, eta: (eta, 0.0))
    wide = rate_curves.reference_curve(ROBERTS, 1e-3, 0.2, cache)
    assert wide[0, 0] == pytest.approx(rate_curves.ROBERTS_CURVE_MIN)
    assert np.allclose(np.diff(np.log(wide[:, 0])), np.log(0.2 / 5e-3) / (rate_curves.CURVE_POINTS - 1))


def test_abc_window_edges_and_mode_change_are_interpolated(monkeypatch):
    """gamma(Rm) = 1e-4 (Rm - 16)(31 - Rm) below Rm = 42, omega dropping from 0.31 to 0.075
    between Rm = 40 and 45: the report gives the roots of the line between the samples that
    bracket Rm = 16 and 31, and the branch change between 40 and 45, each beside the
    reference's value."""
    rms = [14.0, 18.0, 25.0, 29.0, 33.0, 40.0, 45.0, 60.0]

    def gamma(rm):
        return 1e-4 * (rm - 16.0) * (31.0 - rm) if rm < 42 else 0.004 * (rm - 44.0) / 16.0

    rows = [{ETA: 1.0 / rm, "measured": gamma(rm), "omega": 0.31 if rm < 42 else 0.075} for rm in rms]
    monkeypatch.setattr(ref, "abc_window_onset", lambda **kw: 15.47)
    monkeypatch.setattr(ref, "abc_window_close", lambda **kw: 30.41)
    monkeypatch.setattr(ref, "abc_mode_transition", lambda **kw: 41.68)
    text = "\n".join(rate_curves.abc_window_lines(_sweep([r[ETA] for r in rows]), rows, ABC))

    def root(a, b):  # zero of the line through (a, gamma(a)) and (b, gamma(b))
        return a - gamma(a) * (b - a) / (gamma(b) - gamma(a))

    on, off = root(14.0, 18.0), root(29.0, 33.0)
    assert f"opens at Rm = {on:.2f}" in text and f"({100 * (on / 15.47 - 1):+.1f} %)" in text
    assert f"closes at Rm = {off:.2f}" in text and "reference 30.41" in text
    assert "changes branch between Rm = 40 and 45" in text and "reference 41.68" in text
    # Rates that never change sign say so instead of inventing an edge.
    flat = [dict(r, measured=-0.01) for r in rows]
    text = "\n".join(rate_curves.abc_window_lines(_sweep([r[ETA] for r in rows]), flat, ABC))
    assert "opens: no sign change of gamma" in text


def test_growth_against_eta_figure(tmp_path, monkeypatch):
    monkeypatch.setattr(rate_curves, "exact_rate", lambda pv, eta: (0.18 - eta, 0.0))
    rows = [{ETA: e, "InitialConditions:n_side": n, "measured": 0.18 - e + 0.002 * n / 16,
             "fluctuation": 0.01} for e in (0.15, 0.175, 0.2) for n in (16, 32)]
    sweep = _sweep([0.15, 0.175, 0.2], {"InitialConditions:n_side": [16, 32]})
    path = rate_curves.plot_rates(sweep, rows, ROBERTS, tmp_path)
    assert path.name == "growth_vs_eta.png" and path.stat().st_size > 5000
    # No eta grid, no figure.
    assert rate_curves.plot_rates(SimpleNamespace(grid={}, path=Path("s.toml")), rows, ROBERTS,
                                  tmp_path) is None
