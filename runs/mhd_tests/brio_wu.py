"""Brio-Wu MHD shock tube: positions of the five waves, plateau values and post-shock
oscillations against a high-resolution 1-D finite-volume reference; mean div B error.

    python runs/mhd_tests/brio_wu.py [--n 60 120 240] [--set S:k=v ...] [--reuse]
                                     [--field-width F]

States of cosmo_spmhd/analysis/brio_wu.py (gamma = 2, mu0 = 1, B_x = 0.75) in the thin
periodic tube of ics/shock_tube.py (interface at x = 1, its mirror at x = 0, which sends
no wave into 0.5 <= x < 1.5 by t = 0.1), n left-state spacings per unit length. The SPH
profile is the mean over x-bins one right-state spacing wide. A wave's error is its
offset from the reference position in units of the mean smoothing length of the
particles at the reference position. Writes results/brio_wu.md and results/brio_wu.png;
run data go to output/brio_wu/.

The B_y reversal starts as a tanh profile of width F left-state smoothing lengths
(``--field-width``, default 1; 0 for the sharp jump, reported as brio_wu_field_width0.md):
a reversal one particle wide is a current sheet whose dissipation in the first steps
heats the light gas right of the interface, 45 % above the entropy the slow shock gives
it, and that hot gas pushes the slow shock ahead (README, "Measured"). Density and
pressure start with their jumps; the reference is the sharp Riemann problem.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))

from cosmo_spmhd.analysis import brio_wu as bw  # noqa: E402
from cosmo_spmhd.analysis.shock_tube import binned_profile  # noqa: E402
from cosmo_spmhd.config import load_scene  # noqa: E402
from ics.shock_tube import TubeState, write_tube_ics  # noqa: E402
from cosmo_spmhd.io.snapshot import read_snapshot  # noqa: E402
from cosmo_spmhd.io.statistics import read_statistics  # noqa: E402
from study import results_tag, run_scene, run_study, tube_cross_cells  # noqa: E402

SCENE = HERE / "brio_wu.toml"
X0 = 1.0
LEFT = TubeState(rho=bw.LEFT.rho, P=bw.LEFT.P, B=(bw.B_X, *bw.LEFT.B_t))
RIGHT = TubeState(rho=bw.RIGHT.rho, P=bw.RIGHT.P, B=(bw.B_X, *bw.RIGHT.B_t))
WINDOW = (0.5, 1.5)
_REFERENCE = {}


def reference(n_cells: int):
    """The finite-volume reference, its plateaus and wave positions (computed once)."""
    if n_cells not in _REFERENCE:
        p = bw.reference(n_cells, x0=X0)
        f = bw.profile_fields(p)
        plat = bw.plateau_values(p.x, f, X0)
        levels = bw.wave_levels(plat)
        _REFERENCE[n_cells] = (p, plat, levels, bw.wave_positions(p.x, f, X0, levels))
    return _REFERENCE[n_cells]


FIELD_WIDTH = 1.0
DEFAULT_N = [60, 120, 240]


def run_brio_wu(n: int, out: Path, *, load: str = "glass", overrides=(), log=print,
                reference_cells: int = 8000, reuse: bool = False,
                field_width: float = FIELD_WIDTH, balance_pressure: bool = False) -> dict:
    """One run at resolution n, measured from its final snapshot and statistics. With
    ``reuse`` an existing run directory that reached the end time is measured again
    without re-running (the IC file and the snapshot are those of the same n, load and
    overrides, which name the directory)."""
    out.mkdir(parents=True, exist_ok=True)
    scene = load_scene(SCENE, overrides=list(overrides))
    if scene["EoS"].adiabatic_index != bw.GAMMA or scene["PhysicalConstants"].vacuum_permeability != 1.0:
        raise ValueError("the Brio-Wu reference is for EoS:adiabatic_index = 2 and "
                         "PhysicalConstants:vacuum_permeability = 1")
    tag = "_".join([load, str(n)] + ([] if field_width == 0.0 else [f"fw{field_width:g}"])
                   + (["pb"] if balance_pressure else [])
                   + ["".join(c if c.isalnum() else "-" for c in o) for o in overrides])
    run_dir = out / f"run_{tag}"
    t_end = scene["TimeIntegration"].time_end
    snaps = sorted(run_dir.glob("snapshot_*.hdf5"))
    done = bool(snaps) and abs(float(read_snapshot(snaps[-1]).header["Time"]) - t_end) < 1e-9
    if not (reuse and done):
        ics = out / f"brio_wu_ics_{tag}.hdf5"
        sph = scene["SPH"]
        # The left state has n spacings per unit length, so its smoothing length is eta / n.
        write_tube_ics(ics, n, LEFT, RIGHT, bw.GAMMA, particle_load=load,
                       cross_cells=tube_cross_cells(scene), kernel=sph.kernel, eta=sph.resolution_eta,
                       field_width=field_width * sph.resolution_eta / n,
                       balance_pressure=balance_pressure)
        run_scene(SCENE, ics, run_dir, overrides, log)
        snaps = sorted(run_dir.glob("snapshot_*.hdf5"))
    return measure(read_snapshot(snaps[-1]), read_statistics(run_dir / scene["Statistics"].filename),
                   n, reference_cells)


def measure(snap, stats, n: int, reference_cells: int) -> dict:
    """The wave positions, plateaus, post-shock oscillations, R0 and energy of a snapshot."""
    f = snap.fields
    ref, ref_plat, levels, ref_pos = reference(reference_cells)
    # Bins one right-state spacing wide average the glass over the cross-section.
    dx = 2.0 * (float(np.median(f["mass"])) / bw.LEFT.rho) ** (1.0 / 3.0)
    edges = np.arange(WINDOW[0], WINDOW[1] + 0.5 * dx, dx)
    xc = 0.5 * (edges[1:] + edges[:-1])
    fields = {"rho": f["rho"], "vx": f["vel"][:, 0], "vy": f["vel"][:, 1], "By": f["B"][:, 1]}
    x = f["pos"][:, 0]
    binned = {k: binned_profile(x, v, edges) for k, v in fields.items()}
    h_at = {w: float(np.mean(f["h"][np.abs(x - X0 - p) < dx])) for w, p in ref_pos.items()}
    pos = bw.wave_positions(xc, binned, X0, levels)
    plat = bw.plateau_values(x, fields, X0, shrink=0.0)
    # Behind each shock: its downstream plateau less two smoothing lengths at either end.
    osc = bw.post_shock_oscillation(xc, binned, X0, ref_plat,
                                    {sh: 2.0 * h_at[sh] for sh, _ in bw.SHOCKS})
    E = np.asarray(stats["E_tot"])
    R0 = np.asarray(stats["R0_mean"])
    return {"n": n, "N": len(x), "t": float(snap.header["Time"]), "steps": int(snap.header["Step"]),
            "wall": float(np.asarray(stats["wall"])[-1]),
            "pos": pos, "ref_pos": ref_pos, "h_at": h_at,
            "err_h": {w: abs(pos[w] - ref_pos[w]) / h_at[w] for w in pos},
            "plateaus": plat, "ref_plateaus": ref_plat, "oscillation": osc,
            "R0_mean_final": float(R0[-1]), "R0_mean_max": float(R0.max()),
            "dE_rel": float(np.max(np.abs(E - E[0])) / E[0]),
            "xc": xc, "binned": binned, "ref": ref}


def write_report(results: list[dict], path_md: Path, path_png: Path, load: str,
                 overrides=(), field_width: float = FIELD_WIDTH, balanced: bool = False) -> None:
    r0 = results[0]
    names = [w.name for w in bw.WAVES]
    lines = ["# Brio-Wu MHD shock tube (gamma = 2, B_x = 0.75) against a finite-volume reference", "",
             f"Load: {load}; t = {r0['t']:.3g}; overrides: {list(overrides) or 'none'}; initial B_y "
             + (f"reversal a tanh of width {field_width:g} left-state smoothing lengths"
                if field_width else "jump sharp")
             + (", P + B^2/2 continuous through it" if balanced else "") + ". Reference: "
             "MUSCL-HLL on 8000 cells (cosmo_spmhd/analysis/mhd_fv.py; converged to 1e-3 in the "
             "wave positions between 2000 and 16000 cells). Reproduce: "
             "`python runs/mhd_tests/brio_wu.py"
             + ("" if [r["n"] for r in results] == DEFAULT_N else
                " --n " + " ".join(str(r["n"]) for r in results))
             + ("" if field_width == FIELD_WIDTH else
                                                   f" --field-width {field_width:g}")
             + (" --balance-pressure" if balanced else "")
             + "".join(f" --set {o}" for o in overrides) + "`.", "",
             "Wave positions (offset from the interface; error in local smoothing lengths h):", "",
             "| n | particles | steps | wall [s] | " + " | ".join(names) + " | max err [h] |",
             "|---|---|---|---|" + "---|" * (len(names) + 1)]
    lines.append("| reference | | | | " + " | ".join(f"{r0['ref_pos'][w]:+.4f}" for w in names) + " | |")
    for r in results:
        cells = [f"{r['pos'][w]:+.4f} ({r['err_h'][w]:.2f} h)" for w in names]
        lines.append(f"| {r['n']} | {r['N']} | {r['steps']} | {r['wall']:.0f} | " + " | ".join(cells)
                     + f" | {max(r['err_h'].values()):.2f} |")
    lines += ["", "Plateau means (particles in the reference plateau windows), highest resolution "
              "against the reference:", "", "| plateau | window | " + " | ".join(
                  f"{v} SPH | {v} ref" for v in bw.VARIABLES) + " |",
              "|---|---|" + "---|---|" * len(bw.VARIABLES)]
    best = results[-1]
    for p in bw.PLATEAUS:
        vals = " | ".join(f"{best['plateaus'][p.name][v]:.4f} | {best['ref_plateaus'][p.name][v]:.4f}"
                          for v in bw.VARIABLES)
        lines.append(f"| {p.name} | {p.window[0]:+.3f}..{p.window[1]:+.3f} | {vals} |")
    lines += ["", "Behind each shock (its downstream plateau, 2 h from either end): the post-shock oscillation, max abs(profile - its mean there), and "
              "the deviation from the reference plateau, max abs(profile - reference), both over "
              "the jump (largest over rho, v_x, v_y, B_y with a jump above a tenth of the largest; nan where "
              "fewer than three profile points remain); "
              "and the divergence error and energy:", "",
              "| n | " + " | ".join(f"{sh}: oscillation / jump | {sh}: deviation / jump"
                                    for sh, _ in bw.SHOCKS)
              + " | mean R0 at t_end | max over t of mean R0 | max abs dE/E |",
              "|---|" + "---|---|" * len(bw.SHOCKS) + "---|---|---|"]
    for r in results:
        osc = r["oscillation"]
        lines.append(f"| {r['n']} | " + " | ".join(f"{osc[sh]['ripple']:.3f} | {osc[sh]['deviation']:.3f}"
                                                   for sh, _ in bw.SHOCKS)
                     + f" | {r['R0_mean_final']:.3g} | {r['R0_mean_max']:.3g} | {r['dE_rel']:.2e} |")
    path_md.write_text("\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5))
    ref = best["ref"]
    rf = bw.profile_fields(ref)
    for ax, key in zip(axes.ravel(), bw.VARIABLES):
        for r in results:
            ax.plot(r["xc"], r["binned"][key], lw=1, label=f"SPH n = {r['n']}")
        ax.plot(ref.x, rf[key], "k--", lw=0.8, label="finite volume")
        for w in bw.WAVES:
            ax.axvline(X0 + best["ref_pos"][w.name], color="0.8", lw=0.5, zorder=0)
        ax.set_xlim(*WINDOW)
        ax.set_xlabel("x")
        ax.set_ylabel(key)
    axes[0, 0].legend(fontsize=8)
    start = (f"B_y reversal a tanh {field_width:g} h wide" if field_width else "sharp start")
    fig.suptitle(f"Brio-Wu, t = {best['t']:.2f}, {start}: SPH (x-binned means) and reference")
    fig.tight_layout()
    fig.savefig(path_png, dpi=110)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # --reuse: measure runs that already reached the end time instead of repeating them.
    reuse = "--reuse" in argv
    argv = [a for a in argv if a != "--reuse"]
    field_width = FIELD_WIDTH
    if "--field-width" in argv:
        i = argv.index("--field-width")
        field_width = float(argv[i + 1])
        if field_width < 0.0:
            raise SystemExit(f"--field-width {argv[i + 1]}: must be >= 0 (smoothing lengths)")
        del argv[i:i + 2]
    # --balance-pressure: P + B^2/2 continuous through the smoothed reversal (no start-up well).
    balance = "--balance-pressure" in argv
    argv = [a for a in argv if a != "--balance-pressure"]
    results, res, load, overrides = run_study(
        "brio_wu", DEFAULT_N,
        lambda *a, **k: run_brio_wu(*a, reuse=reuse, field_width=field_width,
                                     balance_pressure=balance, **k),
        lambda r: (f"max wave error {max(r['err_h'].values()):.2f} h, oscillation "
                   f"{max(o['ripple'] for o in r['oscillation'].values()):.3f}, R0 {r['R0_mean_final']:.3g}, "
                   f"dE/E {r['dE_rel']:.2e}, wall {r['wall']:.0f} s"), argv=argv)
    tag = results_tag(overrides)
    if field_width != FIELD_WIDTH:
        tag += f"_field_width{field_width:g}"
    if balance:
        tag += "_balanced"
    write_report(results, res / f"brio_wu{tag}.md", res / f"brio_wu{tag}.png", load, overrides,
                 field_width, balance)
    print(f"wrote {res / f'brio_wu{tag}.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
