"""Sedov-Taylor blast: shock radius against the self-similar value, energy conservation.

    python runs/mhd_tests/sedov.py [--n 16 24] [--load glass] [--set S:k=v ...]

E = 1 in a cold uniform gas (rho = 1, u = 1e-5) in a periodic unit cube (sedov.toml),
run to t = 0.05; the shock radius is the peak of the shell-averaged density and is
compared with R = xi0 (E t^2 / rho)^(1/5), xi0 = 1.1517 for gamma = 5/3, which
cosmo_spmhd.analysis.sedov computes by integrating the Sedov ODEs and the energy
integral. Writes results/sedov.md and results/sedov.png; run data go to output/sedov/.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))

from cosmo_spmhd.analysis.sedov import radial_profile, sedov_solution, shock_radius_from_peak  # noqa: E402
from study import results_tag, run_scene, run_study  # noqa: E402
from ics.sedov import write_sedov_ics  # noqa: E402

SCENE = HERE / "sedov.toml"
E_BLAST = 1.0
RHO0 = 1.0


def run_sedov(n_side: int, out: Path, *, load: str = "glass", overrides=(), log=print) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    ics = out / f"sedov_ics_{load}_{n_side}.hdf5"
    info = write_sedov_ics(ics, n_side, E=E_BLAST, rho0=RHO0, particle_load=load)
    sim, wall, stats = run_scene(SCENE, ics, out / f"run_{load}_{n_side}", overrides, log)
    s, T = sim.store, sim.state.time
    sol = sedov_solution(sim.hydro.eos.gamma)
    R_exact = sol.shock_radius(E_BLAST, RHO0, T)
    R = shock_radius_from_peak(s.pos, s.rho, 0.5 * sim.box, 0.5 * float(sim.box.min()))
    E = np.asarray(stats["E_tot"])
    return {"n": n_side, "N": s.n, "t": T, "steps": sim.state.step, "wall": wall,
            "R": R, "R_exact": R_exact, "R_err": R / R_exact - 1.0, "xi0": sol.xi0,
            "dE_rel": float(np.max(np.abs(E - E[0])) / E[0]), "u_max0": info["u_max"],
            "pos": s.pos.copy(), "rho": s.rho.copy(), "box": sim.box.copy(), "sol": sol}


def write_report(results: list[dict], path_md: Path, path_png: Path, load: str) -> None:
    r0 = results[0]
    lines = ["# Sedov-Taylor blast (gamma = 5/3) against the self-similar solution", "",
             f"E = {E_BLAST}, rho0 = {RHO0}, background u = 1e-5 (pressure contrast "
             f"{r0['u_max0'] / 1e-5:.1e}), load: {load}, t = {r0['t']:.3g}. "
             f"xi0 = {r0['xi0']:.5f} from the Sedov ODEs (cosmo_spmhd/analysis/sedov.py). "
             "Reproduce: `python runs/mhd_tests/sedov.py`.", "",
             "| n_side | particles | steps | wall [s] | R (density peak) | R self-similar | R / R_ss - 1 "
             "| max abs dE/E |", "|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['n']} | {r['N']} | {r['steps']} | {r['wall']:.0f} | {r['R']:.4f} | "
                     f"{r['R_exact']:.4f} | {r['R_err']:+.3f} | {r['dE_rel']:.2e} |")
    path_md.write_text("\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for r in results:
        edges = np.linspace(0.0, 0.5 * float(r["box"].min()), 61)
        rc = 0.5 * (edges[1:] + edges[:-1])
        ax.plot(rc, radial_profile(r["pos"], r["rho"], 0.5 * r["box"], edges), label=f"n = {r['n']}^3")
    rr = np.linspace(0.0, 0.5, 500)
    ax.plot(rr, r0["sol"].density(rr, E_BLAST, RHO0, r0["t"]), "k--", label="self-similar")
    ax.set_xlabel("r")
    ax.set_ylabel("density (shell mean)")
    ax.legend()
    ax.set_title(f"Sedov, t = {r0['t']:.3g}")
    fig.tight_layout()
    fig.savefig(path_png, dpi=110)


def main() -> int:
    results, res, load, overrides = run_study("sedov", [16, 24], run_sedov,
                                   lambda r: (f"R = {r['R']:.4f} vs {r['R_exact']:.4f} ({r['R_err']:+.3f}), dE/E = {r['dE_rel']:.2e}, wall {r['wall']:.0f} s"))
    tag = results_tag(overrides)
    write_report(results, res / f"sedov{tag}.md", res / f"sedov{tag}.png", load)
    return 0


if __name__ == "__main__":
    sys.exit(main())
