"""The overwinding trigger of the exact, fully resolved Roberts eigenmode: the floor under
<OW> at each resolution (paper eq. 52, Fig. 11).

    python runs/roberts_flow/ow_eigenmode.py [--sizes 16 32] [--etas 0.0125 0.2]

For the leading kz = 1 eigenmode B (eigenvalue gamma) of Roberts flow I at each eta, on
the glass load of each resolution, OW is evaluated twice:

* exact: the induction and diffusion terms of the eigenmode itself, S_diff = eta Lap B and
  S_ind = gamma B - S_diff (so that S_ind + S_diff = dB/dt = gamma B), with the particles'
  h in eq. 52's resolution factor h^2 |Lap B| / (2 |B|);
* scheme: the same field through one induction pass of the code (stretching, Ohmic term,
  the SPH Laplacian), as a run at that eta would see it at the start.

A resolved mode balances induction against diffusion up to its slow growth (|gamma| <<
eta k^2), so |S_ind| / |S_diff| ~ 1, (1 - cos) / 2 ~ 1 and OW ~ h^2 |Lap B| / (2 |B|) =
(k h)^2 / 2: a value set by the resolution and the mode's wavenumber, not by eta. Volume
means over the particles; writes results/ow_eigenmode/ow_eigenmode.md.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
L = 2.0 * math.pi


def factors(S_ind, S_diff, lapB, B, h, vol) -> dict:
    from cosmo_spmhd.mhd.metrics import overwinding_factors

    return overwinding_factors(S_ind, S_diff, lapB, np.sqrt(np.einsum("ij,ij->i", B, B)), h, vol)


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
            S_diff = eta * lap_exact
            exact = factors(gamma * B - S_diff, S_diff, lap_exact, B, load.h, vol)
            r = rates_on_load(load, B, v, eta=eta, corrected=True, normalised_laplacian=True)
            # One pass returns d(B/rho)/dt; the load's rho is ~1, so its terms compare with
            # the exact dB/dt above within the glass's density noise.
            scheme = factors(r["str"] + r["ded"], r["ohm"] + r["ar"], r["lapB"], B, load.h, vol)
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
             "resolution | OW scheme | ratio | angle | resolution |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for n, h, eta, gamma, k2, e, s in rows:
        lines.append(f"| {n}^3 | {h:.3f} | {eta:g} | {gamma:+.4f} | {k2:.2f} | {k2 * h * h / 2:.3f} | "
                     f"{e['OW']:.3g} | {e['ratio']:.3g} | {e['angle']:.3g} | {e['resolution']:.3g} | "
                     f"{s['OW']:.3g} | {s['ratio']:.3g} | {s['angle']:.3g} | {s['resolution']:.3g} |")
    (out / "ow_eigenmode.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
