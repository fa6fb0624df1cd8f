"""Exact reference growth rates of the kinematic scenes, for the run and sweep reports.

The Fourier-Galerkin eigenvalue solver of the induction equation for the prescribed
flows is ``cosmo_spmhd.reference_solver`` (``docs/reference_solver.md``): the initial
conditions use it too (the eigenmode seeds of ``ics.magnetic``), so it lives outside the
analysis, and its names are re-exported here. This module adds what reads like a
measurement: the eq. 42 growth rate a Beltrami-seeded run should measure over its
window (``roberts_beltrami_window_growth``), the resistivity below which the reports quote
no eigenvalue, and the command line::

    python -m cosmo_spmhd.analysis.reference roberts --eta 0.1 0.15 0.2
    python -m cosmo_spmhd.analysis.reference abc --rm 20 60
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from .. import reference_solver
from ..reference_solver import *  # noqa: F401,F403  (re-exported: the analysis's reference)

__all__ = reference_solver.__all__ + ["roberts_beltrami_window_growth", "REPORT_ETA_MIN", "main"]

#: below this resistivity the run and sweep reports quote no eigenvalue: the truncation,
#: and its cost, grow as eta^-1/2 (minutes below eta ~ 1e-3), and eta = 0 has none
REPORT_ETA_MIN = 5e-3


def roberts_beltrami_window_growth(eta, window, k=1, dt=0.05, v0=1.0, w0=math.sqrt(2.0)):
    """Eq. 42 over ``window`` applied to the exact B_rms(t) of a run started from the
    Beltrami seed of eq. 39 (wavenumber ``k``), sampled every ``dt`` like the statistics
    file: the number a finite run should measure, transient included."""
    from ics.magnetic import beltrami

    from .growth import growth_rate

    def seed(x, y, z):
        pos = np.stack([np.ravel(x), np.ravel(y), np.ravel(z)], axis=1)
        return tuple(c.reshape(np.shape(x)) for c in beltrami(pos, float(k), 1.0).T)

    t = np.arange(0.0, window[1] + 0.5 * dt, dt)
    B = roberts_initial_value_brms(seed, eta, t, v0=v0, w0=w0)
    return growth_rate(t, B, window).gamma


# ---------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------

def main(argv=None) -> int:
    """``python -m cosmo_spmhd.analysis.reference``: tables of exact growth rates."""
    p = argparse.ArgumentParser(
        prog="python -m cosmo_spmhd.analysis.reference",
        description="Spectral reference growth rates for kinematic dynamos "
                    "(v_rms = 1, box 2*pi).")
    sub = p.add_subparsers(dest="flow", required=True)
    pr = sub.add_parser("roberts", help="Roberts flow I")
    pr.add_argument("--eta", type=float, nargs="+", default=[0.1, 0.15, 0.2])
    pr.add_argument("--kz", type=float, default=1.0)
    pr.add_argument("--nmax", type=int, default=None,
                    help="truncation |m|,|n| <= nmax "
                         "(default: roberts_default_nmax(eta))")
    pr.add_argument("--modes", type=int, default=2)
    pr.add_argument("--critical", action="store_true",
                    help="also print the critical eta")
    pa = sub.add_parser("abc", help="ABC flow, A = B = C = 1/sqrt(3)")
    pa.add_argument("--rm", type=float, nargs="+", default=[20.0, 60.0])
    pa.add_argument("--nmax", type=int, default=None,
                    help="spherical truncation |k| <= nmax "
                         "(default: abc_default_nmax(Rm))")
    pa.add_argument("--modes", type=int, default=2)
    pa.add_argument("--truncation", choices=("sphere", "cube"),
                    default="sphere")
    args = p.parse_args(argv)

    if args.flow == "roberts":
        print(f"# Roberts flow I, v0=1, w0=sqrt(2), k0=1, kz={args.kz:g}; "
              "Rm = 1/eta; eigenvalue l = gamma + i omega")
        print(f"# {'eta':>8} {'Rm':>8} {'nmax':>4} " + " ".join(
            f"{'gamma' + str(i):>12} {'omega' + str(i):>10}"
            for i in range(args.modes)))
        for eta in args.eta:
            nmax = args.nmax or roberts_default_nmax(eta)
            ev = roberts_eigenvalues(eta, kz=args.kz, nmax=nmax,
                                     n_modes=args.modes)
            print(f"  {eta:8.4f} {1 / eta:8.3f} {nmax:4d} " + " ".join(
                f"{z.real:12.8f} {z.imag:10.6f}" for z in ev), flush=True)
        if args.critical:
            ec = roberts_critical_eta(kz=args.kz, nmax=args.nmax)
            print(f"# critical eta = {ec:.6f}, Rm_crit = {1 / ec:.4f}")
    else:
        print("# ABC flow A=B=C=1/sqrt(3) (v_rms=1), Rm=1/eta; "
              f"truncation: {args.truncation} |k|<=nmax; "
              "literature units: Rm_ref=Rm/sqrt(3), gamma_ref=sqrt(3)*gamma")
        print("# modes listed once (omega >= 0); sector = irrep of the "
              "24-element symmetry group, d-fold degenerate (A:1, E:2, T:3)")
        print(f"# {'Rm':>7} {'Rm_ref':>7} {'nmax':>4} " + " ".join(
            f"{'gamma' + str(i):>11} {'omega' + str(i):>9} {'sec':>3}"
            for i in range(args.modes)) + f" {'time[s]':>7}")
        for rm in args.rm:
            t0 = time.perf_counter()
            nmax = args.nmax or abc_default_nmax(rm)
            lam, sec, _ = abc_spectrum(1.0 / rm, nmax=nmax,
                                       n_modes=2 * args.modes,
                                       truncation=args.truncation)
            keep = lam.imag >= -1e-9 * np.abs(lam)
            lam, sec = lam[keep][:args.modes], sec[keep][:args.modes]
            dt = time.perf_counter() - t0
            print(f"  {rm:7.2f} {rm / SQRT3:7.3f} {nmax:4d} " + " ".join(
                f"{z.real:11.7f} {abs(z.imag):9.6f} {s:>3}"
                for z, s in zip(lam, sec)) + f" {dt:7.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
