"""Error against cost: the work-precision report of a sweep (``cosmo-spmhd report SWEEP.toml``).

For every run of a sweep (:mod:`cosmo_spmhd.sweep`) the report takes its cost from
OUTPUT/run_info.json (wall seconds summed over restarts, steps, particle-steps per second,
peak memory) and measures its error against the scene family's reference:

* ``growth_rate``: gamma over the scene's GrowthRate window (eq. 42, or the fit through the
  peaks of ln B_rms for an oscillatory scene) against the exact eigenvalue (Roberts flow I,
  ABC flow; :mod:`cosmo_spmhd.analysis.reference`). The relative error is
  |gamma - gamma_exact| / |gamma_exact|. With a grid over ``MHD:resistive_eta`` the report
  also interpolates the critical eta of each resolution.
* ``growth_rate_and_frequency`` (oscillatory modes, ABC): the error is that of the angular
  frequency; the growth rate is reported beside it.
* ``divergence``: the time average over the window of the volume-averaged R0 (eq. 33, no
  noise cut); there is no reference, the "error" is R0 itself.

Written to the report folder: report.md (every run, convergence slopes, the cost of each
requested error level), runs.csv, error_vs_wall.png (the work-precision diagram) and, when
the grid varies ``InitialConditions:n_side``, error_vs_resolution.png. Growth sweeps of a
prescribed flow also get brms_vs_time.png and, with a grid over eta, growth_vs_eta.png and
(ABC) the Rm of the dynamo windows' edges (:mod:`cosmo_spmhd.analysis.rate_curves`).
``--status`` lists where each run of a sweep stands without running anything.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from . import rate_curves
from .sweep_rows import ETA, N_SIDE, group_label, group_rows


def critical_eta(etas, gammas) -> float:
    """Zero of the quadratic (two points: linear) interpolant of gamma(eta), near 0.18."""
    etas = np.asarray(etas, float)
    gammas = np.asarray(gammas, float)
    c = np.polyfit(etas, gammas, min(2, len(etas) - 1))
    roots = np.roots(c)
    roots = roots[np.isreal(roots)].real
    roots = roots[(roots > etas.min() - 0.05) & (roots < etas.max() + 0.1)]
    return float(roots[np.argmin(np.abs(roots - 0.18))]) if roots.size else float("nan")


def _window(scene):
    ti, g = scene["TimeIntegration"], scene["GrowthRate"]
    t0 = g.window_begin or ti.time_begin + (ti.time_end - ti.time_begin) / 3
    return t0, min(g.window_end or ti.time_end, ti.time_end)


def _reference(scene):
    """(gamma, omega) of the exact eigenvalue for the scene's prescribed flow."""
    return rate_curves.exact_rate(scene["PrescribedVelocity"], scene["MHD"].resistive_eta)


def measure(out: Path, scene, error: str) -> dict:
    """The run's measured quantity, its reference and its errors (NaN where undefined)."""
    from ..io.statistics import read_statistics
    from .growth import best_frequency, growth_from_output

    window = _window(scene)
    if error == "divergence":
        s = read_statistics(Path(out) / "statistics.txt")
        sel = (s["t"] >= window[0]) & (s["t"] <= window[1])
        r0 = float(np.trapezoid(s["R0_mean"][sel], s["t"][sel]) / np.ptp(s["t"][sel]))
        return {"measured": r0, "reference": float("nan"), "error_abs": r0, "error_rel": r0}
    osc = scene["GrowthRate"].oscillatory
    res = growth_from_output(out, window, oscillatory=osc)
    g_ref, w_ref = _reference(scene)
    row = {"measured": res.gamma, "reference": g_ref,
           "fluctuation": res.gamma_err if osc else res.delta_gamma}
    if error == "growth_rate_and_frequency":
        if not osc:
            raise ValueError("error 'growth_rate_and_frequency' needs an oscillatory scene "
                             "(GrowthRate:oscillatory = true)")
        omega, omega_err, method = best_frequency(res)
        row.update(omega=omega, omega_reference=w_ref, omega_method=method,
                   error_abs=abs(omega - w_ref), error_rel=abs(omega / w_ref - 1.0))
    else:
        row.update(error_abs=abs(res.gamma - g_ref),
                   error_rel=abs(res.gamma - g_ref) / abs(g_ref) if g_ref else float("nan"))
    return row


_CRITERIA = {0: "cfl", 1: "resistive", 2: "cleaning", 3: "damping", 4: "dt_max"}


def _time_step_limiter(out: Path) -> str:
    """The criterion that set dt most often over the statistics lines, with its share."""
    from ..io.statistics import read_statistics

    try:
        crit = read_statistics(Path(out) / "statistics.txt")["dt_criterion"].astype(int)
    except (FileNotFoundError, ValueError, KeyError):
        return "-"
    if crit.size == 0:
        return "-"
    codes, counts = np.unique(crit, return_counts=True)
    i = int(np.argmax(counts))
    return f"{_CRITERIA.get(int(codes[i]), codes[i])} ({100 * counts[i] / crit.size:.0f} %)"


def _stop_reason(out: Path) -> str:
    try:
        lines = (Path(out) / "run.log").read_text().splitlines()
    except FileNotFoundError:
        return "no log"
    stops = [ln for ln in lines if "run stopped" in ln or "Error" in ln]
    return (stops[-1] if stops else lines[-1] if lines else "")[:160]


def _cost(out: Path, n: int) -> dict:
    """run_info.json's totals; for runs made before those records, the DONE file's wall time
    (the whole subprocess) and the last step of the statistics file."""
    from ..io.statistics import read_statistics
    from ..run_record import run_cost
    from ..sweep import wall_seconds

    cost = run_cost(out)
    if cost["wall_s"] == cost["wall_s"]:
        return cost
    wall = wall_seconds(out)
    try:
        steps = int(read_statistics(Path(out) / "statistics.txt")["step"][-1])
    except (FileNotFoundError, ValueError, KeyError, IndexError):
        steps = 0
    return {**cost, "wall_s": wall, "steps": steps,
            "particle_steps_per_s": steps * n / wall if wall > 0 else float("nan")}


def collect(sweep) -> list[dict]:
    from ..config import load_scene
    from ..run_record import run_cost

    rows = []
    for run in sweep.runs():
        out = sweep.run_dir(run)
        scene = load_scene(sweep.scene, overrides=run.overrides)
        n = int(scene["InitialConditions"].n_side) ** 3
        base = {"run": run.name, **run.values, "particles": n}
        if (out / "FAILED").exists() and not (out / "DONE").exists():
            nan = float("nan")
            rows.append({**base, **run_cost(out), "measured": nan, "reference": nan,
                         "error_abs": nan, "error_rel": nan, "stable": "no",
                         "dt_limiter": _time_step_limiter(out), "stop": _stop_reason(out)})
            continue
        if not (out / "DONE").exists():
            continue
        try:
            m = measure(out, scene, sweep.error)
        except (FileNotFoundError, ValueError, KeyError) as err:
            print(f"{run.name}: no measurement ({err})")
            continue
        rows.append({**base, **_cost(out, n), **m, "stable": "yes",
                     "dt_limiter": _time_step_limiter(out), "stop": ""})
    return rows


def loglog_slope(x, y) -> tuple[float, float]:
    """Least-squares slope of ln y against ln x and its standard error."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    if lx.size < 2:
        return float("nan"), float("nan")
    if lx.size == 2:
        return float((ly[1] - ly[0]) / (lx[1] - lx[0])), float("nan")
    (b, a), cov = np.polyfit(lx, ly, 1, cov=True)
    return float(b), float(math.sqrt(cov[0, 0]))


def write_report(sweep, rows) -> Path:
    out = sweep.report
    out.mkdir(parents=True, exist_ok=True)
    fields = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    what = {"growth_rate": "growth rate gamma", "growth_rate_and_frequency": "angular frequency",
            "divergence": "time-averaged R0 (no noise cut)"}[sweep.error]
    grid_cols = list(sweep.grid)
    lines = [f"# Work-precision report: {sweep.path.name}", "",
             f"Scene `{sweep.scene.name}`, shared overrides: {' '.join(sweep.overrides) or 'none'}; "
             f"error measure: {sweep.error} ({what}). Wall time is that of the runs inside their "
             "processes (set-up and steps, not interpreter start-up), summed over restarts; "
             "memory is the peak resident size summed over ranks.", "",
             "| " + " | ".join(k.split(":")[-1] for k in grid_cols) +
             " | measured | reference | rel. error | stable | dt set by | wall s | steps | "
             "particle-steps/s | peak MB |",
             "|" + "---|" * (len(grid_cols) + 9)]
    for r in sorted(rows, key=lambda r: r["wall_s"]):
        lines.append("| " + " | ".join(f"{r[k]:g}" if isinstance(r[k], (int, float)) else str(r[k])
                                       for k in grid_cols) +
                     f" | {r['measured']:.4g} | {r['reference']:.4g} | {r['error_rel']:.3g} | "
                     f"{r['stable']} | {r['dt_limiter']} | "
                     f"{r['wall_s']:.0f} | {r['steps']} | {r['particle_steps_per_s']:.3g} | "
                     f"{r['peak_rss_mb']:.0f} |")
    failed = [r for r in rows if r["stable"] == "no"]
    if failed:
        lines += ["", "Runs that stopped:"] + [f"- {r['run']}: {r['stop']}" for r in failed]
    rows = [r for r in rows if r["stable"] == "yes"]
    if not rows:
        (out / "report.md").write_text("\n".join(lines) + "\n")
        return out / "report.md"
    if N_SIDE in sweep.grid:
        lines += ["", "## Convergence with resolution", ""]
        for key, grp in group_rows(rows, sweep.grid, {N_SIDE}).items():
            ok = [r for r in grp if r["error_abs"] > 0]
            if len(ok) >= 2:
                b, e = loglog_slope([r["particles"] for r in ok], [r["error_abs"] for r in ok])
                lines.append(f"- {group_label(key)}: |error| ~ N^{b:.2f}"
                             + (f" +/- {e:.2f}" if e == e else "") +
                             f" over {min(r[N_SIDE] for r in ok)}^3-{max(r[N_SIDE] for r in ok)}^3")
    lines += ["", "## Cost of an error level", ""]
    for level in sweep.levels:
        good = [r for r in rows if r["error_rel"] <= level]
        if good:
            best = min(good, key=lambda r: r["wall_s"])
            lines.append(f"- relative error <= {level:g}: cheapest run {best['run']} "
                         f"({best['wall_s']:.0f} s wall, error {best['error_rel']:.3g})")
        else:
            lines.append(f"- relative error <= {level:g}: not reached by any run (best "
                         f"{min(r['error_rel'] for r in rows):.3g})")
    if sweep.error == "growth_rate" and ETA in sweep.grid and len(sweep.grid[ETA]) >= 2:
        from .reference import roberts_critical_eta

        ec = roberts_critical_eta()
        lines += ["", "## Critical eta (Roberts flow I)", ""]
        crit = []
        for key, grp in group_rows(rows, sweep.grid, {ETA}).items():
            if len(grp) >= 2:
                e = critical_eta([r[ETA] for r in grp], [r["measured"] for r in grp])
                lines.append(f"- {group_label(key)}: eta_crit = {e:.4f} (Rm_crit = {1 / e:.3f}); "
                             f"exact {ec:.4f} ({100 * (e / ec - 1):+.1f} %)")
                if e == e:
                    crit.append((dict(key), grp[0]["particles"], 1.0 / e))
        lines += critical_rm_convergence(crit, 1.0 / ec, out)
    lines += _rate_figures(sweep, rows, out)
    (out / "report.md").write_text("\n".join(lines) + "\n")
    _plots(sweep, rows, out)
    return out / "report.md"


def _rate_figures(sweep, rows, out: Path) -> list[str]:
    """The paper's Fig. 2 / 9 (rates against eta or Rm) and Fig. 3 (B_rms against time)
    for sweeps of a prescribed-flow scene; the ABC window lines for the text."""
    from ..config import load_scene

    if sweep.error not in ("growth_rate", "growth_rate_and_frequency"):
        return []
    scene = load_scene(sweep.scene, overrides=sweep.overrides)
    if "PrescribedVelocity" not in scene:
        return []
    pv = scene["PrescribedVelocity"]
    lines = []
    if pv.flow == "abc" and ETA in sweep.grid:
        lines += rate_curves.abc_window_lines(sweep, rows, pv)
    made = [p for p in (rate_curves.plot_rates(sweep, rows, pv, out),
                        rate_curves.plot_brms(sweep, scene, out)) if p is not None]
    if made:
        lines += ["", "Figures: " + ", ".join(f"`{p.name}`" for p in made) + " (exact rates: "
                  "`cosmo_spmhd.analysis.reference`, cached in `reference_curve.csv`)."]
    return lines


def critical_rm_convergence(crit, rm_exact: float, out: Path) -> list[str]:
    """Paper Fig. 4: Rm_crit against particle number, its relative deviation from the
    exact value and from the highest resolution, and power-law slopes in N with their
    standard errors (paper, DI: -0.762 +/- 0.023 from 16^3-64^3 against 128^3). ``crit``
    holds (grid values other than eta, particles, Rm_crit); grouped by everything but
    the resolution. Writes critical_rm.png; returns report lines."""
    groups: dict[tuple, list] = {}
    for key, n, rm in crit:
        rest = tuple((k, v) for k, v in key.items() if k != N_SIDE)
        groups.setdefault(rest, []).append((n, rm))
    groups = {k: sorted(v) for k, v in groups.items() if len(v) >= 2 and len({n for n, _ in v}) == len(v)}
    if not groups:
        return []
    lines = ["", "## Critical Rm against resolution (paper Fig. 4)", ""]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.2, 4.4))
    for rest, pts in groups.items():
        n = np.array([p[0] for p in pts], float)
        rm = np.array([p[1] for p in pts])
        dev_exact = np.abs(rm / rm_exact - 1.0)
        dev_top = np.abs(rm[:-1] / rm[-1] - 1.0)
        label = group_label(rest)
        lines += [f"{label}; exact Rm_crit = {rm_exact:.4f}:", "",
                  "| N | Rm_crit | rel. deviation from exact | from the highest resolution |",
                  "|---|---|---|---|"]
        for k in range(n.size):
            top = f"{dev_top[k]:.4f}" if k < n.size - 1 else "-"
            lines.append(f"| {round(n[k] ** (1 / 3))}^3 | {rm[k]:.4f} | {dev_exact[k]:.4f} | {top} |")
        b, e = loglog_slope(n, dev_exact)
        lines += ["", f"- deviation from exact ~ N^{b:.3f}" + (f" +/- {e:.3f}" if e == e else "")
                  + f" over {n.size} resolutions"]
        if n.size >= 3:
            b, e = loglog_slope(n[:-1], dev_top)
            lines.append(f"- deviation from the highest resolution ~ N^{b:.3f}"
                         + (f" +/- {e:.3f}" if e == e else "") + f" over {n.size - 1} resolutions "
                         "(the paper's measure; DI: -0.762 +/- 0.023)")
        lines.append("")
        ax.loglog(n, dev_exact, "o-", label=f"from exact ({label})")
        if n.size >= 2:
            ax.loglog(n[:-1], dev_top, "s--", label=f"from {round(n[-1] ** (1 / 3))}^3 ({label})")
    n_all = np.array(sorted({p[0] for pts in groups.values() for p in pts}), float)
    d0 = max(np.abs(p[1] / rm_exact - 1.0) for pts in groups.values() for p in pts)
    ax.loglog(n_all, d0 * (n_all / n_all[0]) ** -0.5, "k:", lw=0.8, label=r"$\propto N^{-1/2}$")
    ax.loglog(n_all, d0 * (n_all / n_all[0]) ** -1.0, "k-.", lw=0.8, label=r"$\propto N^{-1}$")
    ax.set_xlabel("particles N")
    ax.set_ylabel(r"$|R_m^{crit}(N) / R_m^{crit,ref} - 1|$")
    ax.set_title("Roberts flow I: critical Rm against resolution", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "critical_rm.png", dpi=110)
    plt.close(fig)
    return lines


def _plots(sweep, rows, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.2, 4.4))
    for key, grp in group_rows(rows, sweep.grid, {N_SIDE}).items():
        grp = sorted(grp, key=lambda r: r["wall_s"])
        ax.loglog([r["wall_s"] for r in grp], [r["error_rel"] for r in grp], "o-", label=group_label(key))
        for r in grp:
            ax.annotate(f"{r['particles']}", (r["wall_s"], r["error_rel"]), fontsize=6,
                        textcoords="offset points", xytext=(3, 3))
    for level in sweep.levels:
        ax.axhline(level, color="0.7", lw=0.7, ls=":")
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("relative error" if sweep.error != "divergence" else r"$\langle R_0\rangle$")
    ax.set_title(f"work-precision: {sweep.path.stem} ({sweep.error})", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "error_vs_wall.png", dpi=110)
    plt.close(fig)
    if N_SIDE not in sweep.grid:
        return
    fig, ax = plt.subplots(figsize=(6.2, 4.4))
    for key, grp in group_rows(rows, sweep.grid, {N_SIDE}).items():
        grp = sorted(grp, key=lambda r: r["particles"])
        ax.loglog([r["particles"] for r in grp], [r["error_abs"] for r in grp], "o-",
                  label=group_label(key))
    n = np.array(sorted({r["particles"] for r in rows}), float)
    if n.size >= 2:
        e0 = max(r["error_abs"] for r in rows)
        ax.loglog(n, e0 * (n / n[0]) ** -0.5, "k:", label=r"$\propto N^{-1/2}$")
    ax.set_xlabel("particles N")
    ax.set_ylabel("absolute error")
    ax.set_title(f"convergence: {sweep.path.stem}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "error_vs_resolution.png", dpi=110)
    plt.close(fig)


def sweep_status(sweep) -> list[str]:
    """One line per run: done (wall, steps), failed (its stop), running (the sweep process
    that holds it and the run's last progress line), started (interrupted; restarts from
    its last snapshot) or waiting."""
    from ..run_record import run_cost
    from ..sweep import LOCK, last_restart_point

    lines = []
    for run in sweep.runs():
        out = sweep.run_dir(run)
        if (out / "DONE").exists():
            c = run_cost(out)
            state = f"done ({c['wall_s']:.0f} s, {c['steps']} steps)" if c["steps"] else "done"
        elif (out / LOCK).exists():
            state = f"running (sweep pid {(out / LOCK).read_text().split()[0]})"
        elif (out / "FAILED").exists():
            state = f"failed: {_stop_reason(out)}"
        elif (out / "run.log").exists():
            snap = last_restart_point(out)
            state = f"interrupted (restarts from {snap.name})" if snap else "interrupted (no snapshot)"
        else:
            state = "waiting"
        progress = ""
        if not (out / "DONE").exists() and (out / "run.log").exists():
            steps = [ln for ln in (out / "run.log").read_text().splitlines() if ln.startswith("step ")]
            progress = f" | {' '.join(steps[-1].split())}" if steps else ""
        lines.append(f"{run.name}: {state}{progress}")
    return lines


def main_report(argv=None) -> int:
    import argparse

    from ..sweep import SweepError, execute_all, load_sweep

    p = argparse.ArgumentParser(prog="cosmo-spmhd report",
                                description="run a sweep (resumable) and write its "
                                            "work-precision report")
    p.add_argument("sweep", help="sweep TOML file")
    p.add_argument("--report-only", action="store_true", help="do not run; report what exists")
    p.add_argument("--workers", type=int, help="runs at once (default: the sweep file's)")
    p.add_argument("--status", action="store_true",
                   help="do not run; list each run as done, failed, running or waiting, with "
                        "its last progress line")
    a = p.parse_args(argv)
    try:
        sweep = load_sweep(a.sweep)
    except SweepError as err:
        print(f"cosmo-spmhd report: {err}")
        return 2
    if a.status:
        for line in sweep_status(sweep):
            print(line)
        return 0
    if not a.report_only:
        execute_all(sweep.runs(), sweep.output, workers=a.workers or sweep.workers,
                    threads=sweep.threads, archive=sweep.archive)
    sweep.archive_finished()
    rows = collect(sweep)
    if not rows:
        print("cosmo-spmhd report: no finished runs yet")
        return 1
    path = write_report(sweep, rows)
    print(path.read_text())
    return 0
