"""A comoving box of dark matter alone (runs/cosmo/dm_75.toml: no gas, P3M gravity, time
bins), from the ICs of runs/cosmo/make_ics.py --dark-matter-only: 16^3 in 150 Mpc, z = 63
to 10. Known answers: on the two largest shells (k <= k_Nyq / 4 of the particles) the
growth of P(k) follows linear theory, [D(a) / D(a_63)]^2, within 2 % (measured -0.4 % and
-1.3 %); and the total momentum stays zero to round-off against sum m |v|. Closer to the
particle Nyquist frequency a displaced lattice grows slower than the fluid (measured at
z = 10, k = 0.375 k_Nyq: -8 % at 16^3 and -7 % at 32^3 under P3M, -6 % and -6 % under PM
alone), the discreteness effect of Joyce et al. (2005, PRL 95, 011304), which is why the
shells stop at k_Nyq / 4."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cosmo_spmhd.analysis.power_spectrum import particle_power_spectrum
from cosmo_spmhd.config import load_scene
from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.io.statistics import read_statistics
from ics.cosmological import ICParameters, make_cosmological_ics
from ics.ic_file import write_dark_matter_initial_conditions

SCENE = Path(__file__).resolve().parents[2] / "runs" / "cosmo" / "dm_75.toml"
N, BOX = 16, 150.0


def test_dark_matter_box_grows_linearly_on_large_scales(tmp_path):
    cosmo = Cosmology(FLAMINGO)
    ics = make_cosmological_ics(cosmo, ICParameters(box=BOX, n=N, gas=False))
    dm = ics.dark_matter
    path = tmp_path / "ics.hdf5"
    write_dark_matter_initial_conditions(path, BOX, dm.pos, dm.vel, dm.mass)
    spacing = BOX / N
    scene = load_scene(SCENE, overrides=[
        f"InitialConditions:file_name={path}", "Cosmology:a_end=0.0909090909",
        f"Gravity:mesh_side_length={3 * N}", f"Gravity:comoving_DM_softening={spacing / 25}",
        f"Gravity:max_physical_DM_softening={spacing / 25 / 3.91}"])
    sim = Simulation(scene, tmp_path / "out", log=lambda *a, **k: None)
    sim.run()

    kf = 2.0 * math.pi / BOX
    edges = kf * (np.arange(1, 4) - 0.5)
    P0 = particle_power_spectrum(np.mod(dm.pos, BOX), BOX, 2 * N, k_edges=edges)[1]
    P1 = particle_power_spectrum(np.mod(sim.dm.pos, BOX), BOX, 2 * N, k_edges=edges)[1]
    expected = (float(cosmo.growth_factor(0.0909090909)) / float(cosmo.growth_factor(ics.a))) ** 2
    growth = P1[:2] / P0[:2] / expected - 1.0
    assert np.all(np.abs(growth) < 0.02), growth

    st = read_statistics(tmp_path / "out" / "statistics.txt")
    scale = float(np.sum(sim.dm.mass * np.linalg.norm(sim.dm.vel, axis=1)))
    for c in ("mom_dm_x", "mom_dm_y", "mom_dm_z"):
        assert abs(float(st[c][-1])) < 1e-10 * scale
