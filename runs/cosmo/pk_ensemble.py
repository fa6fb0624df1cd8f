"""An ensemble of dark-matter boxes for issue 21's P(k) criterion: the mean over seeds of
the z = 0 power against CAMB halofit, with the standard error of that mean.

One 150 Mpc box cannot test halofit to 10 % at k > 0.2 / Mpc: its one-halo power is
carried by a few haloes above 10^14.5 Msun, and Poisson draws of Sheth-Tormen catalogues
of that volume scatter the sum of M^2 by +-40 % (results/halo_sampling/README.md). The mean
of K boxes scatters by about 40 % / sqrt(K).

    python runs/cosmo/pk_ensemble.py --seeds 1 2 3 4           # resumable, one box at a time
    python runs/cosmo/pk_ensemble.py --seeds 1 2 --n 16        # smoke test (outputs under output/)
    python runs/cosmo/pk_ensemble.py --report-only

Each seed: ICs of dark matter alone (make_ics.py --dark-matter-only --seed S, 2LPT at
z = 63), then runs/cosmo/dm_75.toml over that file on ``--ranks`` ranks. The production
box's gravity is kept per spacing: P3M on a mesh of 3 cells per spacing, softening 1/25 of
the spacing, capped at its z = 2.91 physical value. The run goes through
cosmo_spmhd.sweep (DONE never redone, restarts from the last snapshot). Then
pk_vs_camb.py on its z = 0 snapshot: its JSON (per shell: P_run, P_ICs, P_input, halofit)
is kept in the archive with the run's records, and the snapshots are deleted.

Report, per shell from k_f to k_Nyq / 2:
- raw = <P_run> / P_halofit;
- corrected = raw / (<P_ICs> / P_input), the ensemble's own linear cosmic variance
  divided out;
- the standard error of the mean of P_run / P_halofit over the seeds.
Written to results/pk_ensemble/pk_ensemble.md and .json.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
for path in (ROOT, HERE):  # the package, and pk_vs_camb.py beside this script
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

from cosmo_spmhd import sweep  # noqa: E402
from cosmo_spmhd.config import load_scene  # noqa: E402
from pk_vs_camb import main as pk_vs_camb  # noqa: E402

SCENE = HERE / "dm_75.toml"
# FLAMINGO's softening: 1/25 of the mean spacing comoving, capped at the physical value it
# reaches at z = 2.91 (cosmo_2x64.toml).
SOFTENING_FRACTION = 1.0 / 25.0
CAP_FACTOR = 1.0 / 3.91


def _name(seed: int, n: int, box: float) -> str:
    return f"dm{n}_{box:g}_seed{seed}"


def overrides(ics: Path, n: int, box: float) -> list[str]:
    eps = SOFTENING_FRACTION * box / n
    return [f"InitialConditions:file_name={ics.resolve()}", f"Gravity:mesh_side_length={3 * n}",
            f"Gravity:comoving_DM_softening={eps!r}",
            f"Gravity:max_physical_DM_softening={eps * CAP_FACTOR!r}"]


def one_box(seed: int, n: int, box: float, ranks: int, out_root: Path, archive: Path) -> Path:
    name = _name(seed, n, box)
    kept = archive / name
    if (kept / "pk_vs_camb.json").exists():
        print(f"[{name}] measured already", flush=True)
        return kept
    ics = out_root / f"ics_{name}.hdf5"
    if not ics.exists():
        subprocess.run([sys.executable, str(HERE / "make_ics.py"), "--n", str(n), "--box", repr(box),
                        "--seed", str(seed), "--layout", "engine", "--dark-matter-only",
                        "--output", str(ics)], check=True, cwd=ROOT)
    ov = overrides(ics, n, box)
    load_scene(SCENE, ov)  # every override valid before any work
    out = out_root / name
    sweep.execute(sweep.Run(name, SCENE, ov, ranks=ranks), out_root, archive=archive)
    last = sorted(out.glob("snapshot_*.hdf5"))[-1]
    pk_vs_camb(["--ics", str(ics), "--run", f"{name}={last}", "--out", str(kept)])
    for snap in out.glob("snapshot_*.hdf5"):
        snap.unlink()  # the P(k) and the records are what is kept
    (out / "restart.hdf5").unlink(missing_ok=True)
    return kept


def report(archive: Path, out: Path) -> str:
    runs = sorted(p for p in archive.glob("dm*_seed*") if (p / "pk_vs_camb.json").exists())
    if not runs:
        return "no measured boxes"
    data = [json.loads((p / "pk_vs_camb.json").read_text()) for p in runs]
    shells = data[0]["shells"]
    sel = np.asarray(shells["in_criterion_range"], dtype=bool)
    k = np.asarray(shells["k_per_Mpc"])[sel]
    halofit = np.asarray(shells["P_halofit_zrun"])[sel]
    P_in = np.asarray(shells["P_input_zics"])[sel]
    P_run = np.array([next(iter(d["runs_measured"].values()))["P"] for d in data])[:, sel]
    P_ics = np.array([d["shells"]["P_ics"] for d in data])[:, sel]
    K = len(runs)
    raw = P_run.mean(axis=0) / halofit
    sem = P_run.std(axis=0, ddof=1) / math.sqrt(K) / halofit if K > 1 else np.full(k.size, np.nan)
    cv = P_ics.mean(axis=0) / P_in
    corrected = raw / cv
    lines = [f"# Dark-matter P(k) at z = 0 against CAMB halofit: the mean of {K} boxes", "",
             f"`python runs/cosmo/pk_ensemble.py --seeds {' '.join(p.name.split('seed')[1] for p in runs)}` "
             f"({data[0]['n_side']}^3 dark matter, {data[0]['box_Mpc']:g} Mpc, runs/cosmo/dm_75.toml; "
             "per box pk_vs_camb.py's estimator, shot noise subtracted).", "",
             f"Largest |corrected - 1| from k_f to k_Nyq / 2: {np.max(np.abs(corrected - 1)):.3f} "
             f"(criterion 0.10).", "",
             "| k [1/Mpc] | <P_run> / halofit | s.e. of the mean | <P_ICs> / P_in | corrected |",
             "|---|---|---|---|---|"]
    lines += [f"| {a:.4f} | {b:.3f} | {c:.3f} | {d:.3f} | {e:.3f} |"
              for a, b, c, d, e in zip(k, raw, sem, cv, corrected)]
    text = "\n".join(lines) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    (out / "pk_ensemble.md").write_text(text)
    (out / "pk_ensemble.json").write_text(json.dumps(
        {"boxes": [p.name for p in runs], "k_per_Mpc": k.tolist(), "raw": raw.tolist(),
         "standard_error": sem.tolist(), "cv": cv.tolist(), "corrected": corrected.tolist()},
        indent=1) + "\n")
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 17)))
    ap.add_argument("--n", type=int, default=64, help="particles per side")
    ap.add_argument("--box", type=float, default=150.0, help="comoving Mpc")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args(argv)
    smoke = args.n != 64 or args.box != 150.0
    tag = f"pk_ensemble_n{args.n}_{args.box:g}" if smoke else "pk_ensemble"
    out_root = (HERE / "output" / tag).resolve()
    archive = out_root / "archive" if smoke else (HERE / "results" / "pk_ensemble" / "boxes").resolve()
    results = out_root / "report" if smoke else HERE / "results" / "pk_ensemble"
    if not args.report_only:
        out_root.mkdir(parents=True, exist_ok=True)
        for seed in args.seeds:
            one_box(seed, args.n, args.box, args.ranks, out_root, archive)
    print(report(archive, results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
