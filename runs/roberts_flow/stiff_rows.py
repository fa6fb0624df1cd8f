"""The stiffest rows of the Taylor Ohmic operator on the load Roberts flow I makes, and what
the response floor of consistent_ohmic.py (RESPONSE_FLOOR) does to the RKL2 stage bound.

The glass at each N is drifted by the flow alone in the runs' own steps (drift_midpoint,
dt = 0.05: to rounding the positions of a roberts_beltrami.toml run at time t, which do not
depend on the field; ohmic_operator_check._advected), frozen, and the operator's coefficients are built as the engine builds them
(eta = 0.15). Per load and floor:

- response / m2 per row: the |x|^2 / 2 response left once the gradient term is removed,
  over the Brookshaw form's; 1 on a glass, small for a particle whose neighbourhood is
  lopsided (the edge of a clump). It is read as twice the |x|^2 / 2 weight of the operator
  built with a floor of 2, under which every row is floored (the weight of a floored row is
  response / (floor m2); a row whose response is not positive keeps the Brookshaw weights
  and counts as 0);
- the rows below the floor, the largest Gershgorin row sum and the second largest;
- the Collatz-Wielandt bound of the fourth-order form (super_step.collatz_wielandt_bound),
  which sets the RKL2 stage count, s ~ sqrt(dt lambda).

    python runs/roberts_flow/stiff_rows.py --n 32 64 --t 9.1 27.5
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.mhd.consistent_ohmic import (RESPONSE_FLOOR, laplacian_coefficients,
                                              quartic_moments)
from cosmo_spmhd.mhd.super_step import collatz_wielandt_bound, gershgorin_rows
from ohmic_operator_check import _advected  # the glass drifted by the flow alone, frozen

HERE = Path(__file__).parent
ETA = 0.15
# The runs' step (their statistics cadence), so the positions are a run's to rounding.
STEP = 0.05
FLOORS = (0.0, 0.1, RESPONSE_FLOOR, 0.5)


def _coefficients(sim: Simulation, floor: float):
    """(kappa, coef, fallback) of the operator with this floor, as the engine builds them."""
    s, p, k = sim.store, sim.pairs, sim.kernel
    n = p.offsets.shape[0] - 1
    kappa, coef = np.empty(p.nbr.shape[0]), np.empty(p.nbr.shape[0])
    fallback = np.empty(n, dtype=np.int8)
    laplacian_coefficients(k.kid, k.gamma, s.pos, s.mass, s.h, s.rho,
                           np.asarray(sim.box, dtype=float), p.offsets, p.nbr,
                           -ETA / s.rho[:n], kappa, coef, fallback, floor)
    return kappa, coef, fallback


def response_ratio(sim: Simulation) -> np.ndarray:
    """response / m2 per row: twice the |x|^2 / 2 weight under a floor of 2, which floors
    every row; 0 where the row kept the Brookshaw weights (no positive response)."""
    s, p = sim.store, sim.pairs
    n = p.offsets.shape[0] - 1
    kappa, _, fallback = _coefficients(sim, 2.0)
    box = np.asarray(sim.box, dtype=float)
    a = np.repeat(np.arange(n), np.diff(p.offsets))
    dx = s.pos[p.nbr] - s.pos[a]
    dx -= box * np.rint(dx / box)
    weight = np.bincount(a, kappa * 0.5 * (dx * dx).sum(1), n) / 3.0
    return np.where(fallback == 1, 0.0, 2.0 * weight)


def operator_rows(sim: Simulation, floor: float) -> dict:
    """The largest Gershgorin rows and the fourth-order form's Collatz-Wielandt bound."""
    s, p = sim.store, sim.pairs
    off, nbr = p.offsets, p.nbr
    n = off.shape[0] - 1
    box = np.asarray(sim.box, dtype=float)
    kappa, coef, _ = _coefficients(sim, floor)
    quartic = np.empty(n)
    quartic_moments(s.pos, box, off, nbr, kappa, quartic)
    G = np.empty(n)
    gershgorin_rows(off, nbr, coef, s.rho, G)
    cw = collatz_wielandt_bound(off, nbr, coef, s.rho, lambda x: x, lambda x: x, quartic, ETA)
    return dict(G=np.sort(G), cw=cw)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, nargs="+", default=[32])
    p.add_argument("--t", type=float, nargs="+", default=[27.5])
    a = p.parse_args(argv)
    lines = ["# The Taylor Ohmic operator's stiffest rows on the Roberts-advected glass "
             f"(eta = {ETA})", "",
             "Command: `python runs/roberts_flow/stiff_rows.py --n "
             + " ".join(map(str, a.n)) + " --t " + " ".join(f"{t:g}" for t in a.t) + "`.", "",
             "| N | t | response / m2: min, 0.01 %, 1 %, median | floor | rows below | "
             "largest G | second G | Collatz-Wielandt bound (fourth order) |",
             "|---|---|---|---|---|---|---|---|"]
    for n in a.n:
        for t in a.t:
            with tempfile.TemporaryDirectory() as d:
                sim = _advected(n, t, [], ETA, d, dt=STEP)
                ratio = response_ratio(sim)
                q = np.percentile(ratio, [0.0, 0.01, 1.0, 50.0])
                for floor in FLOORS:
                    r = operator_rows(sim, floor)
                    lines.append(f"| {n}^3 | {t:g} | {q[0]:.3f}, {q[1]:.3f}, {q[2]:.3f}, "
                                 f"{q[3]:.3f} | {floor:g} | {int((ratio < floor).sum())} | "
                                 f"{r['G'][-1]:.4g} | {r['G'][-2]:.4g} | {r['cw']:.4g} |")
                    print(lines[-1], flush=True)
    out = HERE / "results" / "stiff_rows"
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
