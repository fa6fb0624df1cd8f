"""Issue 20's stretching ablation: Roberts flow I with the stretching term of the induction
equation taken from the analytic velocity gradient instead of the SPH one.

Particles move along the prescribed flow, so with the exact grad v at each particle the ideal
part of the scheme, d(B/rho)_a/dt = (B/rho)_a . grad v(x_a), is each particle's exact
Lagrangian solution: whatever then separates the measured growth rate from the eigenvalue
comes from the Ohmic and Dedner operators (and the time integration) alone. The SPH term's
own error is the difference between the two runs at the same N.

    python runs/roberts_flow/exact_stretching.py --eta 0.2 --n 24 32 [--set KEY=VALUE ...]
                                                 [--tag NAME] [--report-only]

The variant "exact" replaces, after each induction pass, the pass's stretching term
(kept with the metric terms) by the analytic one; everything else is the scene's
(roberts_beltrami.toml: split integrators, CFL 0.2, window [15, 40]). It patches the MHD
module's pass in this process only: a diagnostic, not an option of the code.
Each run goes in a process of its own. Resumable: each finished run leaves
results/exact_stretching_eta<eta><tag>/runs/<variant>_n<N>/ (statistics, the per-rank
statistics with the per-pass walls, and a record); the
table is rewritten from the finished runs.
"""
from __future__ import annotations

import argparse
import gzip
import json
import shutil
import sys
from pathlib import Path

import numpy as np

from cosmo_spmhd.analysis.reference import roberts_beltrami_window_growth
from cosmo_spmhd.config import load_scene
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.mhd.scheme import DirectInduction
from cosmo_spmhd.reference_solver import roberts_growth_rate

sys.path.insert(0, str(Path(__file__).parent))
from compare_integrators import _statistics, _summary  # noqa: E402

HERE = Path(__file__).parent
WINDOW = (15.0, 40.0)


def use_exact_stretching(flow) -> None:
    """From now on, the induction pass of this process takes its stretching term from the
    flow's analytic gradient: rate += (B/rho) . grad v - (the pass's SPH stretching)."""
    sph_force = DirectInduction.force

    def force(self, store, box, pairs, psi_hat, with_terms=True, **kw):
        sph_force(self, store, box, pairs, psi_hat, with_terms=True, **kw)
        n = pairs.offsets.shape[0] - 1
        b = store.B[:n] / store.rho[:n, None]
        exact = np.einsum("aij,aj->ai", flow.velocity_gradient(store.pos[:n]), b)
        store.dB_over_rho_dt[:n] += exact - store.ind_stretching[:n]
        store.ind_stretching[:n] = exact

    DirectInduction.force = force


def run_one(name: str, overrides: list[str], exact: bool, root: Path, archive: Path) -> dict:
    kept = archive / name
    if (kept / "record.json").exists():
        return json.loads((kept / "record.json").read_text())
    scene = load_scene(HERE / "roberts_beltrami.toml", overrides=overrides)
    out = root / name
    shutil.rmtree(out, ignore_errors=True)
    sim = Simulation(scene, out)
    if exact:
        use_exact_stretching(sim.flow)
    state = sim.run()
    if state.stopped:
        # A run ended early (a signal, the wall-time limit) is not a result: keep it out of
        # the archive, so that the next launch runs it again.
        raise SystemExit(f"{name}: stopped at t = {state.time:g} ({state.stopped}); not archived")
    rec = _summary(_statistics(out), WINDOW)
    rec.update(name=name, exact_stretching=exact, overrides=overrides)
    kept.mkdir(parents=True, exist_ok=True)
    # statistics_ranks carries the per-pass wall columns: where the run's time went.
    for stats_file in ("statistics.txt", "statistics_ranks.txt"):
        (kept / f"{stats_file}.gz").write_bytes(gzip.compress((out / stats_file).read_bytes()))
    (kept / "record.json").write_text(json.dumps(rec, indent=1))
    return rec


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--eta", type=float, required=True)
    p.add_argument("--n", type=int, nargs="+", default=[24, 32])
    p.add_argument("--variants", nargs="+", default=["sph", "exact"], choices=["sph", "exact"])
    p.add_argument("--set", nargs="+", default=[], metavar="SECTION:KEY=VALUE")
    p.add_argument("--tag", default="", help="suffix of the results folder for --set runs")
    p.add_argument("--report-only", action="store_true")
    p.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    report = HERE / "results" / f"exact_stretching_eta{a.eta:g}{a.tag}"
    archive = report / "runs"
    root = HERE / "output" / f"exact_stretching_eta{a.eta:g}{a.tag}"
    base = [f"MHD:resistive_eta={a.eta}", "Snapshots:delta_time=50", "Scheme:metrics=true"] + a.set
    if a.one:
        # One run per process: the patch of use_exact_stretching must not outlive its run.
        (n,), (v,) = a.n, a.variants
        run_one(f"{v}_n{n}", base + [f"InitialConditions:n_side={n}"], v == "exact", root, archive)
        return 0
    for n in a.n:
        for v in a.variants:
            if not a.report_only and not (archive / f"{v}_n{n}" / "record.json").exists():
                import subprocess

                subprocess.run([sys.executable, __file__, "--one", "--eta", str(a.eta), "--n",
                                str(n), "--variants", v, "--tag", a.tag]
                               + (["--set", *a.set] if a.set else []), check=True)
    exact_rate = roberts_growth_rate(a.eta)
    # What the exact evolution of the Beltrami seed gives over the same window (eq. 42 on
    # its B_rms every 0.05): the seed's other modes have not all decayed by t = 15.
    window_rate = roberts_beltrami_window_growth(a.eta, WINDOW)
    lines = [f"# Roberts flow I, eta = {a.eta:g} (exact rate {exact_rate:.5f}): SPH against "
             "analytic stretching, window [15, 40]", "",
             f"Command: `python runs/roberts_flow/exact_stretching.py --eta {a.eta:g}"
             + (f" --n {' '.join(map(str, a.n))}" if a.n != [24, 32] else "")
             + (f" --variants {' '.join(a.variants)}" if a.variants != ["sph", "exact"] else "")
             + (f" --set {' '.join(a.set)} --tag {a.tag}" if a.set else "") + "`; scene "
             "roberts_beltrami.toml.", "",
             f"gamma - exact: against the eigenvalue {exact_rate:.5f}; gamma - window: against "
             f"{window_rate:.5f}, what the exact evolution of the seed gives over the window "
             "(`analysis.reference.roberts_beltrami_window_growth`).", "",
             "| stretching | N | gamma | +/- (eq. 42) | gamma - exact | gamma - window | steps | "
             "wall s | <R0> | <OW> |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for kept in sorted(archive.glob("*/record.json")):
        r = json.loads(kept.read_text())
        n = next(o.split("=")[1] for o in r["overrides"] if o.startswith("InitialConditions:n_side"))
        lines.append(f"| {'analytic' if r['exact_stretching'] else 'SPH'} | {n}^3 | {r['gamma']:.5f} | "
                     f"{r['delta']:.5f} | {r['gamma'] - exact_rate:+.5f} | "
                     f"{r['gamma'] - window_rate:+.5f} | {r['steps']} | "
                     f"{r['wall']:.0f} | {r['R0']:.3g} | {r['OW']:.3g} |")
    report.mkdir(parents=True, exist_ok=True)
    (report / "report.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
