"""`cosmo-spmhd report`: an interrupted sweep resumes from the last snapshot to the result of
an uninterrupted run, finished runs are never redone, the report carries each run's cost and
its error against the exact reference, and a run that stops (runaway time step) is reported
as unstable with its diagnostic."""
import json
import math
from pathlib import Path

import numpy as np

from cosmo_spmhd.analysis.work_precision import main_report
from cosmo_spmhd.cli import main as cli_main
from cosmo_spmhd.io.statistics import read_statistics

SCENE = (Path(__file__).parents[2] / "runs" / "roberts_flow" / "roberts_beltrami.toml").resolve()
# The explicit integrators at CFL 0.1 (the scene's split ones at 0.2 put every 12^3 step at
# dt_max): the cleaning speed then sets a CFL step below 0.05, which the dt_min = 0.05 run
# must hit, and the report's "dt set by" column names that criterion.
COMMON = ["InitialConditions:n_side=12", "Snapshots:delta_time=1", "GrowthRate:window_begin=0.5",
          "GrowthRate:window_end=2", "SPH:CFL_condition=0.1", "MHD:diffusion_integrator=explicit",
          "MHD:cleaning_integrator=explicit"]


def _sets(items):
    return [x for o in items for x in ("--set", o)]


def test_interrupted_sweep_resumes_and_finished_runs_are_not_redone(tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f"""
[Sweep]
scene = "{SCENE}"
output = "out"
report = "rep"
error = "growth_rate"
set = {json.dumps(COMMON + ["TimeIntegration:time_end=2", "MHD:resistive_eta=0.1"])}
workers = 1
[Grid]
"TimeIntegration:dt_min" = [1e-9, 0.05]
""")
    run_dir = tmp_path / "out" / "dt_min1e-09"
    # The "interruption": the run got as far as its t = 1 snapshot.
    assert cli_main(["run", str(SCENE), "--output-dir", str(run_dir), "--threads", "1"]
                    + _sets(COMMON + ["MHD:resistive_eta=0.1", "TimeIntegration:time_end=1"])) == 0
    ref = tmp_path / "uninterrupted"
    assert cli_main(["run", str(SCENE), "--output-dir", str(ref), "--threads", "1"]
                    + _sets(COMMON + ["MHD:resistive_eta=0.1", "TimeIntegration:time_end=2"])) == 0
    # Every prescribed-flow run draws its ln B_rms(t) with the fit and the exact slope.
    png = (ref / "growth.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000

    assert main_report([str(sweep)]) == 0
    inv = json.loads((run_dir / "run_info.json").read_text())["invocations"]
    assert len(inv) == 2 and inv[1]["restart"].endswith("snapshot_0001.hdf5")
    assert inv[1]["step_begin"] == inv[0]["step_end"]
    a, b = read_statistics(ref / "statistics.txt"), read_statistics(run_dir / "statistics.txt")
    assert np.array_equal(a["t"], b["t"])
    assert np.allclose(a["B_rms"], b["B_rms"], rtol=1e-10, atol=0)

    # A second call runs nothing and reports the same run.
    assert main_report([str(sweep)]) == 0
    assert len(json.loads((run_dir / "run_info.json").read_text())["invocations"]) == 2
    report = (tmp_path / "rep" / "report.md").read_text()
    row = [ln for ln in report.splitlines() if ln.startswith("| 1e-09 |")]
    assert len(row) == 1
    measured, reference, rel = (float(x) for x in row[0].split("|")[2:5])
    assert reference == 0.1005  # the exact eigenvalue, printed to 4 digits
    # The table rounds gamma to 4 significant digits and the relative error to 3.
    tol = 0.5 * 10.0 ** (math.floor(math.log10(rel)) - 2) + 0.5e-4 / 0.1005
    assert abs(rel - abs(measured - 0.1005) / 0.1005) <= tol
    steps = sum(i["step_end"] - i["step_begin"] for i in inv)
    assert f"| {steps} |" in row[0]
    assert "| yes | cfl (" in row[0]
    for png in ("error_vs_wall.png", "brms_vs_time.png"):
        assert (tmp_path / "rep" / png).stat().st_size > 1000
    # dt_min = 0.05 is above the CFL step: the run stops with a diagnostic naming the particle.
    bad = [ln for ln in report.splitlines() if ln.startswith("| 0.05 |")]
    assert len(bad) == 1 and "| no |" in bad[0]
    assert "Runs that stopped" in report and "particle id" in report

    # The finished run is archived beside the report (no snapshots): with the output
    # directories lost, the sweep neither redoes it nor changes its row.
    kept = tmp_path / "rep" / "runs" / "dt_min1e-09"
    assert sorted(p.name for p in kept.iterdir()) == ["DONE", "run_info.json", "statistics.txt.gz"]
    import shutil
    shutil.rmtree(tmp_path / "out")
    assert main_report([str(sweep)]) == 0
    assert not (tmp_path / "out" / "dt_min1e-09").exists()
    again = (tmp_path / "rep" / "report.md").read_text()
    assert [ln for ln in again.splitlines() if ln.startswith("| 1e-09 |")] == row


def test_ideal_run_reports_its_growth_without_a_reference(tmp_path, capsys):
    """eta = 0 has no spectral reference: the run ends normally and says so."""
    rc = cli_main(["run", str(SCENE), "--output-dir", str(tmp_path / "ideal"), "--threads", "1"]
                  + _sets(["InitialConditions:n_side=12", "MHD:resistive_eta=0", "Snapshots:delta_time=1",
                           "TimeIntegration:time_end=1", "GrowthRate:window_begin=0.3",
                           "GrowthRate:window_end=1"]))
    assert rc == 0
    out = capsys.readouterr().out
    assert "growth rate over t in [0.3, 1]" in out and "no exact reference printed for eta = 0" in out


def test_kinematic_run_is_linear_in_the_seed_amplitude(tmp_path):
    """A prescribed flow makes B passive: a seed 1e6 times stronger (B_rms = 100 B_eq, where
    an Alfven speed would dominate every signal speed) takes the same steps and gives the
    same B_rms(t) / B_rms(0)."""
    ratios, steps = [], []
    for amp in ("1e-4", "100"):
        out = tmp_path / amp
        assert cli_main(["run", str(SCENE), "--output-dir", str(out), "--threads", "1"]
                        + _sets(["InitialConditions:n_side=12", "Snapshots:delta_time=1",
                                 "TimeIntegration:time_end=1", "GrowthRate:window_begin=0.3",
                                 "GrowthRate:window_end=1",
                                 f"InitialConditions:B_rms_over_B_eq={amp}"])) == 0
        s = read_statistics(out / "statistics.txt")
        ratios.append(s["B_rms"] / s["B_rms"][0])
        steps.append(s["step"])
    assert np.array_equal(steps[0], steps[1])
    np.testing.assert_allclose(ratios[0], ratios[1], rtol=1e-9)
