"""A short cosmological run (2 x 8^3 gas and dark matter, PM gravity, comoving MHD with the
Beltrami seed, z = 63 to 31) on 2 ranks against the same run on 1 rank (serial, this
process), particle by particle by ID: the decomposition (slabs, ghosts, migration, the
slab-distributed mesh) must not change the answer beyond round-off. Measured after 71
steps: max relative difference 7.2e-16 (gas), 9.6e-16 (dark matter), 45 migrations."""
from __future__ import annotations

import pytest

from cosmo_spmhd.config import load_scene
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.parallel.comm import SerialComm

from .test_ranks import ROOT, _launch, _ok

pytestmark = pytest.mark.mpi
SCENE = ROOT / "runs" / "cosmo" / "cosmo_2x16.toml"


def test_two_ranks_reproduce_the_serial_cosmological_run(tmp_path):
    from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
    from ics.cosmological import ICParameters, make_cosmological_ics
    from ics.ic_file import write_cosmological_initial_conditions

    ics = tmp_path / "ics.hdf5"
    write_cosmological_initial_conditions(
        ics, make_cosmological_ics(Cosmology(FLAMINGO), ICParameters(box=75.0, n=8, seed=3)))
    text = SCENE.read_text().replace('file_name = "output/ics_2x16.hdf5"', f'file_name = "{ics}"')
    text = text.replace("a_end = 1.0", "a_end = 0.03125").replace(
        "mesh_side_length = 16 ", "mesh_side_length = 8 ")
    scene_file = tmp_path / "scene.toml"
    scene_file.write_text(text)
    Simulation(load_scene(scene_file), tmp_path / "serial", comm=SerialComm(),
               log=lambda *a: None).run()
    ref = sorted((tmp_path / "serial").glob("snapshot_*.hdf5"))[-1]
    proc, v, _ = _launch(2, str(scene_file), str(tmp_path / "two"), str(ref),
                         module="tests.mpi.cosmo_rank_checks")
    _ok(proc, v)
    assert v["ranks"] == 2 and v["steps"] >= 69 and v["a"] == pytest.approx(0.03125, rel=1e-12)
    assert (v["n_gas"], v["n_dm"]) == (512, 512)
    assert min(v["n_ghost"]) > 0
    assert v["gas_max_rel_diff"] < 1e-9 and v["dm_max_rel_diff"] < 1e-9
