"""Write the paper's cosmological initial conditions (section 5.1) as a SWIFT HDF5 IC file.

    python runs/cosmo/make_ics.py --n 64 --output ics_64.hdf5

Defaults: FLAMINGO cosmology, 150 Mpc box, z = 63, 2LPT, EH98 spectrum with wiggles
normalised by A_s, gas at the CMB-coupled temperature, an eq. 39 Beltrami seed with 10
waves and a comoving rms of 1e-6 microgauss. ``--check`` prints sigma_8 and the measured
P(k) of the dark matter against the input, shell by shell, with the cosmic-variance error.
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from cosmo_spmhd.analysis.power_spectrum import particle_power_spectrum
from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
from ics.cosmological import ICParameters, make_cosmological_ics
from ics.gaussian_field import GridSpec, band_limited, gaussian_field
from ics.power_spectrum import LinearPowerSpectrum
from ics.ic_file import write_cosmological_initial_conditions, write_dark_matter_initial_conditions
from ics.swift_ic_format import write_swift_ics


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=64, help="particles per side and species (even)")
    ap.add_argument("--box", type=float, default=150.0, help="comoving box side in Mpc")
    ap.add_argument("--z", type=float, default=63.0, help="starting redshift")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--lpt", type=int, default=2, choices=(1, 2))
    ap.add_argument("--no-wiggles", action="store_true", help="EH98 zero-wiggle fit instead of the full one")
    ap.add_argument("--B-rms-uG", type=float, default=1e-6, help="comoving seed B_rms in microgauss")
    ap.add_argument("--B-waves", type=int, default=10)
    ap.add_argument("--B-kind", default="eq39", choices=("eq39", "helical"))
    ap.add_argument("--no-radiation", action="store_true")
    ap.add_argument("--modes-of", type=int, metavar="N_FINE",
                    help="draw the realisation at N_FINE per side and keep its modes below this "
                         "load's Nyquist frequency (the same phases as the N_FINE ICs of this seed)")
    ap.add_argument("--dark-matter-only", action="store_true",
                    help="no gas: the dark matter carries Omega_m (a gravity-only comoving box)")
    ap.add_argument("--output", required=True)
    ap.add_argument("--layout", default="swift", choices=("swift", "engine"),
                    help="SWIFT's IC format, or a snapshot of this code's layout, the IC file of "
                         "the runs/cosmo scenes (InitialConditions:particle_load = 'file')")
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    cosmo = Cosmology(FLAMINGO, radiation=not args.no_radiation)
    p = ICParameters(box=args.box, n=args.n, z_start=args.z, seed=args.seed, lpt_order=args.lpt,
                     wiggles=not args.no_wiggles, B_rms_comoving_uG=args.B_rms_uG,
                     B_waves=args.B_waves, B_kind=args.B_kind, gas=not args.dark_matter_only)
    delta_k = None
    if args.modes_of:
        fine = GridSpec(args.modes_of, args.box)
        spectrum = LinearPowerSpectrum(cosmo, normalisation=p.normalisation, wiggles=p.wiggles)
        delta_k = band_limited(fine, gaussian_field(fine, spectrum, args.seed), GridSpec(args.n, args.box))
    ics = make_cosmological_ics(cosmo, p, delta_k=delta_k)
    # The README's commands write into runs/cosmo/output/, which a fresh checkout lacks.
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    dm = ics.dark_matter
    if args.layout == "swift":
        write_swift_ics(args.output, ics, cosmo)
    elif ics.gas is None:
        write_dark_matter_initial_conditions(args.output, args.box, dm.pos, dm.vel, dm.mass)
    else:
        write_cosmological_initial_conditions(args.output, ics)
    gas = "" if ics.gas is None else (f"m_gas = {ics.gas.mass[0] * 1e10:.4g} Msun, "
                                      f"T = {ics.temperature:.2f} K, ")
    print(f"wrote {args.output}: {1 if ics.gas is None else 2} x {args.n}^3, box {args.box} Mpc, "
          f"z = {args.z}, {gas}m_dm = {dm.mass[0] * 1e10:.4g} Msun ({time.perf_counter() - t0:.1f} s)")
    if args.check:
        P = LinearPowerSpectrum(cosmo, wiggles=not args.no_wiggles)
        print(f"sigma_8 = {P.sigma_8:.4f} (A_s = {FLAMINGO.A_s})")
        kf = 2.0 * math.pi / args.box
        edges = kf * (np.arange(1, args.n // 2 + 1) - 0.5)
        k, Pm, n_modes, rel = particle_power_spectrum(ics.dark_matter.pos, args.box, 2 * args.n, k_edges=edges)
        Pin = P(k, ics.a)
        print(f"{'k [1/Mpc]':>10} {'P_meas/P_in':>12} {'sigma_CV':>9} {'n_modes':>8}")
        for row in zip(k, Pm / Pin, rel, n_modes):
            print(f"{row[0]:10.4f} {row[1]:12.4f} {row[2]:9.4f} {int(row[3]):8d}")


if __name__ == "__main__":
    main()
