"""Zel'dovich pancake of gas and dark matter in the FLAMINGO background (pancake.toml).

    python runs/cosmo/pancake.py [--n 32] [--nt 16] [--set Section:key=value ...]

One plane-wave mode along x in a 64 Mpc comoving box, n planes along x and nt particles
across (one plane per cell of the PM mesh of pancake.toml, the rows across at most two
cells apart), from z = 31 to the first shell crossing at a_cross = 1/2 (ics/comoving_boxes.py).
Dark matter: positions and velocities at a = 1/16, 1/8, 1/4 (D / D_cross = 0.13, 0.27,
0.53) against the exact Zel'dovich trajectories x = q - D/D_c sin(kq)/k, relative to the
largest displacement (velocities relative to the largest velocity, the same as their
displacement equivalent u / (a H f)). Gas at shell crossing: the density and temperature
along x (a cold pancake shock-heats its centre; the gas outside keeps the entropy of the
start, T = T_adiabat (rho / rho_mean)^(2/3)), its mirror symmetry about x = 0. Writes results/pancake.md and results/pancake.png.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from cosmo_spmhd.config import load_scene  # noqa: E402
from cosmo_spmhd.engine import Simulation  # noqa: E402
from ics.comoving_boxes import pancake_solution, zeldovich_pancake  # noqa: E402

SCENE = HERE / "pancake.toml"
BOX = 64.0
T_START = 100.0  # K at z = 31: cold against the ~1e4 K of the shocked centre


def temperature(cosmology, u_c, a, mu=1.22):
    """Physical T from the comoving u_c = a^2 u (gamma = 5/3)."""
    u_phys = np.asarray(u_c) / a ** 2
    return u_phys * (2.0 / 3.0) * mu / cosmology.units.boltzmann_over_proton_mass()


def run_pancake(n: int, nt: int, out: Path, log=print, overrides=()) -> dict:
    from cosmo_spmhd.cosmology.step import ComovingIntegration
    from cosmo_spmhd.io.snapshot import read_snapshot

    out.mkdir(parents=True, exist_ok=True)
    ics = out / f"pancake_ics_{n}_{nt}.hdf5"
    scene = load_scene(SCENE, overrides=[f"InitialConditions:file_name={ics}", *overrides])
    integ = ComovingIntegration.from_scene(scene)
    c = integ.cosmology
    a_cross = integ.a_end
    mesh = scene["Gravity"].mesh_side_length
    # Transverse rows half a mesh cell off the nodes: a TSC lattice of spacing 1 or 2 cells
    # then deposits a uniform density across, so the mesh sees the plane wave alone.
    zeldovich_pancake(ics, c, n, BOX, integ.a_begin, a_cross, n_transverse=nt,
                      transverse_offset=0.5 * nt / mesh, T=T_START)
    t0 = time.perf_counter()
    sim = Simulation(scene, out / f"run_{n}_{nt}", log=log)
    sim.run()
    wall = time.perf_counter() - t0
    snaps = sorted((out / f"run_{n}_{nt}").glob("snapshot_*.hdf5"))
    res = {"n": n, "nt": nt, "steps": sim.state.step, "wall": wall, "a_check": [],
           "x_err": [], "u_err": [], "yz_drift": 0.0}
    k = 2.0 * math.pi / BOX
    # Snapshots at a = 1/32, 1/16, 1/8, 1/4, 1/2 (ratio 2); the last is the shell crossing.
    for snap in snaps[1:4]:
        before = read_snapshot(snap, part_type=1)
        a_b = float(before.header["Scale-factor"])
        # The dark matter's Lagrangian x from its ID: IDs follow the gas's, x index slowest
        # (q = i L / n along x, ics/comoving_boxes.py).
        index = before.fields["ids"].astype(np.int64) - n * nt * nt - 1
        q = (index // (nt * nt)) * BOX / n
        x_ex, _, u_ex = pancake_solution(c, q, a_b, a_cross, BOX)
        dx = (before.fields["pos"][:, 0] - x_ex + 0.5 * BOX) % BOX - 0.5 * BOX
        disp_max = float(c.growth_factor(a_b) / c.growth_factor(a_cross)) / k
        u_max = np.abs(u_ex).max()
        res["a_check"].append(a_b)
        res["x_err"].append(float(np.abs(dx).max() / disp_max))
        res["u_err"].append(float(np.abs(before.fields["vel"][:, 0] - u_ex).max() / u_max))
        res["yz_drift"] = max(res["yz_drift"], float(np.abs(before.fields["vel"][:, 1:]).max() / u_max))
    gas = read_snapshot(snaps[-1])
    a_c = float(gas.header["Scale-factor"])
    x = gas.fields["pos"][:, 0]
    xs = (x + 0.5 * BOX) % BOX - 0.5 * BOX  # centred on the pancake plane x = 0
    T = temperature(c, gas.fields["u"], a_c)
    rho = gas.fields["rho"] / (c.params.Omega_b * 3.0 * c.H0 ** 2 / (8.0 * math.pi * c.units.G))
    centre = np.abs(xs) < 0.05 * BOX
    outside = np.abs(xs) > 0.3 * BOX
    T_adiabat = T_START * (integ.a_begin / a_c) ** 2  # u_c constant on the mean adiabat
    # Entropy T / rho^(2/3) in units of the start's: 1 where the gas was not shocked.
    entropy = T / (T_adiabat * rho ** (2.0 / 3.0))
    # Mirror symmetry: profiles binned in x and -x (bins wider than the plane spacing).
    edges = np.linspace(0.0, 0.5 * BOX, n // 4 + 1)
    prof = lambda sel: np.array([np.median(T[sel & (np.abs(xs) >= lo) & (np.abs(xs) < hi)])
                                 for lo, hi in zip(edges[:-1], edges[1:])])
    T_right, T_left = prof(xs >= 0), prof(xs < 0)
    res.update({"a_cross": a_c, "T_centre": float(np.median(T[centre])),
                "T_outside": float(np.median(T[outside])), "T_adiabat": T_adiabat,
                "entropy_outside": float(np.median(entropy[outside])),
                "entropy_centre": float(np.median(entropy[centre])),
                "rho_centre": float(np.median(rho[centre])), "rho_outside": float(np.median(rho[outside])),
                "asymmetry": float(np.max(np.abs(np.log(T_right / T_left)))),
                "x_profile": 0.5 * (edges[1:] + edges[:-1]), "T_profile": 0.5 * (T_right + T_left),
                "xs": xs, "T": T, "rho": rho})
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=32)
    ap.add_argument("--nt", type=int, default=16)
    ap.add_argument("--set", action="append", default=[], metavar="Section:key=value",
                    help="override a key of pancake.toml (the variants of runs/cosmo/README.md)")
    args = ap.parse_args(argv)
    r = run_pancake(args.n, args.nt, HERE / "output" / "pancake", overrides=args.set)
    sets = "".join(f" --set {kv}" for kv in args.set)
    lines = ["# Zel'dovich pancake (gas + dark matter, FLAMINGO, z = 31 to a_cross = 1/2)", "",
             f"`python runs/cosmo/pancake.py --n {args.n} --nt {args.nt}{sets}`: {args.n} planes x {args.nt}^2, "
             f"{r['steps']} steps, {r['wall']:.0f} s.", "",
             "| quantity | measured | expected |", "|---|---|---|",
             *[f"| DM max abs(x - x_Zel) / max displacement, a = {a:.4f} | {x:.2e} | < 1e-2 |"
               for a, x in zip(r["a_check"], r["x_err"])],
             *[f"| DM max abs(u - u_Zel) / max u, a = {a:.4f} | {u:.2e} | < 1e-2 |"
               for a, u in zip(r["a_check"], r["u_err"])],
             f"| DM transverse velocity / max u | {r['yz_drift']:.1e} | 0 |",
             f"| gas T at the centre (abs(x) < 0.05 L), K | {r['T_centre']:.3g} | shock-heated, >> outside |",
             f"| gas T outside (abs(x) > 0.3 L), K | {r['T_outside']:.3g} | below the mean adiabat {r['T_adiabat']:.3g} (underdense) |",
             f"| gas entropy T / (T_adiabat rho^(2/3)), outside and centre | {r['entropy_outside']:.3f}, {r['entropy_centre']:.3g} | 1 (floor), >> 1 (shocked) |",
             f"| gas density / mean, centre and outside | {r['rho_centre']:.2f}, {r['rho_outside']:.2f} | > 1, < 1 |",
             f"| max abs(ln T(x) / T(-x)) over {args.n // 4} bins | {r['asymmetry']:.2e} | 0 (mirror symmetry) |"]
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "pancake.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].semilogy(r["xs"], r["rho"], ".", ms=2)
    ax[0].set(xlabel="x [comoving Mpc]", ylabel="rho_gas / mean", title=f"a = {r['a_cross']:.2f}")
    ax[1].semilogy(r["xs"], r["T"], ".", ms=2)
    ax[1].axhline(r["T_adiabat"], color="k", ls="--", label="adiabat of the start")
    ax[1].set(xlabel="x [comoving Mpc]", ylabel="T [K]")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(HERE / "results" / "pancake.png", dpi=120)


if __name__ == "__main__":
    main()
