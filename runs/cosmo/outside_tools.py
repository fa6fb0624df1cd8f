"""The 2 x 16^3 cosmological box through outside tools, end to end (issue 25):

1. initial conditions written by swiftsimio's IC writer (``swiftsimio.Writer``, SWIFT's IC
   dataset names, swiftsimio's cosmo units Mpc / 1e10 Msun / km/s) are run as given by
   ``cosmo-spmhd run runs/cosmo/cosmo_2x16.toml`` from z = 63 to z = 0 on one rank;
2. the z = 0 snapshot is opened with a plain ``yt.load`` and a density slice drawn;
3. swiftsimio loads it and makes a projected-mass map and a density slice; the map's
   total mass is checked against the particles'.

    python runs/cosmo/outside_tools.py [--n 16] [--threads 2]

Writes results/outside_tools/{yt_slice_density.png, swiftsimio_projection.png,
swiftsimio_slice.png, outside_tools.md}; the run itself goes to output/outside_tools/.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    import swiftsimio
    import yt
    from swiftsimio.visualisation.projection import project_gas
    from swiftsimio.visualisation.slice import slice_gas

    from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
    from ics.cosmological import ICParameters, make_cosmological_ics
    from ics.swiftsimio_writer import write_cosmo_ics

    out = HERE / "output" / "outside_tools"
    res = HERE / "results" / "outside_tools"
    out.mkdir(parents=True, exist_ok=True)
    res.mkdir(parents=True, exist_ok=True)
    ics_path = out / f"swiftsimio_ics_2x{a.n}.hdf5"
    ics = make_cosmological_ics(Cosmology(FLAMINGO), ICParameters(box=150.0, n=a.n, seed=1))
    write_cosmo_ics(ics_path, ics, physical_u=False)
    run = out / "run"
    cmd = [sys.executable, "-m", "cosmo_spmhd.cli", "run", str(HERE / "cosmo_2x16.toml"),
           "--output-dir", str(run), "--threads", str(a.threads),
           "--set", f"InitialConditions:file_name={ics_path.resolve()}",
           "--set", f"Gravity:mesh_side_length={a.n}"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    wall = time.perf_counter() - t0
    snap = sorted(run.glob("snapshot_*.hdf5"))[-1]

    ds = yt.load(str(snap))
    ad = ds.all_data()
    yt_mass = float(ad["gas", "mass"].sum().to("Msun"))
    z_yt = float(ds.current_redshift)
    p = yt.SlicePlot(ds, "z", ("gas", "density"))
    p.annotate_title(f"cosmo-spmhd 2 x {a.n}^3 from swiftsimio ICs, z = {z_yt:.2f} (yt.load)")
    p.save(str(res / "yt_slice_density.png"))

    data = swiftsimio.load(str(snap))
    box = data.metadata.boxsize
    n_pix = 256
    proj = project_gas(data, resolution=n_pix, project="masses", periodic=True, backend="fast")
    total = float((proj.sum() * (box[0] / n_pix) * (box[1] / n_pix)).to("Msun").value)
    particles = float(data.gas.masses.sum().to("Msun").value)
    sl = slice_gas(data, resolution=n_pix, z_slice=0.5 * box[2], project="masses", periodic=True)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    extent = [0, float(box[0].to("Mpc").value), 0, float(box[1].to("Mpc").value)]
    for name, image, label in (
            ("swiftsimio_projection.png", proj.to("Msun/Mpc**2").value, "log10 Sigma_gas [Msun / Mpc^2]"),
            ("swiftsimio_slice.png", sl.to("Msun/Mpc**3").value, "log10 rho_gas [Msun / Mpc^3], z = L/2")):
        fig, ax = plt.subplots(figsize=(5.6, 4.8))
        im = ax.imshow(np.log10(np.asarray(image).T), origin="lower", extent=extent, cmap="magma")
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xlabel("x [comoving Mpc]")
        ax.set_ylabel("y [comoving Mpc]")
        ax.set_title(f"swiftsimio, z = {data.metadata.z:.2f}")
        fig.tight_layout()
        fig.savefig(res / name, dpi=110)
        plt.close(fig)

    lines = [
        f"# 2 x {a.n}^3 cosmological box through outside tools",
        "",
        f"Command: `python runs/cosmo/outside_tools.py --n {a.n} --threads {a.threads}`",
        "",
        f"- ICs written by `swiftsimio.Writer` {swiftsimio.__version__} (cosmo units), "
        f"run by cosmo-spmhd to z = {float(data.metadata.z):.3f} in {wall:.0f} s "
        f"(one rank, {a.threads} thread{"s" if a.threads > 1 else ""}): `{snap.name}`",
        f"- `yt.load` (yt {yt.__version__}): redshift {z_yt:.3f}, gas mass {yt_mass:.6e} Msun; "
        "slice `yt_slice_density.png`",
        f"- swiftsimio projection ({n_pix}^2, periodic): total {total:.6e} Msun against the "
        f"particles' {particles:.6e} Msun (ratio {total / particles:.7f}); "
        "`swiftsimio_projection.png`, slice at z = L/2 `swiftsimio_slice.png`",
    ]
    (res / "outside_tools.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
