"""ABC flow growth rates and frequencies against the exact reference (paper section 3.6).

    python runs/abc_flow/growth_runs.py [--rm 20 60] [--sizes 24] [--set S:k=v ...]
        [--tag NAME] [--workers 2] [--threads 1] [--report-only]

Each (Rm, n_side) run of abc_random.toml is resumable. The mode is oscillatory, so the
growth rate comes from a fit of ln B_rms at its peaks and the frequency from the peak
spacing and from the FFT of gamma_i (the better of the two is reported, as the paper does);
omega is the eigenvalue's angular frequency (B_rms peaks are pi/omega apart). Writes
results/<tag>/abc_growth.md and abc_Brms.png.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from sweep_tools import Run, execute_all, wall_seconds  # noqa: E402

from cosmo_spmhd.analysis.growth import best_frequency, growth_from_output  # noqa: E402
from cosmo_spmhd.analysis.reference import abc_growth_rate_and_frequency  # noqa: E402
from cosmo_spmhd.config import load_scene  # noqa: E402
from cosmo_spmhd.io.statistics import read_statistics  # noqa: E402

SCENE = HERE / "abc_random.toml"


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--rm", type=float, nargs="+", default=[20.0, 60.0])
    p.add_argument("--sizes", type=int, nargs="+", default=[24])
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--tag", default="default")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--threads", type=int, default=1, help="numba threads per run")
    p.add_argument("--report-only", action="store_true")
    a = p.parse_args()
    root = HERE / "output" / a.tag
    runs = [Run(f"rm{rm:g}_n{n}", SCENE, [f"MHD:resistive_eta={1.0 / rm!r}",
                                          f"InitialConditions:n_side={n}"] + a.set)
            for rm in a.rm for n in a.sizes]
    if not a.report_only:
        execute_all(runs, root, workers=a.workers, threads=a.threads)
    scene = load_scene(SCENE, overrides=a.set)
    window = (scene["GrowthRate"].window_begin, scene["GrowthRate"].window_end)
    out = HERE / "results" / a.tag
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# ABC flow growth rates ({a.tag})", "",
             f"Scene `runs/abc_flow/abc_random.toml` ({' '.join(a.set) or 'no overrides'}); window "
             f"t in [{window[0]:g}, {window[1]:g}]; reference: Fourier-Galerkin eigenvalue.", "",
             "| Rm | N | gamma (peaks) | exact gamma | omega (method) | exact omega | omega error | wall s |",
             "|---|---|---|---|---|---|---|---|"]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for run in runs:
        d = run.output(root)
        rm = float(run.name.split("_")[0][2:])
        n = int(run.name.split("_n")[1])
        g_ref, w_ref = abc_growth_rate_and_frequency(1.0 / rm)
        try:
            res = growth_from_output(d, window, oscillatory=True)
            s = read_statistics(d / "statistics.txt")
        except (FileNotFoundError, ValueError) as err:
            print(f"{run.name}: no result ({err})")
            continue
        omega, omega_err, method = best_frequency(res)
        lines.append(f"| {rm:g} | {n}^3 | {res.gamma:.4f} +/- {res.gamma_err:.4f} | {g_ref:.4f} | "
                     f"{omega:.4f} +/- {omega_err:.4f} ({method}) | {w_ref:.4f} | "
                     f"{100 * (omega / w_ref - 1):+.1f} % | {wall_seconds(d):.0f} |")
        ax.semilogy(s["t"], s["B_rms"], label=f"Rm {rm:g}, {n}^3")
    ax.set_xlabel("t")
    ax.set_ylabel(r"$B_{rms}$")
    ax.set_title("ABC flow, random vector-potential seed, direct induction")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "abc_Brms.png", dpi=110)
    (out / "abc_growth.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
