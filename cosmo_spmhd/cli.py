"""Command line: ``cosmo-spmhd run|report|analyse|bench ...``.

``cosmo-spmhd run`` with no scene runs the embedded default scene (a short
Roberts flow I run) and prints its measured growth rate next to the exact one.
"""
from __future__ import annotations

import argparse
import sys
import time
from importlib import resources
from pathlib import Path

DEFAULT_SCENE = "roberts_default.toml"


def _set_threads(n: int | None) -> None:
    if n:
        import numba

        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


def _load(scene_path: str | None, overrides: list[str]):
    from .config import load_scene, load_scene_text

    if scene_path is None:
        text = resources.files("cosmo_spmhd.scenes").joinpath(DEFAULT_SCENE).read_text()
        return load_scene_text(text, name=f"<embedded {DEFAULT_SCENE}>", overrides=overrides)
    return load_scene(scene_path, overrides=overrides)


def cmd_run(args) -> int:
    from .parallel.comm import world
    from .parallel.failure import abort_on_error

    comm = world()
    with abort_on_error(comm):
        return _run(args, comm)


def _run(args, comm) -> int:
    from .config import SceneError
    from .engine import Simulation, SimulationError
    from .run_control import EXIT_RESTARTABLE

    _set_threads(args.threads)
    # Errors found by every rank alike are printed once.
    say = (lambda m: print(m, file=sys.stderr)) if comm.rank == 0 else (lambda m: None)
    try:
        scene = _load(args.scene, args.set or [])
    except (SceneError, FileNotFoundError) as err:
        say(f"cosmo-spmhd: {err}")
        return 2
    out = Path(args.output_dir or ("output_default" if args.scene is None
                                   else Path(args.scene).with_suffix("").name + "_output"))
    from .run_record import record_invocation

    t0 = time.perf_counter()  # the cost includes the set-up (initial conditions, restart)
    try:
        sim = Simulation(scene, out, restart=args.restart, comm=comm)
    except SimulationError as err:
        say(f"cosmo-spmhd: run stopped: {err}")
        return 3
    n_total = comm.sum(sim.n_local)
    ranks = f" on {comm.size} ranks" if comm.size > 1 else ""
    physics = "gravity only (dark matter, PM)"
    if sim.has_gas:
        physics = f"kernel {sim.kernel.name}, eta_MHD {sim.mhd.eta:g}" + \
            (" (floor of the OW-adaptive eta)" if sim.mhd.adaptive is not None else "")
    sim.log(f"scene {scene.path}: {n_total} particles{ranks}, {physics}, output in {out}")
    step0 = sim.state.step
    try:
        sim.run()
    except SimulationError as err:
        # A stopped run still cost something: the report of a sweep charges it.
        record_invocation(out, sim, wall=time.perf_counter() - t0, step_begin=step0,
                          restart=args.restart)
        say(f"cosmo-spmhd: run stopped: {err}")
        return 3
    record_invocation(out, sim, wall=time.perf_counter() - t0, step_begin=step0,
                      restart=args.restart)
    if sim.state.stopped:
        say(f"cosmo-spmhd: run stopped early ({sim.state.stopped}); continue with "
            f"--restart {sim.state.restart_file}")
        return EXIT_RESTARTABLE
    if comm.rank == 0 and scene["Scheme"].velocity == "prescribed":
        _report_growth(scene, out)
    return 0


def _report_growth(scene, out: Path) -> None:
    """Growth rate over the scene's window next to the exact eigenvalue reference."""
    from .analysis.growth import best_frequency, growth_from_output

    ti = scene["TimeIntegration"]
    g = scene["GrowthRate"]
    t0 = g.window_begin or ti.time_begin + (ti.time_end - ti.time_begin) / 3
    t1 = min(g.window_end or ti.time_end, ti.time_end)
    if t1 <= t0:
        print(f"growth rate not measured: the run ends at t = {ti.time_end:g}, before the "
              f"window GrowthRate:window_begin = {t0:g} starts")
        return
    pv = scene["PrescribedVelocity"]
    eta = scene["MHD"].resistive_eta
    res = growth_from_output(out, (t0, t1), oscillatory=g.oscillatory)
    if g.oscillatory:
        omega, omega_err, method = best_frequency(res)
        line = (f"growth rate over t in [{t0:g}, {t1:g}] (peaks of ln B_rms): gamma = {res.gamma:.5f} "
                f"+/- {res.gamma_err:.5f}; frequency omega = {omega:.4f} +/- {omega_err:.4f} ({method})")
    else:
        line = (f"growth rate over t in [{t0:g}, {t1:g}]: gamma = {res.gamma:.5f} "
                f"+/- {res.delta_gamma:.5f} (eq. 42)")
    from .analysis.reference import REPORT_ETA_MIN

    exact, exact_label = None, "exact"
    if eta < REPORT_ETA_MIN:
        line += (f";  no exact reference printed for eta = {eta:g} < {REPORT_ETA_MIN:g} "
                 "(python -m cosmo_spmhd.analysis.reference computes it with a larger truncation)")
    elif pv.flow == "roberts":
        from .analysis.reference import roberts_growth_rate

        exact = roberts_growth_rate(eta, v0=pv.v0, w0=pv.w0, k0=pv.k0)
        exact_label = "exact eigenvalue"
        line += f";  exact (Fourier-Galerkin eigenvalue, kz = 1): {exact:.5f}"
        ic = scene["InitialConditions"]
        if ic.magnetic_field == "beltrami" and pv.k0 == 1.0 and ic.beltrami_k <= 3:
            from .analysis.reference import roberts_beltrami_window_growth

            # The seed's decaying modes still bend ln B_rms in a finite window.
            w = roberts_beltrami_window_growth(eta, (t0, t1), k=ic.beltrami_k, v0=pv.v0, w0=pv.w0)
            line += f"; exact for this seed over the same window: {w:.5f}"
            exact, exact_label = w, "exact for this seed and window"
    elif eta > 0 and pv.k0 == 1.0:
        from .analysis.reference import abc_growth_rate_and_frequency

        gam, om = abc_growth_rate_and_frequency(eta, A=pv.A, B=pv.B, C=pv.C)
        line += f";  exact (Fourier-Galerkin eigenvalue): gamma = {gam:.5f}, omega = {om:.4f}"
        exact, exact_label = gam, "exact eigenvalue"
    print(line)
    from .analysis.growth_plot import plot_growth

    print(f"plot of ln B_rms(t), the fit and the exact slope: "
          f"{plot_growth(out, (t0, t1), res.gamma, exact, exact_label=exact_label)}")


def cmd_analyse(args) -> int:
    if args.what == "growth":
        from .analysis.growth import main_growth

        try:
            return main_growth(args.rest)
        except (ValueError, KeyError, FileNotFoundError) as err:
            # A window with too few samples or maxima, a missing column or file: say which.
            print(f"cosmo-spmhd analyse growth: {err}", file=sys.stderr)
            return 2
    if args.what == "map":
        from .analysis.maps import main_map

        return main_map(args.rest)
    if args.what == "timeseries":
        from .analysis.maps import main_timeseries

        return main_timeseries(args.rest)
    print(f"cosmo-spmhd analyse: unknown analysis {args.what!r}; allowed: growth, map, timeseries",
          file=sys.stderr)
    return 2


def cmd_report(args) -> int:
    from .analysis.work_precision import main_report

    return main_report(args.rest)


BENCH_FAMILIES = {"kinematic": "speed of the kinematic step, per pass",
                  "memory": "peak memory per particle, largest box per GiB",
                  "mpi": "speed-up of 2 ranks over 1 on slabs",
                  "pm": "one PM gravity solve on 1 and 2 ranks",
                  "gravity": "P3M gravity (mesh + pairs) on a clustered load, 1 and 2 ranks",
                  "full": "full SPMHD step (SPHENIX + induction) on a magnetised box, per pass",
                  "cosmo": "cosmological gas + dark-matter step per pass, 1 and 2 ranks, to a z"}
# The scripts are not part of the installed package: they live in the checkout that an
# editable install points at, next to the package directory.
BENCH_DIR = Path(__file__).resolve().parent.parent / "benchmarks"


def cmd_bench(args) -> int:
    script = BENCH_DIR / f"bench_{args.family}.py"
    if not script.is_file():
        print(f"cosmo-spmhd bench: {script} not found: the benchmarks are in the git "
              "checkout, not in the installed package (install the checkout with pip install -e)",
              file=sys.stderr)
        return 2
    import importlib

    # In this process, as `python benchmarks/bench_<family>.py` would run it: the script's
    # directory first on sys.path (bench_mpi imports bench_kinematic) and its options in
    # sys.argv, where its argparse reads them; its workers re-run the script file itself.
    sys.path.insert(0, str(BENCH_DIR))
    sys.argv = [f"cosmo-spmhd bench {args.family}", *args.rest]
    return importlib.import_module(script.stem).main()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="cosmo-spmhd", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene (default: the embedded Roberts flow scene)")
    r.add_argument("scene", nargs="?", help="scene TOML file")
    r.add_argument("--set", action="append", metavar="Section:key=value",
                   help="override a parameter (repeatable)")
    r.add_argument("--output-dir", help="output directory")
    r.add_argument("--restart", metavar="SNAPSHOT", help="continue from this snapshot")
    r.add_argument("--threads", type=int, help="numba threads")
    r.set_defaults(func=cmd_run)
    w = sub.add_parser("report", help="run a sweep (resumable) and write its work-precision "
                                      "report: cosmo-spmhd report SWEEP.toml [--report-only]")
    w.add_argument("rest", nargs=argparse.REMAINDER)
    w.set_defaults(func=cmd_report)
    a = sub.add_parser("analyse", help="analyse outputs: growth, map, timeseries")
    a.add_argument("what")
    a.add_argument("rest", nargs=argparse.REMAINDER)
    a.set_defaults(func=cmd_analyse)
    b = sub.add_parser("bench", help="run a benchmark of benchmarks/: "
                                     + ", ".join(BENCH_FAMILIES),
                       description="Run benchmarks/bench_FAMILY.py with the options given "
                                   "after FAMILY (cosmo-spmhd bench FAMILY --help lists them).")
    b.add_argument("family", choices=list(BENCH_FAMILIES), metavar="FAMILY",
                   help="; ".join(f"{k}: {v}" for k, v in BENCH_FAMILIES.items()))
    b.add_argument("rest", nargs=argparse.REMAINDER, metavar="OPTIONS",
                   help="the script's options")
    b.set_defaults(func=cmd_bench)
    args = p.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
