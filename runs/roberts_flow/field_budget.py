"""A Roberts run's field growth from its snapshots: B_rms as the statistics measure it
(SPH volumes m / rho_SPH) against the field on the exact volumes, and each induction
term's share of the growth (issue 20).

The flow is incompressible and moves the particles exactly, so every particle keeps the
volume m / rho_0; the SPH density of the load the flow makes is biased (its mean rises
~30 % by t = 15 and keeps rising), and B = rho_SPH (B/rho) with it. Per snapshot:

- B_rms (SPH) = sqrt(sum V |B|^2 / sum V), V = m / rho_SPH (the statistics' definition);
- B_rms (exact volumes) = rho_0 sqrt(sum m |B/rho|^2 / sum m);
- <rho_SPH> / rho_0;
- per term X of d(B/rho)/dt (the snapshot's Induction*Terms, written with Scheme:metrics):
  S_X = sum m (B/rho) . X / sum m |B/rho|^2, the rate each term gives ln B_rms (exact
  volumes) at that moment; the exact mode's split is printed beside them.

Then the slopes of ln B_rms (both) and ln <rho_SPH> over the window from the snapshots.
Needs snapshots every few time units (Snapshots:delta_time) with the metrics on.

    python runs/roberts_flow/field_budget.py OUTPUT_DIR --eta 0.15 [--window 15 40]
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from cosmo_spmhd.io.snapshot import read_snapshot
from cosmo_spmhd.reference_solver import roberts_leading_mode

# Each term's column name and its store field (mhd/fields.py).
TERMS = {"Stretching": "ind_stretching", "Ohmic": "ind_ohmic", "Dedner": "ind_dedner",
         "ArtificialResistivity": "ind_artificial"}


def snapshot_budget(path: Path) -> dict:
    snap = read_snapshot(path)
    f = snap.fields
    t, box = snap.time, snap.box_size
    m, rho, b = f["mass"], f["rho"], f["B_over_rho"]
    B = f["B"].astype(float)
    terms = {k: f[name].astype(float) for k, name in TERMS.items()}
    rho0 = m.sum() / np.prod(box)
    V = m / rho
    energy = np.sum(m * np.sum(b * b, axis=1))
    return dict(t=t, brms_sph=math.sqrt(np.sum(V * np.sum(B * B, axis=1)) / V.sum()),
                brms_exact=rho0 * math.sqrt(energy / m.sum()), rho_mean=float(np.mean(rho) / rho0),
                shares={k: float(np.sum(m * np.sum(b * v, axis=1)) / energy) for k, v in terms.items()})


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("output", type=Path)
    p.add_argument("--eta", type=float, required=True)
    p.add_argument("--window", type=float, nargs=2, default=(15.0, 40.0))
    a = p.parse_args(argv)
    lattice, b, lam = roberts_leading_mode(a.eta)
    k2 = (np.asarray(lattice, dtype=float) ** 2).sum(axis=1)
    ohmic = -a.eta * float(np.sum(k2[:, None] * np.abs(b) ** 2) / np.sum(np.abs(b) ** 2))
    print(f"exact mode: gamma {lam.real:+.5f} = stretching {lam.real - ohmic:+.5f} + Ohmic {ohmic:+.5f}")
    rows = [snapshot_budget(s) for s in sorted(a.output.glob("snapshot_*.hdf5"))]
    print("| t | B_rms (SPH volumes) | B_rms (exact volumes) | <rho_SPH> / rho_0 | "
          + " | ".join(f"S {k}" for k in TERMS) + " |")
    print("|---|---|---|---|" + "---|" * len(TERMS))
    for r in rows:
        print(f"| {r['t']:g} | {r['brms_sph']:.5e} | {r['brms_exact']:.5e} | {r['rho_mean']:.4f} | "
              + " | ".join(f"{r['shares'][k]:+.5f}" for k in TERMS) + " |")
    t = np.array([r["t"] for r in rows])
    inside = (t >= a.window[0] - 1e-9) & (t <= a.window[1] + 1e-9)
    if inside.sum() >= 2:
        for key, name in (("brms_sph", "B_rms (SPH volumes)"), ("brms_exact", "B_rms (exact volumes)"),
                          ("rho_mean", "<rho_SPH>")):
            y = np.log([r[key] for r in rows])
            slope = np.polyfit(t[inside], y[inside], 1)[0]
            print(f"slope of ln {name} over [{a.window[0]:g}, {a.window[1]:g}] "
                  f"({int(inside.sum())} snapshots): {slope:+.5f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
