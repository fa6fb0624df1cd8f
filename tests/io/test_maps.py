"""Slices by SPH interpolation: a uniform field and a sinusoid are reproduced on the
pixel grid; the map and time-series commands write PNG files from a real run."""
import numpy as np
import pytest

from cosmo_spmhd.analysis.maps import render_map, render_panels, render_timeseries, slice_field
from cosmo_spmhd.particle_load import prepare_load
from ics.glass import glass

L = 2 * np.pi


def test_slice_reproduces_smooth_fields():
    load = prepare_load(glass(16, L), L)
    x, y = load.pos[:, 0], load.pos[:, 1]
    values = np.stack([np.ones_like(x), np.sin(x) * np.cos(y)], 1)
    grid, unity, _ = slice_field(load.pos, load.h, load.mass, load.rho, values, load.box,
                                 "cubic_spline", "z", 0.3, npix=48)
    u = (np.arange(48) + 0.5) * L / 48
    exact = np.sin(u)[:, None] * np.cos(u)[None, :]
    assert np.abs(grid[:, :, 0] - 1).max() < 0.05  # partition of unity on a glass
    assert np.sqrt(((grid[:, :, 1] - exact) ** 2).mean()) < 0.05


def test_map_and_timeseries_commands_write_pngs(tmp_path):
    from cosmo_spmhd.config import load_scene_text
    from cosmo_spmhd.engine import Simulation

    from ..scenes.test_kinematic_run import BASE

    scene = load_scene_text(BASE.format(eta=0.1, v0=1.0, w0=2 ** 0.5, t_end=0.2, snap_dt=0.2, n=10))
    Simulation(scene, tmp_path, log=lambda *a: None).run()
    snap = sorted(tmp_path.glob("snapshot_*.hdf5"))[-1]
    for field, comp in (("B", "y"), ("OW", None), ("R0", None)):
        png = render_map(str(snap), field, component=comp, npix=40, normalise_rms=field == "B")
        assert png.exists() and png.stat().st_size > 1000
    snaps = sorted(tmp_path.glob("snapshot_*.hdf5"))
    png = render_panels([str(s) for s in snaps], [("B", "y", True), ("OW", None, False)],
                        str(tmp_path / "panels.png"), npix=32, title="two times")
    assert png.exists() and png.stat().st_size > 1000
    png = render_timeseries(str(tmp_path), ["B_rms", "OW_mean"], log=True)
    assert png.exists()
    with pytest.raises(ValueError, match="allowed"):
        render_map(str(snap), "NoSuchField")
