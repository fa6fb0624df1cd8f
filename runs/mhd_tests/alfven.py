"""Circularly polarised Alfven wave (Toth 2000): error after one period, convergence order,
amplitude kept.

    python runs/mhd_tests/alfven.py [--n 16 32 64] [--set S:k=v ...]

The 1-D version of Toth's set-up along x (ics/alfven.py) in a thin periodic box (8
particles across), cubic lattice, alfven.toml. After one period t = 1 the exact state
is the initial one. Error: the particle mean of |B_perp - B_perp,exact|; amplitude: the
fitted amplitude of B_y, B_z over 0.1; phase: the fitted phase lag of B_y. Writes
results/alfven.md and results/alfven.png; run data go to output/alfven/.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))

from cosmo_spmhd.analysis.shock_tube import convergence_order  # noqa: E402
from ics.alfven import AMPLITUDE, alfven_fields, write_alfven_ics  # noqa: E402
from study import results_tag, run_scene, run_study  # noqa: E402

SCENE = HERE / "alfven.toml"


def fit_wave(x: np.ndarray, f: np.ndarray) -> tuple[float, float]:
    """Amplitude and phase of f = A sin(2 pi x + phi) by least squares."""
    M = np.column_stack([np.sin(2 * np.pi * x), np.cos(2 * np.pi * x)])
    (a, b), *_ = np.linalg.lstsq(M, f, rcond=None)
    return float(np.hypot(a, b)), float(np.arctan2(b, a))


def run_alfven(n: int, out: Path, *, load: str = "lattice", overrides=(), log=print) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    ics = out / f"alfven_ics_{n}.hdf5"
    from cosmo_spmhd.config import load_scene

    sph = load_scene(SCENE, overrides=list(overrides))["SPH"]
    write_alfven_ics(ics, n, kernel=sph.kernel, eta=sph.resolution_eta)
    sim, wall, stats = run_scene(SCENE, ics, out / f"run_{n}", overrides, log)
    s, T = sim.store, sim.state.time
    B = s.B_over_rho * s.rho[:, None]
    x = s.pos[:, 0].copy()
    B_ex, _ = alfven_fields(x, T, mu0=sim.mhd.mu0)
    amp_y, phase_y = fit_wave(x, B[:, 1])
    amp_z, _ = fit_wave(x, B[:, 2])
    _, phase_ex = fit_wave(x, B_ex[:, 1])
    E = np.asarray(stats["E_tot"])
    return {"n": n, "N": s.n, "t": T, "steps": sim.state.step, "wall": wall,
            "err": float(np.mean(np.linalg.norm(B[:, 1:] - B_ex[:, 1:], axis=1))),
            "amplitude": 0.5 * (amp_y + amp_z) / AMPLITUDE,
            "phase_lag": float(np.angle(np.exp(1j * (phase_ex - phase_y)))),
            "rho_rms": float(s.rho.std() / s.rho.mean()),
            "dE_rel": float(np.max(np.abs(E - E[0])) / E[0]), "x": x, "By": B[:, 1].copy()}


def write_report(results, path_md: Path, path_png: Path) -> float:
    n = np.array([r["n"] for r in results], dtype=float)
    err = np.array([r["err"] for r in results])
    order = convergence_order(n, err) if len(results) > 1 else float("nan")
    lines = ["# Circularly polarised Alfven wave (Toth 2000) after one period", "",
             "rho = 1, P = 0.1, gamma = 5/3, B_x = 1, amplitude 0.1 (plasma beta 0.2); thin periodic "
             "box along x, lattice, 8 particles across; Wendland C2, eta = 1.4. "
             "Reproduce: `python runs/mhd_tests/alfven.py`.", "",
             "| n per wavelength | particles | steps | wall [s] | mean abs(B_perp error) | amplitude kept "
             "| phase lag [rad] | density rms | max abs dE/E |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['n']} | {r['N']} | {r['steps']} | {r['wall']:.0f} | {r['err']:.3e} | "
                     f"{r['amplitude']:.4f} | {r['phase_lag']:+.4f} | {r['rho_rms']:.1e} | {r['dE_rel']:.1e} |")
    pair = [convergence_order(n[i:i + 2], err[i:i + 2]) for i in range(len(n) - 1)]
    lines += ["", f"Convergence order of the error (least-squares over all n): **{order:.2f}**; "
              "between successive resolutions: " + ", ".join(f"{p:.2f}" for p in pair), ""]
    path_md.write_text("\n".join(lines))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for r in results:
        k = np.argsort(r["x"])
        ax.plot(r["x"][k], r["By"][k], ".", ms=2, label=f"n = {r['n']}")
    xs = np.linspace(0, 1, 400)
    ax.plot(xs, AMPLITUDE * np.sin(2 * np.pi * (xs - results[0]["t"])), "k--", label="exact")
    ax.set_xlabel("x")
    ax.set_ylabel("B_y")
    ax.legend()
    ax.set_title(f"Alfven wave after one period; error order {order:.2f}")
    fig.tight_layout()
    fig.savefig(path_png, dpi=110)
    return order


def main() -> int:
    results, res, _, overrides = run_study(
        "alfven", [16, 32, 64], run_alfven,
        lambda r: f"error {r['err']:.3e}, amplitude {r['amplitude']:.4f}, wall {r['wall']:.0f} s")
    tag = results_tag(overrides)
    order = write_report(results, res / f"alfven{tag}.md", res / f"alfven{tag}.png")
    print(f"convergence order {order:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
