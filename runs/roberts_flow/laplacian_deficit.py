"""How much weaker than the exact Laplacian the scheme's Ohmic term is on the Roberts mode.

    python runs/roberts_flow/laplacian_deficit.py [--sizes 24 32 48] [--eta 0.15]

On the glass load of each resolution (the t = 0 load of every Roberts run) the induction
pass's Brookshaw Laplacian (normalised, the default) is applied to Beltrami fields of
k = 1, 2, 3 (exact Laplacian -k^2 B) and to the leading Roberts eigenmode at ``--eta``
(whose power-weighted mean squared wavenumber is <k^2>), and the script reports

    r = -sum_a V_a B_a . (Lap B)_a / (<k^2> sum_a V_a |B_a|^2),

1 for an exact operator. The deficit 1 - r is the fraction of the Ohmic diffusion the scheme
misses on that field. To first order a uniform deficit shifts the growth rate by
-(1 - r) eta d gamma / d eta and the critical eta up by (1 - r) eta_crit; the table prints
both with the reference's slope d gamma / d eta. Writes
results/laplacian_deficit/laplacian_deficit.md.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
L = 2.0 * math.pi


def ohmic_ratio(load, B: np.ndarray, k2: float) -> float:
    from cosmo_spmhd.mhd.direct_induction import rates_on_load

    lap = rates_on_load(load, B, np.zeros_like(B), eta=1.0, normalised_laplacian=True)["lapB"]
    V = (load.mass / load.rho)[:, None]
    return -float((V * B * lap).sum() / (V * B * B).sum()) / k2


def main() -> int:
    from cosmo_spmhd.analysis.reference import (roberts_critical_eta, roberts_growth_rate,
                                                roberts_leading_mode)
    from cosmo_spmhd.particle_load import prepare_load
    from ics.glass import glass
    from ics.magnetic import beltrami, fourier_field

    p = argparse.ArgumentParser()
    p.add_argument("--sizes", type=int, nargs="+", default=[24, 32, 48])
    p.add_argument("--eta", type=float, default=0.15)
    a = p.parse_args()
    lattice, b, _ = roberts_leading_mode(a.eta)
    power = (np.abs(b) ** 2).sum(axis=1)
    k2_mode = float(((lattice ** 2).sum(axis=1) * power).sum() / power.sum())
    de = 1e-4
    slope = (roberts_growth_rate(a.eta + de) - roberts_growth_rate(a.eta - de)) / (2 * de)
    eta_c = roberts_critical_eta()
    rows = []
    for n in a.sizes:
        load = prepare_load(glass(n, L), L)
        h_mean = float(np.mean(load.h))
        r = {f"k = {k}": ohmic_ratio(load, beltrami(load.pos, k, 1.0), float(k * k)) for k in (1, 2, 3)}
        r["mode"] = ohmic_ratio(load, fourier_field(load.pos, lattice, b, L), k2_mode)
        rows.append((n, h_mean, r))
        print(n, h_mean, {k: round(v, 4) for k, v in r.items()}, flush=True)
    out = HERE / "results" / "laplacian_deficit"
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# Roberts flow I: the Ohmic term's deficit on the glass loads", "",
             f"Reproduce: `python runs/roberts_flow/laplacian_deficit.py --sizes "
             f"{' '.join(map(str, a.sizes))} --eta {a.eta:g}`. Ratio r of the scheme's (normalised "
             "Brookshaw) Laplacian to the exact one, volume-weighted over the particles (1 = exact); "
             f"the mode is the leading Roberts eigenmode at eta = {a.eta:g} (<k^2> = {k2_mode:.3f}). "
             f"Growth-rate shift -(1 - r) eta d gamma/d eta with the exact slope {slope:.3f} at "
             f"eta = {a.eta:g}; critical-eta shift (1 - r) eta_crit with eta_crit = {eta_c:.4f}.", "",
             "| N | mean h | r (k = 1) | r (k = 2) | r (k = 3) | r (mode) | deficit on the mode | "
             "gamma shift | eta_crit shift |", "|---|---|---|---|---|---|---|---|---|"]
    for n, h, r in rows:
        d = 1.0 - r["mode"]
        lines.append(f"| {n}^3 | {h:.4f} | {r['k = 1']:.4f} | {r['k = 2']:.4f} | {r['k = 3']:.4f} | "
                     f"{r['mode']:.4f} | {100 * d:.2f} % | {-d * a.eta * slope:+.4f} | "
                     f"{100 * d:+.2f} % |")
    if len(rows) >= 2:
        hs = np.log([h for _, h, _ in rows])
        ds = np.log([1.0 - r["mode"] for _, _, r in rows])
        lines += ["", f"- The deficit on the mode falls as h^{np.polyfit(hs, ds, 1)[0]:.2f} "
                      f"over {rows[0][0]}^3-{rows[-1][0]}^3 (a second-order smoothing error)."]
    (out / "laplacian_deficit.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
