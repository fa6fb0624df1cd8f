"""Speed of the full SPMHD step (SPHENIX + direct induction) per pass, on a magnetised gas box.

Several resolutions, thread and rank counts:

    python benchmarks/bench_full.py [--sizes 16 32] [--threads 1 2] [--ranks 1 2]
                                    [--steps 20] [--warm 3] [--load perturbed_lattice]
                                    [--oversubscribe] [--set SECTION:KEY=VALUE ...]
                                    [--out FILE.md]

The box: unit side, rho = 1, c_s = 1 (gamma 5/3), an ABC flow of rms speed 0.3 and the
eq. 39 Beltrami field at rms v_A = 0.3 (both at k = 2 pi, divergence-free, and v x B != 0, so
the switches, the Lorentz force and the induction terms all work), on a perturbed lattice
(the cosmological gas starts as a displaced lattice), ``--load lattice`` or ``glass``. The
[SPH] and [MHD] sections are those of the cosmological scene (runs/cosmo/cosmo_2x16.toml:
Wendland C2, eta 1.4, CFL 0.1, ideal MHD), so the figures are those of its gas step
without gravity and expansion; ``--set`` overrides any key.

Per configuration, in a fresh process (under ``mpiexec -n R`` for R ranks): a warm-up run
at 8^3 (numba's cache, libraries), the resident size then as the memory baseline, the
case's set-up, ``--warm`` steps, then ``--steps`` steps in 5 blocks between barriers,
each an ``advance()`` as ``Simulation.run`` takes it (no outputs fall due in them). Printed:
seconds per step (median block, the slowest rank), us per particle-step over all passes
and per pass, ns per neighbour interaction (the density pass's gather count within H),
steps per unit time (one sound crossing), peak memory and (peak - baseline) per particle,
and the share of the stepping wall that no engine timer holds.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pass_figures as pf  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
# The cosmological scene whose gas settings (kernel, neighbour number, CFL, MHD) are used.
COSMO_SCENE = ROOT / "runs" / "cosmo" / "cosmo_2x16.toml"
GAMMA = 5.0 / 3.0
MACH = 0.3          # rms flow speed over c_s
ALFVEN = 0.3        # rms Alfven speed over c_s
WARM_N = 8
SCENE = """
[Scheme]
hydro = "sphenix"
mhd = "direct_induction"
velocity = "evolved"
metrics = false

[PhysicalConstants]
vacuum_permeability = 1.0

[EoS]
adiabatic_index = {gamma!r}

[TimeIntegration]
time_end = 1e6
dt_max = 0.1                      # CFL sets the step, not the cap
max_steps = {max_steps}

[Snapshots]
delta_time = 1e6
time_first = 1e6                  # no snapshot in the benchmark

[Statistics]
delta_time = 1e6                  # one line at t = 0 (begin), none in the timed steps

[InitialConditions]
particle_load = "file"
file_name = "{ic}"
magnetic_field = "none"
"""


def cosmological_gas_settings() -> list[str]:
    """The [SPH] and [MHD] keys of the cosmological scene as overrides: the benchmark then
    follows that scene when its settings change."""
    raw = tomllib.loads(COSMO_SCENE.read_text())
    return [f"{section}:{k}={json.dumps(v)}" for section in ("SPH", "MHD")
            for k, v in raw.get(section, {}).items()]


def scene(ic: str, max_steps: int, extra: list[str]):
    from cosmo_spmhd.config import load_scene_text

    text = SCENE.format(gamma=GAMMA, max_steps=max_steps, ic=ic)
    return load_scene_text(text, name="bench_full", overrides=cosmological_gas_settings() + extra)


# ------------------------------------------------------------------ initial conditions
def abc_flow(pos: np.ndarray, amplitude: float) -> np.ndarray:
    k = 2.0 * math.pi
    x, y, z = (k * pos[:, i] for i in range(3))
    return amplitude * np.stack([np.sin(z) + np.cos(y), np.sin(x) + np.cos(z),
                                 np.sin(y) + np.cos(x)], axis=1)


def positions(n: int, load: str, kernel: str, eta: float):
    from ics.lattice import cubic_lattice, perturbed_lattice

    if load == "lattice":
        return cubic_lattice(n, 1.0)
    if load == "perturbed_lattice":
        # Displaced by a tenth of the spacing, as the cosmological gas starts (a lattice
        # moved by 2LPT), without the exact lattice's ties in neighbour distance.
        return perturbed_lattice(n, 1.0, 0.1, seed=1)
    from ics.glass import glass

    return glass(n, 1.0, kernel=kernel, eta=eta)


def write_ics(path: Path, n: int, load: str, extra: list[str]) -> str:
    from ics.ic_file import write_initial_conditions
    from ics.magnetic import beltrami

    sph = scene("unused", 1, extra)["SPH"]
    pos = positions(n, load, sph.kernel, sph.resolution_eta)
    u = 1.0 / (GAMMA * (GAMMA - 1.0))  # c_s = 1 at rho = 1
    # Each component of either field (two unit waves) has an rms equal to the amplitude,
    # the magnitude sqrt(3) times it: these amplitudes give rms |v| = MACH, v_A = ALFVEN.
    B = beltrami(pos, 2.0 * math.pi, ALFVEN / math.sqrt(3.0))
    v = abc_flow(pos, MACH / math.sqrt(3.0))
    write_initial_conditions(path, 1.0, pos, v, 1.0 / n ** 3, u, B=B, eta=sph.resolution_eta)
    return str(path)


# ------------------------------------------------------------------ worker
def worker(case: dict) -> dict:
    import gc

    from cosmo_spmhd.engine import Simulation
    from cosmo_spmhd.parallel.comm import world

    comm = world()
    extra = case["set"]
    with pf.shared_directory(comm) as d:
        warm = Simulation(scene(case["warm_ic"], 2, extra), d / "warm",
                          comm=comm, log=lambda *a: None)
        warm.begin()
        pf.advance_until(warm, lambda: True)
        warm.finish()
        del warm
    gc.collect()
    baseline = pf.resident()
    reset = pf.reset_peak()
    with pf.shared_directory(comm) as d:
        t0 = time.perf_counter()
        sim = Simulation(scene(case["ic"], case["warm"] + case["steps"], extra),
                         d / "run", comm=comm, log=lambda *a: None)
        setup_s = comm.max(time.perf_counter() - t0)
        timing = pf.timed_steps(sim, comm, case["steps"], case["warm"])
        rows = comm.gather(pf.rank_row(sim, timing, baseline, reset))
        sim.finish()
    r = pf.combine(rows, timing)
    r.update(n_side=case["n"], load=case["load"], setup_s=setup_s,
             kernel=sim.kernel.name, eta=sim.hydro.eta)
    return r


# ------------------------------------------------------------------ report
def line(r: dict) -> str:
    n = r["n_gas"]
    return (f"{r['n_side']}^3 {r['load']} {r['kernel']} n_ngb={r['n_ngb']:.0f} "
            f"{r['ranks']} rank(s) x {r['threads']} thread(s): {r['step_s']:.4f} s/step, "
            f"{pf.us_per(r['step_s'], n):.2f} us/particle-step, "
            f"{pf.ns_per_neighbour(r['step_s'], r):.1f} ns/neighbour-step, "
            f"{pf.steps_per_unit(r):.1f} steps per unit time; {pf.memory_text(r)}; "
            f"{pf.coverage(r)}\n    per pass [us/particle-step]: {pf.pass_list(r, False)}")


COLUMNS = ("density", "gradient", "induction", "hydro_force", "neighbours", "ghosts",
           "force", "kick", "drift")


def table(rows: list[dict], a) -> str:
    head = (f"Full SPMHD step (SPHENIX + direct induction, magnetised ABC box, Mach {MACH}, "
            f"v_A / c_s {ALFVEN}), {a.steps} timed steps after {a.warm}; per pass in us per "
            "particle-step (ns per neighbour interaction).\n\n"
            "| N | load | ranks x threads | neighbours | s/step | us per particle-step | "
            "ns per neighbour-step | steps per unit time | "
            + " | ".join(COLUMNS) + " | other | unattributed | peak MB | B/particle |\n"
            "|" + "---|" * (12 + len(COLUMNS)) + "\n")
    out = []
    for r in rows:
        n, p = r["n_gas"], r["passes"]
        cells = pf.pass_cells(r, COLUMNS)
        other = sum(v for k, v in p.items() if k not in COLUMNS)
        out.append(f"| {r['n_side']}^3 | {r['load']} | {r['ranks']} x {r['threads']} | "
                   f"{r['n_ngb']:.0f} | {r['step_s']:.4f} | {pf.us_per(r['step_s'], n):.2f} | "
                   f"{pf.ns_per_neighbour(r['step_s'], r):.1f} | {pf.steps_per_unit(r):.1f} | "
                   + " | ".join(cells) + f" | {pf.tail_cells(r, other)} |")
    return head + "\n".join(out) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[16, 32],
                   help="gas particles per side (n^3)")
    pf.add_common_options(p, threads_default=[1, 2])
    p.add_argument("--load", choices=("perturbed_lattice", "lattice", "glass"),
                   default="perturbed_lattice")
    a = p.parse_args()
    if pf.run_worker(a, worker):
        return 0
    pf.check_common_options(a)
    extra = a.set
    try:
        scene("unused", 1, extra)  # a bad --set fails here, before any process is launched
    except ValueError as err:
        raise SystemExit(f"bench_full: {err}") from None
    configs = pf.configurations(a.ranks, a.threads, a.oversubscribe)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        warm_ic = write_ics(Path(tmp) / f"ics_{WARM_N}.hdf5", WARM_N, "perturbed_lattice", extra)
        for n in a.sizes:
            ic = write_ics(Path(tmp) / f"ics_{n}.hdf5", n, a.load, extra)
            for ranks, threads in configs:
                case = {"n": n, "ic": ic, "warm_ic": warm_ic, "load": a.load,
                        "steps": a.steps, "warm": a.warm, "set": extra}
                r = pf.launch(os.path.abspath(__file__), case, ranks, threads)
                rows.append(r)
                print(line(r), flush=True)
    if a.out:
        Path(a.out).write_text(table(rows, a))
    return 0


if __name__ == "__main__":
    sys.exit(main())
