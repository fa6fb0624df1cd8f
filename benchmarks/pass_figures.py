"""What bench_full.py and bench_cosmo.py share: launching a configuration (ranks x
threads) in a fresh process, stepping a Simulation as ``run()`` does while timing it, the
memory probes, and the figures per pass.

Not a benchmark family itself (``cosmo-spmhd bench`` runs ``bench_<family>.py`` only).

A worker reports, per rank, the engine's pass timers (``Simulation.timers``: exclusive, so
they add up to the time spent in timed code) over the timed steps, and its own wall over
those steps with the barriers between blocks left out; the gap between the two is wall
that no timer holds ("unattributed"). Passes outside ``summary.TIMED_PASSES`` are time
that ``statistics_ranks.txt`` has no column for.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

RESULT = "RESULT "
# The passes whose cost grows with the neighbours of a gas particle: the ns per neighbour
# interaction figure is given for these.
PAIR_PASSES = ("density", "gradient", "induction", "hydro_force")
# Blocks of timed steps: the step figure is their median, which a stray slow block (the
# other user's runs on this machine) does not move.
BLOCKS = 5


# ------------------------------------------------------------------ options
def parse_set(values: list[str]) -> list[str]:
    """--set SECTION:KEY=VALUE strings, checked for shape here so that a typo fails before
    any process is launched (the scene's own check names unknown keys later)."""
    for v in values:
        lhs = v.split("=", 1)[0]
        if "=" not in v or lhs.count(":") != 1 or not all(p.strip() for p in lhs.split(":")):
            raise SystemExit(f"--set {v!r}: expected SECTION:KEY=VALUE "
                             "(e.g. SPH:CFL_condition=0.2)")
    return list(values)


def check_positive(name: str, values) -> None:
    for v in np.atleast_1d(values):
        if v < 1:
            raise SystemExit(f"{name} {v}: must be a positive integer")


def configurations(ranks: list[int], threads: list[int], oversubscribe: bool) -> list[tuple]:
    """(ranks, threads per rank) pairs; those needing more cores than the machine has are
    left out (with a note) unless asked for: their times measure the contention."""
    cores = os.cpu_count() or 1
    out = []
    for r in ranks:
        for t in threads:
            if r * t > cores and not oversubscribe:
                print(f"skipped {r} rank(s) x {t} thread(s): more than the {cores} cores "
                      "(--oversubscribe runs it)", flush=True)
                continue
            out.append((r, t))
    if not out:
        raise SystemExit("no configuration fits the cores; pass --oversubscribe")
    return out


def add_common_options(p, threads_default: list[int]) -> None:
    """The options every family takes beside its own: configurations, steps, overrides,
    output table and the worker hook."""
    p.add_argument("--threads", type=int, nargs="+", default=threads_default)
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    p.add_argument("--steps", type=int, default=20, help="timed steps")
    p.add_argument("--warm", type=int, default=3, help="steps before the timed ones")
    p.add_argument("--oversubscribe", action="store_true",
                   help="also run configurations with ranks x threads above the core count")
    p.add_argument("--set", nargs="+", default=[], metavar="SECTION:KEY=VALUE",
                   help="overrides of the scene (e.g. SPH:neighbour_skin=0.1)")
    p.add_argument("--out", help="write the table (markdown) to this file")
    p.add_argument("--worker", help=argparse.SUPPRESS)


def check_common_options(a) -> None:
    """The common options' values, before any process is launched."""
    for name in ("sizes", "threads", "ranks", "steps"):
        check_positive(f"--{name}", getattr(a, name))
    if a.warm < 0:
        raise SystemExit(f"--warm {a.warm}: must be >= 0")
    a.set = parse_set(a.set)


def run_worker(a, worker) -> bool:
    """In a worker process (--worker CASE): run the case and print its result."""
    if not a.worker:
        return False
    from cosmo_spmhd.parallel.comm import world

    report(worker(json.loads(a.worker)), world())
    return True


# ------------------------------------------------------------------ launching
def mpiexec() -> str:
    found = shutil.which("mpiexec", path=os.pathsep.join(
        [str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    if found is None:
        raise SystemExit("no mpiexec found for --ranks > 1 (pip install mpich)")
    return found


def launch(script: str, case: dict, ranks: int, threads: int) -> dict:
    """Run ``script --worker CASE`` in a fresh process (numba's thread count is fixed per
    process), under mpiexec for more than one rank; returns the worker's result."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads), OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    cmd = [sys.executable, script, "--worker", json.dumps(case)]
    if ranks > 1:
        cmd = [mpiexec(), "-n", str(ranks)] + cmd
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"{Path(script).name}: {ranks} rank(s) x {threads} thread(s), "
                         f"case {case} failed:\n{out.stderr[-4000:]}")
    line = next((x for x in reversed(out.stdout.splitlines()) if x.startswith(RESULT)), None)
    if line is None:
        raise SystemExit(f"{Path(script).name}: the worker printed no result:\n"
                         f"{out.stdout[-2000:]}")
    r = json.loads(line[len(RESULT):])
    r.update(ranks=ranks, threads=threads)
    return r


@contextmanager
def shared_directory(comm):
    """One temporary output directory for every rank: a snapshot is written collectively
    (rank 0 makes the file, the others attach to it), so the ranks must share it."""
    made = tempfile.mkdtemp(prefix="bench_") if comm.rank == 0 else None
    path = Path(comm.bcast(made))
    try:
        yield path
    finally:
        comm.barrier()
        if comm.rank == 0:
            shutil.rmtree(path, ignore_errors=True)


def report(result: dict, comm) -> None:
    if comm.rank == 0:
        print(RESULT + json.dumps(result), flush=True)


# ------------------------------------------------------------------ memory
def _status(key: str) -> int | None:
    """A /proc/self/status figure in bytes (None where /proc is not there)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def resident() -> int:
    r = _status("VmRSS")
    return r if r is not None else peak()


def peak() -> int:
    h = _status("VmHWM")
    return h if h is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def reset_peak() -> bool:
    """Reset the kernel's resident high-water mark (Linux): the peak is then the case's,
    not the warm-up's. False where it cannot be reset."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


# ------------------------------------------------------------------ stepping
def advance_until(sim, condition) -> int:
    """Simulation.run's loop body (advance: dt cut to the next output, the step, the outputs
    due) while ``condition()`` holds and the run is not done; returns the steps taken."""
    n = 0
    while not sim.done and condition():
        sim.advance()
        n += 1
    return n


def timed_steps(sim, comm, steps: int, warm: int) -> dict:
    """begin(), ``warm`` steps, then ``steps`` steps in blocks between barriers. Returns the
    median seconds per step of the blocks (the slowest rank's, since every block ends at a
    barrier), this rank's stepping wall without the barrier waits, the pass seconds over
    the timed steps, and the run variable (t, or ln a) at their start and end."""
    sim.begin()
    advance_until(sim, lambda: sim.state.step < warm)
    before = dict(sim.timers)
    n_blocks = min(BLOCKS, steps)
    sizes = [steps // n_blocks + (i < steps % n_blocks) for i in range(n_blocks)]
    t_begin, step0 = sim.state.time, sim.state.step
    blocks, local = [], 0.0
    for size in sizes:
        comm.barrier()
        t0 = time.perf_counter()
        n = advance_until(sim, lambda k=sim.state.step + size: sim.state.step < k)
        local += time.perf_counter() - t0
        comm.barrier()
        if n:
            blocks.append((time.perf_counter() - t0) / n)
    taken = sim.state.step - step0
    if taken == 0:
        raise SystemExit("no step was timed: the run ended during the warm-up steps")
    passes = {k: v - before.get(k, 0.0) for k, v in sim.timers.items()}
    return {"step_s": float(np.median(blocks)), "local_s": local, "taken": taken,
            "passes": {k: v for k, v in passes.items() if v > 0.0},
            "run_begin": t_begin, "run_end": sim.state.time}


def rank_row(sim, timing: dict, baseline: int, reset: bool) -> dict:
    """What one rank contributes: its particles, ghosts, pass seconds and memory."""
    from cosmo_spmhd.summary import TIMED_PASSES

    n_gas = sim.store.n if sim.has_gas else 0
    n_dm = sim.dm.n if sim.dm is not None else 0
    ngb = float(np.sum(sim.store.n_ngb)) if n_gas else 0.0
    passes = timing["passes"]
    return {"n_gas": n_gas, "n_dm": n_dm, "ngb_sum": ngb, "n_ghost": sim.domain.n_ghost,
            "passes": passes, "local_s": timing["local_s"],
            "outside_columns": sorted(set(passes) - set(TIMED_PASSES)),
            "peak": peak(), "baseline": baseline, "peak_reset": reset}


def combine(ranks: list[dict], timing: dict) -> dict:
    """One result from every rank's row: particle totals, pass seconds per step averaged
    over ranks, and the share of each rank's stepping wall that no timer holds."""
    steps = timing["taken"]
    n_gas = sum(r["n_gas"] for r in ranks)
    n_dm = sum(r["n_dm"] for r in ranks)
    names = sorted({k for r in ranks for k in r["passes"]})
    passes = {k: sum(r["passes"].get(k, 0.0) for r in ranks) / (len(ranks) * steps)
              for k in names}
    unattributed = [(r["local_s"] - sum(r["passes"].values())) / r["local_s"] for r in ranks]
    return {"n_gas": n_gas, "n_dm": n_dm, "n_ngb": sum(r["ngb_sum"] for r in ranks) / max(n_gas, 1),
            "step_s": timing["step_s"], "steps": steps, "passes": passes,
            "run_per_step": (timing["run_end"] - timing["run_begin"]) / steps,
            "unattributed": unattributed,
            "outside_columns": sorted({k for r in ranks for k in r["outside_columns"]}),
            "ghosts": [r["n_ghost"] for r in ranks],
            "peak_mb": max(r["peak"] for r in ranks) / 2 ** 20,
            "bytes_per_particle": sum(r["peak"] - r["baseline"] for r in ranks) / (n_gas + n_dm),
            "peak_reset": all(r["peak_reset"] for r in ranks)}


# ------------------------------------------------------------------ figures
def us_per(seconds: float, n: int) -> float:
    return seconds / n * 1e6


def ns_per_neighbour(seconds: float, r: dict) -> float:
    return seconds / (r["n_gas"] * r["n_ngb"]) * 1e9


def pass_cells(r: dict, columns) -> list[str]:
    """Table cells of the given passes: us per gas particle-step, and for the pair passes
    ns per neighbour interaction in brackets."""
    n, p = r["n_gas"], r["passes"]
    cells = []
    for k in columns:
        text = f"{us_per(p.get(k, 0.0), n):.2f}"
        if k in PAIR_PASSES:
            text += f" ({ns_per_neighbour(p.get(k, 0.0), r):.0f})"
        cells.append(text)
    return cells


def tail_cells(r: dict, other_s: float) -> str:
    """The table cells every family ends a row with: the passes outside its columns, the
    unattributed share, peak memory and memory per particle."""
    return (f"{us_per(other_s, r['n_gas']):.2f} | {100 * max(r['unattributed'], key=abs):+.1f} % | "
            f"{r['peak_mb']:.0f} | {r['bytes_per_particle']:.0f}")


def pass_list(r: dict, gravity_per_all: bool) -> str:
    """Every timed pass in us per gas particle-step (gravity per particle of any type when
    there is dark matter), the pair passes also in ns per neighbour interaction."""
    out = []
    for k, v in sorted(r["passes"].items(), key=lambda kv: -kv[1]):
        n = r["n_gas"] + r["n_dm"] if (k == "gravity" and gravity_per_all) else r["n_gas"]
        text = f"{k} {us_per(v, n):.2f}"
        if k in PAIR_PASSES:
            text += f" ({ns_per_neighbour(v, r):.0f} ns/ngb)"
        out.append(text)
    return ", ".join(out)


def coverage(r: dict) -> str:
    worst = max(r["unattributed"], key=abs)
    text = f"unattributed {100 * worst:+.1f} % of the stepping wall"
    if r["outside_columns"]:
        text += f"; timers without a statistics_ranks column: {', '.join(r['outside_columns'])}"
    return text


def memory_text(r: dict) -> str:
    note = "" if r["peak_reset"] else " (peak not reset: includes the warm-up)"
    return f"peak {r['peak_mb']:.0f} MB, {r['bytes_per_particle']:.0f} B/particle{note}"


def steps_per_unit(r: dict) -> float:
    return 1.0 / r["run_per_step"] if r["run_per_step"] > 0 else math.inf
