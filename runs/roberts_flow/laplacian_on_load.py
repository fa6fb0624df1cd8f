"""How well does the scheme's Ohmic term diffuse on the load the flow makes? (issue 20)

Roberts flow I advects the particles exactly, and the load it makes is the same at every N
(runs/roberts_flow/pair_list_check.py: density scatter ~0.3 and neighbourhood anisotropy
~2 by t = 10 at 24^3). Here the glass at each N is advected to time t by the flow alone
(the scheme's own midpoint drift), the k = 1 Beltrami field eq. 39 is put on the
particles, and one induction pass with the flow switched off gives dB/dt, which for this
field must be -eta k^2 B. Reported per N, t and Laplacian form:

- the effective diffusion ratio R = sum V dB/dt . B / sum V (-eta k^2 |B|^2): 1 is exact;
  a run's decay or growth rate is off by about eta k_eff^2 (1 - R);
- the rms of the per-particle error relative to the rms of -eta k^2 B.

    python runs/roberts_flow/laplacian_on_load.py --n 16 24 32 48 --t 0 5 20
"""
from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

from cosmo_spmhd.config import load_scene
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.forcing import drift_midpoint
from ics.magnetic import beltrami

HERE = Path(__file__).parent


def measure(n: int, t: float, overrides: list[str], dt: float = 0.02) -> dict:
    eta = 1.0
    scene = load_scene(HERE / "roberts_beltrami.toml", overrides=overrides + [
        f"InitialConditions:n_side={n}", f"MHD:resistive_eta={eta}",
        "MHD:diffusion_integrator=explicit", "MHD:cleaning_integrator=explicit"])
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation(scene, d, log=lambda *a: None)
        s = sim.store
        steps = int(round(t / dt))
        for _ in range(steps):
            drift_midpoint(sim.flow.fid, sim.flow.coeffs, s.pos, dt, sim.box)
        sim.rebuild()
        sim.density_pass()
        s = sim.store
        k = 2.0 * math.pi / float(sim.box[0])
        B = beltrami(s.pos, k, 1.0)
        s.B_over_rho = B / s.rho[:, None]
        s.vel = 0.0
        zero = np.zeros(s.n)
        s.psi_hat = zero
        sim.mhd.derive(s, s.B_over_rho, zero, sim.hydro.sound_speeds(s))
        sim.induction_pass(zero)
        dBdt = sim.store.dB_over_rho_dt * sim.store.rho[:, None]
        B = sim.store.B
        V = sim.store.mass / sim.store.rho
        exact = -eta * k * k * B
        R = float(np.sum(V[:, None] * dBdt * B) / np.sum(V[:, None] * exact * B))
        err = float(np.sqrt(np.sum(V[:, None] * (dBdt - exact) ** 2) / np.sum(V[:, None] * exact ** 2)))
        scatter = float(np.std(sim.store.rho) / np.mean(sim.store.rho))
    return dict(R=R, err=err, scatter=scatter)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[16, 24, 32])
    ap.add_argument("--t", type=float, nargs="+", default=[0.0, 5.0, 20.0])
    a = ap.parse_args(argv)
    forms = {"normalised (default)": [], "plain Brookshaw": ["MHD:normalised_laplacian=false"]}
    lines = ["# The Ohmic term on the advected load: k = 1 Beltrami field, one pass, flow off", "",
             f"Command: `python runs/roberts_flow/laplacian_on_load.py --n {' '.join(map(str, a.n))} "
             f"--t {' '.join(f'{t:g}' for t in a.t)}`", "",
             "| N | t | std(rho)/<rho> | Laplacian | R = effective / exact diffusion | rms error |",
             "|---|---|---|---|---|---|"]
    for n in a.n:
        for t in a.t:
            for name, over in forms.items():
                m = measure(n, t, over)
                lines.append(f"| {n}^3 | {t:g} | {m['scatter']:.4f} | {name} | {m['R']:.4f} | "
                             f"{m['err']:.4f} |")
                print(lines[-1], flush=True)
    out = HERE / "results" / "load_quality"
    out.mkdir(parents=True, exist_ok=True)
    (out / "laplacian_on_load.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
