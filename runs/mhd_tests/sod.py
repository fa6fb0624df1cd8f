"""Sod shock tube: L1 density error against the exact Riemann solution, convergence order,
total-energy conservation.

    python runs/mhd_tests/sod.py [--n 24 48 96] [--load glass] [--set S:k=v ...]

rho = 1, P = 1 | rho = 0.125, P = 0.1 (gamma = 5/3), at rest, in the thin periodic tube of
ics/shock_tube.py (x in [0, 2), interfaces at x = 1 and its mirror x = 0; cross-section
12 left-state spacings). Runs sod.toml to t = 0.2 at each resolution (n = left-state
spacings per unit length; the L1 error is measured over 0.5 <= x < 1.5, which the mirror
interface's waves do not reach by t = 0.2). Writes results/sod.md and results/sod.png;
run data go to output/sod/.

Three L1 norms of the density, each against the exact solution:
- per particle (mass-weighted mean of |rho_a - rho(x_a)|): it holds the transverse
  scatter of the glass (0.3 % rms), which does not fall with resolution at a fixed
  neighbour number, so it flattens at high n;
- of the profile: (1 / L) int |<rho> - <rho_exact>| dx over PROFILE_BINS equal x-bins
  (cross-section means against exact bin averages), the norm a 1-D grid code reports; the
  acceptance figure;
- of the profile in the smooth regions only (SMOOTH: the rarefaction fan and both star
  plateaus, each at least 0.025 from the head, tail, contact and shock), where a
  first-order-consistent scheme converges at order ~1; at the contact and the shock the
  L1 norm of any captured discontinuity falls at most like the smoothing length.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))

from cosmo_spmhd.analysis.riemann import State, riemann_solution  # noqa: E402
from cosmo_spmhd.analysis.shock_tube import (binned_profile, convergence_order, l1_error,  # noqa: E402
                                             l1_error_volume, profile_l1)
from cosmo_spmhd.config import load_scene  # noqa: E402
from study import results_tag, run_scene, run_study, tube_cross_cells  # noqa: E402
from ics.shock_tube import TubeState, write_tube_ics  # noqa: E402

SCENE = HERE / "sod.toml"
LEFT = TubeState(rho=1.0, P=1.0)
RIGHT = TubeState(rho=0.125, P=0.1)
WINDOW = (0.5, 1.5)
X0 = 1.0
PROFILE_BINS = 100
# Exact waves at t = 0.2: rarefaction head 0.742, tail 0.966, contact 1.168, shock 1.369.
SMOOTH = ((0.78, 0.94), (0.99, 1.14), (1.2, 1.34))


def run_sod(n: int, out: Path, *, load: str = "glass", overrides=(), log=print) -> dict:
    """One Sod run at resolution n; returns the measured figures and the final state."""
    out.mkdir(parents=True, exist_ok=True)
    scene = load_scene(SCENE, overrides=list(overrides))
    gamma = scene["EoS"].adiabatic_index
    ics = out / f"sod_ics_{load}_{n}.hdf5"
    sph = scene["SPH"]
    write_tube_ics(ics, n, LEFT, RIGHT, gamma, particle_load=load, cross_cells=tube_cross_cells(scene),
                   kernel=sph.kernel, eta=sph.resolution_eta)
    sim, wall, stats = run_scene(SCENE, ics, out / f"run_{load}_{n}", overrides, log)
    s, T = sim.store, sim.state.time
    L, R = State(LEFT.rho, 0.0, LEFT.P), State(RIGHT.rho, 0.0, RIGHT.P)

    def exact_rho(x):
        return riemann_solution(L, R, gamma, (x - X0) / T)[0]

    x = s.pos[:, 0].copy()
    E = np.asarray(stats["E_tot"])
    return {"n": n, "N": s.n, "t": T, "steps": sim.state.step, "wall": wall,
            "L1_rho": l1_error(x, s.rho, exact_rho, WINDOW),
            "L1_rho_vol": l1_error_volume(x, s.rho, s.mass / s.rho, exact_rho, WINDOW),
            "L1_profile": profile_l1(x, s.rho, exact_rho, WINDOW, PROFILE_BINS),
            "L1_smooth": profile_l1(x, s.rho, exact_rho, WINDOW, PROFILE_BINS, regions=SMOOTH),
            "dE_rel": float(np.max(np.abs(E - E[0])) / E[0]),
            "x": x, "rho": s.rho.copy(), "vx": s.vel[:, 0].copy(), "P": s.P.copy(), "gamma": gamma}


def orders(results: list[dict], key: str) -> tuple[float, list[float]]:
    """Least-squares order over all resolutions and the order between successive ones."""
    n = np.array([r["n"] for r in results], dtype=float)
    err = np.array([r[key] for r in results])
    if len(results) < 2:
        return float("nan"), []
    steps = [convergence_order(n[i:i + 2], err[i:i + 2]) for i in range(len(n) - 1)]
    return convergence_order(n, err), steps


def write_report(results: list[dict], path_md: Path, path_png: Path, load: str) -> float:
    lines = ["# Sod shock tube (gamma = 5/3) against the exact Riemann solution", "",
             f"Load: {load} (particle masses calibrated to the glass's SPH density); "
             f"t = {results[0]['t']:.3g}; window {WINDOW}. Reproduce: `python runs/mhd_tests/sod.py`.",
             "", "L1 norms of the density (definitions in the docstring of runs/mhd_tests/sod.py): "
             "per particle; of the x-profile over "
             f"{PROFILE_BINS} bins (the acceptance figure); of the profile in the smooth regions "
             f"{SMOOTH} only.", "",
             "| n (per unit length) | particles | steps | wall [s] | L1 per particle | L1 profile "
             "| L1 profile, smooth regions | max abs dE/E |", "|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['n']} | {r['N']} | {r['steps']} | {r['wall']:.0f} | {r['L1_rho']:.4g} "
                     f"| {r['L1_profile']:.4g} | {r['L1_smooth']:.4g} | {r['dE_rel']:.2e} |")
    lines += ["", "| norm | order (least squares, all n) | order between successive n |", "|---|---|---|"]
    for key, label in (("L1_rho", "per particle"), ("L1_profile", "profile"),
                       ("L1_smooth", "profile, smooth regions")):
        o, steps = orders(results, key)
        lines.append(f"| {label} | **{o:.2f}** | {', '.join(f'{x:.2f}' for x in steps)} |")
    order = orders(results, "L1_profile")[0]
    lines.append("")
    path_md.write_text("\n".join(lines))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    best = results[-1]
    g, T = best["gamma"], best["t"]
    xs = np.linspace(*WINDOW, 800)
    ex = riemann_solution(State(LEFT.rho, 0, LEFT.P), State(RIGHT.rho, 0, RIGHT.P), g, (xs - X0) / T)
    edges = np.linspace(*WINDOW, 161)
    xc = 0.5 * (edges[1:] + edges[:-1])
    for ax, key, k, label in zip(axes, ("rho", "vx", "P"), (0, 1, 2), ("density", "v_x", "pressure")):
        for r in results:
            ax.plot(xc, binned_profile(r["x"], r[key], edges), lw=1, label=f"n = {r['n']}")
        ax.plot(xs, ex[k], "k--", lw=1, label="exact")
        ax.set_xlabel("x")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Sod, t = {T:.2f}: SPH (x-binned means) and exact solution; profile L1 order {order:.2f}")
    fig.tight_layout()
    fig.savefig(path_png, dpi=110)
    return order


def main() -> int:
    results, res, load, overrides = run_study(
        "sod", [24, 48, 96], run_sod,
        lambda r: (f"L1(rho) per particle {r['L1_rho']:.4g}, profile {r['L1_profile']:.4g}, smooth "
                   f"{r['L1_smooth']:.4g}, dE/E = {r['dE_rel']:.2e}, wall {r['wall']:.0f} s"))
    tag = results_tag(overrides)
    order = write_report(results, res / f"sod{tag}.md", res / f"sod{tag}.png", load)
    print(f"profile L1 order {order:.2f}; wrote {res / 'sod.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
