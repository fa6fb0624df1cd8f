"""Particle fields of the direct-induction MHD module.

Evolved state: B/rho and psi_hat = psi / c_h, with their time derivatives
(kept so that a restart continues the kick-drift-kick exactly). Units are
exponents of (U_M, U_L, U_t, U_I, U_T); B is a flux density (tesla-like with
U_I in Ampere). The a-exponents are those of docs/comoving.md (B_comoving = a^2 B_physical,
psi/c_h = a^-2 of its comoving value, rates d/dtau with dtau = dt / a^2).
"""
from __future__ import annotations

from ..particles import FieldSpec

_B = (1, 0, -2, -1, 0)
_B_OVER_RHO = (0, 3, -2, -1, 0)

DIRECT_INDUCTION_FIELDS = (
    FieldSpec("B_over_rho", "f8", 3, _B_OVER_RHO, 1.0, "MagneticFluxDensitiesOverDensities",
              "Evolved B/rho (paper eq. 12)", state=True),
    FieldSpec("dB_over_rho_dt", "f8", 3, (0, 3, -3, -1, 0), -1.0,
              "MagneticFluxDensitiesOverDensitiesTimeDerivatives",
              "d(B/rho)/dt at the last force pass (restart state of the leapfrog)", state=True),
    FieldSpec("psi_hat", "f8", 1, _B, -2.0, "DednerScalarsOverCleaningSpeeds",
              "Dedner scalar divided by the cleaning speed, psi/c_h (paper eq. 13)", state=True),
    FieldSpec("dpsi_hat_dt", "f8", 1, (1, 0, -3, -1, 0), -4.0,
              "DednerScalarsOverCleaningSpeedsTimeDerivatives",
              "d(psi/c_h)/dt at the last force pass (restart state)", state=True),
    FieldSpec("B", "f8", 3, _B, -2.0, "MagneticFluxDensities",
              "Magnetic flux densities B = rho (B/rho)", output_dtype="f4"),
    FieldSpec("divB", "f8", 1, (1, -1, -2, -1, 0), -3.0, "MagneticDivergences",
              "SPH divergence of B, antisymmetric form (paper eq. 15)", output_dtype="f4"),
    FieldSpec("curlB", "f8", 3, (1, -1, -2, -1, 0), -3.0, "MagneticFluxCurl",
              "SPH curl of B, difference form", output_dtype="f4"),
    FieldSpec("divv", "f8", 1, (0, 0, -1, 0, 0), -2.0, "VelocityDivergences",
              "SPH divergence of the velocity, difference form", output_dtype="f4"),
    FieldSpec("dh_dt", "f8", 1, (0, 1, -1, 0, 0), -1.0, None,
              "Smoothing-length rate h div v / 3 of the last induction pass (guess of the next h)"),
    FieldSpec("diff_rate", "f8", 1, (0, 0, -1, 0, 0), -2.0, None,
              "Bound on the decay rate of the explicit diffusion (Ohmic, artificial "
              "resistivity) in the particle's row: the resistive time step's stability limit"),
    FieldSpec("psi", "f8", 1, (1, 0, -3, -1, 0), -3.0, None,
              "Dedner scalar psi = c_h psi_hat of the step being computed (read at neighbours)"),
    FieldSpec("c_h", "f8", 1, (0, 1, -1, 0, 0), -1.0, "CleaningSpeeds",
              "Dedner cleaning speed sqrt(c_s^2 + v_A^2) (paper eq. 14)", output_dtype="f4"),
    FieldSpec("v_sig", "f8", 1, (0, 1, -1, 0, 0), -1.0, "SignalVelocities",
              "Largest pair signal speed, used by the CFL criterion", output_dtype="f4"),
)

# Source terms of d(B/rho)/dt kept separately when asked for (metrics, OW).
INDUCTION_TERM_FIELDS = (
    FieldSpec("ind_stretching", "f8", 3, (0, 3, -3, -1, 0), -1.0, "InductionStretchingTerms",
              "Stretching source term Omega_str of d(B/rho)/dt (paper eq. 17)", output_dtype="f4"),
    FieldSpec("ind_dedner", "f8", 3, (0, 3, -3, -1, 0), -1.0, "InductionDednerTerms",
              "Dedner source term Omega_Dedner of d(B/rho)/dt (paper eq. 18)", output_dtype="f4"),
    FieldSpec("ind_ohmic", "f8", 3, (0, 3, -3, -1, 0), -1.0, "InductionOhmicTerms",
              "Ohmic source term Omega_Ohm of d(B/rho)/dt (paper eq. 19)", output_dtype="f4"),
    FieldSpec("ind_artificial", "f8", 3, (0, 3, -3, -1, 0), -1.0, "InductionArtificialResistivityTerms",
              "Artificial-resistivity term Omega_AR of d(B/rho)/dt", output_dtype="f4"),
    FieldSpec("f_mag", "f8", 3, (0, 1, -2, 0, 0), -3.0, "MagneticForces",
              "Magnetic acceleration: Maxwell-stress part of eq. 9 plus the monopole correction M "
              "(diagnostic in kinematic scenes)", output_dtype="f4"),
    FieldSpec("lapB", "f8", 3, (1, -2, -2, -1, 0), -4.0, "MagneticFluxDensityLaplacians",
              "SPH Laplacian of B (the Ohmic term is eta lapB / rho)", output_dtype="f4"),
)

# MHD:resistivity = 'ow_adaptive' (mhd/resistivity.py, docs/adaptive_resistivity.md). Both
# are physical resistivities in comoving runs too (a-exponent 0, docs/comoving.md).
ADAPTIVE_RESISTIVITY_FIELDS = (
    FieldSpec("eta_ohm", "f8", 1, (0, 2, -1, 0, 0), 0.0, "Resistivities",
              "Per-particle Ohmic resistivity eta_a, relaxed toward the value at which OW equals "
              "MHD:adaptive_resistivity_OW (restart state)", state=True),
    FieldSpec("ow_eta", "f8", 1, (0, 2, -1, 0, 0), 0.0, "OverwindingResistivities",
              "W_a: the resistivity at which OW_a = 1 for a uniform resistivity without "
              "artificial resistivity (OW = W / eta), from the last induction pass",
              output_dtype="f4"),
)

# MHD:ohmic_operator = 'taylor_fourth_order': the quartic moment q_a of the last pass's
# Taylor-corrected operator, which the deferred correction L f - q L(L f) and the RKL2
# operator built from that pass read (consistent_ohmic.py).
FOURTH_ORDER_OHMIC_FIELDS = (
    FieldSpec("ohm_quartic", "f8", 1, (0, 2, 0, 0, 0), 0.0, None,
              "q_a = sum_b kappa_ab r_ab^4 / 120 of the fourth-order Ohmic operator (last pass)"),
)
