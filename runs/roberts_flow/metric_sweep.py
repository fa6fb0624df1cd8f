"""Divergence-error and overwinding metrics of Roberts flow I against resolution and eta
(paper section 4: Fig. 6, Fig. 11, Table 1 and the scaling of eq. 53).

    python runs/roberts_flow/metric_sweep.py [--sizes 16 24 32] [--etas 0.003 0.01 0.03 0.1 0.2]
        [--cleaning on off] [--set Section:key=value ...] [--tag NAME] [--workers 2]
        [--average 30 70] [--maps] [--report-only]

Every (n_side, eta, cleaning) run of the random-seed scene `roberts_random.toml` goes to
t = 75 (the time of the paper's Fig. 11) and is resumable; a finished run is archived
(statistics, no snapshots) under results/<tag>/runs/, so the sweep can go on in a later sitting
after the outputs are gone (--maps needs the snapshots). The statistics are averaged in
time over ``--average`` (the paper's [30, 70] for Fig. 6): <OW> (volume-weighted over the
particles where OW is finite), <R0> without the noise cut (Fig. 6) and with it, and the
volume-filling fraction of R0c > 0.1. The report (results/<tag>/metrics.md, metrics.csv,
ow_vs_eta.png, r0_vs_eta.png) gives

* the eq. 53 scaling: at each resolution the fitted slope of ln<OW> against ln eta and the
  spread of <OW> eta over the runs (1/eta scaling means a constant product); at each eta
  the slope of ln<OW> against ln h (h^2 scaling means slope 2);
* Table 1: the overwinding resistivity eta_min at which <OW> = 1 (log-log interpolation
  between the bracketing runs) next to eq. 48's h^2 v_rms / L_v and the paper's values;
* with ``--maps``, B_y / B_rms and OW slices of the last snapshot of each cleaned run
  (Fig. 5 and 11), written as maps_n<N>_eta<eta>_{By,OW}.png.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from sweep_tools import Run, execute_all, finished_dir, wall_seconds  # noqa: E402

from cosmo_spmhd.analysis.work_precision import loglog_slope  # noqa: E402
from cosmo_spmhd.config import load_scene  # noqa: E402
from cosmo_spmhd.io.statistics import read_statistics  # noqa: E402

SCENE = HERE / "roberts_random.toml"
T_END = 75.0
#: Table 1 of the paper (SWIFT, direct induction): overwinding resistivity at 16^3, 32^3, 64^3
PAPER_ETA_MIN = {16: 8e-2, 32: 2e-2, 64: 5e-3}
#: Roberts cells are pi wide in the 2 pi box (the vortex size L_v of eq. 45-48), v_rms = 1
L_VORTEX = math.pi
V_RMS = 1.0
NO_CLEANING = ["MHD:hyperbolic_dedner=0", "MHD:parabolic_dedner=0", "MHD:hyperbolic_dedner_divv=0"]


def run_name(n: int, eta: float, cleaning: str) -> str:
    return f"n{n}_eta{eta:g}_clean{cleaning}"


def smoothing_length(n: int, resolution_eta: float, box: float = 2.0 * math.pi) -> float:
    """The h of eq. 48: resolution_eta times the mean interparticle spacing."""
    return resolution_eta * box / n


def eta_min_eq48(h: float) -> float:
    return h * h * V_RMS / L_VORTEX


def time_average(stats, column: str, window) -> float:
    t = stats["t"]
    sel = (t >= window[0]) & (t <= window[1]) & np.isfinite(stats[column])
    if sel.sum() < 2:
        return float("nan")
    return float(np.trapezoid(stats[column][sel], t[sel]) / (t[sel][-1] - t[sel][0]))


def crossing(etas, ows, level: float = 1.0) -> float:
    """eta at which <OW>(eta) crosses ``level``, log-log interpolation; NaN if not bracketed."""
    order = np.argsort(etas)
    le, lo = np.log(np.asarray(etas, float)[order]), np.log(np.asarray(ows, float)[order])
    for i in range(len(le) - 1):
        a, b = lo[i] - math.log(level), lo[i + 1] - math.log(level)
        if a == 0.0:
            return float(np.exp(le[i]))
        if a * b < 0.0:
            return float(np.exp(le[i] + (le[i + 1] - le[i]) * a / (a - b)))
    return float("nan")


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--sizes", type=int, nargs="+", default=[16, 24, 32])
    p.add_argument("--etas", type=float, nargs="+", default=[0.003, 0.01, 0.03, 0.1, 0.2])
    p.add_argument("--cleaning", nargs="+", choices=("on", "off"), default=["on"])
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--tag", default="metrics")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--average", type=float, nargs=2, default=[30.0, 70.0], metavar=("T0", "T1"))
    p.add_argument("--maps", action="store_true")
    p.add_argument("--report-only", action="store_true")
    a = p.parse_args()
    if not a.average[0] < a.average[1] <= T_END:
        p.error(f"--average {a.average}: need T0 < T1 <= {T_END:g}")
    root = HERE / "output" / a.tag
    runs = []
    for n in a.sizes:
        for eta in a.etas:
            for c in a.cleaning:
                over = [f"InitialConditions:n_side={n}", f"MHD:resistive_eta={eta}",
                        f"TimeIntegration:time_end={T_END}", "Snapshots:delta_time=25"]
                over += (NO_CLEANING if c == "off" else []) + a.set
                runs.append(Run(run_name(n, eta, c), SCENE, over))
    runs.sort(key=lambda r: -int(r.name.split("_")[0][1:]))
    # Finished runs are kept (statistics, no snapshots) beside the report, which can then be
    # rebuilt, and the sweep continued, after the outputs are gone.
    archive = HERE / "results" / a.tag / "runs"
    if not a.report_only:
        execute_all(runs, root, workers=a.workers, archive=archive)
    res_eta = load_scene(SCENE, overrides=a.set)["SPH"].resolution_eta
    rows = []
    for run in runs:
        out = finished_dir(run, root, archive)
        n, eta, c = (int(run.name.split("_")[0][1:]), float(run.name.split("_eta")[1].split("_")[0]),
                     run.name.rsplit("clean", 1)[1])
        try:
            s = read_statistics(out / "statistics.txt")
        except (FileNotFoundError, ValueError) as err:
            print(f"{run.name}: no result ({err})")
            continue
        if s["t"][-1] < a.average[1]:
            print(f"{run.name}: unfinished (t = {s['t'][-1]:.1f})")
            continue
        rows.append(dict(n=n, eta=eta, cleaning=c, h=smoothing_length(n, res_eta),
                         OW=time_average(s, "OW_mean", a.average),
                         R0=time_average(s, "R0_mean", a.average),
                         R0c=time_average(s, "R0c_mean", a.average),
                         R0c_gt0p1=time_average(s, "R0c_gt0p1", a.average),
                         wall=wall_seconds(out)))
    if not rows:
        print("no finished runs: the report in results/ is left as it was")
        return 1
    out = HERE / "results" / a.tag
    out.mkdir(parents=True, exist_ok=True)
    write_report(rows, a, out)
    if a.maps:
        write_maps(runs, root, out)
    return 0


def write_report(rows, a, out: Path) -> None:
    with open(out / "metrics.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    t0, t1 = a.average
    lines = [f"# Roberts flow I: divergence errors and the overwinding trigger ({a.tag})", "",
             f"Scene `runs/roberts_flow/roberts_random.toml` to t = {T_END:g} with "
             f"{' '.join(a.set) or 'no further overrides'}; averages over t in [{t0:g}, {t1:g}] "
             "of the volume-weighted statistics (OW over the particles where it is finite). "
             "Cleaning off: sigma_h = sigma_p = div v coefficient = 0.", "",
             "| N | eta | cleaning | <OW> | <OW> eta | <R0> (no cut) | <R0c> | R0c > 0.1 | wall s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["cleaning"], r["n"], r["eta"])):
        lines.append(f"| {r['n']}^3 | {r['eta']:g} | {r['cleaning']} | {r['OW']:.3g} | "
                     f"{r['OW'] * r['eta']:.3g} | {r['R0']:.3g} | {r['R0c']:.3g} | "
                     f"{r['R0c_gt0p1']:.3f} | {r['wall']:.0f} |")
    clean = [r for r in rows if r["cleaning"] == "on"]
    ns = sorted({r["n"] for r in clean})
    lines += ["", "## Eq. 53 scaling", ""]
    for n in ns:
        sel = sorted((r for r in clean if r["n"] == n), key=lambda r: r["eta"])
        if len(sel) < 2:
            continue
        e = np.array([r["eta"] for r in sel])
        ow = np.array([r["OW"] for r in sel])
        prod = ow * e
        lines.append(f"- {n}^3: slope d ln<OW> / d ln eta = {loglog_slope(e, ow)[0]:.2f} over eta "
                     f"{e.min():g}-{e.max():g} (1/eta: -1); <OW> eta spread "
                     f"{prod.min():.3g}-{prod.max():.3g} (max/min - 1 = "
                     f"{100 * (prod.max() / prod.min() - 1):.0f} %)")
    for eta in sorted({r["eta"] for r in clean}):
        sel = sorted((r for r in clean if r["eta"] == eta), key=lambda r: r["n"])
        if len(sel) < 2:
            continue
        h = np.array([r["h"] for r in sel])
        ow = np.array([r["OW"] for r in sel])
        lines.append(f"- eta = {eta:g}: slope d ln<OW> / d ln h = {loglog_slope(h, ow)[0]:.2f} over "
                     f"{sel[0]['n']}^3-{sel[-1]['n']}^3 (h^2: 2)")
    lines += ["", "## Table 1: overwinding resistivity (<OW> = 1)", "",
              "| N | h | eta_min measured | eq. 48 h^2 v_rms / L_v | paper (SWIFT DI) |",
              "|---|---|---|---|---|"]
    for n in ns:
        sel = [r for r in clean if r["n"] == n]
        em = crossing([r["eta"] for r in sel], [r["OW"] for r in sel])
        h = sel[0]["h"]
        paper = PAPER_ETA_MIN.get(n)
        lines.append(f"| {n}^3 | {h:.3f} | {em:.3g} | {eta_min_eq48(h):.3g} | "
                     f"{paper if paper is not None else '-'} |")
    (out / "metrics.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    _plots(rows, out)


def _plots(rows, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for key, fname, ylabel in (("OW", "ow_vs_eta.png", r"$\langle OW\rangle$"),
                               ("R0", "r0_vs_eta.png", r"$\langle R_0\rangle$ (no noise cut)")):
        fig, ax = plt.subplots(figsize=(6, 4.2))
        for c in ("on", "off"):
            for n in sorted({r["n"] for r in rows}):
                sel = sorted((r for r in rows if r["n"] == n and r["cleaning"] == c),
                             key=lambda r: r["eta"])
                if sel:
                    ax.loglog([r["eta"] for r in sel], [r[key] for r in sel],
                              "o-" if c == "on" else "s--",
                              label=f"{n}^3, cleaning {c}")
        if key == "OW":
            e = np.geomspace(min(r["eta"] for r in rows), max(r["eta"] for r in rows), 20)
            ax.axhline(1.0, color="0.6", lw=0.8)
            ax.loglog(e, 0.05 / e, "k:", label=r"$\propto 1/\eta$")
        else:
            ax.axhline(0.1, color="0.6", lw=0.8)
        ax.set_xlabel(r"resistivity $\eta$")
        ax.set_ylabel(ylabel)
        ax.set_title("Roberts flow I, random seed, direct induction")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / fname, dpi=110)
        plt.close(fig)


def write_maps(runs, root: Path, out: Path) -> None:
    from cosmo_spmhd.analysis.maps import render_map

    for run in runs:
        if not run.name.endswith("cleanon"):
            continue
        snaps = sorted(run.output(root).glob("snapshot_*.hdf5"))
        if not snaps:
            continue
        stem = run.name.replace("_cleanon", "")
        render_map(str(snaps[-1]), "B", component="y", normalise_rms=True,
                   at=0.05, npix=160, out=str(out / f"maps_{stem}_By.png"))
        render_map(str(snaps[-1]), "OW", at=0.05, npix=160,
                   out=str(out / f"maps_{stem}_OW.png"))


if __name__ == "__main__":
    sys.exit(main())
