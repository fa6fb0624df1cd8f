"""The Ohmic operators on the load Roberts flow I makes (issue 20): a glass advected by the
flow alone to time t, frozen, the k = 1 Beltrami field eq. 39 on it, and the Ohmic term
alone (no flow, no cleaning) integrated over one diffusion time 1 / (eta k^2) by the
engine's own passes. Per N, t and MHD:ohmic_operator:

- R, the one-pass effective diffusion: sum V dB/dt . B / sum V (-eta k^2 |B|^2);
- the mode's decay rate over t in [0.4, 1] / (eta k^2), in units of eta k^2: what a run's
  growth rate sees. Below R when the operator couples the mode to particle-scale noise
  (the noise, damped at ~eta / h^2, feeds back and slows the mode by an amount that does
  not fall with N);
- the rms of the non-mode part of B at the end, relative to the mode;
- the growth of a random field over the same time (log of the norm ratio per unit time):
  negative for a stable operator.

    python runs/roberts_flow/ohmic_operator_check.py --n 16 24 32 --t 0 5 20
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
OPERATORS = {"brookshaw": [], "taylor_corrected": ["MHD:ohmic_operator=taylor_corrected"]}


def _advected(n: int, t: float, overrides: list[str], eta: float, d: str, dt: float = 0.02):
    scene = load_scene(HERE / "roberts_beltrami.toml", overrides=overrides + [
        f"InitialConditions:n_side={n}", f"MHD:resistive_eta={eta}",
        "MHD:diffusion_integrator=explicit", "MHD:cleaning_integrator=explicit"])
    sim = Simulation(scene, d, log=lambda *a: None)
    for _ in range(int(round(t / dt))):
        drift_midpoint(sim.flow.fid, sim.flow.coeffs, sim.store.pos, dt, sim.box)
    sim.rebuild()
    sim.density_pass()
    return sim


def _rate(sim, b: np.ndarray) -> np.ndarray:
    """d(B/rho)/dt of the Ohmic term alone (psi = 0, v = 0) for B/rho = b."""
    s = sim.store
    zero = np.zeros(s.n)
    s.B_over_rho = b
    s.psi_hat = zero
    s.vel = 0.0
    sim.mhd.derive(s, s.B_over_rho, zero, sim.hydro.sound_speeds(s))
    sim.induction_pass(zero)
    return s.dB_over_rho_dt.copy()


def measure(n: int, t: float, overrides: list[str], cfl: float = 0.1) -> dict:
    eta = 1.0
    with tempfile.TemporaryDirectory() as d:
        sim = _advected(n, t, overrides, eta, d)
        s = sim.store
        k = 2.0 * math.pi / float(sim.box[0])
        Bm = beltrami(s.pos, k, 1.0)
        rho = s.rho.copy()
        V = s.mass / rho
        norm = float(np.sum(V[:, None] * Bm * Bm))
        T = 1.0 / (eta * k * k)
        dt = cfl * float(np.min(s.h)) ** 2 / eta
        steps = int(math.ceil(T / dt))
        dt = T / steps

        def evolve(b0):
            b, amps = b0, []
            for i in range(steps + 1):
                B = b * rho[:, None]
                amps.append(float(np.sum(V[:, None] * B * Bm)) / norm)
                if i < steps:  # Heun: second order, stable inside the Gershgorin bound
                    k1 = _rate(sim, b)
                    k2 = _rate(sim, b + dt * k1)
                    b = b + 0.5 * dt * (k1 + k2)
            return b, np.array(amps)

        d0 = _rate(sim, Bm / rho[:, None]) * rho[:, None]
        R = float(np.sum(V[:, None] * d0 * Bm) / (-eta * k * k * norm))
        b, amps = evolve(Bm / rho[:, None])
        ts = np.arange(steps + 1) * dt
        sel = ts >= 0.4 * T
        rate = float(np.polyfit(ts[sel], np.log(np.abs(amps[sel])), 1)[0]) / (eta * k * k)
        B = b * rho[:, None]
        resid = B - amps[-1] * Bm
        noise = math.sqrt(float(np.sum(V[:, None] * resid ** 2)) / norm) / abs(amps[-1])
        rng = np.random.default_rng(1)
        x = rng.standard_normal(Bm.shape)
        x -= x.mean(axis=0)
        x0 = float(np.sqrt(np.sum(V[:, None] * (x * rho[:, None]) ** 2)))
        xb, _ = evolve(x / rho[:, None])
        x1 = float(np.sqrt(np.sum(V[:, None] * (xb * rho[:, None]) ** 2)))
        growth = math.log(x1 / x0) / T
        scatter = float(np.std(rho) / np.mean(rho))
    return dict(R=R, rate=-rate, noise=noise, growth=growth, scatter=scatter, steps=steps)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[16, 24, 32])
    ap.add_argument("--t", type=float, nargs="+", default=[0.0, 5.0, 20.0])
    ap.add_argument("--operators", nargs="+", default=list(OPERATORS), choices=list(OPERATORS))
    a = ap.parse_args(argv)
    lines = ["# Ohmic operators on the advected Roberts load: the k = 1 Beltrami mode under the "
             "Ohmic term alone", "",
             f"Command: `python runs/roberts_flow/ohmic_operator_check.py --n {' '.join(map(str, a.n))} "
             f"--t {' '.join(f'{t:g}' for t in a.t)}`", "",
             "Exact: R = 1 and decay 1 (in units of eta k^2); the glass at t = 0 shows the "
             "operators' O((kh)^2) truncation.", "",
             "| N | t | std(rho)/<rho> | operator | R (one pass) | decay / (eta k^2) | R - decay (slow-down) | "
             "noise / mode at the end | random-field growth rate |",
             "|---|---|---|---|---|---|---|---|---|"]
    for n in a.n:
        for t in a.t:
            for name in a.operators:
                m = measure(n, t, OPERATORS[name])
                lines.append(f"| {n}^3 | {t:g} | {m['scatter']:.3f} | {name} | {m['R']:.4f} | "
                             f"{m['rate']:.4f} | {m['R'] - m['rate']:+.4f} | {m['noise']:.3f} | "
                             f"{m['growth']:+.2f} |")
                print(lines[-1], flush=True)
    out = HERE / "results" / "load_quality"
    out.mkdir(parents=True, exist_ok=True)
    (out / "ohmic_operator_check.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
