"""Speed of the cosmological gas + dark-matter step per pass, and of the whole run to a z.

The step is comoving SPHENIX + direct induction under PM gravity, on 1 and 2 ranks:

    python benchmarks/bench_cosmo.py [--sizes 16 32] [--threads 1] [--ranks 1 2]
                                     [--steps 20] [--warm 3] [--to-z Z]
                                     [--scene runs/cosmo/cosmo_2x16.toml] [--mesh-per-side 1]
                                     [--outputs off|scene] [--oversubscribe]
                                     [--set SECTION:KEY=VALUE ...] [--out FILE.md]

The scene is the committed 2 x n^3 box (runs/cosmo/cosmo_2x16.toml: 150 Mpc, FLAMINGO,
z = 63, Wendland C2 at eta 1.4, PM on one cell per particle spacing, global step) reading
an IC file of 2 x n^3 particles that make_ics.py's defaults give (2LPT, seed 1, Beltrami
seed), written once per size into a temporary directory, at the scene's a_begin;
``Gravity:mesh_side_length`` is ``--mesh-per-side`` x n (the production scenes, P3M with
time bins, use 3: ``--scene runs/cosmo/cosmo_2x64.toml --mesh-per-side 3``; with time
bins a "step" is a top step, so the per particle-step figures count every gas particle
once per top step whether it was active or not).

Per configuration, in a fresh process (``mpiexec -n R`` for R ranks): a warm-up run at
2 x 8^3, the memory baseline, the case's set-up, ``--warm`` steps, then ``--steps`` steps
in 5 blocks between barriers, each ``advance()`` as ``Simulation.run`` takes it. With
``--outputs off`` (the default) no statistics line or snapshot falls due inside them
(begin() still writes the ones at a_begin); ``--outputs scene`` keeps the scene's cadences,
so the statistics pass and the metrics are timed as a run pays them. Printed: seconds per
step (median block, slowest rank), us per gas particle-step over all passes and per pass
(gravity per particle of either type), ns per neighbour interaction (the density pass's
gather count), steps per unit ln a, peak memory and (peak - baseline) per particle, and
the share of the stepping wall no engine timer holds. ``--to-z Z`` then goes on stepping
to z = Z (``Cosmology:a_end`` = 1 / (1 + Z)) and reports the whole run's wall from the
start of the set-up to ``finish()``, steps and mean dln a per step.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pass_figures as pf  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENE = ROOT / "runs" / "cosmo" / "cosmo_2x16.toml"
BOX_MPC = 150.0   # the committed scenes' box (their softenings are set for it)
WARM_N = 8
# A ratio of scale factors no run of the benchmark reaches: no output falls due.
NEVER = 1e6


def mesh_side(n: int, per_side: float) -> int:
    m = int(round(per_side * n))
    if m < 4 or m % 2:
        raise SystemExit(f"--mesh-per-side {per_side} at n = {n}: mesh side {m} must be even "
                         "and >= 4")
    return m


def scene(case: dict, n: int, ic: str, max_steps: int, outputs: str):
    from cosmo_spmhd.config import load_scene

    sets = [f"InitialConditions:file_name={json.dumps(ic)}",
            f"Gravity:mesh_side_length={mesh_side(n, case['mesh_per_side'])}",
            f"TimeIntegration:max_steps={max_steps}"]
    if outputs == "off":
        sets += [f"Snapshots:delta_time={NEVER}", f"Statistics:delta_time={NEVER}"]
    if case.get("to_z") is not None:
        sets.append(f"Cosmology:a_end={1.0 / (1.0 + case['to_z'])!r}")
    return load_scene(case["scene"], sets + case["set"])


# ------------------------------------------------------------------ initial conditions
def write_ics(path: Path, n: int, a_begin: float) -> str:
    """make_ics.py --layout engine with its defaults, at the scene's starting redshift."""
    from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
    from ics.cosmological import ICParameters, make_cosmological_ics
    from ics.ic_file import write_cosmological_initial_conditions

    if n % 2:
        raise SystemExit(f"--sizes {n}: the cosmological ICs need an even n")
    p = ICParameters(box=BOX_MPC, n=n, z_start=1.0 / a_begin - 1.0)
    write_cosmological_initial_conditions(path, make_cosmological_ics(Cosmology(FLAMINGO), p))
    return str(path)


def scene_start(a) -> tuple[float, bool]:
    """a_begin of the scene (the ICs' redshift) and whether it steps on time bins; a bad
    --scene or --set fails here, before any process is launched."""
    from cosmo_spmhd.config import load_scene

    try:
        s = load_scene(a.scene, a.set)
    except ValueError as err:
        raise SystemExit(f"bench_cosmo: {err}") from None
    if not s["Scheme"].cosmology:
        raise SystemExit(f"--scene {a.scene}: not a cosmological scene (Scheme:cosmology)")
    a_begin = s["Cosmology"].a_begin
    if a.to_z is not None and not 1.0 / (1.0 + a.to_z) > a_begin:
        raise SystemExit(f"--to-z {a.to_z}: must be below the scene's z_start "
                         f"{1.0 / a_begin - 1.0:.6g}")
    return a_begin, s["TimeBins"].scheme == "bins"


# ------------------------------------------------------------------ worker
def worker(case: dict) -> dict:
    import gc

    from cosmo_spmhd.engine import Simulation
    from cosmo_spmhd.parallel.comm import world

    comm = world()
    quiet = lambda *a, **k: None  # noqa: E731
    with pf.shared_directory(comm) as d:
        warm = Simulation(scene(dict(case, to_z=None), WARM_N, case["warm_ic"], 2, "off"),
                          d / "warm", comm=comm, log=quiet)
        warm.begin()
        pf.advance_until(warm, lambda: True)
        warm.finish()
        del warm
    gc.collect()
    baseline = pf.resident()
    reset = pf.reset_peak()
    to_z = case.get("to_z") is not None
    with pf.shared_directory(comm) as d:
        t0 = time.perf_counter()
        sim = Simulation(scene(case, case["n"], case["ic"],
                               0 if to_z else case["warm"] + case["steps"], case["outputs"]),
                         d / "run", comm=comm, log=quiet)
        setup_s = comm.max(time.perf_counter() - t0)
        timing = pf.timed_steps(sim, comm, case["steps"], case["warm"])
        rows = comm.gather(pf.rank_row(sim, timing, baseline, reset))
        z_timed = [1.0 / math.exp(timing[k]) - 1.0 for k in ("run_begin", "run_end")]
        whole = None
        if to_z:
            pf.advance_until(sim, lambda: True)
            sim.finish()
            wall = time.perf_counter() - t0
            # The timers start inside the constructor: the share of the whole run they miss.
            missed = comm.max((wall - sum(sim.timers.values())) / wall)
            whole = {"wall_s": comm.max(wall), "steps": sim.state.step, "unattributed": missed,
                     "z_end": 1.0 / math.exp(sim.state.time) - 1.0}
        else:
            sim.finish()
    r = pf.combine(rows, timing)
    r.update(n_side=case["n"], setup_s=setup_s, z_timed=z_timed, whole=whole,
             mesh=mesh_side(case["n"], case["mesh_per_side"]))
    return r


# ------------------------------------------------------------------ report
def line(r: dict) -> str:
    n_all = r["n_gas"] + r["n_dm"]
    grav = r["passes"].get("gravity", 0.0)
    sph = r["step_s"] - grav
    text = (f"2 x {r['n_side']}^3 (mesh {r['mesh']}) {r['ranks']} rank(s) x {r['threads']} "
            f"thread(s), timed z {r['z_timed'][0]:.3g} -> {r['z_timed'][1]:.3g}: "
            f"{r['step_s']:.4f} s/step, "
            f"{pf.us_per(r['step_s'], r['n_gas']):.2f} us/gas-particle-step "
            f"({pf.us_per(sph, r['n_gas']):.2f} without gravity; "
            f"{pf.ns_per_neighbour(sph, r):.1f} ns/neighbour-step, n_ngb={r['n_ngb']:.0f}), "
            f"gravity {pf.us_per(grav, n_all):.2f} us/particle-step, "
            f"{pf.steps_per_unit(r):.1f} steps per unit ln a; {pf.memory_text(r)}; "
            f"{pf.coverage(r)}\n    per pass [us/gas-particle-step; gravity per particle]: "
            f"{pf.pass_list(r, True)}")
    w = r["whole"]
    if w is not None:
        text += (f"\n    whole run to z = {w['z_end']:.3g}: {w['wall_s']:.1f} s wall "
                 f"(set-up {r['setup_s']:.1f} s), {w['steps']} steps, unattributed "
                 f"{100 * w['unattributed']:+.1f} % of its wall")
    return text


COLUMNS = ("density", "gradient", "induction", "hydro_force", "neighbours", "ghosts",
           "migration", "force", "kick", "drift")


def table(rows: list[dict], a, bins: bool) -> str:
    step = "top step (time bins)" if bins else "step"
    head = (f"Cosmological box ({Path(a.scene).name}, 2 x n^3 gas + dark matter, "
            f"outputs {a.outputs}), {a.steps} timed {step}s after {a.warm} from the scene's "
            "z_start; "
            f"per pass in us per gas particle-{step} (ns per neighbour interaction), gravity "
            "per particle of either type.\n\n"
            "| N | mesh | ranks x threads | z timed | neighbours | s/step | us per gas "
            "particle-step | gravity us per particle | ns per neighbour-step (SPH) | steps "
            "per unit ln a | " + " | ".join(COLUMNS) + " | other | unattributed | peak MB | "
            "B/particle | whole run |\n"
            "|" + "---|" * (15 + len(COLUMNS)) + "\n")
    out = []
    for r in rows:
        n, p = r["n_gas"], r["passes"]
        grav = p.get("gravity", 0.0)
        cells = pf.pass_cells(r, COLUMNS)
        other = sum(v for k, v in p.items() if k not in COLUMNS + ("gravity",))
        w = r["whole"]
        whole = "-" if w is None else f"z {w['z_end']:.3g}: {w['wall_s']:.1f} s, {w['steps']} steps"
        out.append(f"| 2 x {r['n_side']}^3 | {r['mesh']} | {r['ranks']} x {r['threads']} | "
                   f"{r['z_timed'][0]:.3g} - {r['z_timed'][1]:.3g} | {r['n_ngb']:.0f} | "
                   f"{r['step_s']:.4f} | {pf.us_per(r['step_s'], n):.2f} | "
                   f"{pf.us_per(grav, n + r['n_dm']):.2f} | "
                   f"{pf.ns_per_neighbour(r['step_s'] - grav, r):.1f} | "
                   f"{pf.steps_per_unit(r):.1f} | "
                   + " | ".join(cells) + f" | {pf.tail_cells(r, other)} | {whole} |")
    return head + "\n".join(out) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[16, 32],
                   help="particles per side and species (2 x n^3; even)")
    pf.add_common_options(p, threads_default=[1])
    p.add_argument("--to-z", type=float, help="then run on to this redshift and time the whole run")
    p.add_argument("--scene", default=str(DEFAULT_SCENE), help="a cosmological scene file")
    p.add_argument("--mesh-per-side", type=float, default=1.0,
                   help="PM mesh cells per particle spacing (Gravity:mesh_side_length / n)")
    p.add_argument("--outputs", choices=("off", "scene"), default="off",
                   help="statistics and snapshots: none in the steps, or the scene's cadences")
    a = p.parse_args()
    if pf.run_worker(a, worker):
        return 0
    pf.check_common_options(a)
    if not Path(a.scene).is_file():
        raise SystemExit(f"--scene {a.scene}: no such file")
    a.scene = str(Path(a.scene).resolve())
    odd = [n for n in a.sizes if n % 2]
    if odd:
        raise SystemExit(f"--sizes {' '.join(map(str, odd))}: the cosmological ICs need an "
                         "even n (two offset lattices of n^3)")
    for n in a.sizes + [WARM_N]:
        mesh_side(n, a.mesh_per_side)
    a_begin, bins = scene_start(a)
    configs = pf.configurations(a.ranks, a.threads, a.oversubscribe)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        warm_ic = write_ics(Path(tmp) / f"ics_2x{WARM_N}.hdf5", WARM_N, a_begin)
        for n in a.sizes:
            ic = write_ics(Path(tmp) / f"ics_2x{n}.hdf5", n, a_begin)
            for ranks, threads in configs:
                case = {"n": n, "ic": ic, "warm_ic": warm_ic, "scene": a.scene,
                        "mesh_per_side": a.mesh_per_side, "steps": a.steps, "warm": a.warm,
                        "to_z": a.to_z, "outputs": a.outputs, "set": a.set}
                r = pf.launch(os.path.abspath(__file__), case, ranks, threads)
                rows.append(r)
                print(line(r), flush=True)
    if a.out:
        Path(a.out).write_text(table(rows, a, bins))
    return 0


if __name__ == "__main__":
    sys.exit(main())
