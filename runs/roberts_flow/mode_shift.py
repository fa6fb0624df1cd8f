"""Which operator still shifts the Roberts growth rate, from one pass of the engine (issue 20).

The first-order eigenvalue shift of each term of the scheme on the load the flow makes:
the glass at each N advected exactly to time t (the engine's midpoint drift), the leading
kz = 1 eigenmode v of Roberts flow I and its adjoint w put on the particles
(``reference_solver.roberts_leading_mode``), one induction pass of the engine with the
scene's options (``--set``, e.g. the Taylor-corrected Ohmic term and the cubic-fit
stretching), and per term

    d lambda = <w, dL v> / <w, v>   (analysis/mode_rates.py: first_order_shift)

with dL v the pass's Lagrangian rate of B minus the exact one at the same particles
(stretching (B . grad) v by central differences of the flow, with the pass's compression
term; Ohmic eta Lap B from the mode's coefficients). Quadrature weights: the particles'
exact volumes (the flow is incompressible, so every particle keeps m / rho_0; the SPH
volumes of the advected load scatter by ~30 %). The Dedner term is zero here (psi = 0) and
the density's drift along the run is not in these numbers: what a run adds to them is the
cleaning, the time integration and the measurement of B_rms from the SPH density.

    python runs/roberts_flow/mode_shift.py --n 16 24 32 --t 0 20 --eta 0.15
        [--set MHD:ohmic_operator=taylor_corrected MHD:stretching_gradient=cubic_fit] [--tag NAME]

Writes results/mode_shift<tag>/mode_shift.md.
"""
from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

from cosmo_spmhd.analysis.mode_rates import first_order_shift
from cosmo_spmhd.config import load_scene
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.forcing import drift_midpoint, flow_velocity
from cosmo_spmhd.reference_solver import roberts_leading_mode
from ics.magnetic import fourier_field

HERE = Path(__file__).parent


def _exact_stretching(flow, pos, B, box, step=1e-5):
    norm = np.linalg.norm(B, axis=1)
    e = B / np.where(norm > 0, norm, 1.0)[:, None]
    up = flow.velocities(np.mod(pos + step * e, box))
    down = flow.velocities(np.mod(pos - step * e, box))
    return (up - down) / (2.0 * step) * norm[:, None]


def measure(n: int, t: float, eta: float, overrides: list[str], dt: float = 0.02) -> dict:
    scene = load_scene(HERE / "roberts_beltrami.toml", overrides=overrides + [
        f"InitialConditions:n_side={n}", f"MHD:resistive_eta={eta}", "Scheme:metrics=true",
        "MHD:diffusion_integrator=explicit", "MHD:cleaning_integrator=explicit"])
    lattice, b, lam, w = roberts_leading_mode(eta, adjoint=True)
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation(scene, d, log=lambda *a: None)
        s = sim.store
        for _ in range(int(round(t / dt))):
            drift_midpoint(sim.flow.fid, sim.flow.coeffs, s.pos, dt, sim.box)
        sim.rebuild()
        sim.density_pass()
        s = sim.store
        box = float(sim.box[0])
        pos, rho = s.pos[:s.n], s.rho[:s.n]
        k2 = (np.asarray(lattice, dtype=float) ** 2).sum(axis=1) * (2.0 * math.pi / box) ** 2
        flow_velocity(sim.flow.fid, sim.flow.coeffs, s.pos, s.vel)
        zero = np.zeros(s.n)
        s.psi_hat = zero
        d_str = np.zeros((s.n, 3), dtype=complex)
        d_ohm = np.zeros_like(d_str)
        v = np.zeros_like(d_str)
        for part, coef in ((1.0, b), (1j, -1j * b)):
            B = fourier_field(pos, lattice, coef, box)
            v += part * B
            s.B_over_rho = B / rho[:, None]
            sim.mhd.derive(s, s.B_over_rho, zero, sim.hydro.sound_speeds(s))
            sim.induction_pass(zero)
            s = sim.store
            scheme_str = rho[:, None] * s.ind_stretching[:s.n] - B * s.divv[:s.n, None]
            d_str += part * (scheme_str - _exact_stretching(sim.flow, pos, B, box))
            exact_ohm = eta * fourier_field(pos, lattice, -k2[:, None] * coef, box)
            d_ohm += part * (rho[:, None] * s.ind_ohmic[:s.n] - exact_ohm)
        wf = fourier_field(pos, lattice, w, box) + 1j * fourier_field(pos, lattice, -1j * w, box)
        exact_volume = np.full(s.n, box ** 3 / s.n)
        sph_volume = s.mass[:s.n] / rho
        out = dict(n=n, t=t, lam=lam.real,
                   scatter=float(np.std(rho) / np.mean(rho)),
                   rho_mean=float(np.mean(rho) * box ** 3 / np.sum(s.mass[:s.n])))
        for name, V in (("exact", exact_volume), ("sph", sph_volume)):
            out[f"str_{name}"] = first_order_shift(wf, d_str, v, V).real
            out[f"ohm_{name}"] = first_order_shift(wf, d_ohm, v, V).real
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, nargs="+", default=[16, 24, 32])
    p.add_argument("--t", type=float, nargs="+", default=[0.0, 20.0])
    p.add_argument("--eta", type=float, default=0.15)
    p.add_argument("--set", nargs="+", default=[], metavar="SECTION:KEY=VALUE")
    p.add_argument("--tag", default="")
    a = p.parse_args(argv)
    cmd = (f"python runs/roberts_flow/mode_shift.py --n {' '.join(map(str, a.n))} --t "
           f"{' '.join(f'{t:g}' for t in a.t)} --eta {a.eta:g}"
           + (f" --set {' '.join(a.set)}" if a.set else "") + (f" --tag {a.tag}" if a.tag else ""))
    lines = [f"# First-order shift of the Roberts growth rate by each operator, eta = {a.eta:g}", "",
             f"Command: `{cmd}`; scene roberts_beltrami.toml. d gamma = Re <w, dL v> / <w, v> "
             "with exact volumes (SPH volumes in brackets); Dedner term and the run's density "
             "drift not included.", "",
             "| N | t | rho_SPH scatter | <rho_SPH> / rho_0 | d gamma stretching | d gamma Ohmic | "
             "d gamma total |", "|---|---|---|---|---|---|---|"]
    for n in a.n:
        for t in a.t:
            r = measure(n, t, a.eta, a.set)
            lines.append(f"| {n}^3 | {t:g} | {r['scatter']:.3f} | {r['rho_mean']:.3f} | "
                         f"{r['str_exact']:+.5f} ({r['str_sph']:+.5f}) | "
                         f"{r['ohm_exact']:+.5f} ({r['ohm_sph']:+.5f}) | "
                         f"{r['str_exact'] + r['ohm_exact']:+.5f} |")
            print(lines[-1], flush=True)
    out = HERE / "results" / f"mode_shift{a.tag}"
    out.mkdir(parents=True, exist_ok=True)
    (out / "mode_shift.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
