"""Where a shock tube makes its entropy: the median entropy function A = P / rho^gamma of
the particles binned by their initial x, at every snapshot of a run.

    python runs/mhd_tests/entropy_tracks.py RUN_DIR [--gamma 2] [--edges 0.9 0.94 ...]

A fluid element keeps its A until a shock (or numerical dissipation) raises it, so a bin
whose A rises before any wave of the exact solution reaches it, or past the value the
exact shock gives, shows the excess and when it was made. Brio-Wu's exact values: 1 in
the left state, 1.056 behind the compound wave, 6.4 in the right state and 9.31 behind the
slow shock (runs/mhd_tests/README.md). The run needs a snapshot at t = 0 (the initial
positions) and more along the way (`--set Snapshots:delta_time=0.01`).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from cosmo_spmhd.io.snapshot import read_snapshot  # noqa: E402

EDGES = (0.90, 0.94, 0.97, 0.985, 0.995, 1.0, 1.005, 1.015, 1.03, 1.06, 1.10, 1.15)


def entropy_tracks(run_dir: Path, gamma: float, edges) -> tuple[list[float], np.ndarray]:
    """Times and the median A per initial-x bin (rows: snapshots, columns: bins)."""
    snaps = sorted(Path(run_dir).glob("snapshot_*.hdf5"))
    if len(snaps) < 2:
        raise SystemExit(f"{run_dir}: needs the t = 0 snapshot and at least one more")
    first = read_snapshot(snaps[0])
    if float(first.header["Time"]) != 0.0:
        raise SystemExit(f"{snaps[0]} is at t = {first.header['Time']}, not the initial state")
    order = np.argsort(first.fields["ids"])
    x0 = first.fields["pos"][order, 0]
    which = np.digitize(x0, edges) - 1
    times, rows = [], []
    for path in snaps[1:]:
        s = read_snapshot(path)
        f = s.fields
        o = np.argsort(f["ids"])
        A = (gamma - 1.0) * f["u"][o] / f["rho"][o] ** (gamma - 1.0)
        rows.append([np.median(A[which == k]) if np.any(which == k) else np.nan
                     for k in range(len(edges) - 1)])
        times.append(float(s.header["Time"]))
    return times, np.array(rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir", type=Path)
    p.add_argument("--gamma", type=float, default=2.0)
    p.add_argument("--edges", type=float, nargs="+", default=list(EDGES))
    a = p.parse_args(argv)
    times, A = entropy_tracks(a.run_dir, a.gamma, a.edges)
    print("initial x: " + " ".join(f"{lo:.3f}-{hi:.3f}" for lo, hi in zip(a.edges[:-1], a.edges[1:])))
    for t, row in zip(times, A):
        print(f"t = {t:.3f}: " + " ".join(f"{v:11.3f}" for v in row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
