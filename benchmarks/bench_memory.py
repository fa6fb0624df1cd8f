"""Peak memory per particle of the kinematic Roberts-flow scene and the cosmological box,
and the largest box that fits in a given RAM.

    python benchmarks/bench_memory.py [--kinematic 16 24 32 48] [--cosmo 16 24 32 48]
                                      [--steps 5] [--rebuilds 1] [--max-steps 40]
                                      [--to-end] [--set SECTION:KEY=VALUE ...]
                                      [--threads 1] [--no-tracemalloc]
                                      [--out FILE.md [--append]]

(``--kinematic`` or ``--cosmo`` with no sizes leaves that scene out; ``--to-end`` runs each
case to the scene's end, or to ``--set TimeIntegration:time_end=T``, for the peak of the
clumped or clustered state; ``--append`` adds the invocation's tables to ``--out``.)

Every case runs in a fresh subprocess (serial, one rank, ``NUMBA_NUM_THREADS=--threads``):

1. imports, then a warm-up run of the same scene at the smallest size (Roberts flow at
   8^3, the cosmological box at 2 x 8^3, two steps and on to a pair-list rebuild), so
   that numba's compiled (or cached) functions, h5py, astropy and the rest are loaded
   and their one-off costs are paid;
2. the warm-up simulation is dropped, ``gc.collect()``, and the resident size then is the
   **baseline**; the kernel's peak counter (VmHWM) is reset through /proc/self/clear_refs;
3. the case: ``Simulation(scene)`` (set-up: particle load, smoothing lengths, first pass),
   then ``Simulation.run``'s loop (``begin``: the t = 0 snapshot and the statistics with
   the metrics included; then ``advance``: step and outputs due) for ``--steps`` steps and
   on until the pair list has been rebuilt ``--rebuilds`` times: a rebuild holds the old
   and the new list at once, so it sets the peak of a long run (Roberts flow at 32^3:
   +640 B/particle at the first rebuild, step 6). The **peak** is VmHWM after set-up and
   after the steps (``ru_maxrss`` where /proc is not there). The cosmological cases set
   ``Snapshots:delta_time = 1.05`` so that a snapshot, and with it a rebuild, falls due
   after ~5 steps (their particles hardly move at z = 63).

bytes/particle = (peak - baseline) / N, N = all particles (gas + dark matter). A second
subprocess per case repeats step 3 under ``tracemalloc`` (started after the baseline) for
the peak of the Python-side allocations (numpy arrays made outside numba; numba's own
allocations inside compiled functions are not traced), unless ``--no-tracemalloc``.

The scenes are the committed ones: ``runs/roberts_flow/roberts_beltrami.toml`` with
``InitialConditions:n_side = n``, and ``runs/cosmo/cosmo_2x<n>.toml`` (``cosmo_2x32.toml``
with ``Gravity:mesh_side_length = n`` where there is none) reading an IC file of 2 x n^3
particles that ``runs/cosmo/make_ics.py --layout engine`` writes into a temporary
directory. The glass loads are made (and cached) before the measured runs, so the set-up
reads them.

The fit peak = a + b N (least squares over the cases of one scene) separates the fixed
cost a (interpreter, libraries, compiled code) from the cost per particle b; the largest
box per GiB is (k GiB - a) / b particles, given as n_side^3 (kinematic) or 2 x n_side^3
(cosmological, one PM cell per particle spacing as in the committed scenes).
"""
from __future__ import annotations

import argparse
import gc
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pass_figures as pf  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
KINEMATIC_SCENE = ROOT / "runs" / "roberts_flow" / "roberts_beltrami.toml"
COSMO_DIR = ROOT / "runs" / "cosmo"
MIB = 1024.0 ** 2
GIB = 1024.0 ** 3
WARM_N = 8


# ----------------------------------------------------------------------------- probes
def _array_bytes(obj, depth: int = 4, seen: set | None = None) -> int:
    """Bytes of the distinct numpy buffers reachable from obj through attributes, dicts,
    lists and tuples (depth-limited): what the simulation holds between steps."""
    seen = set() if seen is None else seen
    if isinstance(obj, np.ndarray):
        base = obj
        while isinstance(base.base, np.ndarray):
            base = base.base
        if id(base) in seen:
            return 0
        seen.add(id(base))
        return int(base.nbytes)
    if depth <= 0 or isinstance(obj, (str, bytes, int, float, bool, type(None))):
        return 0
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, dict):
        items = obj.values()
    elif isinstance(obj, (list, tuple, set)):
        items = obj
    elif hasattr(obj, "__dict__"):
        items = vars(obj).values()
    else:
        return 0
    return sum(_array_bytes(v, depth - 1, seen) for v in items)


# ----------------------------------------------------------------------------- worker
def _scene(case: dict, n: int, ic_file: str | None, steps: int):
    from cosmo_spmhd.config import load_scene

    sets = [f"TimeIntegration:max_steps={steps}"] + list(case.get("set", []))
    if case["kind"] == "kinematic":
        return load_scene(KINEMATIC_SCENE, sets + [f"InitialConditions:n_side={n}"])
    path = COSMO_DIR / f"cosmo_2x{n}.toml"
    if not path.exists():
        path = COSMO_DIR / "cosmo_2x32.toml"
    # A step that ends at a snapshot rebuilds the pair list (engine); at z = 63 the
    # particles barely move (no rebuild in the first ~90 steps at 2 x 16^3), so the next
    # snapshot is put ~5 steps of dt_max = 0.01 in ln a after the first.
    sets += [f"InitialConditions:file_name={ic_file}", f"Gravity:mesh_side_length={n}"]
    return load_scene(path, sets if case.get("to_end") else sets + ["Snapshots:delta_time=1.05"])


def _simulate(case: dict, n: int, ic_file: str | None, max_steps: int, out_dir: str):
    from cosmo_spmhd.engine import Simulation

    return Simulation(_scene(case, n, ic_file, max_steps), out_dir, log=lambda *a, **k: None)


def _advance(sim, steps: int, rebuilds: int, to_end: bool = False) -> None:
    """Simulation.run's loop (begin, then advance) for ``steps`` steps, continued until the
    pair list has been rebuilt ``rebuilds`` times after set-up (a rebuild holds the old and
    the new list at once: the peak of a long run), at most the scene's max_steps; with
    ``to_end`` to the scene's end instead. The caller calls ``sim.finish()``."""
    st = sim.state
    sim.begin()
    builds0 = st.list_builds
    while not sim.done and (to_end or st.step < steps or st.list_builds - builds0 < rebuilds):
        sim.advance()


def worker(case: dict) -> dict:
    import cosmo_spmhd.engine  # noqa: F401  (imports before the warm-up, as a run does)

    with tempfile.TemporaryDirectory() as d:
        warm = _simulate(case, WARM_N, case.get("warm_ic"), case["max_steps"],
                         os.path.join(d, "warm"))
        _advance(warm, 2, case["rebuilds"])
        warm.finish()
        del warm
    gc.collect()
    baseline = pf.resident()
    trace = case.get("tracemalloc", False)
    if trace:
        import tracemalloc

        tracemalloc.start()
    reset = pf.reset_peak()
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        # To the end, --max-steps does not cap the steps (max_steps 0: unlimited).
        sim = _simulate(case, case["n"], case.get("ic"),
                        0 if case.get("to_end") else case["max_steps"], os.path.join(d, "run"))
        t_setup = time.perf_counter() - t0
        peak_setup = pf.peak()
        builds0 = sim.state.list_builds
        t0 = time.perf_counter()
        _advance(sim, case["steps"], case["rebuilds"], case.get("to_end", False))
        t_run = time.perf_counter() - t0
        peak = pf.peak()
        st = sim.state
        n_gas = sim.store.n if sim.has_gas else 0
        n_dm = sim.dm.n if sim.dm is not None else 0
        held = _array_bytes(sim)
        store = sum(a.nbytes for a in sim.store.arrays.values()) if sim.has_gas else 0
        if sim.dm is not None:
            store += sum(a.nbytes for a in sim.dm.arrays.values())
        pairs = _array_bytes(sim.pairs) if sim.pairs is not None else 0
        n_pairs = sim.pairs.n_pairs if sim.pairs is not None else 0
        r = {"t_end": float(st.time if sim.cosmology is None else 1.0 / math.exp(st.time) - 1.0),
             "baseline": baseline, "peak_setup": peak_setup, "peak": peak,
             "peak_reset": reset, "n_gas": n_gas, "n_dm": n_dm, "held": held,
             "store": store, "pairs": pairs, "n_pairs": n_pairs,
             "builds": st.list_builds - builds0, "steps": st.step,
             "t_setup": t_setup, "t_run": t_run}
        if trace:
            r["trace_peak"] = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
        # After the measurements: a run's final snapshot is not part of the figures.
        sim.finish()
    return r


# ----------------------------------------------------------------------------- driver
def _run_worker(case: dict, threads: int) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads), OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    cmd = [sys.executable, __file__, "--worker", json.dumps(case)]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"bench_memory: case {case} failed:\n{out.stderr[-4000:]}")
    line = next(x for x in reversed(out.stdout.splitlines()) if x.startswith("RESULT "))
    return json.loads(line[len("RESULT "):])


def _prepare(kinematic, cosmo, tmp: Path, threads: int) -> dict:
    """Glass loads into the cache and the cosmological IC files; returns {n: ic path}."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    if kinematic:
        from cosmo_spmhd.config import load_scene

        sph = load_scene(KINEMATIC_SCENE)["SPH"]
        code = ("import math, sys; from ics.glass import glass\n"
                "for n in map(int, sys.argv[1:]):\n"
                f"    glass(n, 2 * math.pi, kernel={sph.kernel!r}, eta={sph.resolution_eta!r})\n")
        subprocess.run([sys.executable, "-c", code, str(WARM_N), *map(str, kinematic)],
                       env=env, check=True)
    ics = {}
    for n in ([WARM_N] + list(cosmo)) if cosmo else []:
        path = tmp / f"ics_2x{n}.hdf5"
        subprocess.run([sys.executable, str(COSMO_DIR / "make_ics.py"), "--n", str(n),
                        "--layout", "engine", "--output", str(path)],
                       env=env, check=True, capture_output=True)
        ics[n] = str(path)
    return ics


def _fit(rows):
    """Least-squares peak = a + b N over rows (bytes); a, b and their standard errors."""
    N = np.array([r["N"] for r in rows], float)
    y = np.array([r["peak"] for r in rows], float)
    A = np.vstack([np.ones_like(N), N]).T
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    a, b = coef
    err = (np.nan, np.nan)
    if len(rows) > 2:
        res = y - A @ coef
        s2 = float(res @ res) / (len(rows) - 2)
        cov = s2 * np.linalg.inv(A.T @ A)
        err = (math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1]))
    return float(a), float(b), err


def _limit(a: float, b: float, gib: float, species: int) -> tuple[int, int]:
    """Largest particle count and n_side with a + b N <= gib GiB (N = species n_side^3)."""
    n_max = (gib * GIB - a) / b
    side = int(math.floor((max(n_max, 0.0) / species) ** (1.0 / 3.0) + 1e-9))
    while species * (side + 1) ** 3 <= n_max:
        side += 1
    while side > 0 and species * side ** 3 > n_max:
        side -= 1
    return int(n_max), side


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kinematic", type=int, nargs="*", default=[16, 24, 32, 48],
                   help="n_side of the Roberts-flow cases (n_side^3 particles)")
    p.add_argument("--cosmo", type=int, nargs="*", default=[16, 24, 32, 48],
                   help="n_side of the cosmological cases (2 x n_side^3 particles)")
    p.add_argument("--steps", type=int, default=5, help="steps after set-up, at least")
    p.add_argument("--rebuilds", type=int, default=1,
                   help="go on stepping until the pair list has been rebuilt this often")
    p.add_argument("--max-steps", type=int, default=40, help="cap on the steps of a case")
    p.add_argument("--threads", type=int, default=1, help="NUMBA_NUM_THREADS of each case")
    p.add_argument("--no-tracemalloc", action="store_true",
                   help="skip the second, traced subprocess per case")
    p.add_argument("--to-end", action="store_true",
                   help="run each case to the scene's end (time_end, a_end) instead")
    p.add_argument("--set", action="append", default=[], metavar="SECTION:KEY=VALUE",
                   help="scene override for every case (e.g. TimeIntegration:time_end=15)")
    p.add_argument("--out")
    p.add_argument("--append", action="store_true",
                   help="add this invocation's tables to --out as a section")
    p.add_argument("--worker")
    a = p.parse_args()
    if a.worker:
        print("RESULT " + json.dumps(worker(json.loads(a.worker))), flush=True)
        return 0

    t_start = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        ics = _prepare(a.kinematic, a.cosmo, Path(tmp), a.threads)
        cases = [{"kind": "kinematic", "n": n} for n in a.kinematic] + \
                [{"kind": "cosmo", "n": n, "ic": ics[n], "warm_ic": ics[WARM_N]} for n in a.cosmo]
        for case in cases:
            case.update(steps=a.steps, rebuilds=a.rebuilds, max_steps=a.max_steps,
                        to_end=a.to_end, set=a.set)
            r = _run_worker(case, a.threads)
            if not a.no_tracemalloc:
                r["trace_peak"] = _run_worker(dict(case, tracemalloc=True), a.threads)["trace_peak"]
            r.update(kind=case["kind"], n_side=case["n"], N=r["n_gas"] + r["n_dm"])
            rows.append(r)
            print(_line(r), flush=True)
    wall = time.perf_counter() - t_start
    fits = {}
    for kind, species in (("kinematic", 1), ("cosmo", 2)):
        sub = [r for r in rows if r["kind"] == kind]
        if len(sub) >= 2:
            fits[kind] = (species,) + _fit(sub)
            s, fa, fb, (ea, eb) = fits[kind]
            print(f"{kind}: peak = {fa / MIB:.1f} MiB + {fb:.0f} B x N"
                  f" (+/- {ea / MIB:.1f} MiB, {eb:.0f} B)")
            for gib in (1, 24):
                n_max, side = _limit(fa, fb, gib, s)
                box = f"{side}^3" if s == 1 else f"2 x {side}^3"
                print(f"  {gib:2d} GiB: N <= {n_max:.3g} ({box})")
    cmd = "python benchmarks/bench_memory.py " + " ".join(sys.argv[1:])
    if a.out:
        text = _report(rows, fits, a, cmd, wall)
        if a.append and Path(a.out).exists():
            text = Path(a.out).read_text().rstrip("\n") + "\n\n" + text
        Path(a.out).write_text(text)
    print(f"total {wall:.0f} s")
    return 0


NAMES = {"kinematic": "Roberts flow I (roberts_beltrami.toml)",
         "cosmo": "cosmological box (cosmo_2x<n>.toml)"}


def _row_limits(r) -> str:
    """Largest box in 1 and 24 GiB with a = this row's baseline, b = its bytes/particle."""
    sp = 1 if r["kind"] == "kinematic" else 2
    b = (r["peak"] - r["baseline"]) / r["N"]
    cells = []
    for gib in (1, 24):
        _, side = _limit(r["baseline"], b, gib, sp)
        cells.append(f"{side}^3" if sp == 1 else f"2 x {side}^3")
    return " / ".join(cells)


def _line(r) -> str:
    tr = f", traced {r['trace_peak'] / MIB:.1f} MiB" if "trace_peak" in r else ""
    return (f"{r['kind']:9s} n_side={r['n_side']:3d} N={r['N']:7d}: baseline "
            f"{r['baseline'] / MIB:.1f} MiB, set-up peak {r['peak_setup'] / MIB:.1f}, run peak "
            f"{r['peak'] / MIB:.1f} MiB -> {(r['peak'] - r['baseline']) / r['N']:.0f} B/particle"
            f"; held arrays {r['held'] / r['N']:.0f} B/particle{tr} ({r['steps']} steps, "
            f"{r['builds']} pair-list builds, "
            f"{r['t_setup']:.1f} + {r['t_run']:.1f} s); 1 / 24 GiB: {_row_limits(r)}"
            + ("" if r["peak_reset"] else " [peak counter not reset: includes the warm-up]"))


METHOD = ("Baseline: resident size after imports and a warm-up run of the same scene at "
          "the smallest size (compiled code loaded), that run dropped. Peak: the process's "
          "resident high-water mark (VmHWM, reset after the baseline) over set-up and the "
          "steps. bytes/particle = (peak - baseline) / N, N all particles (gas + dark "
          "matter). Held arrays: the numpy buffers the simulation holds after the steps "
          "(particle fields, pair list, PM mesh, ...); particle fields and the pair list are "
          "parts of it. Traced: tracemalloc's peak of the Python-side allocations in a second "
          "run of the case (numba's allocations inside compiled functions are not traced). "
          "Every case is a fresh serial process (one rank).")


def _report(rows, fits, a, cmd, wall) -> str:
    kinds = " and ".join(dict.fromkeys(
        "Roberts flow I" if r["kind"] == "kinematic" else "cosmological box" for r in rows))
    mode = ((f"run to the end ({', '.join(a.set)})" if a.set else "run to the scene's end")
            if a.to_end else
            f"at least {a.steps} steps and on to {a.rebuilds} pair-list rebuild(s)")
    L = [] if a.append else ["# Peak memory per particle (bench_memory.py)", "", METHOD, ""]
    L += [f"## {kinds}: {mode}", "",
          f"`{cmd}` ({wall:.0f} s in all; NUMBA_NUM_THREADS={a.threads}"
          + (f"; overrides {', '.join(a.set)}" if a.set else "") + ").", "",
          "| scene | n_side | N | ends at | baseline MiB | set-up peak MiB | peak RSS MiB | "
          "bytes/particle | held arrays B/particle | particle fields B/particle | "
          "pair list B/particle (pairs per gas particle) | traced peak MiB | steps (rebuilds) | "
          "set-up s | steps s | largest box in 1 / 24 GiB at this row's baseline and B/particle |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        kin = r["kind"] == "kinematic"
        nm = "Roberts flow I" if kin else "cosmological"
        side = f"{r['n_side']}^3" if kin else f"2 x {r['n_side']}^3"
        end = f"t = {r['t_end']:.3g}" if kin else f"z = {r['t_end']:.3g}"
        pairs = (f"{r['pairs'] / r['N']:.0f} ({r['n_pairs'] / max(r['n_gas'], 1):.0f})"
                 if r["n_pairs"] else "-")
        tr = f"{r['trace_peak'] / MIB:.1f}" if "trace_peak" in r else "-"
        L.append(f"| {nm} | {side} | {r['N']} | {end} | {r['baseline'] / MIB:.1f} | "
                 f"{r['peak_setup'] / MIB:.1f} | {r['peak'] / MIB:.1f} | "
                 f"{(r['peak'] - r['baseline']) / r['N']:.0f} | {r['held'] / r['N']:.0f} | "
                 f"{r['store'] / r['N']:.0f} | {pairs} | {tr} | {r['steps']} ({r['builds']}) | "
                 f"{r['t_setup']:.1f} | {r['t_run']:.1f} | {_row_limits(r)} |")
    if fits:
        L += ["", "Fit peak = a + b N (least squares over the rows of each scene; +/- its "
              "standard errors) and the largest box, (k GiB - a) / b particles:", "",
              "| scene | a (fixed) MiB | b B/particle | particles per GiB (1 / b) | "
              "largest box in 1 GiB | largest box in 24 GiB |", "|---|---|---|---|---|---|"]
        for kind, (sp, fa, fb, (ea, eb)) in fits.items():
            cells = []
            for gib in (1, 24):
                n_max, side = _limit(fa, fb, gib, sp)
                box = f"{side}^3" if sp == 1 else f"2 x {side}^3"
                cells.append(f"{n_max:.3g} particles ({box})")
            err_a = f" +/- {ea / MIB:.1f}" if not math.isnan(ea) else ""
            err_b = f" +/- {eb:.0f}" if not math.isnan(eb) else ""
            L.append(f"| {NAMES[kind]} | {fa / MIB:.1f}{err_a} | {fb:.0f}{err_b} | "
                     f"{GIB / fb:.3g} | {cells[0]} | {cells[1]} |")
    L.append("")
    return "\n".join(L)


if __name__ == "__main__":
    sys.exit(main())
