"""The numerical growth-rate error of the ABC dynamo, measured on its exact eigenmode.

    python runs/abc_flow/eigenmode_error.py [--rm 20] [--sizes 16 24 32] [--t-end 40]
        [--skip 2] [--set S:k=v ...] [--tag NAME] [--workers 1] [--threads 2] [--report-only]

A random seed spends 50 time units at Rm = 20 in its transient (README), so a run from it
says little about the growing mode before t ~ 100. Seeded with the leading eigenmode itself
(``InitialConditions:magnetic_field = "abc_eigenmode"``: the Fourier-Galerkin mode sampled
at the particles) a run has no transient. The sampled field of its first snapshot is evolved
exactly (``analysis.initial_value.abc_continuation``: it also keeps what the sampling adds,
the particle noise and the small longitudinal part), and

    error(t) = ln B_rms,run(t) / B_rms,exact(t)

is the accumulated numerical growth-rate error: its slope over [skip, t_end] is the rate
error, and the scheme's growth rate of the mode is the exact one plus it. The halves of the
window are fitted too: their spread says how steady the error is. Each run is resumable;
finished runs are not redone. Writes results/<tag>/eigenmode_error.md and .png.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from sweep_tools import Run, execute_all, wall_seconds  # noqa: E402

from cosmo_spmhd.analysis.growth import oscillatory_growth  # noqa: E402
from cosmo_spmhd.analysis.initial_value import abc_continuation  # noqa: E402
from cosmo_spmhd.analysis.reference import abc_growth_rate_and_frequency, abc_window_onset  # noqa: E402
from cosmo_spmhd.io.snapshot import read_snapshot  # noqa: E402
from cosmo_spmhd.io.statistics import read_statistics  # noqa: E402

SCENE = HERE / "abc_random.toml"
# The set-up of the committed ABC results (README): normalised Laplacian, u = 1.
BASE = ["InitialConditions:magnetic_field=abc_eigenmode", "MHD:normalised_laplacian=true",
        "EoS:isothermal_internal_energy=1"]


def measure(out: Path, eta: float, skip: float) -> dict:
    """Rate error of one finished run against the exact evolution of its own t = 0 field."""
    snap = read_snapshot(out / "snapshot_0000.hdf5")
    f = snap.fields
    s = read_statistics(out / "statistics.txt")
    t, b = np.asarray(s["t"], dtype=float), np.asarray(s["B_rms"], dtype=float)
    exact = abc_continuation(f["pos"], f["B"], f["mass"] / f["rho"], eta, t)
    err = np.log(b / exact.B_rms) - math.log(b[0] / exact.B_rms[0])
    t_end = float(t[-1])
    fits = {}
    for name, (lo, hi) in {"all": (skip, t_end), "first half": (skip, 0.5 * (skip + t_end)),
                           "second half": (0.5 * (skip + t_end), t_end)}.items():
        sel = (t >= lo) & (t <= hi)
        fits[name] = float(np.polyfit(t[sel], err[sel], 1)[0])
    # The same peak fit (section 3.6) on both curves: the oscillation of B_rms biases a
    # line through ln B_rms, and the bias cancels in the difference.
    run_peaks = oscillatory_growth(t, b, (skip, t_end))
    exact_peaks = oscillatory_growth(t, exact.B_rms, (skip, t_end))
    return {"t": t, "err": err, "t_end": t_end, "fits": fits, "run_peaks": run_peaks,
            "exact_peaks": exact_peaks,
            "longitudinal": exact.longitudinal_fraction,
            "projected": exact.projected_rms / exact.particle_rms}


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--rm", type=float, nargs="+", default=[20.0])
    p.add_argument("--sizes", type=int, nargs="+", default=[16, 24, 32])
    p.add_argument("--t-end", type=float, default=40.0)
    p.add_argument("--skip", type=float, default=2.0)
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--tag", default="eigenmode")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--report-only", action="store_true")
    a = p.parse_args()
    root = HERE / "output" / a.tag
    common = BASE + [f"TimeIntegration:time_end={a.t_end!r}", "Snapshots:delta_time=10"] + a.set
    runs = [Run(f"rm{rm:g}_n{n}", SCENE, [f"MHD:resistive_eta={1.0 / rm!r}",
                                          f"InitialConditions:n_side={n}"] + common)
            for rm in a.rm for n in a.sizes]
    if not a.report_only:
        execute_all(runs, root, workers=a.workers, threads=a.threads)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = HERE / "results" / a.tag
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# ABC flow: numerical growth-rate error on the exact eigenmode ({a.tag})", "",
             f"Scene `runs/abc_flow/abc_random.toml` with {' '.join(common)}. Error = slope of "
             f"ln(B_rms,run / B_rms,exact) over [{a.skip:g}, t_end] (and its halves), the exact curve being the "
             "exact evolution of the run's own sampled t = 0 field; the scheme's growth rate of "
             "the mode is the exact rate plus the error. Reproduce: `python "
             f"runs/abc_flow/eigenmode_error.py --rm {' '.join(f'{r:g}' for r in a.rm)} --sizes "
             f"{' '.join(map(str, a.sizes))} --t-end {a.t_end:g}"
             + "".join(f" --set {o}" for o in a.set) + (f" --tag {a.tag}" if a.tag != "eigenmode" else "")
             + "`.", "",
             "The peak columns apply the peak fit of section 3.6 to the run and to the exact curve "
             "over the same window; their difference is the error free of the fit's bias.", "",
             "| Rm | N | exact gamma | rate error (ln ratio) | first half | second half | "
             "peaks: run gamma | peaks: exact curve | peaks: error | run omega (peaks) | "
             "exact omega | scheme's gamma | grows | longitudinal share | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    fig, ax = plt.subplots(figsize=(7, 4))
    results = []
    for run in runs:
        d = run.output(root)
        rm = float(run.name.split("_")[0][2:])
        n = int(run.name.split("_n")[1])
        if not (d / "DONE").exists():
            print(f"{run.name}: not finished")
            continue
        g_ref, w_ref = abc_growth_rate_and_frequency(1.0 / rm)
        m = measure(d, 1.0 / rm, a.skip)
        e = m["fits"]
        rp, ep = m["run_peaks"], m["exact_peaks"]
        pe = rp.gamma - ep.gamma
        g = g_ref + pe
        results.append((rm, n, pe, g))
        lines.append(f"| {rm:g} | {n}^3 | {g_ref:.4f} | {e['all']:+.4f} | {e['first half']:+.4f} | "
                     f"{e['second half']:+.4f} | {rp.gamma:+.4f} +/- {rp.gamma_err:.4f} | "
                     f"{ep.gamma:+.4f} | {pe:+.4f} | {rp.omega_peaks:.4f} | {w_ref:.4f} | "
                     f"{g:+.4f} | {'yes' if g > 0 else 'no'} | "
                     f"{m['longitudinal']:.1e} | {wall_seconds(d):.0f} |")
        ax.plot(m["t"], m["err"], label=f"Rm {rm:g}, {n}^3")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("t")
    ax.set_ylabel(r"$\ln(B_{rms,run} / B_{rms,exact})$")
    ax.set_title("ABC flow from its exact eigenmode: accumulated growth-rate error")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "eigenmode_error.png", dpi=110)
    # Scaling of the peak-fit error with resolution, where it is negative (damping).
    for rm in a.rm:
        pts = [(n, abs(e)) for r, n, e, _ in results if r == rm and e < 0]
        if len(pts) >= 2:
            ns, es = np.array(pts, dtype=float).T
            slope, icpt = np.polyfit(np.log(ns), np.log(es), 1)
            g_ref, _ = abc_growth_rate_and_frequency(1.0 / rm)
            line = (f"Rm = {rm:g}: |rate error| ~ N^{slope:.2f} over N = "
                    f"{', '.join(f'{n:.0f}' for n in ns)}")
            if slope < 0:
                n_grow = math.exp((math.log(g_ref) - icpt) / slope)
                line += f"; the mode would grow (|error| < {g_ref:.4f}) from N ~ {n_grow:.0f}"
            lines += ["", line + "."]
    # Onset of the first window at each N: where the scheme's growth rate, linear in Rm
    # between neighbouring runs, changes sign (the exact onset from the reference's root).
    for n in sorted({r[1] for r in results}):
        pts = sorted((r, g) for r, nn, _, g in results if nn == n)
        for (r0, g0), (r1, g1) in zip(pts[:-1], pts[1:]):
            if g0 <= 0.0 < g1:
                onset = r0 - g0 * (r1 - r0) / (g1 - g0)
                exact = abc_window_onset()
                lines += ["", f"{n}^3: the scheme's growth rate changes sign between Rm = {r0:g} and "
                          f"{r1:g}: onset of the first window at Rm = {onset:.2f} (linear "
                          f"interpolation), exact {exact:.2f} ({100 * (onset / exact - 1):+.1f} %)."]
    (out / "eigenmode_error.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
