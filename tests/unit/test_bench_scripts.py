"""The workers of benchmarks/bench_full.py and bench_cosmo.py on 8^3 loads, 2 steps, in
this process (serial): every printed figure positive, and the pass timers covering the
step's wall (what the benchmarks rely on to attribute the step to passes)."""
import math
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))

import bench_cosmo  # noqa: E402
import bench_full  # noqa: E402
import pass_figures as pf  # noqa: E402


def _check(r: dict, line: str) -> None:
    assert r["steps"] == 2 and r["n_gas"] == 8 ** 3
    figures = [r["step_s"], pf.us_per(r["step_s"], r["n_gas"]),
               pf.ns_per_neighbour(r["step_s"], r), pf.steps_per_unit(r), r["peak_mb"]]
    assert all(math.isfinite(x) and x > 0 for x in figures), figures
    # The memory per particle is the case's growth of the peak over the process's resident
    # size before it: positive in the benchmark's fresh process, but in this shared test
    # process the heap that earlier tests freed can hold the whole 8^3 case (0 in a full run).
    assert math.isfinite(r["bytes_per_particle"]) and r["bytes_per_particle"] >= 0
    assert all(v > 0 for v in r["passes"].values())
    for name in ("density", "gradient", "induction", "hydro_force"):
        assert r["passes"][name] > 0, name
    # Serial: the two one-step blocks' median is their mean, the passes' sum per step.
    assert sum(r["passes"].values()) == pytest.approx(r["step_s"], rel=0.10)
    assert r["outside_columns"] == []
    assert "nan" not in line and "inf" not in line


def test_full_worker_figures(tmp_path):
    ics = {n: bench_full.write_ics(tmp_path / f"ics_{n}.hdf5", n, "perturbed_lattice", [])
           for n in (8,)}
    case = {"n": 8, "ic": ics[8], "warm_ic": ics[8], "load": "perturbed_lattice",
            "steps": 2, "warm": 1, "set": []}
    r = bench_full.worker(case)
    r.update(ranks=1, threads=1)
    _check(r, bench_full.line(r))
    assert "| 8^3 |" in bench_full.table([r], type("A", (), {"steps": 2, "warm": 1}))


def test_cosmo_worker_figures_and_whole_run(tmp_path):
    ic = bench_cosmo.write_ics(tmp_path / "ics_2x8.hdf5", 8, 0.015625)
    case = {"n": 8, "ic": ic, "warm_ic": ic, "scene": str(bench_cosmo.DEFAULT_SCENE),
            "mesh_per_side": 1.0, "steps": 2, "warm": 1, "to_z": 60.0, "outputs": "off",
            "set": []}
    r = bench_cosmo.worker(case)
    r.update(ranks=1, threads=1)
    _check(r, bench_cosmo.line(r))
    assert r["n_dm"] == 8 ** 3 and r["passes"]["gravity"] > 0
    w = r["whole"]
    assert w["z_end"] == pytest.approx(60.0, rel=1e-9) and w["steps"] > 3 and w["wall_s"] > 0


@pytest.mark.parametrize("script, argv, message", [
    (bench_full, ["--set", "SPH:kernel"], "expected SECTION:KEY=VALUE"),
    (bench_full, ["--sizes", "0"], "must be a positive integer"),
    (bench_cosmo, ["--sizes", "7"], "even"),
    (bench_cosmo, ["--to-z", "70"], "below the scene's z_start"),
    (bench_cosmo, ["--scene", "no_such.toml"], "no such file"),
    (bench_full, ["--set", "SPH:bogus=1"], "unknown key"),
    (bench_cosmo, ["--set", "Gravity:bogus=1"], "unknown key"),
])
def test_bad_options_say_which(script, argv, message, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["bench", *argv])
    with pytest.raises(SystemExit, match=message):
        script.main()
