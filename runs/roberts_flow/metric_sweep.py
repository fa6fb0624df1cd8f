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
* with ``--maps`` (the snapshots must still be there), the paper's map figures from the
  cleaned runs: fig5_By.png (B_y / B_rms at t = 50, eta = 0.01 at each resolution and
  eta = 0), fig7_R0_R2.png (R0 and R2 with the noise cut, t = 75) and fig11_By_OW.png,
  and ow_factors.md: eq. 52's three factors at t = 75 on each cleaned run.

eta = 0 runs (Fig. 5 and 7) enter the table and the maps but not the fits.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import NamedTuple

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


class Case(NamedTuple):
    n: int
    eta: float
    cleaning: str
    t_end: float = T_END

    @property
    def name(self) -> str:
        # Runs stopped before the paper's t = 75 carry their end time in the name, so they
        # never pass for (or resume as) the full-length run.
        tail = "" if self.t_end == T_END else f"_t{self.t_end:g}"
        return f"n{self.n}_eta{self.eta:g}_clean{self.cleaning}{tail}"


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


def best_decade(etas, products, tolerance: float = 0.3) -> str:
    """The widest run of consecutive eta over which <OW> eta stays within ``tolerance``
    (max/min - 1): eq. 53's 1/eta scaling holds there."""
    best = None
    for i in range(len(etas)):
        for j in range(i + 1, len(etas)):
            p = products[i:j + 1]
            if p.max() / p.min() - 1 <= tolerance and (
                    best is None or etas[j] / etas[i] > etas[best[1]] / etas[best[0]]):
                best = (i, j)
    if best is None:
        return f"no two neighbouring eta within {100 * tolerance:.0f} %"
    i, j = best
    p = products[i:j + 1]
    return (f"within {100 * (p.max() / p.min() - 1):.0f} % over eta {etas[i]:g}-{etas[j]:g} "
            f"(a factor {etas[j] / etas[i]:.3g})")


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--sizes", type=int, nargs="+", default=[16, 24, 32])
    p.add_argument("--etas", type=float, nargs="+", default=[0.003, 0.01, 0.03, 0.1, 0.2])
    p.add_argument("--cleaning", nargs="+", choices=("on", "off"), default=["on"])
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--tag", default="metrics")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--average", type=float, nargs=2, default=[30.0, 70.0], metavar=("T0", "T1"))
    p.add_argument("--t-end", type=float, default=T_END,
                   help="end time of the runs (the paper's Fig. 11 is at t = 75); a shorter "
                        "run needs a shorter --average window and is named apart")
    p.add_argument("--maps", action="store_true")
    p.add_argument("--report-only", action="store_true")
    a = p.parse_args()
    if not 0 < a.t_end <= T_END:
        p.error(f"--t-end {a.t_end:g}: need 0 < t_end <= {T_END:g}")
    if not a.average[0] < a.average[1] <= a.t_end:
        p.error(f"--average {a.average}: need T0 < T1 <= t_end = {a.t_end:g}")
    if any(eta < 0 for eta in a.etas):
        p.error(f"--etas {a.etas}: resistivities must be >= 0")
    root = HERE / "output" / a.tag
    cases = sorted((Case(n, eta, c, a.t_end) for n in a.sizes for eta in a.etas
                    for c in a.cleaning), key=lambda k: -k.n)
    runs = []
    for k in cases:
        over = [f"InitialConditions:n_side={k.n}", f"MHD:resistive_eta={k.eta}",
                f"TimeIntegration:time_end={k.t_end}", "Snapshots:delta_time=25"]
        over += (NO_CLEANING if k.cleaning == "off" else []) + a.set
        runs.append(Run(k.name, SCENE, over))
    # Finished runs are kept (statistics, no snapshots) beside the report, which can then be
    # rebuilt, and the sweep continued, after the outputs are gone.
    archive = HERE / "results" / a.tag / "runs"
    if not a.report_only:
        execute_all(runs, root, workers=a.workers, archive=archive)
    res_eta = load_scene(SCENE, overrides=a.set)["SPH"].resolution_eta
    rows = []
    finished = []  # the maps and the OW split use only runs that reached the window's end
    for k, run in zip(cases, runs):
        out = finished_dir(run, root, archive)
        n, eta, c = k.n, k.eta, k.cleaning
        try:
            s = read_statistics(out / "statistics.txt")
        except (FileNotFoundError, ValueError) as err:
            print(f"{run.name}: no result ({err})")
            continue
        if s["t"][-1] < a.average[1]:
            print(f"{run.name}: unfinished (t = {s['t'][-1]:.1f})")
            continue
        finished.append((k, run))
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
        write_maps(finished, root, out)
        write_ow_factors(finished, root, out, t=a.t_end)
    return 0


def write_report(rows, a, out: Path) -> None:
    with open(out / "metrics.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    t0, t1 = a.average
    lines = [f"# Roberts flow I: divergence errors and the overwinding trigger ({a.tag})", "",
             f"Scene `runs/roberts_flow/roberts_random.toml` to t = {a.t_end:g} with "
             f"{' '.join(a.set) or 'no further overrides'}; averages over t in [{t0:g}, {t1:g}] "
             "of the volume-weighted statistics (OW over the particles where it is finite). "
             "Cleaning off: sigma_h = sigma_p = div v coefficient = 0.", "",
             "| N | eta | cleaning | <OW> | <OW> eta | <R0> (no cut) | <R0c> | R0c > 0.1 | wall s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["cleaning"], r["n"], r["eta"])):
        lines.append(f"| {r['n']}^3 | {r['eta']:g} | {r['cleaning']} | {r['OW']:.3g} | "
                     f"{r['OW'] * r['eta']:.3g} | {r['R0']:.3g} | {r['R0c']:.3g} | "
                     f"{r['R0c_gt0p1']:.3f} | {r['wall']:.0f} |")
    resistive = [r for r in rows if r["eta"] > 0]
    clean = [r for r in resistive if r["cleaning"] == "on"]
    ns = sorted({r["n"] for r in clean})
    lines += ["", "## Eq. 53 scaling", ""]
    for c in ("off", "on"):
        for n in sorted({r["n"] for r in resistive}):
            sel = sorted((r for r in resistive if r["n"] == n and r["cleaning"] == c),
                         key=lambda r: r["eta"])
            if len(sel) < 2:
                continue
            e = np.array([r["eta"] for r in sel])
            ow = np.array([r["OW"] for r in sel])
            prod = ow * e
            lines.append(f"- {n}^3, cleaning {c}: slope d ln<OW> / d ln eta = "
                         f"{loglog_slope(e, ow)[0]:.2f} over eta {e.min():g}-{e.max():g} "
                         f"(1/eta: -1); <OW> eta {prod.min():.3g}-{prod.max():.3g}; "
                         f"{best_decade(e, prod)}")
    for c in ("off", "on"):
        for eta in sorted({r["eta"] for r in resistive}):
            sel = sorted((r for r in resistive if r["eta"] == eta and r["cleaning"] == c),
                         key=lambda r: r["n"])
            if len(sel) < 2:
                continue
            h = np.array([r["h"] for r in sel])
            ow = np.array([r["OW"] for r in sel])
            lines.append(f"- eta = {eta:g}, cleaning {c}: slope d ln<OW> / d ln h = "
                         f"{loglog_slope(h, ow)[0]:.2f} over {sel[0]['n']}^3-{sel[-1]['n']}^3 "
                         "(h^2: 2)")
    lines += ["", "## Fig. 6: averaged R0 (no noise cut) against eta", ""]
    for n in sorted({r["n"] for r in rows}):
        for c in ("on", "off"):
            sel = sorted((r for r in rows if r["n"] == n and r["cleaning"] == c),
                         key=lambda r: -r["eta"])
            if sel:
                lines.append(f"- {n}^3, cleaning {c}, eta = "
                             + ", ".join(f"{r['eta']:g}: {r['R0']:.3g}" for r in sel)
                             + (f"; largest at eta >= 3e-3: "
                                f"{max(r['R0'] for r in sel if r['eta'] >= 3e-3):.3g}"
                                if any(r["eta"] >= 3e-3 for r in sel) else ""))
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

    rows = [r for r in rows if r["eta"] > 0]  # eta = 0 has no place on a log axis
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


def snapshot_at(run_dir: Path, t: float) -> Path | None:
    """The run's snapshot nearest to time t (None when the run left none)."""
    import h5py

    best = None
    for path in sorted(run_dir.glob("snapshot_*.hdf5")):
        with h5py.File(path, "r") as f:
            dt = abs(float(np.ravel(f["Header"].attrs["Time"])[0]) - t)
        if best is None or dt < best[0]:
            best = (dt, path)
    return None if best is None else best[1]


def ow_factors(snapshot: Path) -> dict:
    """Eq. 52 split into its three factors on one snapshot (``overwinding_factors``)."""
    from cosmo_spmhd.io.snapshot import read_snapshot
    from cosmo_spmhd.mhd.metrics import overwinding_factors

    snap = read_snapshot(str(snapshot))
    f = snap.fields
    absB = np.sqrt(np.einsum("ij,ij->i", f["B"], f["B"]))
    S_diff = f["ind_ohmic"] + f["ind_artificial"]
    args = (S_diff, f["lapB"], absB, f["h"], f["mass"] / f["rho"])
    # The Dedner term counts as induction in eq. 49; without it OW reads the stretching
    # alone, which is what the exact eigenmode's OW (ow_eigenmode.py) is made of.
    stretching_only = overwinding_factors(f["ind_stretching"], *args)["OW"]
    return dict(t=snap.time, OW_str=stretching_only,
                **overwinding_factors(f["ind_stretching"] + f["ind_dedner"], *args))


def write_ow_factors(finished, root: Path, out: Path, t: float = T_END) -> None:
    lines = [f"# OW term by term on the snapshot nearest t = {t:g} (eq. 52), cleaned runs", "",
             "Volume-weighted means over the particles with finite OW. ratio = |S_ind| / |S_diff|, "
             "angle = (1 - cos(S_ind, S_diff)) / 2, resolution = h^2 |Laplacian B| / (2 |B|) "
             "(= (k h)^2 / 2 for a field of wavenumber k). Compare with the exact eigenmode's "
             "values in results/ow_eigenmode/.", "",
             "<OW> str: the same with S_ind = Omega_str alone (no Dedner term).", "",
             "| run | t | <OW> | <ratio> | <angle> | <resolution> | <OW> str |",
             "|---|---|---|---|---|---|---|"]
    header = len(lines)
    for k, run in finished:
        if k.cleaning != "on" or k.eta == 0:
            continue
        snap = snapshot_at(run.output(root), t)
        if snap is None:
            continue
        r = ow_factors(snap)
        lines.append(f"| {run.name} | {r['t']:.3g} | {r['OW']:.3g} | {r['ratio']:.3g} | "
                     f"{r['angle']:.3g} | {r['resolution']:.3g} | {r['OW_str']:.3g} |")
    if len(lines) > header:
        (out / "ow_factors.md").write_text("\n".join(lines) + "\n")
        print("\n".join(lines))


def write_maps(finished, root: Path, out: Path) -> None:
    """The paper's map figures from the cleaned runs' snapshots, at the times of its figures:
    Fig. 5 (B_y / B_rms at t = 50, eta = 0.01 at each resolution, then eta = 0), Fig. 7 (R0
    and R2 with the noise cut, same runs, t = 75) and Fig. 11 (B_y / B_rms and OW at t = 75:
    the lowest resolution at eta = 0.0125 and 0.2, then the highest at 0.0125)."""
    from cosmo_spmhd.analysis.maps import render_panels

    cleaned = {}
    for k, run in finished:
        if k.cleaning == "on" and any(run.output(root).glob("snapshot_*.hdf5")):
            cleaned[(k.n, k.eta)] = run.output(root)
    if not cleaned:
        print("maps: no snapshots of cleaned runs (the outputs are gone); none drawn")
        return
    ns = sorted({n for n, _ in cleaned})
    by = ("B", "y", True)
    series = [(n, 0.01) for n in ns if (n, 0.01) in cleaned]
    series += [(n, 0.0) for n in ns[-1:] if (n, 0.0) in cleaned]
    eleven = [k for k in ((ns[0], 0.0125), (ns[0], 0.2), (ns[-1], 0.0125)) if k in cleaned]
    figures = [("fig5_By.png", series, 50.0, [by], "Fig. 5: B_y / B_rms, Roberts flow I"),
               ("fig7_R0_R2.png", series, 75.0, [("R0_cut", None, False), ("R2_cut", None, False)],
                "Fig. 7: R0 and R2 with the noise cut"),
               ("fig11_By_OW.png", list(dict.fromkeys(eleven)), 75.0, [by, ("OW", None, False)],
                "Fig. 11: B_y / B_rms and the overwinding trigger")]
    for fname, keys, t, columns, title in figures:
        snaps = [snapshot_at(cleaned[k], t) for k in keys]
        if not snaps:
            print(f"maps: {fname} has no runs to draw")
            continue
        print(render_panels([str(s) for s in snaps], columns, str(out / fname), title=title))


if __name__ == "__main__":
    sys.exit(main())
