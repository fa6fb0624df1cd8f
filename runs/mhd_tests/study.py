"""The command line shared by the test-scene scripts of this folder: resolutions, load,
overrides, output folder; one run per resolution, in order."""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def run_study(name: str, default_n: list[int], run, describe, argv=None,
              default_load: str = "glass") -> tuple:
    """Parse the options, call ``run(n, out, load=..., overrides=..., log=...)`` for each
    resolution and print ``describe(result)`` after each; returns the results, the results
    folder, the load and the overrides."""
    p = argparse.ArgumentParser(description=f"{name} resolution study")
    p.add_argument("--n", type=int, nargs="+", default=default_n)
    p.add_argument("--load", default=default_load, choices=("glass", "lattice"))
    p.add_argument("--set", action="append", default=[], help="scene override Section:key=value")
    p.add_argument("--out", default=str(HERE / "output" / name))
    a = p.parse_args(argv)
    results = []
    for n in a.n:
        r = run(n, Path(a.out), load=a.load, overrides=a.set, log=lambda *x, **k: None)
        print(f"n = {n}: {describe(r)}", flush=True)
        results.append(r)
    results_dir = HERE / "results"
    results_dir.mkdir(exist_ok=True)
    return results, results_dir, a.load, a.set


def results_tag(overrides) -> str:
    """Suffix of a results file for scene overrides ("" for none), so that a study run with
    --set writes beside the committed default-scene results instead of over them:
    MHD:artificial_resistivity_alpha=0.5 -> "_artificial_resistivity_alpha0.5"."""
    return "".join("_" + o.split("=")[0].split(":")[-1] + o.split("=")[1] for o in overrides)


def run_scene(scene_path: Path, ics: Path, run_dir: Path, overrides=(), log=print):
    """Run a scene on an IC file; returns the finished simulation, its wall time and its
    statistics table."""
    import time

    from cosmo_spmhd.config import load_scene
    from cosmo_spmhd.engine import Simulation
    from cosmo_spmhd.io.statistics import read_statistics

    scene = load_scene(scene_path, overrides=list(overrides) + [f"InitialConditions:file_name={ics}"])
    t0 = time.perf_counter()
    sim = Simulation(scene, run_dir, log=log, progress_every=60.0)
    sim.run()
    wall = time.perf_counter() - t0
    return sim, wall, read_statistics(run_dir / scene["Statistics"].filename)


def tube_cross_cells(scene, h_growth: float = 1.0) -> int:
    """Right-state spacings across a shock tube: the cross-section must hold twice the
    largest kernel support with the pair-list skin, for smoothing lengths up to
    ``h_growth`` times those of the right state."""
    import math

    from cosmo_spmhd.kernels import Kernel

    sph = scene["SPH"]
    support = Kernel.from_name(sph.kernel).gamma * sph.resolution_eta * (1.0 + sph.neighbour_skin)
    return max(6, math.ceil(2.0 * support * h_growth))


def energy_budget(stats) -> dict:
    """Initial energies, their changes over the run and the largest relative drift of the
    total, from a statistics table of an evolved scene."""
    E0 = {k: float(np.asarray(stats[k])[0]) for k in ("E_kin", "E_therm", "E_mag_full", "E_tot")}
    d = {k: float(np.asarray(stats[k])[-1]) - E0[k] for k in E0}
    E = np.asarray(stats["E_tot"])
    i = int(np.argmax(np.abs(E - E[0])))
    return {"E0": E0, "dE_kin": d["E_kin"], "dE_therm": d["E_therm"], "dE_mag": d["E_mag_full"],
            "dE_rel": float((E[i] - E[0]) / E[0])}
