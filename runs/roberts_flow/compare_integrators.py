"""Compare the archived runs of two sweeps run by run: growth rate (eq. 41-42), steps, wall
time, window means of R0 and OW, and the largest relative B_rms difference at common times.

    python runs/roberts_flow/compare_integrators.py \
        runs/roberts_flow/results/work_precision_eta0.15/runs \
        runs/roberts_flow/results/work_precision_eta0.15_split/runs \
        --pairs n_side24_resistive_eta0.15:n_side24 n_side32_resistive_eta0.15:n_side32 \
                n_side48_resistive_eta0.15:n_side48 --window 15 40 --out FILE.md

Reads each run's ``statistics.txt`` or the archived ``statistics.txt.gz``.
"""
from __future__ import annotations

import argparse
import gzip
import tempfile
from pathlib import Path

import numpy as np

from cosmo_spmhd.analysis.growth import growth_rate
from cosmo_spmhd.io.statistics import read_statistics


def _statistics(run: Path):
    plain = run / "statistics.txt"
    if plain.exists():
        return read_statistics(plain)
    with tempfile.NamedTemporaryFile("wb", suffix=".txt") as tmp:
        tmp.write(gzip.decompress((run / "statistics.txt.gz").read_bytes()))
        tmp.flush()
        return read_statistics(tmp.name)


def _summary(s, window):
    t = s["t"]
    inside = (t >= window[0]) & (t <= window[1])
    g = growth_rate(t, s["B_rms"], window)
    return {"gamma": g.gamma, "delta": g.delta_gamma, "steps": int(s["step"][-1]),
            "wall": float(s["wall"][-1]), "R0": float(s["R0_mean"][inside].mean()),
            "OW": float(s["OW_mean"][inside].mean())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("first", type=Path, help="run folder of the first sweep (archive or output)")
    p.add_argument("second", type=Path)
    p.add_argument("--pairs", nargs="+", required=True, help="RUN_A:RUN_B names")
    p.add_argument("--window", type=float, nargs=2, default=(15.0, 40.0))
    p.add_argument("--out", type=Path)
    a = p.parse_args(argv)
    lines = [f"| run A / run B | gamma A | gamma B | B - A | delta gamma (A) | steps A / B | "
             f"wall s A / B | <R0> A / B | <OW> A / B | max abs B_rms(B)/B_rms(A) - 1 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for pair in a.pairs:
        na, nb = pair.split(":")
        sa, sb = _statistics(a.first / na), _statistics(a.second / nb)
        A, B = _summary(sa, a.window), _summary(sb, a.window)
        # Common sample times (either run may write its lines at other times).
        common, ia, ib = np.intersect1d(np.round(sa["t"], 9), np.round(sb["t"], 9),
                                        return_indices=True)
        dev = float(np.abs(sb["B_rms"][ib] / sa["B_rms"][ia] - 1.0).max()) if common.size else np.nan
        lines.append(f"| {na} / {nb} | {A['gamma']:.5f} | {B['gamma']:.5f} | "
                     f"{B['gamma'] - A['gamma']:+.5f} | {A['delta']:.5f} | {A['steps']} / {B['steps']} | "
                     f"{A['wall']:.0f} / {B['wall']:.0f} | {A['R0']:.5f} / {B['R0']:.5f} | "
                     f"{A['OW']:.4f} / {B['OW']:.4f} | {dev:.4f} |")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if a.out:
        a.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
