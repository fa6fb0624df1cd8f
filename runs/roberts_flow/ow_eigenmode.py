"""The overwinding trigger of the exact, fully resolved Roberts eigenmode: the floor under
<OW> at each resolution (paper eq. 52, Fig. 11).

    python runs/roberts_flow/ow_eigenmode.py [--sizes 16 32] [--etas 0.0125 0.2]

For the leading kz = 1 eigenmode B (eigenvalue gamma) of Roberts flow I at each eta, on
the glass load of each resolution, OW is evaluated twice:

* exact: the mode's own source terms in the particles' (Lagrangian) frame, the stretching
  S_ind = (B . grad) v of the analytic flow (incompressible, so no B div v term) and
  S_diff = eta Lap B, with the particles' h in eq. 52's resolution factor
  h^2 |Lap B| / (2 |B|);
* scheme: the same field through one induction pass of the code (corrected-gradient
  stretching, Ohmic term, the SPH Laplacian), as a run at that eta would see it.

R0 scheme is the volume mean of |div B| h / |B| (no noise cut) of the solenoidal mode: the
discretisation floor under Fig. 6's metric on the t = 0 glass (a run's load is stirred
into a less regular one, so its floor rises with time). Neither is an overwound field: both are the value eq. 52 gives the true solution, a floor
that no run at that resolution and eta should be expected to go below. The mode's phase
along z is arbitrary (eigs), which moves the values by ~1 % from one call to the next.
Volume means over the particles; writes results/ow_eigenmode/ow_eigenmode.md.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
L = 2.0 * math.pi

from metric_sweep import crossing, eta_min_eq48  # noqa: E402


def factors(S_ind, S_diff, lapB, B, h, vol) -> dict:
    from cosmo_spmhd.mhd.metrics import overwinding_factors

    return overwinding_factors(S_ind, S_diff, lapB, np.sqrt(np.einsum("ij,ij->i", B, B)), h, vol)


def roberts_stretching(pos, B):
    """(B . grad) v for Roberts flow I, v = (sin x cos y, -cos x sin y, sqrt 2 sin x sin y)."""
    x, y = pos[:, 0], pos[:, 1]
    r2 = math.sqrt(2.0)
    dvdx = np.stack([np.cos(x) * np.cos(y), np.sin(x) * np.sin(y), r2 * np.cos(x) * np.sin(y)], 1)
    dvdy = np.stack([-np.sin(x) * np.sin(y), -np.cos(x) * np.cos(y), r2 * np.sin(x) * np.cos(y)], 1)
    return B[:, :1] * dvdx + B[:, 1:2] * dvdy


def main() -> int:
    from cosmo_spmhd.analysis.reference import roberts_leading_mode
    from cosmo_spmhd.forcing import PrescribedFlow
    from cosmo_spmhd.mhd.direct_induction import rates_on_load
    from cosmo_spmhd.particle_load import prepare_load
    from ics.glass import glass
    from ics.magnetic import fourier_field

    p = argparse.ArgumentParser()
    p.add_argument("--sizes", type=int, nargs="+", default=[16, 32])
    p.add_argument("--etas", type=float, nargs="+", default=[0.0125, 0.2])
    a = p.parse_args()
    if any(e <= 0 for e in a.etas):
        p.error(f"--etas {a.etas}: the eigenmode needs eta > 0")
    modes = {}
    for eta in a.etas:
        lattice, b, lam = roberts_leading_mode(eta)
        k2 = (lattice ** 2).sum(axis=1)
        power = (np.abs(b) ** 2).sum(axis=1)
        modes[eta] = (lattice, b, lam.real, float((k2 * power).sum() / power.sum()))
    flow = PrescribedFlow.roberts()
    rows = []
    for n in a.sizes:
        load = prepare_load(glass(n, L), L)
        vol = load.mass / load.rho
        v = flow.velocities(load.pos)
        for eta in a.etas:
            lattice, b, gamma, k2 = modes[eta]
            B = fourier_field(load.pos, lattice, b, L)
            lap_exact = fourier_field(load.pos, lattice, -(lattice ** 2).sum(axis=1)[:, None] * b, L)
            exact = factors(roberts_stretching(load.pos, B), eta * lap_exact, lap_exact, B,
                            load.h, vol)
            r = rates_on_load(load, B, v, eta=eta, corrected=True, normalised_laplacian=True)
            # One pass returns d(B/rho)/dt; the load's rho is ~1, so its terms compare with
            # the exact dB/dt above within the glass's density noise.
            scheme = factors(r["str"] + r["ded"], r["ohm"] + r["ar"], r["lapB"], B, load.h, vol)
            # The mode is solenoidal: its R0 is the discretisation floor of Fig. 6's metric.
            scheme["R0"] = float((vol * np.abs(r["divB"]) * load.h
                                  / np.sqrt(np.einsum("ij,ij->i", B, B))).sum() / vol.sum())
            rows.append((n, float(np.mean(load.h)), eta, gamma, k2, exact, scheme))
            print(n, eta, {k: round(x, 4) for k, x in exact.items()},
                  {k: round(x, 4) for k, x in scheme.items()}, flush=True)
    out = HERE / "results" / "ow_eigenmode"
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# OW of the exact Roberts eigenmode (the floor of eq. 52 at each resolution)", "",
             f"Reproduce: `python runs/roberts_flow/ow_eigenmode.py --sizes "
             f"{' '.join(map(str, a.sizes))} --etas {' '.join(f'{e:g}' for e in a.etas)}`. Leading "
             "kz = 1 eigenmode of the Fourier-Galerkin reference on the glass load; volume means "
             "over the particles. ratio = |S_ind| / |S_diff|, angle = (1 - cos) / 2, resolution = "
             "h^2 |Lap B| / (2 |B|); (k h)^2 / 2 uses the mode's power-weighted <k^2>.", "",
             "| N | mean h | eta | gamma | <k^2> | (k h)^2 / 2 | OW exact | ratio | angle | "
             "resolution | OW scheme | ratio | angle | resolution | R0 scheme |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for n, h, eta, gamma, k2, e, s in rows:
        lines.append(f"| {n}^3 | {h:.3f} | {eta:g} | {gamma:+.4f} | {k2:.2f} | {k2 * h * h / 2:.3f} | "
                     f"{e['OW']:.3g} | {e['ratio']:.3g} | {e['angle']:.3g} | {e['resolution']:.3g} | "
                     f"{s['OW']:.3g} | {s['ratio']:.3g} | {s['angle']:.3g} | {s['resolution']:.3g} | "
                     f"{s['R0']:.3g} |")
    lines += ["", "## Resistivity at which the exact mode's <OW> is 1", "",
              "Log-log interpolation between the bracketing eta of the table (the true "
              "solution's own overwinding resistivity: a run that overwinds has a larger <OW>, "
              "so its measured eta_min is at or above this).", "",
              "| N | mean h | eta(<OW> = 1) exact | scheme | eq. 48 h^2 v_rms / L_v |",
              "|---|---|---|---|---|"]
    for n in a.sizes:
        sel = [r for r in rows if r[0] == n]
        h = sel[0][1]
        ex = crossing([r[2] for r in sel], [r[5]["OW"] for r in sel])
        sc = crossing([r[2] for r in sel], [r[6]["OW"] for r in sel])
        lines.append(f"| {n}^3 | {h:.3f} | {ex:.3g} | {sc:.3g} | {eta_min_eq48(h):.3g} |")
    (out / "ow_eigenmode.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
