"""MPI speed-up of the kinematic Roberts-flow step on slabs.

    python benchmarks/bench_mpi.py [--sizes 32 64] [--steps 40] [--warm 5] [--out FILE.md]
                                   [--load glass|perturbed_lattice]

For every size it times, each in a fresh ``mpiexec`` launch, 1 rank x 1 thread,
2 ranks x 1 thread and 1 rank x 2 threads, and reports the speed-up of 2 ranks over
1 rank and the ratio of 1 rank x 2 threads to 2 ranks x 1 thread (above 1: the ranks
are faster). Steps are timed after set-up and ``--warm`` steps, between barriers, so
the figure is the slowest rank's; per-rank pass timers and ghost counts show where the
difference goes. The first launch also fills numba's cache for the others.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pass_figures as pf  # noqa: E402
# The scene of the kinematic benchmark, so that the figures compare with its table.
from bench_kinematic import SCENE  # noqa: E402

KERNEL, ETA = "cubic_spline", 1.2348
CONFIGS = ((1, 1), (2, 1), (1, 2))  # (ranks, threads per rank)


def worker(case: dict) -> dict:
    from importlib import resources

    from cosmo_spmhd.config import load_scene_text
    from cosmo_spmhd.engine import Simulation
    from cosmo_spmhd.parallel.comm import world

    comm = world()
    n, steps, warm = case["n"], case["steps"], case["warm"]
    text = resources.files("cosmo_spmhd.scenes").joinpath(SCENE).read_text()
    sets = [f"InitialConditions:n_side={n}", f"InitialConditions:particle_load={case['load']}",
            f"SPH:kernel={KERNEL}", f"SPH:resolution_eta={ETA}", "Scheme:metrics=false",
            "TimeIntegration:time_end=1000", f"TimeIntegration:max_steps={steps + warm + 1}",
            "Snapshots:delta_time=1e6", "Statistics:delta_time=1e6",
            "GrowthRate:window_begin=0", "GrowthRate:window_end=1000"]
    scene = load_scene_text(text, name=SCENE, overrides=sets)
    with pf.shared_directory(comm) as d:
        sim = Simulation(scene, d, comm=comm, log=lambda *a: None)
        sim.begin()
        for _ in range(warm):
            sim.advance()
        sim.timers.clear()
        comm.barrier()
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.advance()
        comm.barrier()
        step_s = (time.perf_counter() - t0) / steps
        per_rank = comm.gather({"n_own": sim.store.n, "n_ghost": sim.domain.n_ghost,
                             "passes": {k: v / steps for k, v in sim.timers.items()}})
        sim.finish()
    # comm.gather gives the list on rank 0 only, which is the rank that reports.
    return {"n": sum(r["n_own"] for r in per_rank) if per_rank else 0, "step_s": step_s,
            "per_rank": per_rank}


def _launch(n, ranks, threads, a) -> dict:
    r = pf.launch(os.path.abspath(__file__), {"n": n, "steps": a.steps, "warm": a.warm,
                                              "load": a.load}, ranks, threads)
    r.update(n_side=n, n_ranks=ranks)
    return r


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[32, 64])
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--warm", type=int, default=5)
    p.add_argument("--load", choices=("glass", "perturbed_lattice"), default="glass",
                   help="particle load (a perturbed lattice needs no cached glass at 64^3)")
    p.add_argument("--out")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    a = p.parse_args()
    if pf.run_worker(a, worker):
        return 0
    rows = []
    for n in a.sizes:
        runs = {(r, t): _launch(n, r, t, a) for r, t in CONFIGS}
        for (r, t), res in runs.items():
            rank0 = res["per_rank"][0]["passes"]
            passes = ", ".join(f"{k} {v:.4f}" for k, v in sorted(rank0.items()))
            print(f"{n}^3 {r} rank(s) x {t} thread(s): {res['step_s']:.4f} s/step; ghosts "
                  f"{[x['n_ghost'] for x in res['per_rank']]}; rank 0 passes [s/step]: {passes}",
                  flush=True)
        one, two, threads2 = runs[(1, 1)], runs[(2, 1)], runs[(1, 2)]
        row = {"n_side": n, "t_1x1": one["step_s"], "t_2x1": two["step_s"],
               "t_1x2": threads2["step_s"], "speedup_2ranks": one["step_s"] / two["step_s"],
               "threads_over_ranks": threads2["step_s"] / two["step_s"],
               "ghost_fraction": sum(x["n_ghost"] for x in two["per_rank"]) / two["n"]}
        rows.append(row)
        print(f"{n}^3: speed-up 2 ranks / 1 rank = {row['speedup_2ranks']:.2f}; "
              f"(1 rank x 2 threads) / (2 ranks x 1 thread) time ratio = "
              f"{row['threads_over_ranks']:.2f}", flush=True)
    if a.out:
        with open(a.out, "w") as f:
            f.write(_table(rows, a))
    return 0


def _table(rows, a) -> str:
    head = (f"Roberts flow step ({a.load}, {KERNEL}), {a.steps} timed steps after {a.warm}; "
            "seconds per step.\n\n"
            "| N | 1 rank x 1 thread | 2 ranks x 1 thread | 1 rank x 2 threads | "
            "speed-up 2 ranks | (1x2) / (2x1) | ghosts / particles (2 ranks) |\n"
            "|---|---|---|---|---|---|---|\n")
    return head + "\n".join(
        f"| {r['n_side']}^3 | {r['t_1x1']:.4f} | {r['t_2x1']:.4f} | {r['t_1x2']:.4f} | "
        f"{r['speedup_2ranks']:.2f} | {r['threads_over_ranks']:.2f} | {r['ghost_fraction']:.2f} |"
        for r in rows) + "\n"


if __name__ == "__main__":
    sys.exit(main())
