"""Simulation's public run-driver hooks (begin, advance, done, finish), which the benchmarks
drive instead of run(), and the ``cosmo-spmhd bench`` entry point to those benchmarks."""
import sys
from pathlib import Path

import numpy as np
import pytest

from cosmo_spmhd.cli import BENCH_FAMILIES, main
from cosmo_spmhd.config import load_scene
from cosmo_spmhd.engine import Simulation

ROOT = Path(__file__).resolve().parents[2]
# The committed Roberts scene at 8^3, ~10 steps (the 0.05 statistics cadence); snapshots inside the run and at its end,
# so that finish() meets both of its cases.
OVERRIDES = ["InitialConditions:n_side=8", 'InitialConditions:particle_load="perturbed_lattice"',
             "TimeIntegration:time_end=0.5", "Snapshots:delta_time=0.2"]


def _columns_but_wall(path) -> dict[str, list[str]]:
    """Each column's values as written (the text, so equal means bitwise equal), without
    the wall-clock columns."""
    from cosmo_spmhd.io.statistics import statistics_columns

    names = [c.name for c in statistics_columns(path)]
    rows = [line.split() for line in path.read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    return {name: [r[j] for r in rows] for j, name in enumerate(names)
            if not name.startswith("wall")}


def test_begin_advance_finish_give_the_run_bitwise(tmp_path):
    scene = load_scene(ROOT / "runs" / "roberts_flow" / "roberts_beltrami.toml", OVERRIDES)
    ran = Simulation(scene, tmp_path / "run", log=lambda *a: None)
    ran.run()

    driven = Simulation(scene, tmp_path / "driven", log=lambda *a: None)
    driven.begin()
    driven.begin()  # idempotent: the t = 0 outputs once
    while not driven.done:
        driven.advance()
    driven.finish()

    assert 8 <= driven.state.step == ran.state.step <= 30
    for name in ("statistics.txt", "statistics_ranks.txt"):
        a = _columns_but_wall(tmp_path / "run" / name)
        b = _columns_but_wall(tmp_path / "driven" / name)
        assert len(a["t"]) == 11 and a == b, name
    snapshots = sorted(p.name for p in (tmp_path / "run").glob("snapshot_*.hdf5"))
    assert len(snapshots) == 4  # t = 0, 0.2, 0.4 and the end
    assert sorted(p.name for p in (tmp_path / "driven").glob("snapshot_*.hdf5")) == snapshots
    assert np.array_equal(ran.store.B_over_rho, driven.store.B_over_rho)
    with pytest.raises(RuntimeError, match="reached time_end"):
        driven.advance()


def test_bench_lists_the_seven_families(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert set(BENCH_FAMILIES) == {"kinematic", "memory", "mpi", "pm", "gravity", "full", "cosmo"}
    assert all(f"{family}:" in out for family in BENCH_FAMILIES)


def test_bench_passes_the_options_to_the_script(capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    monkeypatch.setattr(sys, "path", list(sys.path))
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "pm", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "usage: cosmo-spmhd bench pm" in out and "--meshes" in out


def test_bench_without_the_benchmarks_directory_says_which(tmp_path, capsys, monkeypatch):
    import cosmo_spmhd.cli

    monkeypatch.setattr(cosmo_spmhd.cli, "BENCH_DIR", tmp_path / "benchmarks")
    assert main(["bench", "kinematic", "--sizes", "8"]) == 2
    assert str(tmp_path / "benchmarks") in capsys.readouterr().err
