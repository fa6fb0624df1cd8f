"""The scheme's first-order shift of the ABC eigenvalue, term by term, from one pass per load.

    python runs/abc_flow/eigenvalue_shift.py [--rm 16] [--sizes 32] [--snapshots S ...]

For each glass load (and each snapshot given, whose particle positions are taken as the
load: an advected load from a run) the induction pass is applied to the exact leading mode
and weighted by the adjoint mode (``cosmo_spmhd.analysis.mode_rates``): the shift of the
growth rate (real part) and of the frequency (imaginary part) from the stretching and from
the Ohmic term, to first order. Writes results/eigenvalue_shift/eigenvalue_shift.md.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
L = 2.0 * math.pi


def main() -> int:
    from cosmo_spmhd.analysis.mode_rates import eigenvalue_shift
    from cosmo_spmhd.analysis.reference import SQRT3, abc_leading_mode
    from cosmo_spmhd.config import load_scene
    from cosmo_spmhd.forcing import PrescribedFlow
    from cosmo_spmhd.io.snapshot import read_snapshot
    from cosmo_spmhd.particle_load import prepare_load
    from ics.glass import glass

    p = argparse.ArgumentParser()
    p.add_argument("--rm", type=float, default=16.0)
    p.add_argument("--sizes", type=int, nargs="*", default=[32])
    p.add_argument("--snapshots", nargs="*", default=[])
    a = p.parse_args()
    eta = 1.0 / a.rm
    mhd = load_scene(HERE / "abc_random.toml")["MHD"]
    c = 1.0 / SQRT3
    flow = PrescribedFlow.abc(c, c, c)
    lattice, b, lam, w = abc_leading_mode(eta, adjoint=True)
    loads = [(f"glass {n}^3", glass(n, L)) for n in a.sizes]
    for s in a.snapshots:
        snap = read_snapshot(s)
        loads.append((f"{Path(s).parent.name}/{Path(s).name} (t = {float(snap.header['Time']):g})",
                      np.mod(snap.fields["pos"], L)))
    lines = ["# ABC flow: the scheme's first-order eigenvalue shift", "",
             f"Reproduce: `python runs/abc_flow/eigenvalue_shift.py --rm {a.rm:g} --sizes "
             f"{' '.join(map(str, a.sizes))}" + (f" --snapshots {' '.join(a.snapshots)}" if a.snapshots else "")
             + f"`. Exact eigenvalue {lam.real:+.5f} {lam.imag:+.5f} i at Rm = {a.rm:g}; scheme "
             f"settings of abc_random.toml (corrected gradients {mhd.corrected_gradients}, normalised "
             f"Laplacian {mhd.normalised_laplacian}, grad-h floor {mhd.grad_h_floor}); shifts "
             "<w, dL v> / <w, v> (analysis/mode_rates.py), Dedner term not included.", "",
             "| load | N | d gamma: stretching | d gamma: Ohmic | d gamma | d omega: stretching | "
             "d omega: Ohmic | d omega |", "|---|---|---|---|---|---|---|---|"]
    for name, pos in loads:
        load = prepare_load(np.ascontiguousarray(pos), L)
        s = eigenvalue_shift(load, flow, lattice, b, w, eta, corrected=mhd.corrected_gradients,
                             normalised_laplacian=mhd.normalised_laplacian,
                             omega_floor=mhd.grad_h_floor)
        lines.append(f"| {name} | {load.pos.shape[0]} | {s.stretching.real:+.5f} | {s.ohmic.real:+.5f} | "
                     f"{s.total.real:+.5f} | {s.stretching.imag:+.5f} | {s.ohmic.imag:+.5f} | "
                     f"{s.total.imag:+.5f} |")
        print(lines[-1], flush=True)
    out = HERE / "results" / "eigenvalue_shift"
    out.mkdir(parents=True, exist_ok=True)
    (out / "eigenvalue_shift.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
