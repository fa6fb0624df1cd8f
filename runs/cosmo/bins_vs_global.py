"""Issue 22's cosmological comparison: time bins against one global step on the 2 x 64^3
box with resolved gravity (cosmo_2x64.toml, P3M), over the same stretch of ln a at z < 3.

The global-step run from z = 63 cannot reach z < 3 in a sitting (it pays the densest
halo's gravity step for every particle), so both runs start from the same state: a
snapshot of the bins production run (runs/cosmo/production.py, 2x64_eta0) read as the IC
file (snapshot 7: a = 0.287, z = 2.48; snapshot 9: a = 0.657, z = 0.52, where the hierarchy
is deeper), and run to ``--a-end`` on 2 ranks,
one after the other (nothing else running), alternating their order on repeats. The
global run starts with every particle synchronised; so does the bins run (a fresh start
from the file puts each particle in the bin its criteria give).

Reported per run: particle updates and wall seconds per unit ln a (from statistics.txt:
the ``updates`` and ``wall`` columns between the first and the last line), the steps, and
at the common end: the dark-matter P(k) of each run against the other in every shell to
half the particle Nyquist wavenumber, and B_rms.

    python runs/cosmo/bins_vs_global.py --snapshot runs/cosmo/output/production/2x64_eta0/snapshot_0007.hdf5
    python runs/cosmo/bins_vs_global.py --snapshot .../snapshot_0009.hdf5 --a-end 0.69
    python runs/cosmo/bins_vs_global.py ... --repeats 2 --a-end 0.32
    python runs/cosmo/bins_vs_global.py --report-only

Runs go to output/bins_vs_global/<scheme>_<snapshot number>_<repeat>/ (one segment per
starting snapshot); the tables and the small records to results/bins_vs_global/.
"""
from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from cosmo_spmhd.analysis.power_spectrum import particle_power_spectrum  # noqa: E402
from cosmo_spmhd.config import load_scene  # noqa: E402
from cosmo_spmhd.io.snapshot import read_snapshot  # noqa: E402
from cosmo_spmhd.io.statistics import read_statistics  # noqa: E402
from cosmo_spmhd.particles import DARK_MATTER  # noqa: E402

SCENE = HERE / "cosmo_2x64.toml"
OUT = HERE / "output" / "bins_vs_global"
RESULTS = HERE / "results" / "bins_vs_global"


def scale_factor(path: Path) -> float:
    return float(read_snapshot(str(path), rows=slice(0, 0)).cosmology["Scale-factor"])


def run_one(name: str, scheme: str, snapshot: Path, a_end: float, ranks: int) -> Path:
    out = OUT / name
    if (out / "DONE").exists():
        print(f"[{name}] done already", flush=True)
        return out
    if out.exists():
        shutil.rmtree(out)  # a segment is short: an interrupted one starts again
    a0 = scale_factor(snapshot)
    sets = [f"InitialConditions:file_name={snapshot.resolve()}", f"Cosmology:a_begin={a0!r}",
            f"Cosmology:a_end={a_end!r}", f"TimeBins:scheme={scheme}",
            "Restarts:delta_hours=10.0"]
    load_scene(SCENE, sets)  # every override valid before any work
    cmd = ["mpiexec", "-n", str(ranks), sys.executable, "-m", "cosmo_spmhd.cli", "run", str(SCENE),
           "--output-dir", str(out), "--threads", "1"]
    for s in sets:
        cmd += ["--set", s]
    print(f"[{name}] {' '.join(cmd)}", flush=True)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    (out / "DONE").write_text(f"{wall:.1f} s\n")
    return out


def dark_matter_pk(path: Path, n_mesh: int):
    """(k, P) of the dark matter in the snapshot's own length unit (the scenes': Mpc)."""
    snap = read_snapshot(str(path), part_type=DARK_MATTER)
    box = float(snap.box_size[0])
    k, P, _, _ = particle_power_spectrum(np.mod(snap.fields["pos"], box), box, n_mesh)
    return k, P, box


def summarise(out: Path) -> dict:
    st = read_statistics(out / "statistics.txt")
    lna = np.log(st["a"])
    span = float(lna[-1] - lna[0])
    snaps = sorted(out.glob("snapshot_*.hdf5"))
    steps = int(st["step"][-1] - st["step"][0])
    if "updates" in st.dtype.names:
        updates = float(st["updates"][-1] - st["updates"][0])
        updates_dm = float(st["updates_dm"][-1] - st["updates_dm"][0])
    else:  # the global step updates every particle on every step (no bin columns)
        n_dm = int(st["n_dm"][-1])
        header = read_snapshot(str(snaps[-1]), rows=slice(0, 0)).header
        n_all = int(np.sum(header["NumPart_Total"].astype(np.int64)))
        updates, updates_dm = float(steps * n_all), float(steps * n_dm)
    return dict(out=out, span=span, a0=float(st["a"][0]), a1=float(st["a"][-1]),
                updates=updates, updates_dm=updates_dm,
                wall=float(st["wall"][-1] - st["wall"][0]), steps=steps,
                B_rms=float(st["B_rms"][-1]), last=snaps[-1])


def report(n_side: int = 64) -> str:
    """One table per segment (runs named <scheme>_<snapshot number>_<repeat>)."""
    runs = sorted(p for p in OUT.glob("*_*_*") if (p / "DONE").exists())
    if not runs:
        return "no finished runs"
    rows = {p.name: summarise(p) for p in runs}
    lines = ["# Time bins against the global step: 2 x 64^3, P3M, same segments of ln a", "",
             "Command: `python runs/cosmo/bins_vs_global.py --snapshot "
             "runs/cosmo/output/production/2x64_eta0/snapshot_<NNNN>.hdf5 --a-end A` per segment "
             "(2 ranks, 1 thread each; runs one after the other, nothing else running; each run starts "
             "from the bins production run's snapshot with every particle synchronised)", ""]
    for seg in sorted({name.split("_")[1] for name in rows}):
        mine = {n: r for n, r in rows.items() if n.split("_")[1] == seg}
        lines += [f"## From snapshot_{seg}", "",
                  "| run | a from | a to | steps | updates per unit ln a | wall s per unit ln a | B_rms end |",
                  "|---|---|---|---|---|---|---|"]
        for name, r in mine.items():
            lines.append(f"| {name} | {r['a0']:.4f} | {r['a1']:.4f} | {r['steps']} | "
                         f"{r['updates'] / r['span']:.4g} | {r['wall'] / r['span']:.4g} | {r['B_rms']:.6g} |")
        bins = [r for n, r in mine.items() if n.startswith("bins")]
        glob = [r for n, r in mine.items() if n.startswith("global")]
        if bins and glob:
            ub = np.median([r["updates"] / r["span"] for r in bins])
            ug = np.median([r["updates"] / r["span"] for r in glob])
            wb = np.median([r["wall"] / r["span"] for r in bins])
            wg = np.median([r["wall"] / r["span"] for r in glob])
            lines += ["", f"Particle updates per unit ln a: global / bins = {ug / ub:.2f} (medians); "
                          f"wall per unit ln a: global / bins = {wg / wb:.2f}."]
            k, pb, box = dark_matter_pk(bins[0]["last"], 2 * n_side)
            _, pg, _ = dark_matter_pk(glob[0]["last"], 2 * n_side)
            k_half_nyq = 0.5 * math.pi * n_side / box
            sel = (k <= k_half_nyq) & (pg > 0)
            dev = np.abs(pb[sel] / pg[sel] - 1.0)
            lines += [f"Dark-matter P(k) at a = {bins[0]['a1']:.4f}, bins against global, {int(sel.sum())} "
                      f"shells up to half the particle Nyquist k = {k_half_nyq:.3f} / Mpc: largest "
                      f"|P_bins / P_global - 1| = {dev.max():.2e} (at k = {k[sel][np.argmax(dev)]:.3f} / Mpc), "
                      f"rms {np.sqrt(np.mean(dev ** 2)):.2e}; B_rms: bins / global - 1 = "
                      f"{bins[0]['B_rms'] / glob[0]['B_rms'] - 1:+.2e}."]
        lines.append("")
    text = "\n".join(lines)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "results.md").write_text(text)
    for name, r in rows.items():
        dest = RESULTS / name
        dest.mkdir(exist_ok=True)
        for f in ("statistics.txt", "timesteps.txt", "run_info.json", "DONE"):
            if (r["out"] / f).exists():
                shutil.copy2(r["out"] / f, dest / f)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--snapshot", type=Path, help="state to start both runs from")
    ap.add_argument("--a-end", type=float, default=0.35)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    a = ap.parse_args(argv)
    if not a.report_only:
        if a.snapshot is None or not a.snapshot.exists():
            ap.error(f"--snapshot {a.snapshot}: no such file (a snapshot of the production run)")
        a0 = scale_factor(a.snapshot)
        ratio = load_scene(SCENE)["Statistics"].delta_time
        if not a.a_end >= a0 * ratio ** 2:
            ap.error(f"--a-end {a.a_end}: must be at least {a0 * ratio ** 2:.5f}, two statistics "
                     f"intervals (ratio {ratio}) above the snapshot's scale factor {a0:.5f}, so that "
                     f"both runs' rates per unit ln a are measured")
        for rep in range(a.repeats):
            order = ("bins", "global") if rep % 2 == 0 else ("global", "bins")
            segment = a.snapshot.stem.split("_")[-1]
            for scheme in order:
                run_one(f"{scheme}_{segment}_{rep}", scheme, a.snapshot, a.a_end, a.ranks)
    print(report())
    return 0


if __name__ == "__main__":
    sys.exit(main())
