"""The slow shock of Brio-Wu on its own: does the SPMHD slow shock keep its jump conditions?

Left and right states are the finite-volume reference's plateaus C and D of the Brio-Wu
tube at t = 0.1 (cosmo_spmhd/analysis/brio_wu.py, 8000 cells), which satisfy the
Rankine-Hugoniot conditions of the slow shock between them (to the reference's accuracy,
about 1e-4), so the exact solution is that shock alone, moving at
s = [rho v_x] / [rho] = 1.427. Both states sit on one particle load and the density jump
is carried by the masses (``write_tube_ics(equal_spacing=True)``). The mirror interface at
x = 0 opens a rarefaction whose heads stay outside the measured window [0.6, 1.5] up to
t = 0.1; the smoothing lengths are capped there (SPH:h_max) so the thin tube holds it.

Measured per resolution, from snapshots every 0.02:
- the shock position (the crossing of the mid density) and its speed fitted over
  t in [0.04, 0.1], against s;
- the state just ahead of the shock (v_x, rho), against the right state;
- the budgets of mass, x- and y-momentum, total energy and the magnetic flux
  Phi_y = integral of B_y dx in the window, against the exact boundary fluxes: the error
  of each change, relative to its exact change over the run.

    python runs/mhd_tests/slow_shock.py [--n 60 120 240] [--set Section:key=value ...]

Writes results/slow_shock.md and results/slow_shock.png; runs resume (a run that reached
t = 0.1 is measured again, not repeated).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))

from cosmo_spmhd.analysis import brio_wu as bw  # noqa: E402
from cosmo_spmhd.config import load_scene  # noqa: E402
from cosmo_spmhd.io.snapshot import read_snapshot  # noqa: E402
from cosmo_spmhd.io.statistics import read_statistics  # noqa: E402
from cosmo_spmhd.kernels import Kernel  # noqa: E402
from ics.shock_tube import TubeState, write_tube_ics  # noqa: E402
from study import results_tag, run_scene, run_study  # noqa: E402

SCENE = HERE / "brio_wu.toml"
X0 = 1.0
WINDOW = (0.6, 1.5)
CROSS_CELLS = 10
SNAP_DT = 0.02
FIT_FROM = 0.04
DEFAULT_N = [60, 120, 240]
BUDGETS = ("mass", "x-momentum", "y-momentum", "energy", "flux Phi_y")


def _mean_state(p, lo: float, hi: float) -> dict:
    sel = (p.x >= lo) & (p.x < hi)
    return {"rho": float(p.rho[sel].mean()), "P": float(p.P[sel].mean()),
            "v": tuple(float(c) for c in p.v[sel].mean(axis=0)),
            "B": tuple(float(c) for c in p.B[sel].mean(axis=0))}


def shock_states(reference_cells: int = 8000) -> tuple[dict, dict, float]:
    """Plateaus C (behind the slow shock, left) and D (ahead of it, right) of the
    reference, and the shock speed from the mass flux."""
    p = bw.reference(reference_cells, x0=X0)
    windows = {pl.name: pl.window for pl in bw.PLATEAUS}
    C = _mean_state(p, X0 + windows["C"][0], X0 + windows["C"][1])
    D = _mean_state(p, X0 + windows["D"][0], X0 + windows["D"][1])
    s = (C["rho"] * C["v"][0] - D["rho"] * D["v"][0]) / (C["rho"] - D["rho"])
    return C, D, s


def fluxes(st: dict, gamma: float) -> dict:
    """Flux of each budget quantity through a surface at rest (mu0 = 1)."""
    rho, P = st["rho"], st["P"]
    v, B = np.array(st["v"]), np.array(st["B"])
    B2, v2 = B @ B, v @ v
    E = P / (gamma - 1.0) + 0.5 * rho * v2 + 0.5 * B2
    PT = P + 0.5 * B2
    return {"mass": rho * v[0],
            "x-momentum": rho * v[0] ** 2 + PT - B[0] ** 2,
            "y-momentum": rho * v[0] * v[1] - B[0] * B[1],
            "energy": (E + PT) * v[0] - B[0] * (v @ B),
            "flux Phi_y": v[0] * B[1] - B[0] * v[1]}


def budgets(snap) -> dict:
    """The budget quantities per unit cross-section over the particles in WINDOW."""
    F = snap.fields
    area = snap.box_size[1] * snap.box_size[2]
    x = F["pos"][:, 0]
    sel = (x > WINDOW[0]) & (x < WINDOW[1])
    m, v, B = F["mass"][sel], F["vel"][sel], F["B"][sel]
    e = F["u"][sel] + 0.5 * (v ** 2).sum(axis=1) + 0.5 * (B ** 2).sum(axis=1) / F["rho"][sel]
    return {"mass": m.sum() / area, "x-momentum": (m * v[:, 0]).sum() / area,
            "y-momentum": (m * v[:, 1]).sum() / area, "energy": (m * e).sum() / area,
            "flux Phi_y": (m * F["B_over_rho"][sel, 1]).sum() / area}


def shock_position(snap, level: float) -> float:
    """Last downward crossing of ``level`` by the running median (31 particles) of the
    x-sorted density, right of the interface."""
    F = snap.fields
    x = F["pos"][:, 0]
    sel = (x > X0 - 0.1) & (x < WINDOW[1])
    order = np.argsort(x[sel])
    xs, r = x[sel][order], F["rho"][sel][order]
    k = 15
    med = np.array([np.median(r[max(0, i - k):i + k + 1]) for i in range(len(r))])
    i = np.nonzero((med[:-1] > level) & (med[1:] <= level))[0]
    return float(xs[i[-1]]) if len(i) else float("nan")


def _state_ahead(snap, x_s: float, width: float) -> tuple[float, float]:
    F = snap.fields
    x = F["pos"][:, 0]
    sel = (x > x_s + 0.25 * width) & (x < x_s + 1.25 * width)
    return float(F["vel"][sel, 0].mean()), float(F["rho"][sel].mean())


def stretching_ratio(snap, x_s: float, half_width: float = 0.03, edge: float = 0.004) -> float:
    """sum_a m_a d(B_y/rho)_a/dt over the particles within ``half_width`` of the shock,
    over B_x times the jump of v_y between the two ends of that slab (mean v_y within
    ``edge`` of each end): 1 where the Lagrangian flux change telescopes exactly."""
    F = snap.fields
    x = F["pos"][:, 0]
    lo, hi = x_s - half_width, x_s + half_width
    sel = (x > lo) & (x < hi)
    rate = float((F["mass"][sel] * F["dB_over_rho_dt"][sel, 1]).sum())
    end = lambda c: float(F["vel"][np.abs(x - c) < edge, 1].mean())  # noqa: E731
    area = snap.box_size[1] * snap.box_size[2]
    return rate / area / (bw.B_X * (end(hi) - end(lo)))


def run_slow_shock(n: int, out: Path, *, load: str = "glass", overrides=(), log=print) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    C, D, s = shock_states()
    base = load_scene(SCENE, overrides=list(overrides))
    sph = base["SPH"]
    gamma = base["EoS"].adiabatic_index
    k = Kernel.from_name(sph.kernel)
    # The support with its skin must stay below half the cross-section.
    W = CROSS_CELLS / n
    h_max = 0.49 * W / (k.gamma * (1.0 + sph.neighbour_skin))
    ov = [f"Snapshots:delta_time={SNAP_DT}", f"SPH:h_max={h_max:.6g}"] + list(overrides)
    tag = "_".join([load, str(n)] + ["".join(c if c.isalnum() else "-" for c in o)
                                     for o in overrides])
    run_dir = out / f"run_{tag}"
    t_end = base["TimeIntegration"].time_end
    snaps = sorted(run_dir.glob("snapshot_*.hdf5"))
    done = bool(snaps) and abs(float(read_snapshot(snaps[-1]).header["Time"]) - t_end) < 1e-9
    if not done:
        ics = out / f"slow_shock_ics_{load}_{n}.hdf5"
        write_tube_ics(ics, n, TubeState(C["rho"], C["P"], C["v"], C["B"]),
                       TubeState(D["rho"], D["P"], D["v"], D["B"]), gamma,
                       particle_load=load, cross_cells=CROSS_CELLS, kernel=sph.kernel,
                       eta=sph.resolution_eta, equal_spacing=True)
        run_scene(SCENE, ics, run_dir, ov, log)
        snaps = sorted(run_dir.glob("snapshot_*.hdf5"))
    # The run's own wall clock (also for a run measured again).
    wall = float(np.asarray(read_statistics(run_dir / base["Statistics"].filename)["wall"])[-1])
    level = 0.5 * (C["rho"] + D["rho"])
    f_in, f_out = fluxes(C, gamma), fluxes(D, gamma)
    rate = {q: f_in[q] - f_out[q] for q in BUDGETS}
    first = read_snapshot(snaps[0])
    q0 = budgets(first)
    track = []
    for path in snaps:
        snap = read_snapshot(path)
        track.append((snap.time, shock_position(snap, level)))
    last = read_snapshot(snaps[-1])
    t_last = last.time - first.time
    q1 = budgets(last)
    err = {q: ((q1[q] - q0[q]) - rate[q] * t_last) / abs(rate[q] * t_last) for q in BUDGETS}
    t, xs = np.array(track).T
    fit = t >= FIT_FROM - 1e-9
    speed = float(np.polyfit(t[fit], xs[fit], 1)[0])
    v_ahead, rho_ahead = _state_ahead(last, xs[-1], 0.05)
    ratio = stretching_ratio(last, xs[-1])
    return {"n": n, "particles": int(last.n), "speed": speed, "s": s,
            "offset": float(xs[-1] - X0 - s * last.time),
            "v_ahead": v_ahead, "rho_ahead": rho_ahead, "D": D, "C": C, "err": err,
            "stretch_ratio": ratio,
            "track": track, "wall": wall, "snap": snaps[-1]}


def write_report(results, md: Path, png: Path, load: str, overrides) -> None:
    r0 = results[0]
    C, D, s = r0["C"], r0["D"], r0["s"]
    lines = ["# The Brio-Wu slow shock alone: speed, upstream state and conservation", "",
             f"Left state: plateau C of the reference (rho {C['rho']:.4f}, v_x {C['v'][0]:+.4f}, "
             f"v_y {C['v'][1]:+.4f}, P {C['P']:.4f}, B_y {C['B'][1]:+.4f}); right: plateau D (rho "
             f"{D['rho']:.4f}, v_x {D['v'][0]:+.4f}, v_y {D['v'][1]:+.4f}, P {D['P']:.4f}, B_y "
             f"{D['B'][1]:+.4f}); B_x = {bw.B_X}, gamma = {bw.GAMMA}. Exact: this slow shock alone, "
             f"speed s = {s:.4f}. Load: {load}, equal spacing on both sides; overrides: "
             f"{', '.join(overrides) or 'none'}. Reproduce: `python runs/mhd_tests/slow_shock.py --n "
             + " ".join(str(r["n"]) for r in results) + "`.", "",
             "| n | particles | wall [s] | shock speed | (speed - s)/s | offset at t = 0.1 | v_x ahead "
             "| rho ahead | " + " | ".join(f"{q} error" for q in BUDGETS) + " | stretching over the "
             "shock / B_x [v_y] |",
             "|---|---|---|---|---|---|---|---|" + "---|" * len(BUDGETS) + "---|"]
    for r in results:
        lines.append(f"| {r['n']} | {r['particles']} | {r['wall']:.0f} | {r['speed']:.4f} | "
                     f"{(r['speed'] - s) / s:+.3f} | {r['offset']:+.4f} | {r['v_ahead']:+.3f} | "
                     f"{r['rho_ahead']:.4f} | " + " | ".join(f"{r['err'][q]:+.3f}" for q in BUDGETS)
                     + f" | {r['stretch_ratio']:.3f} |")
    lines += ["", f"Shock speed fitted over t in [{FIT_FROM}, 0.1]; the state ahead is the mean "
              "over 0.0125-0.0625 in x right of the shock (right state: v_x "
              f"{D['v'][0]:+.4f}, rho {D['rho']:.4f}). Budget errors: the change over the run in "
              f"the window {WINDOW} minus its exact value (boundary fluxes times the time), over "
              "the exact change. Last column: sum_a m_a d(B_y/rho)_a/dt over the particles within "
              "0.03 of the shock at t = 0.1, over B_x times the jump of v_y across that slab (1 "
              "if the stretching term's flux change telescoped).", ""]
    md.write_text("\n".join(lines) + "\n")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for r in results:
        F = read_snapshot(r["snap"]).fields
        x = F["pos"][:, 0]
        order = np.argsort(x)
        edges = np.linspace(X0 - 0.1, WINDOW[1], 200)
        idx = np.digitize(x[order], edges)
        for ax, name, col in ((axes[0], "v_x", F["vel"][order, 0]), (axes[1], "B_y", F["B"][order, 1])):
            means = [col[idx == i].mean() if np.any(idx == i) else np.nan for i in range(1, len(edges))]
            ax.plot(0.5 * (edges[1:] + edges[:-1]), means, label=f"n = {r['n']}")
        t, xs = np.array(r["track"]).T
        axes[2].plot(t, xs - X0 - s * t, "o-", label=f"n = {r['n']}")
    t_end = results[0]["track"][-1][0]
    xs_exact = X0 + s * t_end
    for ax, key, i in ((axes[0], "v", 0), (axes[1], "B", 1)):
        ax.plot([X0 - 0.1, xs_exact, xs_exact, WINDOW[1]],
                [C[key][i], C[key][i], D[key][i], D[key][i]], "k--", lw=1, label="exact")
        ax.set_xlabel("x")
        ax.set_xlim(X0 - 0.1, X0 + 0.45)
    axes[0].set_ylabel("v_x")
    axes[1].set_ylabel("B_y")
    axes[2].set_xlabel("t")
    axes[2].set_ylabel("shock position - exact")
    for ax in axes:
        ax.legend(fontsize=8)
    fig.suptitle(f"Isolated Brio-Wu slow shock at t = {t_end:.2f}: SPH (x-binned means) and exact")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    results, res, load, overrides = run_study(
        "slow_shock", DEFAULT_N, run_slow_shock,
        lambda r: (f"speed {r['speed']:.4f} (exact {r['s']:.4f}), v_x ahead {r['v_ahead']:+.3f}, "
                   + ", ".join(f"{q} {r['err'][q]:+.3f}" for q in BUDGETS)), argv=argv)
    tag = results_tag(overrides)
    write_report(results, res / f"slow_shock{tag}.md", res / f"slow_shock{tag}.png", load, overrides)
    print(f"wrote {res / f'slow_shock{tag}.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
