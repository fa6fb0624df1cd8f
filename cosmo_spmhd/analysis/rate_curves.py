"""Measured growth rates against the scanned resistivity, beside the exact eigenvalue, for a
sweep's report (``cosmo-spmhd report``):

* the paper's Fig. 2 (Roberts flow I): gamma against eta on a linear and, when the grid
  spans more than a decade, a log axis, with the eq. 42 fluctuation as the error bar;
* Fig. 9 (ABC flow): gamma and omega against Rm, and in the text the Rm at which the first
  dynamo window opens and closes and at which the leading mode changes branch, each
  against the reference's;
* Fig. 3 (and every growth sweep): ln B_rms against time of each run, one panel per
  resistivity, with the exact rate's slope.

The reference curve costs seconds per point (minutes for Roberts flow below eta ~ 3e-3), so
it is written beside the report and reused while the flow and the eta range stay the same.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .sweep_rows import ETA, group_label, group_rows

#: smallest eta of the Roberts reference curve; one point at 1e-3 takes ~170 s (the
#: truncation needed grows as eta falls). Runs below it still get their own exact value.
ROBERTS_CURVE_MIN = 5e-3
CURVE_POINTS = 40


def _flow_params(pv) -> dict:
    if pv.flow == "roberts":
        return {"v0": pv.v0, "w0": pv.w0, "k0": pv.k0}
    return {"A": pv.A, "B": pv.B, "C": pv.C}


def abc_vrms(pv) -> float:
    """The velocity scale that turns eta into Rm = v / eta for the ABC flow (1 for the
    paper's A = B = C = 1/sqrt(3)); reference.abc_window_onset uses the same."""
    return math.sqrt(pv.A ** 2 + pv.B ** 2 + pv.C ** 2)


def exact_rate(pv, eta: float) -> tuple[float, float]:
    """(gamma, omega) of the leading exact mode of the scene's prescribed flow."""
    from . import reference as ref

    if pv.flow == "roberts":
        return ref.roberts_growth_rate(eta, **_flow_params(pv)), 0.0
    return ref.abc_growth_rate_and_frequency(eta, **_flow_params(pv))


def reference_curve(pv, eta_lo: float, eta_hi: float, cache: Path) -> np.ndarray:
    """Rows (eta, gamma, omega) of the exact leading mode over [eta_lo, eta_hi], evenly
    spaced (logarithmically when the range spans more than a decade); read from ``cache``
    when it holds the same flow and range."""
    lo = max(eta_lo, ROBERTS_CURVE_MIN) if pv.flow == "roberts" else eta_lo
    if lo >= eta_hi:
        return np.empty((0, 3))
    space = np.geomspace if eta_hi / lo > 10.0 else np.linspace
    etas = space(lo, eta_hi, CURVE_POINTS)
    key = (f"# {pv.flow} " + " ".join(f"{k}={v:.12g}" for k, v in _flow_params(pv).items())
           + f" eta {lo:.12g} {eta_hi:.12g} {CURVE_POINTS} {space.__name__}")
    cache = Path(cache)
    if cache.exists():
        lines = cache.read_text().splitlines()
        if lines and lines[0] == key:
            return np.loadtxt(cache, delimiter=",", skiprows=2, ndmin=2)
    data = np.array([(e, *exact_rate(pv, e)) for e in etas])
    cache.write_text(key + "\neta,gamma,omega\n"
                     + "\n".join(",".join(f"{x:.17g}" for x in row) for row in data) + "\n")
    return data


def _crossings(x, y, rising: bool):
    """x where the piecewise-linear y(x) crosses zero upward (rising) or downward."""
    out = []
    for i in range(len(x) - 1):
        a, b = y[i], y[i + 1]
        if (a < 0 <= b) if rising else (a >= 0 > b):
            out.append(x[i] + (x[i + 1] - x[i]) * (-a) / (b - a))
    return out


def abc_window_lines(sweep, rows, pv) -> list[str]:
    """Report lines: where the measured ABC rate opens and closes the first dynamo window
    and where the frequency changes branch, per resolution, against the reference."""
    from . import reference as ref

    params = _flow_params(pv)
    v = abc_vrms(pv)
    lines = ["", "## ABC dynamo windows against Rm (paper Fig. 9)", ""]
    refs: dict[str, float] = {}

    def reference(name):
        if name not in refs:
            refs[name] = {"onset": ref.abc_window_onset, "close": ref.abc_window_close,
                          "transition": ref.abc_mode_transition}[name](**params)
        return refs[name]

    for key, grp in group_rows(rows, sweep.grid, {ETA}).items():
        grp = sorted(grp, key=lambda r: v / r[ETA])
        rm = np.array([v / r[ETA] for r in grp])
        g = np.array([r["measured"] for r in grp])
        if rm.size < 2:
            continue
        lines.append(f"{group_label(key)} (Rm {rm.min():g}-{rm.max():g}, {rm.size} runs):")
        for name, rising, span in (("onset", True, (10.0, 30.0)), ("close", False, (22.0, 40.0))):
            if rm.min() > span[1] or rm.max() < span[0]:
                continue
            found = [x for x in _crossings(rm, g, rising) if span[0] <= x <= span[1]]
            r0 = reference(name)
            what = "opens" if rising else "closes"
            if found:
                lines.append(f"- the first window {what} at Rm = {found[0]:.2f} (linear "
                             f"interpolation of gamma); reference {r0:.2f} "
                             f"({100 * (found[0] / r0 - 1):+.1f} %)")
            else:
                lines.append(f"- the first window {what}: no sign change of gamma in Rm "
                             f"{span[0]:g}-{span[1]:g} (gamma {', '.join(f'{x:+.4f}' for x in g)}); "
                             f"reference {r0:.2f}")
        if "omega" in grp[0] and rm.min() < 41.0 < rm.max():
            w = np.array([r["omega"] for r in grp])
            drops = [i for i in range(rm.size - 1) if w[i] > 2.0 * w[i + 1]]
            r0 = reference("transition")
            if drops:
                i = drops[0]
                lines.append(f"- the leading mode changes branch between Rm = {rm[i]:g} and "
                             f"{rm[i + 1]:g} (omega {w[i]:.3f} -> {w[i + 1]:.3f}); reference "
                             f"{r0:.2f} (paper, SWIFT DI at 64^3: 40-41.67)")
            else:
                lines.append(f"- no branch change of omega among the runs; reference {r0:.2f}")
        lines.append("")
    return lines


def plot_rates(sweep, rows, pv, out: Path) -> Path | None:
    """growth_vs_eta.png: measured gamma (and omega) against eta or Rm beside the exact
    curve; None when the sweep does not scan eta."""
    if ETA not in sweep.grid or len(set(sweep.grid[ETA])) < 2:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    etas = [float(e) for e in sweep.grid[ETA]]
    curve = reference_curve(pv, min(etas), max(etas), Path(out) / "reference_curve.csv")
    groups = group_rows(rows, sweep.grid, {ETA})
    abc = pv.flow == "abc"
    with_omega = abc and any("omega" in r for r in rows)
    log = max(etas) / min(etas) > 10.0
    if abc:
        v = abc_vrms(pv)
        fig, axes = plt.subplots(2 if with_omega else 1, 1, figsize=(6.4, 6.4 if with_omega else 4.0),
                                 sharex=True, squeeze=False)
        axes = axes[:, 0]
        xs = lambda e: v / np.asarray(e, float)  # noqa: E731
        xlabel = r"$R_m = v_{rms} / \eta$"
    else:
        fig, axes = plt.subplots(2 if log else 1, 1, figsize=(6.4, 6.8 if log else 4.0), squeeze=False)
        axes = axes[:, 0]
        xs = lambda e: np.asarray(e, float)  # noqa: E731
        xlabel = r"resistivity $\eta$"
    if curve.size:
        order = np.argsort(xs(curve[:, 0]))
        for k, ax in enumerate(axes):
            col = 2 if (abc and k == 1) else 1
            ax.plot(xs(curve[order, 0]), curve[order, col], "k-", lw=1.0, label="exact (reference solver)")
    for key, grp in groups.items():
        grp = sorted(grp, key=lambda r: r[ETA])
        x = xs([r[ETA] for r in grp])
        g = np.array([r["measured"] for r in grp])
        err = np.array([r.get("fluctuation", np.nan) for r in grp], float)
        for k, ax in enumerate(axes):
            if abc and k == 1:
                ax.errorbar(x, [r.get("omega", np.nan) for r in grp], fmt="o", ms=4, capsize=2,
                            label=group_label(key))
            else:
                ax.errorbar(x, g, yerr=np.where(np.isfinite(err), err, 0.0), fmt="o", ms=4,
                            capsize=2, label=group_label(key))
    for k, ax in enumerate(axes):
        if not (abc and k == 1):
            ax.axhline(0.0, color="0.6", lw=0.7)
            ax.set_ylabel(r"growth rate $\gamma$")
        else:
            ax.set_ylabel(r"frequency $\omega$")
        if (not abc and log and k == 1) or (abc and log):
            ax.set_xscale("log")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    for ax in axes if not abc else axes[-1:]:
        ax.set_xlabel(xlabel)
    what = "ABC flow" if abc else "Roberts flow I"
    bars = "fit error" if abc else "eq. 42 fluctuation"
    axes[0].set_title(f"{what}: measured growth rate against {'Rm' if abc else 'eta'} "
                      f"({sweep.path.stem}; bars: {bars})", fontsize=9)
    fig.tight_layout()
    path = Path(out) / "growth_vs_eta.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_brms(sweep, scene, out: Path) -> Path | None:
    """brms_vs_time.png: ln(B_rms / B_rms(0)) of every run with statistics, one panel per
    resistivity of the grid, with the exact rate's slope through the window's start."""
    from ..config import load_scene
    from ..io.statistics import read_statistics

    series = []
    for run in sweep.runs():
        try:
            s = read_statistics(sweep.run_dir(run) / "statistics.txt")
        except (FileNotFoundError, ValueError, KeyError):
            continue
        t, b = np.asarray(s["t"], float), np.asarray(s["B_rms"], float)
        if t.size < 2 or not b[0] > 0:
            continue
        sc = load_scene(sweep.scene, overrides=run.overrides)
        series.append((run, sc["MHD"].resistive_eta, t, np.log(b / b[0])))
    if not series:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    etas = sorted({e for _, e, _, _ in series})
    ncol = min(3, len(etas))
    nrow = math.ceil(len(etas) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False)
    pv = scene["PrescribedVelocity"]
    g = scene["GrowthRate"]
    for ax, eta in zip(axes.flat, etas):
        mine = [x for x in series if x[1] == eta]
        for run, _, t, lb in mine:
            label = ", ".join(f"{k.split(':')[-1]} = {v}" for k, v in run.values.items() if k != ETA)
            ax.plot(t, lb, lw=0.9, label=label or run.name)
        gamma, _ = exact_rate(pv, eta)
        t0 = g.window_begin or 0.0
        anchor = np.nanmean([np.interp(t0, t, lb) for _, _, t, lb in mine])
        tt = np.linspace(t0, max(x[2][-1] for x in mine), 2)
        ax.plot(tt, anchor + gamma * (tt - t0), "k--", lw=1.0, label=f"exact rate {gamma:+.4f}")
        if g.window_end:
            ax.axvspan(t0, g.window_end, color="0.9", zorder=0)
        ax.set_title(f"{pv.flow}: eta = {eta:g}", fontsize=9)
        ax.set_xlabel("t")
        ax.set_ylabel(r"$\ln B_{rms}/B_{rms}(0)$")
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[len(etas):]:
        ax.set_visible(False)
    fig.suptitle(f"{sweep.path.stem}: B_rms against time (grey: the growth-rate window)", fontsize=9)
    fig.tight_layout()
    path = Path(out) / "brms_vs_time.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
