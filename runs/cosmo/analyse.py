"""Results of a runs/cosmo box: power spectra against linear theory, linear growth, B_rms(z),
wall time. Reads the run's snapshots, statistics and run_info.json (never the live run).

    python runs/cosmo/analyse.py runs/cosmo/output/run_2x32 --name cosmo_2x32

Linear growth: the dark matter's P(k) in each of the first ``--shells`` shells (k up to
that many fundamental modes) at every snapshot over its value at the first snapshot
(z = 63), against [D(a) / D(a_63)]^2 of cosmo_spmhd.cosmology. The same modes at both
times, so the ratio has no cosmic variance of the realisation. Writes
results/<name>.md and results/<name>_pk.png, results/<name>_brms.png.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from cosmo_spmhd.analysis.power_spectrum import particle_power_spectrum  # noqa: E402
from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology  # noqa: E402
from cosmo_spmhd.io.snapshot import read_snapshot  # noqa: E402
from cosmo_spmhd.io.statistics import read_statistics  # noqa: E402
from cosmo_spmhd.particles import DARK_MATTER  # noqa: E402
from ics.power_spectrum import LinearPowerSpectrum  # noqa: E402

GROWTH_TOLERANCE = 0.05  # the criterion


def spectra(run: Path, shells: int):
    """(a, k, P_dm, n_modes) of every snapshot; k bins are the shells of width k_f."""
    out = []
    for snap in sorted(run.glob("snapshot_*.hdf5")):
        s = read_snapshot(snap, part_type=DARK_MATTER)
        box = float(s.box_size[0])
        n = round(len(s.fields["ids"]) ** (1.0 / 3.0))
        kf = 2.0 * math.pi / box
        edges = kf * (np.arange(1, n // 2 + 1) - 0.5)
        k, P, modes, _ = particle_power_spectrum(s.fields["pos"], box, 2 * n, k_edges=edges)
        out.append((float(s.header["Scale-factor"]), k, P, modes))
    return out


def growth_table(specs, cosmo, shells: int):
    a0, _, P0, _ = specs[0]
    D0 = float(cosmo.growth_factor(a0))
    rows = []
    for a, k, P, modes in specs[1:]:
        expected = (float(cosmo.growth_factor(a)) / D0) ** 2
        ratio = P[:shells] / P0[:shells]
        # Mode-weighted mean over the large-scale shells.
        mean = float(np.sum(modes[:shells] * ratio) / np.sum(modes[:shells]))
        rows.append((a, expected, ratio, mean / expected - 1.0))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path)
    ap.add_argument("--name", required=True)
    ap.add_argument("--shells", type=int, default=3)
    args = ap.parse_args(argv)
    cosmo = Cosmology(FLAMINGO)
    P_lin = LinearPowerSpectrum(cosmo)
    specs = spectra(args.run, args.shells)
    rows = growth_table(specs, cosmo, args.shells)
    stats = read_statistics(args.run / "statistics.txt")
    info = json.loads((args.run / "run_info.json").read_text())["invocations"][-1]
    uG = cosmo.units.magnetic_field_to(1.0)  # internal B unit in microgauss
    a_s = np.asarray(stats["a"])
    B_c = np.asarray(stats["B_rms"]) * uG
    lines = [f"# {args.name}: {info['particles'] // 2} gas + {info['particles'] // 2} dark-matter particles, "
             f"z = {1 / a_s[0] - 1:.0f} to {1 / a_s[-1] - 1:.2f}", "",
             f"`python runs/cosmo/analyse.py {args.run} --name {args.name}`", "",
             f"Wall time {info['wall_s']:.0f} s on {info['ranks']} ranks x {info['threads']} thread "
             f"({info['step_end']} steps, peak RSS {info['peak_rss_mb_max_rank']:.0f} MB per rank).", "",
             f"## Linear growth of the dark matter, first {args.shells} shells (k <= {args.shells} k_f)", "",
             "P(k, a) / P(k, a_63) per shell against [D(a) / D(a_63)]^2; the criterion of issue 8 is "
             f"z = 10 within {GROWTH_TOLERANCE:.0%}.", "",
             "| z | D^2 ratio | measured per shell | mean / expected - 1 |", "|---|---|---|---|"]
    for a, expected, ratio, err in rows:
        lines.append(f"| {1 / a - 1:.2f} | {expected:.2f} | {', '.join(f'{r:.2f}' for r in ratio)} | {err:+.3f} |")
    lines += ["", "## B_rms (volume-weighted, gas)", "",
              "| z | comoving B_rms [uG] | physical a^-2 B_rms [uG] |", "|---|---|---|"]
    for z in (63, 30, 10, 5, 2, 1, 0.5, 0):
        i = int(np.argmin(np.abs(1 / a_s - 1 - z)))
        lines.append(f"| {1 / a_s[i] - 1:.2f} | {B_c[i]:.3e} | {B_c[i] / a_s[i] ** 2:.3e} |")
    text = "\n".join(lines) + "\n"
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / f"{args.name}.md").write_text(text)
    print(text)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for (a, k, P, _), col in zip(specs, plt.cm.viridis(np.linspace(0, 1, len(specs)))):
        ax.loglog(k, P, "o", ms=3, color=col, label=f"z = {1 / a - 1:.1f}")
        kk = np.geomspace(k[0], k[-1], 100)
        ax.loglog(kk, P_lin(kk, a), "-", color=col, lw=1)
    ax.set(xlabel="k [1/Mpc]", ylabel="P_dm(k) [Mpc^3]", title=f"{args.name}: dark matter (points), linear (lines)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(HERE / "results" / f"{args.name}_pk.png", dpi=120)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogy(1 / a_s - 1, B_c, label="comoving")
    ax.semilogy(1 / a_s - 1, B_c / a_s ** 2, label="physical")
    ax.invert_xaxis()
    ax.set(xlabel="z", ylabel="B_rms [uG]", title=args.name)
    ax.legend()
    fig.tight_layout()
    fig.savefig(HERE / "results" / f"{args.name}_brms.png", dpi=120)


if __name__ == "__main__":
    main()
