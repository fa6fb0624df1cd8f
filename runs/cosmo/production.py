"""The production runs of issue 23 item 1 (paper section 5): a named set, resumable.

    python runs/cosmo/production.py                 # every run, one after the other
    python runs/cosmo/production.py --only 2x64_eta3e31 2x128_eta0
    python runs/cosmo/production.py --list          # names, eta in cgs and internal units

Runs (scenes cosmo_2x64.toml, cosmo_2x128.toml; constant physical resistivity):

    2 x 64^3:  eta = 0, 6e27, 3e30, 3e31, 9e31 cm^2/s
    2 x 128^3: eta = 0, 3e31 cm^2/s

``MHD:resistive_eta`` is in internal units (L^2 T^-1 of the scene's [InternalUnitSystem]);
each eta in cm^2/s is converted with astropy from that unit system (1 Mpc km/s =
3.0857e29 cm^2/s for the scenes' units) and passed as ``--set MHD:resistive_eta=...``.

Each run is one ``cosmo-spmhd run`` under ``mpiexec -n 2`` (cosmo_spmhd.sweep.execute: a
DONE run is never redone, a RUNNING lock held by a live process is skipped, an interrupted
run continues from its last snapshot or restart file with ``--restart``). A continuation
runs on ``--resume-ranks`` ranks (default: ``--ranks``, 2): a TimeBins file restarts on any
rank count, and on the ranks that wrote it it continues the uninterrupted run bitwise
(docs/time_bins.md section 13). The IC file (2LPT at z = 63, Beltrami seed of 10 waves along z at
the paper's physical rms 2.97e-2 uG) is written by make_ics.py if missing.

After every invocation the small records (statistics, per-rank statistics and step log
gzipped, run_info.json, DONE once finished) are copied to runs/cosmo/results/production/NAME (cosmo_spmhd.sweep.archive_run);
snapshots stay in runs/cosmo/output/production/NAME.

Smoke test at reduced resolution (its outputs and archive go under output/, not results/):

    NUMBA_NUM_THREADS=1 python runs/cosmo/production.py --only 2x64_eta3e31 --n 8 --mesh 24 \\
        --set TimeIntegration:max_steps=2
"""
from __future__ import annotations

import argparse
import gzip
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import astropy.units as u

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
if str(ROOT) not in sys.path:  # `python runs/cosmo/production.py` from anywhere
    sys.path.insert(0, str(ROOT))

from cosmo_spmhd.config import load_scene  # noqa: E402
from cosmo_spmhd.cosmology.units import UNIT_EXPONENTS, UnitSystem  # noqa: E402
from cosmo_spmhd import sweep  # noqa: E402

#: the paper's seed (section 5.1): physical B_rms at z = 63, microgauss
B_RMS_PHYSICAL_UG = 2.97e-2
B_WAVES = 10


@dataclass(frozen=True)
class Production:
    name: str
    scene: str          # relative to runs/cosmo
    n: int              # particles per side and species of the scene's IC file
    eta_cgs: float      # constant physical resistivity, cm^2/s


def _eta_tag(e: float) -> str:
    return "0" if e == 0.0 else f"{e:g}".replace("e+", "e")   # 6e27, 3e30, ...


RUNS = [Production(f"2x64_eta{_eta_tag(e)}", "cosmo_2x64.toml", 64, e) for e in (0.0, 6e27, 3e30, 3e31, 9e31)] + \
       [Production(f"2x128_eta{_eta_tag(e)}", "cosmo_2x128.toml", 128, e) for e in (0.0, 3e31)]


def unit_system(scene) -> UnitSystem:
    """The scene's [InternalUnitSystem] as astropy quantities."""
    us = scene["InternalUnitSystem"]
    return UnitSystem(mass=us.UnitMass_in_cgs * u.g, length=us.UnitLength_in_cgs * u.cm,
                      velocity=us.UnitVelocity_in_cgs * u.cm / u.s,
                      current=us.UnitCurrent_in_cgs * u.A, temperature=us.UnitTemp_in_cgs * u.K)


def eta_internal(scene, eta_cgs: float) -> float:
    """eta in cm^2/s -> the scene's internal L^2 T^-1 (astropy)."""
    return float(unit_system(scene).to_internal(eta_cgs * u.cm ** 2 / u.s, UNIT_EXPONENTS["diffusivity"]))


def seed_comoving_uG(scene) -> dict[str, float]:
    """The paper's physical seed rms at a_begin in both comoving conventions."""
    a = scene["Cosmology"].a_begin
    gamma = scene["EoS"].adiabatic_index
    return {"physical": B_RMS_PHYSICAL_UG,
            "this_project_a2": B_RMS_PHYSICAL_UG * a ** 2,              # B_c = a^2 B (make_ics --B-rms-uG)
            "swift_a3gamma2": B_RMS_PHYSICAL_UG * a ** (1.5 * gamma)}   # B_c = a^(3 gamma/2) B


def ensure_ics(path: Path, n: int, B_c_uG: float, log=print) -> None:
    if path.exists():
        return
    cmd = [sys.executable, str(HERE / "make_ics.py"), "--n", str(n), "--layout", "engine",
           "--B-rms-uG", repr(B_c_uG), "--B-waves", str(B_WAVES), "--output", str(path)]
    log(f"writing ICs: {' '.join(cmd[1:])}")
    subprocess.run(cmd, check=True, cwd=ROOT)


#: small records beyond what sweep.archive_run keeps: the per-rank statistics (issue 23
#: item 2) and the step log, gzipped
EXTRA_RECORDS = ("statistics_ranks.txt", "timesteps.txt")


def archive_extra(out: Path, dest: Path) -> None:
    dest.mkdir(parents=True, exist_ok=True)
    for name in EXTRA_RECORDS:
        src = out / name
        if not src.exists():
            continue
        tmp = dest / (name + ".gz.tmp")
        with open(src, "rb") as fi, open(tmp, "wb") as raw, \
                gzip.GzipFile(filename="", mode="wb", fileobj=raw, compresslevel=9, mtime=0) as fo:
            shutil.copyfileobj(fi, fo)
        os.replace(tmp, dest / (name + ".gz"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run these (default: all)")
    ap.add_argument("--list", action="store_true", help="print the runs and exit")
    ap.add_argument("--ranks", type=int, default=2, help="ranks of a run's first invocation")
    ap.add_argument("--resume-ranks", type=int, default=None,
                    help="ranks of a continuation (default: --ranks, the ranks that wrote the "
                         "file, on which a TimeBins run continues bitwise)")
    ap.add_argument("--threads", type=int, default=1, help="numba threads per rank")
    ap.add_argument("--n", type=int, help="smoke test: particles per side (own ICs, outputs under output/)")
    ap.add_argument("--mesh", type=int, help="override Gravity:mesh_side_length (with --n: default 3 n)")
    ap.add_argument("--set", action="append", default=[], metavar="Section:key=value",
                    help="further overrides (repeatable)")
    ap.add_argument("--output", help="run directories (default output/production, or "
                                     "output/production_smoke_nN with --n)")
    ap.add_argument("--archive", help="records (default results/production, or OUTPUT/archive with --n)")
    args = ap.parse_args(argv)

    names = [r.name for r in RUNS]
    unknown = [x for x in (args.only or []) if x not in names]
    if unknown:
        ap.error(f"unknown run(s) {unknown}; known: {names}")
    runs = [r for r in RUNS if not args.only or r.name in args.only]
    smoke = args.n is not None
    out_root = Path(args.output) if args.output else HERE / "output" / (
        f"production_smoke_n{args.n}" if smoke else "production")
    archive = Path(args.archive) if args.archive else (out_root / "archive" if smoke
                                                       else HERE / "results" / "production")
    out_root = out_root.resolve()
    archive = archive.resolve()

    for r in runs:
        scene_path = HERE / r.scene
        n = args.n if smoke else r.n
        mesh = args.mesh if args.mesh else (3 * n if smoke else None)
        base = [] if mesh is None else [f"Gravity:mesh_side_length={mesh}"]
        scene = load_scene(scene_path, base + args.set)
        eta = eta_internal(scene, r.eta_cgs)
        seed = seed_comoving_uG(scene)
        ics = out_root / f"ics_2x{n}.hdf5" if smoke else (scene_path.parent / scene["InitialConditions"].file_name)
        overrides = base + [f"MHD:resistive_eta={eta!r}", f"InitialConditions:file_name={ics.resolve()}"] + args.set
        load_scene(scene_path, overrides)  # every override valid before any work
        print(f"{r.name}: 2 x {n}^3, eta = {r.eta_cgs:g} cm^2/s = {eta:.6g} internal (L^2/T), "
              f"mesh {scene['Gravity'].mesh_side_length}; seed B_rms physical {seed['physical']:g} uG = "
              f"comoving {seed['this_project_a2']:.5g} uG (B_c = a^2 B) = {seed['swift_a3gamma2']:.5g} uG "
              f"(SWIFT's a^(3 gamma/2) B)", flush=True)
        if args.list:
            continue
        out_root.mkdir(parents=True, exist_ok=True)
        ensure_ics(ics, n, seed["this_project_a2"])
        out = out_root / r.name
        resuming = out.exists() and sweep.last_restart_point(out) is not None
        ranks = args.resume_ranks if resuming and args.resume_ranks is not None else args.ranks
        run = sweep.Run(r.name, scene_path, overrides, ranks=ranks)
        t0 = time.perf_counter()
        sweep.execute(run, out_root, threads=args.threads, archive=archive)
        if (out / "statistics.txt").exists() and not (archive / r.name / "DONE").exists():
            # an unfinished run: its records so far (DONE comes only with the end)
            sweep.archive_run(out, archive / r.name)
        archive_extra(out, archive / r.name)
        print(f"{r.name}: {time.perf_counter() - t0:.0f} s this call, ranks {ranks}; "
              f"records in {archive / r.name}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
