"""Orszag-Tang vortex to t = 0.5: volume-averaged divergence error R0, energy budget, the
density map and its point symmetry.

    python runs/mhd_tests/orszag_tang.py [--n 32 64] [--set S:k=v ...]

Set-up of ics/thin_slab.py on a cubic lattice, n particles along x and y. There is no
exact solution. The density map (SPH interpolant in the mid-plane, NPIX^2 pixels) is
compared with a 2-D finite-volume reference of the same set-up (MUSCL-HLL with GLM
cleaning, cosmo_spmhd/analysis/mhd_fv.py, on 2 NPIX x 2 NPIX cells averaged to NPIX^2):
the mean |rho_SPH - rho_ref| over the mean density and the correlation coefficient of the
two maps. The reference reproduces the published morphology (Stone et al. 2008, the
Athena test page: the central current sheet between two dense arcs, dense ridges at
y = 0 and 1 around x = 0.5, rarefied lobes at the upper left and lower right) and the
published density range (0.08 to 0.50 at 256^2). The map's point symmetry under
(x, y) -> (1 - x, 1 - y), a property of the solution, is reported too. Writes
results/orszag_tang.md and results/orszag_tang.png; run data go to output/orszag_tang/.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))

from cosmo_spmhd.analysis.maps import slice_field  # noqa: E402
from cosmo_spmhd.config import load_scene  # noqa: E402
from cosmo_spmhd.analysis.mhd_fv import evolve_2d  # noqa: E402
from ics.thin_slab import (ORSZAG_TANG_P, ORSZAG_TANG_RHO, orszag_tang_fields,  # noqa: E402
                           write_orszag_tang_ics)
from study import energy_budget, results_tag, run_scene, run_study  # noqa: E402

SCENE = HERE / "orszag_tang.toml"
NPIX = 128


def point_symmetry_error(m: np.ndarray) -> float:
    """Mean |m - m rotated by pi| over the map's range (pixels are cell-centred)."""
    return float(np.mean(np.abs(m - m[::-1, ::-1])) / (m.max() - m.min()))


def reference_map(n_cells: int, t: float, gamma: float, cache: Path) -> np.ndarray:
    """Finite-volume density on n_cells^2 at time t, averaged to n_cells / 2 per side;
    cached in ``cache``."""
    path = cache / f"orszag_tang_reference_{n_cells}_t{t:g}_g{gamma:.6g}.npy"
    if path.exists():
        return np.load(path)
    x = (np.arange(n_cells) + 0.5) / n_cells
    X, Y = np.meshgrid(x, x, indexing="ij")
    v, B = orszag_tang_fields(X, Y)
    rho, _, _, _ = evolve_2d(np.full(X.shape, ORSZAG_TANG_RHO), v, np.full(X.shape, ORSZAG_TANG_P),
                             B, gamma, t)
    m = rho.reshape(n_cells // 2, 2, n_cells // 2, 2).mean(axis=(1, 3))
    cache.mkdir(parents=True, exist_ok=True)
    np.save(path, m)
    return m


def map_difference(m: np.ndarray, ref: np.ndarray) -> dict:
    return {"map_L1": float(np.mean(np.abs(m - ref)) / np.mean(ref)),
            "map_corr": float(np.corrcoef(m.ravel(), ref.ravel())[0, 1])}


def run_orszag_tang(n: int, out: Path, *, load: str = "lattice", overrides=(), log=print,
                    npix: int = NPIX) -> dict:
    if load != "lattice":
        raise ValueError(f"--load {load!r}: the Orszag-Tang load is a lattice")
    out.mkdir(parents=True, exist_ok=True)
    scene = load_scene(SCENE, overrides=list(overrides))
    sph = scene["SPH"]
    ics = out / f"orszag_tang_ics_{n}.hdf5"
    write_orszag_tang_ics(ics, n, gamma=scene["EoS"].adiabatic_index, kernel=sph.kernel,
                          eta=sph.resolution_eta, skin=sph.neighbour_skin)
    sim, wall, stats = run_scene(SCENE, ics, out / f"run_{n}", overrides, log)
    s = sim.store
    grid, norm, _ = slice_field(s.pos, s.h, s.mass, s.rho, s.rho, sim.box, sph.kernel, "z", 0.5, npix)
    rho_map = grid[:, :, 0] / np.where(norm > 0, norm, 1.0)
    ref = reference_map(2 * npix, sim.state.time, scene["EoS"].adiabatic_index, out)
    R0 = np.asarray(stats["R0_mean"])
    return {"n": n, "N": s.n, "t": sim.state.time, "steps": sim.state.step, "wall": wall,
            "R0_final": float(R0[-1]), "R0_max": float(R0.max()),
            "rho_min": float(s.rho.min()), "rho_max": float(s.rho.max()),
            "symmetry": point_symmetry_error(rho_map), "u_min": float(s.u.min()),
            "map": rho_map, "ref": ref, "stats": stats, **map_difference(rho_map, ref),
            **energy_budget(stats)}


def write_report(results, path_md: Path, path_png: Path) -> None:
    lines = ["# Orszag-Tang vortex to t = 0.5", "",
             "Lattice, thin in z; alpha_B = 1 (Price et al. 2018 artificial resistivity), Dedner "
             "cleaning on. Reproduce: `python runs/mhd_tests/orszag_tang.py`.", "",
             "| n | particles | steps | wall [s] | mean R0 at t = 0.5 | max over t of mean R0 | "
             "rho min..max | map vs reference: mean abs diff / mean | correlation | "
             "point-symmetry error | dE_kin | dE_therm | dE_mag | E_tot drift (rel.) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['n']} | {r['N']} | {r['steps']} | {r['wall']:.0f} | {r['R0_final']:.3g} | "
                     f"{r['R0_max']:.3g} | {r['rho_min']:.3f}..{r['rho_max']:.3f} | {r['map_L1']:.3f} | "
                     f"{r['map_corr']:.3f} | {r['symmetry']:.2g} "
                     f"| {r['dE_kin']:+.4f} | {r['dE_therm']:+.4f} | {r['dE_mag']:+.4f} | {r['dE_rel']:+.2e} |")
    lines += ["", "Energy changes are absolute, from t = 0 to 0.5 (initial energies "
              f"E_kin = {results[-1]['E0']['E_kin']:.4f}, E_therm = {results[-1]['E0']['E_therm']:.4f}, "
              f"E_mag = {results[-1]['E0']['E_mag_full']:.4f}). Viscous and resistive heating move "
              "kinetic and magnetic energy into heat and conserve the total; what the total loses "
              "is the energy the Dedner cleaning takes out with div B (docs/hydro_equations.md).", ""]
    path_md.write_text("\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    best = results[-1]
    fig, (a0, ar, a1) = plt.subplots(1, 3, figsize=(17, 5.2))
    lim = (best["ref"].min(), best["ref"].max())
    for ax, m, title in ((a0, best["map"], f"SPH density, t = {best['t']:.2f}, {best['n']}^2 x thin"),
                         (ar, best["ref"], f"finite volume, {2 * best['ref'].shape[0]}^2 cells")):
        im = ax.imshow(m.T, origin="lower", extent=(0, 1, 0, 1), cmap="viridis", vmin=lim[0], vmax=lim[1])
        ax.set_title(title)
    fig.colorbar(im, ax=[a0, ar], label="density")
    st = best["stats"]
    t = np.asarray(st["t"])
    for key, label in (("E_kin", "kinetic"), ("E_therm", "thermal"), ("E_mag_full", "magnetic"),
                       ("E_tot", "total")):
        a1.plot(t, np.asarray(st[key]), label=label)
    a1.set_xlabel("t")
    a1.set_ylabel("energy")
    a1.legend()
    a1.set_title("energy budget")
    fig.savefig(path_png, dpi=110, bbox_inches="tight")


def main() -> int:
    results, res, _, overrides = run_study(
        "orszag_tang", [32, 64], run_orszag_tang,
        lambda r: (f"R0 {r['R0_final']:.3g} (max {r['R0_max']:.3g}), map L1 {r['map_L1']:.3f}, "
                   f"corr {r['map_corr']:.3f}, symmetry {r['symmetry']:.3g}, "
                   f"dE/E {r['dE_rel']:+.2e}, wall {r['wall']:.0f} s"), default_load="lattice")
    tag = results_tag(overrides)
    write_report(results, res / f"orszag_tang{tag}.md", res / f"orszag_tang{tag}.png")
    print(f"wrote {res / 'orszag_tang.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
