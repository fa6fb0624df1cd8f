"""Every scene parameter, declared once.

Section and key names follow SWIFT's parameter files wherever SWIFT has the
same parameter; a doc that starts with "Ours" marks a key (or section) that
SWIFT does not have under that name.  The declarations are the documentation:
``python -m cosmo_spmhd.config docs`` turns them into the tables in
``runs/<family>/README.md``.

Units: ``L``, ``M``, ``T``, ``I`` are the internal length, mass, time and
current units of ``[InternalUnitSystem]``.
"""

from __future__ import annotations

import math

from .schema import REQUIRED, Param, Rule, Schema, Section, Violation, scheme_is, scheme_is_not

__all__ = ["SCHEME", "SECTIONS", "RULES", "FAMILIES", "RESERVED_SECTIONS", "SCHEMA"]


def _p(section: str):
    """Shorthand: ``P = _p("SPH"); P("key", float, default, doc, ...)``."""

    def make(key, type_, default=REQUIRED, doc="", **kw):
        return Param(section, key, type_, default, doc, **kw)

    return make


# --------------------------------------------------------------------------
# [Scheme]
# --------------------------------------------------------------------------

P = _p("Scheme")
SCHEME = Section(
    "Scheme",
    [
        P("hydro", str, "none", "Ours: hydrodynamics module: 'none' runs the density pass only.",
          choices=("none", "sphenix")),
        P("mhd", str, "direct_induction", "Ours: MHD module: 'direct_induction' evolves B with Dedner cleaning.",
          choices=("none", "direct_induction")),
        P("velocity", str, "prescribed",
          "Ours: 'evolved' integrates the momentum equation; 'prescribed' sets v = v_f(x) from [PrescribedVelocity].",
          choices=("evolved", "prescribed")),
        P("gravity", str, "none",
          "Ours: self-gravity module: 'pm' is the particle-mesh solver of [Gravity], for the gas and the "
          "dark matter of the IC file (/PartType1); it needs velocity = 'evolved'. With hydro = 'none' and "
          "mhd = 'none' the scene is gravity-only: dark matter alone, no SPH pass at all.",
          choices=("none", "pm")),
        P("cosmology", bool, False,
          "Ours: comoving integration in the expanding background of [Cosmology] (SWIFT's -c flag): the run "
          "variable is ln a, TimeIntegration:dt_max/dt_min are steps in ln a and the output intervals ratios of "
          "scale factors, as in SWIFT (docs/comoving.md); needs velocity = 'evolved'."),
        P("metrics", bool, True, "Ours: compute the R0, R1, R2 and OW error metrics for the statistics file."),
    ],
    doc="Ours: the physics modules of the run (SWIFT chooses these at compile time).",
)

# --------------------------------------------------------------------------
# always-enabled sections
# --------------------------------------------------------------------------

P = _p("InternalUnitSystem")
INTERNAL_UNITS = Section(
    "InternalUnitSystem",
    [
        P("UnitMass_in_cgs", float, 1.0, "Internal mass unit in grams.", unit="g", min=0.0, min_exclusive=True),
        P("UnitLength_in_cgs", float, 1.0, "Internal length unit in centimetres.", unit="cm", min=0.0, min_exclusive=True),
        P("UnitVelocity_in_cgs", float, 1.0, "Internal velocity unit in centimetres per second.", unit="cm/s",
          min=0.0, min_exclusive=True),
        P("UnitCurrent_in_cgs", float, 1.0, "Internal current unit in amperes.", unit="A", min=0.0, min_exclusive=True),
        P("UnitTemp_in_cgs", float, 1.0, "Internal temperature unit in kelvin.", unit="K", min=0.0, min_exclusive=True),
    ],
    doc="The internal unit system (as in SWIFT).",
)

P = _p("PhysicalConstants")
PHYSICAL_CONSTANTS = Section(
    "PhysicalConstants",
    [
        P("vacuum_permeability", float, 1.0,
          "Ours: mu0 in internal units (SWIFT derives it from the unit system); kinematic scenes use 1.",
          unit="M L T^-2 I^-2", min=0.0, min_exclusive=True),
        P("G", float, 1.0,
          "Newton's constant in internal units (SWIFT's optional override of the unit-system value; here always "
          "this value, 1 for dimensionless scenes). Read only when Scheme:gravity = 'pm'.",
          unit="L^3 M^-1 T^-2", min=0.0, min_exclusive=True),
    ],
    doc="Physical constants in internal units.",
)

P = _p("SPH")
SPH = Section(
    "SPH",
    [
        P("kernel", str, "cubic_spline", "Ours: SPH kernel (SWIFT chooses it at compile time).",
          choices=("cubic_spline", "quintic_spline", "wendland_c2")),
        P("resolution_eta", float, 1.2348,
          "Target smoothing length in units of the mean inter-particle separation (1.2348 = 48 neighbours with the cubic spline).",
          min=0.8, max=3.0),
        P("h_tolerance", float, 1e-4, "Relative accuracy of the Newton-Raphson iteration for the smoothing lengths.",
          min=0.0, max=0.1, min_exclusive=True),
        P("CFL_condition", float, 0.1, "Courant-Friedrichs-Lewy factor of the signal-speed time step.",
          min=0.0, max=1.0, min_exclusive=True),
        P("neighbour_skin", float, 0.15,
          "Ours: fractional widening of the pair-list radius so that the list lasts several steps "
          "(0.15: fastest of 0.1-0.35 on the 32^3 Roberts flow and the n = 120 Brio-Wu tube).",
          min=0.0, max=2.0),
        P("h_max", float, 0.0, "Maximal smoothing length; 0 means no cap.", unit="L", min=0.0),
        P("viscosity_alpha", float, 0.1, "Initial artificial-viscosity coefficient (hydro 'sphenix' only).",
          min=0.0, max=10.0),
        P("viscosity_alpha_max", float, 2.0, "Largest viscosity coefficient of the Cullen-Dehnen-type switch "
          "(hydro 'sphenix' only).", min=0.0, max=10.0, min_exclusive=True),
        P("viscosity_alpha_min", float, 0.0, "Smallest viscosity coefficient of the switch (hydro 'sphenix' only).",
          min=0.0, max=10.0),
        P("viscosity_length", float, 0.25, "Viscosity decay rate in units of the inverse kernel-support crossing "
          "time H / c (hydro 'sphenix' only).", min=0.0, max=10.0, min_exclusive=True),
        P("diffusion_alpha", float, 0.0, "Initial artificial-conduction coefficient (hydro 'sphenix' only).",
          min=0.0, max=10.0),
        P("diffusion_beta", float, 0.25, "Rise rate of the conduction switch, in units of H lap(u) / sqrt(u) "
          "(hydro 'sphenix' only).", min=0.0, max=10.0),
        P("diffusion_alpha_max", float, 1.0, "Largest conduction coefficient (hydro 'sphenix' only).",
          min=0.0, max=10.0),
        P("diffusion_alpha_min", float, 0.0, "Smallest conduction coefficient (hydro 'sphenix' only).",
          min=0.0, max=10.0),
        P("diffusion_viscous_limiter", bool, True,
          "Ours: cap the conduction coefficient at diffusion_alpha_max (1 - alpha_ngb / viscosity_alpha_max), "
          "alpha_ngb the largest neighbour viscosity coefficient (SPHENIX's limiter against energy leaking out of "
          "feedback events; hydro 'sphenix' only)."),
    ],
    doc="Smoothed-particle parameters (SWIFT's [SPH]).",
)

P = _p("EoS")
EOS = Section(
    "EoS",
    [
        P("adiabatic_index", float, 1.6666666666666667,
          "Ours: adiabatic index gamma of the ideal-gas EoS (SWIFT chooses it at compile time).",
          min=1.0, max=10.0, min_exclusive=True),
        P("equation_of_state", str, "ideal_gas",
          "Ours: 'ideal_gas' evolves u with P = (gamma - 1) rho u (paper eq. 5); 'isothermal' holds u at "
          "isothermal_internal_energy (SWIFT chooses the EoS at compile time). Hydro 'none' is always isothermal.",
          choices=("ideal_gas", "isothermal")),
        P("isothermal_internal_energy", float, 10.0,
          "Specific internal energy; the sound speed is sqrt(gamma (gamma - 1) u). In kinematic scenes it only sets "
          "the time step and the Dedner cleaning speed: the default gives c_s = 3.3, twice the largest Roberts/ABC "
          "flow speed, so cleaning signals outrun the flow while the CFL step is 10x that of the paper's u ~ 1000 "
          "(docs/kinematic_results.md compares the growth rates).",
          unit="L^2 T^-2", min=0.0, min_exclusive=True),
    ],
    doc="Equation of state.",
)

# --------------------------------------------------------------------------
# module sections
# --------------------------------------------------------------------------

P = _p("MHD")
MHD = Section(
    "MHD",
    [
        P("resistive_eta", float, 0.0, "Ohmic (physical) resistivity eta; with resistivity = 'ow_adaptive' "
          "the floor of the per-particle resistivity.", unit="L^2 T^-1", min=0.0),
        P("resistivity", str, "constant",
          "Ours: 'constant': the Ohmic term with resistive_eta. 'ow_adaptive': a per-particle resistivity "
          "eta_a, at least resistive_eta, relaxed toward the value at which the particle's overwinding trigger "
          "OW (paper eq. 52) equals adaptive_resistivity_OW, the closing proposal of the paper's section 5.4; "
          "pairs use (eta_a + eta_b) / 2 (docs/adaptive_resistivity.md).",
          choices=("constant", "ow_adaptive")),
        P("adaptive_resistivity_OW", float, 1.0,
          "Ours: the OW that resistivity = 'ow_adaptive' holds where the dynamo is under-resolved; where OW is "
          "below it already, eta_a stays at resistive_eta.", min=0.0, min_exclusive=True),
        P("adaptive_resistivity_relaxation", float, 5.0,
          "Ours: C_tau of resistivity = 'ow_adaptive': eta_a relaxes toward its target over "
          "tau_a = C_tau h_a / v_sig,a (v_sig: the CFL signal speed), an implicit step stable for any dt.",
          min=0.0, min_exclusive=True),
        P("adaptive_resistivity_max", float, 1.0,
          "Ours: C_max of resistivity = 'ow_adaptive': eta_a <= max(resistive_eta, C_max h_a v_sig,a), the "
          "resistivity whose diffusion time across h is C_max^-1 signal crossing times (the artificial "
          "resistivity is (alpha_B/2) v_sig,B r_ab); 0 pins eta_a to resistive_eta.", min=0.0),
        P("hyperbolic_dedner", float, 1.0, "sigma_h of eq. 13 (hyperbolic Dedner cleaning).",
          min=0.0),
        P("hyperbolic_dedner_divv", float, 0.5, "Coefficient of the div v term of eq. 13.", min=0.0),
        P("parabolic_dedner", float, 1.0, "sigma_p of eq. 13 (parabolic Dedner damping).", min=0.0),
        P("artificial_resistivity_alpha", float, 0.0,
          "Ours: artificial resistivity alpha_B, off by default (SWIFT's direct induction has a similar MHD:artificial_diffusion).",
          min=0.0),
        P("diffusion_CFL", float, 0.1, "Ours: resistive time-step factor, dt <= diffusion_CFL * h^2 / eta; the step also stays below 0.9 / (a bound on the diffusion operator's largest rate), which clumped particles need.",
          min=0.0, max=1.0, min_exclusive=True),
        P("diffusion_integrator", str, "explicit",
          "Ours: how the Ohmic term is integrated. 'explicit': inside the kick-drift-kick, with the resistive "
          "step limit (diffusion_CFL, and the operator's Gershgorin bound). 'rkl2': split from the other terms "
          "(Strang-type, second order) and advanced by Runge-Kutta-Legendre super steps (Meyer, Balsara & Aslam "
          "2012) with as many stages as the Gershgorin bound needs, so the time step no longer follows "
          "h^2 / eta (docs/equations.md). Prescribed-velocity scenes only.",
          choices=("explicit", "rkl2")),
        P("cleaning_integrator", str, "explicit",
          "Ours: how the Dedner cleaning terms (eq. 13, 18) are integrated. 'explicit': inside the kick-drift-kick, "
          "with the cleaning speed in the CFL signal speed and the 'cleaning' and 'damping' step limits. "
          "'substeps': split from the other terms (Strang-type, second order) and advanced by Verlet substeps "
          "with exact parabolic damping, as many as a bound on the wave operator's norm needs, so the flow alone "
          "sets the CFL step (docs/equations.md). Prescribed-velocity scenes only.",
          choices=("explicit", "substeps")),
        P("grad_h_floor", float, 0.5,
          "Ours: lower bound applied to the grad-h factor Omega inside the induction pass; 0 leaves "
          "Omega as computed. Clumps a prescribed flow makes drive Omega to ~0.2, where the 1/Omega "
          "weights of the Dedner terms ran away (u = 100 at 16^3, ABC at Rm = 60); with 0.5 the same "
          "run is stable and its growth rate unchanged (docs/kinematic_results.md).",
          min=0.0, max=1.0),
        P("volume_weighted_stretching", bool, False,
          "Ours: the stretching term with neighbour volumes m_b/rho_b instead of m_b/rho_a, and "
          "the Maxwell tension with 1/(Omega rho_a rho_b), its energy-conserving partner (both "
          "equal to eq. 17's at uniform density). Across a density jump the paper's form "
          "(eq. 17) changes the magnetic flux 16 % faster than its boundary fluxes; this one "
          "3-4 % (the Brio-Wu slow shock alone, "
          "runs/mhd_tests/slow_shock.md). Off by default: the kinematic results and the "
          "committed shock-test results are made with eq. 17. Where MHD:corrected_gradients "
          "applies, its linear-exact stretching replaces either form."),
        P("normalised_laplacian", bool, True,
          "Ours: divide the Ohmic (Brookshaw) Laplacian by its particle sum for r^2/2, which is 3 "
          "in the continuum, so that its normalisation survives biased SPH neighbour volumes (a "
          "prescribed flow's disordered load has a mean SPH density ~30 % high, which weakens the "
          "plain form's diffusion: Roberts flow I at 24^3 then grows too fast, gamma(0.15) = 0.068 "
          "against 0.038). Off reproduces the plain Brookshaw form, which conserves the total flux "
          "exactly; on, the Ohmic term's flux error is ~1e-3 of its rate on a strongly disordered "
          "load, 5-10 times below that of the stretching term (docs/kinematic_results.md)."),
        P("ohmic_operator", str, "brookshaw",
          "Ours: the Laplacian of the Ohmic term. 'brookshaw': the pair-symmetric SPH form (with "
          "MHD:normalised_laplacian), which conserves the flux of B/rho pair by pair. 'taylor_corrected': "
          "the first-order Taylor term that a disordered load leaves in that form removed with the "
          "linear-exact gradient, normalised on r^2/2 (exact for linear fields and |x|^2). On the load a "
          "prescribed flow makes, the Brookshaw form couples a smooth mode to particle-scale noise and "
          "diffuses it 8-9 % too slowly at every resolution; this form does not (docs/kinematic_results.md, "
          "mhd/consistent_ohmic.py). 'taylor_fourth_order': that operator L with its own h^2 error "
          "removed by the deferred correction L f - q_a L(L f), q_a = sum_b kappa_ab r_ab^4 / 120: "
          "the first-order shift of the Roberts eigenvalue at eta = 0.15 by the Ohmic term falls from "
          "+0.0022 / +0.0012 to +0.0001 / +0.0000 (24^3 / 32^3 glass), at about twice the stiffness "
          "(runs/roberts_flow/mode_shift.py). Not pair-conservative: prescribed-velocity "
          "scenes with constant resistivity only.",
          choices=("brookshaw", "taylor_corrected", "taylor_fourth_order")),
        P("stretching_gradient", str, "linear_exact",
          "Ours: the velocity gradient of the stretching term. 'linear_exact': the induction pass's "
          "(MHD:corrected_gradients), exact for linear fields but O(h^2) low on a smooth mode (Roberts "
          "flow I on the advected load: -5.2 % at 16^3, -2.4 % at 24^3). 'cubic_fit': a kernel-weighted "
          "fit of every monomial of degree 1-3 to the neighbours' velocity differences (-0.11 % and "
          "-0.02 %, mhd/cubic_gradient.py). Prescribed-velocity scenes only.",
          choices=("linear_exact", "cubic_fit")),
        P("tensile_correction", bool, True,
          "Ours: subtract the B (div B) part of the Maxwell-stress force (Borve et al. 2001 monopole correction) "
          "with SWIFT's plasma-beta weight (full at beta <= 2, none at beta >= 10); evolved-velocity scenes only."),
        P("corrected_gradients", bool, True,
          "Ours: make the velocity and field gradients of the induction pass (stretching, div B, "
          "curl B, div v) exact for linear fields with the particle's second-moment matrix "
          "(Bonet & Lok 1999); off reproduces the standard SPMHD forms of the paper. On by default: on the "
          "disordered loads a prescribed flow makes, it cuts the stretching-term error from ~27 % to ~4 %."),
    ],
    enabled_if=scheme_is_not("mhd", "none"),
    doc="Magnetohydrodynamics (SWIFT's [MHD] of the MHD branch).",
)

P = _p("Gravity")
GRAVITY = Section(
    "Gravity",
    [
        P("mesh_side_length", int, REQUIRED,
          "Cells per side of the PM mesh (even, as in SWIFT); the mesh is cut into x-slabs over the ranks, at "
          "least 2 planes each.", min=4, max=2048),
        P("a_smooth", float, 0.5,
          "Scale r_s of the Gaussian filter exp(-k^2 r_s^2) of the mesh force, in mesh cells; 0 means no filter. "
          "SWIFT's default 1.25 splits the force for its tree; with PM alone 0.5 gives the force within 1 % of "
          "Newton's beyond 4 cells (docs/gravity_pm.md).", min=0.0, max=4.0),
        P("assignment", str, "tsc",
          "Ours: mass assignment and force interpolation window: cloud-in-cell or triangular-shaped cloud.",
          choices=("cic", "tsc")),
        P("gradient", str, "fd4",
          "Ours: mesh gradient of the potential: fourth-order finite difference or spectral (i k); "
          "docs/gravity_pm.md says which when.", choices=("fd4", "spectral")),
        P("short_range", str, "none",
          "Ours: the force below the mesh scale. 'none': PM alone, softened at the mesh scale (about 2 cells); "
          "'p3m': the pairs within r_cut_max * r_s summed directly over a chaining mesh, softened with this "
          "section's softenings, the mesh carrying the complement (needs a_smooth >= 1 and gradient = 'spectral'; "
          "docs/gravity_p3m.md).", choices=("none", "p3m")),
        P("r_cut_max", float, 5.5,
          "Cut of the P3M pair sum in units of r_s (SWIFT's key). Beyond it the mesh alone acts and misses "
          "S(r_cut_max) of Newton's force: 0.17 % at 5.5; SWIFT's default 4.5, whose tree keeps some pairs beyond "
          "the cut, would leave 1.75 % at a sharp cut (docs/gravity_p3m.md). Read with short_range = 'p3m'.",
          min=1.0, max=10.0),
        P("eta", float, 0.025, "Time-step factor of the gravity criterion dt = sqrt(2 eta eps / |a|).",
          min=0.0, max=1.0, min_exclusive=True),
        P("max_physical_DM_softening", float, REQUIRED,
          "Plummer-equivalent softening length eps of the dark-matter particles: it sets their gravity time step, "
          "is written as their Softenings and, with short_range = 'p3m', softens their force (Wendland C2 "
          "support 3 eps, as in SWIFT; with 'none' the PM force is softened at the mesh scale, about 2 cells). "
          "SWIFT's non-cosmological runs use this key alone.", unit="L", min=0.0, min_exclusive=True),
        P("comoving_DM_softening", float, 0.0,
          "Comoving softening of the dark matter (Scheme:cosmology = true, where it is required): the physical "
          "softening is min(max_physical_DM_softening, a * comoving_DM_softening), as in SWIFT.", unit="L", min=0.0),
        P("comoving_baryon_softening", float, 0.0,
          "Comoving softening of the gas (Scheme:cosmology = true with gas, where it is required); as "
          "comoving_DM_softening.", unit="L", min=0.0),
        P("max_physical_baryon_softening", float, 0.0,
          "Plummer-equivalent softening length eps of the gas particles (their gravity time step and, with "
          "short_range = 'p3m', their force); required (> 0) when the scene has gas (Scheme:hydro != 'none'), and "
          "must stay 0 when it has none.", unit="L", min=0.0),
    ],
    enabled_if=scheme_is("gravity", "pm"),
    doc="Self-gravity (SWIFT's [Gravity]).",
)

P = _p("Cosmology")
COSMOLOGY = Section(
    "Cosmology",
    [
        P("h", float, REQUIRED, "Reduced Hubble constant, H0 = 100 h km/s/Mpc.", min=0.0, min_exclusive=True, max=2.0),
        P("a_begin", float, REQUIRED, "Scale factor at the start of the run.", min=1e-3, max=1.0),
        P("a_end", float, 1.0, "Scale factor at the end of the run.", min=1e-3, max=1.0),
        P("Omega_cdm", float, REQUIRED, "Cold dark matter density parameter (the dark matter of /PartType1).",
          min=0.0, max=2.0),
        P("Omega_b", float, REQUIRED, "Baryon density parameter (the gas).", min=0.0, max=2.0),
        P("Omega_lambda", float, REQUIRED,
          "Dark-energy density parameter; curvature is 1 - Omega_m - Omega_lambda - Omega_r.", min=0.0, max=2.0),
        P("w_0", float, -1.0, "Dark-energy equation of state today, w(a) = w_0 + w_a (1 - a).", min=-3.0, max=0.0),
        P("w_a", float, 0.0, "Evolution of the dark-energy equation of state.", min=-3.0, max=3.0),
        P("N_ur", float, 0.0,
          "Massless (ultra-relativistic) neutrino species. With N_ur > 0 the background has radiation: photons at "
          "T_CMB_K plus N_ur species at (4/11)^(1/3) T_CMB_K (SWIFT's N_ur); with 0, no radiation at all (SWIFT's "
          "Omega_r = 0 default; SWIFT's explicit N_ur = 0, photons alone, is not available).", min=0.0, max=10.0),
        P("T_CMB_K", float, 2.7255, "CMB temperature today (radiation density, and the metadata).", unit="K",
          min=0.0, min_exclusive=True, max=10.0),
    ],
    enabled_if=scheme_is("cosmology", True),
    doc="The expanding background (SWIFT's [Cosmology], read with its -c flag); astropy computes it "
        "(cosmo_spmhd/cosmology/background.py).",
)

P = _p("PrescribedVelocity")
PRESCRIBED_VELOCITY = Section(
    "PrescribedVelocity",
    [
        P("flow", str, "roberts", "Ours: prescribed velocity field: Roberts flow or ABC flow.", choices=("roberts", "abc")),
        P("v0", float, 1.0, "Ours: Roberts flow: amplitude of the x and y velocity components.", unit="L T^-1"),
        P("w0", float, 1.4142135623730951, "Ours: Roberts flow: amplitude of the z velocity component.", unit="L T^-1"),
        P("k0", float, 1.0, "Ours: wavenumber of the flow.", unit="L^-1", min=0.0, min_exclusive=True),
        P("density", str, "summation",
          "Ours: the gas density of a prescribed flow. 'summation': rho and h from the density pass at every "
          "step (eq. 8). 'lagrangian': the pass runs once, at the start, and every particle keeps its rho and h, "
          "which the continuity equation conserves along trajectories of these solenoidal flows; the advected "
          "arrangement's summation-density scatter then enters neither B = rho (B/rho) nor the supports, the "
          "grad-h factor is 1 and the reported neighbour number is the first pass's.",
          choices=("summation", "lagrangian")),
        P("A", float, 0.5773502691896258, "Ours: ABC flow: amplitude A.", unit="L T^-1"),
        P("B", float, 0.5773502691896258, "Ours: ABC flow: amplitude B.", unit="L T^-1"),
        P("C", float, 0.5773502691896258, "Ours: ABC flow: amplitude C.", unit="L T^-1"),
    ],
    enabled_if=scheme_is("velocity", "prescribed"),
    doc="Ours: the prescribed (kinematic) velocity field (SWIFT's RobertsFlowForcing has u0 and kv).",
)

# --------------------------------------------------------------------------
# run control
# --------------------------------------------------------------------------

P = _p("TimeIntegration")
TIME_INTEGRATION = Section(
    "TimeIntegration",
    [
        P("time_begin", float, 0.0, "Start time of the simulation.", unit="T", min=0.0),
        P("time_end", float, REQUIRED, "End time of the simulation; left out when Scheme:cosmology = true (the run "
          "then spans Cosmology:a_begin to a_end, as in SWIFT).", unit="T", min=0.0, min_exclusive=True,
          optional_if=scheme_is("cosmology", True)),
        P("dt_max", float, 0.1, "Maximal time step; with Scheme:cosmology = true the largest step in ln a (as in "
          "SWIFT), the cap on the change of the scale factor per step.", unit="T", min=0.0, min_exclusive=True),
        P("dt_min", float, 1e-9, "Minimal time step; with Scheme:cosmology = true the smallest step in ln a.",
          unit="T", min=0.0, min_exclusive=True),
        P("max_steps", int, 0, "Ours: stop after this many steps; 0 means unlimited (SWIFT: command-line -n).", min=0),
    ],
    doc="Time integration (SWIFT's [TimeIntegration]).",
)

P = _p("TimeBins")
TIME_BINS = Section(
    "TimeBins",
    [
        P("scheme", str, "global",
          "Ours (SWIFT always integrates on time bins): 'global': every particle takes the smallest step of "
          "all (TimeIntegration:dt_max caps it). 'bins': each particle takes the largest power-of-two fraction "
          "of the top step TimeIntegration:dt_max (shortened to land on the outputs) below its own criteria, "
          "on SWIFT's integer time line with the Durier & Dalla Vecchia (2012) limiter. Covers hydro "
          "'sphenix' and gravity-only scenes, with PM or P3M gravity (the mesh force kicked on the top step, "
          "the pair force on each particle's own step, dark matter on its own bins) and comoving cosmology "
          "(the time line in ln a, each particle kicked and drifted with the integrals of its own step); "
          "on any number of ranks, with MHD:resistivity = 'constant' in this version; a restart with bins "
          "runs on one rank (docs/time_bins.md).",
          choices=("global", "bins")),
        P("neighbour_max_delta_bin", int, 2,
          "Ours (SWIFT's compile-time time_bin_neighbour_max_delta_bin): with scheme = 'bins', no particle "
          "starting a step has a neighbour on a step more than 2^this longer; the limiter wakes such "
          "neighbours.", min=1, max=8),
    ],
    enabled_if=scheme_is("velocity", "evolved"),
    doc="Ours: individual time steps (power-of-two time bins) of evolved-velocity scenes.",
)

P = _p("Snapshots")
SNAPSHOTS = Section(
    "Snapshots",
    [
        P("basename", str, "snapshot", "Common part of the snapshot file names."),
        P("delta_time", float, 10.0, "Time between consecutive snapshots; with Scheme:cosmology = true the ratio of "
          "the scale factors of consecutive snapshots (> 1, as in SWIFT), starting at Cosmology:a_begin.",
          unit="T", min=0.0, min_exclusive=True),
        P("time_first", float, 0.0, "Time of the first snapshot.", unit="T", min=0.0),
        P("subdir", str, "", "Sub-directory for the snapshots; '' is the run directory."),
    ],
    doc="Snapshot output (SWIFT's [Snapshots]).",
)

P = _p("Statistics")
STATISTICS = Section(
    "Statistics",
    [
        P("delta_time", float, 0.05, "Time between statistics lines; with Scheme:cosmology = true the ratio of the "
          "scale factors of consecutive lines (> 1, as in SWIFT).", unit="T", min=0.0, min_exclusive=True),
        P("filename", str, "statistics.txt", "Ours: statistics file name (SWIFT: Statistics:energy_file_name)."),
        P("exact_times", bool, True,
          "Ours: true: steps are shortened so that every statistics line lands exactly on its time (with a step "
          "a little below delta_time this doubles the steps). false: a line is written at the end of the first "
          "step that reaches its time, at that step's time, and only snapshots and the end time shorten steps; "
          "the growth-rate analysis weights samples by their spacing, so it reads either."),
    ],
    doc="Statistics output (SWIFT's [Statistics]).",
)

P = _p("Restarts")
RESTARTS = Section(
    "Restarts",
    [
        P("max_run_time", float, 0.0,
          "Wall-clock limit of one invocation, in hours (SWIFT's key and unit): the run writes a restart file "
          "and stops when the next step could pass it (margin: twice the longest step or write so far plus 2 % "
          "of the limit); 0: no limit.", min=0.0),
        P("delta_hours", float, 0.0,
          "Ours (SWIFT writes restart files every delta_hours by default): wall-clock hours between restart "
          "files written between snapshots; 0: only at a stop.", min=0.0),
        P("basename", str, "restart",
          "Name of the restart file, <basename>.hdf5 in the output directory: a snapshot of the full state, "
          "replaced atomically, written on SIGTERM/SIGINT, at max_run_time and every delta_hours."),
    ],
    doc="Restart files (SWIFT's [Restarts]); continue with `cosmo-spmhd run SCENE --restart FILE`. "
        "Any snapshot is a restart point too.",
)

P = _p("InitialConditions")
INITIAL_CONDITIONS = Section(
    "InitialConditions",
    [
        P("particle_load", str, "glass", "Ours: how particles are placed; 'file' reads file_name.",
          choices=("glass", "lattice", "perturbed_lattice", "file")),
        P("file_name", str, "", "Initial-conditions file to read (a snapshot of this code: box, positions, velocities, "
          "masses, ids, smoothing lengths, internal energies, B); required when particle_load = 'file'. A relative "
          "path is relative to the scene file."),
        P("n_side", int, 32, "Ours: particles per box side for generated loads (n_side^3 particles).", min=4, max=512),
        P("box_size", float, 6.283185307179586, "Ours: side of the periodic cubic box.", unit="L",
          min=0.0, min_exclusive=True),
        P("density", float, 1.0, "Ours: uniform gas density of generated loads.", unit="M L^-3",
          min=0.0, min_exclusive=True),
        P("lattice_perturbation", float, 0.05, "Ours: perturbed_lattice displacement amplitude, fraction of the spacing.",
          min=0.0, max=0.5),
        P("seed", int, 1, "Ours: random seed of generated loads and random fields.", min=0),
        P("magnetic_field", str, "beltrami", "Ours: initial magnetic field.",
          choices=("beltrami", "random_potential", "random_potential_no_bulk", "random_field",
                   "abc_eigenmode", "roberts_eigenmode", "none")),
        P("beltrami_k", int, 1, "Ours: integer wavenumber of the Beltrami seed field.", min=1),
        P("B_rms_over_B_eq", float, 1e-4, "Ours: initial rms field in units of the equipartition field.",
          min=0.0, min_exclusive=True),
    ],
    doc="Initial conditions (SWIFT's [InitialConditions] has file_name; generated loads are ours).",
)

P = _p("GrowthRate")
GROWTH_RATE = Section(
    "GrowthRate",
    [
        P("window_begin", float, 0.0, "Ours: start of the window over which the growth rate is "
          "measured at the end of a run (paper eq. 41-42); 0 means a third of the way through the run.",
          unit="T", min=0.0),
        P("window_end", float, 0.0, "Ours: end of the growth-rate window; 0 means time_end.",
          unit="T", min=0.0),
        P("oscillatory", bool, False, "Ours: measure an oscillatory mode (growth from the peaks of "
          "ln B_rms, frequency from peak spacing and FFT; paper section 3.6)."),
    ],
    enabled_if=scheme_is("velocity", "prescribed"),
    doc="Ours: growth-rate measurement printed when a kinematic run ends.",
)

P = _p("DomainDecomposition")
DOMAIN_DECOMPOSITION = Section(
    "DomainDecomposition",
    [
        P("rebalance_threshold", float, 0.1,
          "Ours: re-balance the slabs when the relative work imbalance exceeds this (cf. SWIFT's DomainDecomposition:trigger).",
          min=0.0, max=10.0, min_exclusive=True),
    ],
    doc="MPI slab decomposition.",
)

del P

SECTIONS = (
    SCHEME,
    INTERNAL_UNITS,
    PHYSICAL_CONSTANTS,
    SPH,
    EOS,
    MHD,
    GRAVITY,
    COSMOLOGY,
    PRESCRIBED_VELOCITY,
    TIME_INTEGRATION,
    TIME_BINS,
    SNAPSHOTS,
    STATISTICS,
    RESTARTS,
    INITIAL_CONDITIONS,
    GROWTH_RATE,
    DOMAIN_DECOMPOSITION,
)

# --------------------------------------------------------------------------
# cross-checks
# --------------------------------------------------------------------------


def _file_needs_name(get):
    if get("InitialConditions", "particle_load") == "file" and not get("InitialConditions", "file_name").strip():
        return Violation("InitialConditions", "file_name",
                         "a non-empty file_name is required when InitialConditions:particle_load = 'file'")


def _eigenmode_needs_its_flow(get):
    kind = get("InitialConditions", "magnetic_field")
    flow = {"abc_eigenmode": "abc", "roberts_eigenmode": "roberts"}.get(kind)
    if flow is None:
        return None
    if get("Scheme", "velocity") != "prescribed" or get("PrescribedVelocity", "flow") != flow:
        return Violation("InitialConditions", "magnetic_field",
                         f"'{kind}' is the eigenmode of the prescribed {flow} flow: it requires "
                         f"Scheme:velocity = 'prescribed' and PrescribedVelocity:flow = '{flow}'")
    if get("PrescribedVelocity", "k0") != 1.0 or abs(get("InitialConditions", "box_size") - 2.0 * math.pi) > 1e-12:
        return Violation("InitialConditions", "magnetic_field",
                         f"'{kind}' comes from the reference written for k0 = 1 in a 2 pi box: it requires "
                         "PrescribedVelocity:k0 = 1 and InitialConditions:box_size = 2 pi")
    if not get("MHD", "resistive_eta") > 0.0:
        return Violation("MHD", "resistive_eta", f"'{kind}' needs a resistivity > 0 (the reference's "
                         "truncation is set by the resistive scale)")


def _snapshot_interval_positive(get):
    # Also enforced by the declaration (> 0); kept so that loosening the
    # declared range cannot silently allow a zero output interval.
    if not get("Snapshots", "delta_time") > 0:
        return Violation("Snapshots", "delta_time", "must be positive")


def _time_order(get):
    t0, t1 = get("TimeIntegration", "time_begin"), get("TimeIntegration", "time_end")
    if not t1 > t0:
        return Violation("TimeIntegration", "time_end",
                         f"must be greater than TimeIntegration:time_begin = {t0!r}")


def _dt_order(get):
    lo, hi = get("TimeIntegration", "dt_min"), get("TimeIntegration", "dt_max")
    if not lo < hi:
        return Violation("TimeIntegration", "dt_min", f"must be smaller than TimeIntegration:dt_max = {hi!r}")


def _prescribed_no_hydro(get):
    if get("Scheme", "velocity") == "prescribed" and get("Scheme", "hydro") != "none":
        return Violation("Scheme", "hydro",
                         "Scheme:velocity = 'prescribed' requires Scheme:hydro = 'none' "
                         "(a prescribed flow runs no momentum equation)")


def _gravity_needs_evolved_velocity(get):
    if get("Scheme", "gravity") == "pm" and get("Scheme", "velocity") != "evolved":
        return Violation("Scheme", "gravity",
                         "Scheme:gravity = 'pm' requires Scheme:velocity = 'evolved' (a prescribed flow has no "
                         "momentum equation for gravity to act in)")


def _mesh_even(get):
    n = get("Gravity", "mesh_side_length")
    if n % 2:
        return Violation("Gravity", "mesh_side_length", "must be even (as in SWIFT); allowed: an even int in [4, 2048]")


def _baryon_softening_with_gas(get):
    eps = get("Gravity", "max_physical_baryon_softening")
    gas = get("Scheme", "hydro") != "none"
    if gas and not eps > 0.0:
        return Violation("Gravity", "max_physical_baryon_softening",
                         "required (> 0) when the scene has gas (Scheme:hydro != 'none'); allowed: float > 0")
    if not gas and eps != 0.0:
        return Violation("Gravity", "max_physical_baryon_softening",
                         "a gravity-only scene has no gas (Scheme:hydro = 'none'); allowed: 0 (leave it out)")


def _p3m_split(get):
    if get("Gravity", "short_range") != "p3m":
        return None
    out = []
    a_smooth = get("Gravity", "a_smooth")
    if not a_smooth >= 1.0:
        out.append(Violation("Gravity", "a_smooth",
                             "with short_range = 'p3m' the mesh must filter at r_s >= 1 cell (at 0.75 the "
                             "two-particle force is 0.9 % rms off, at 1.25 0.14 %; docs/gravity_p3m.md); "
                             "allowed: float in [1, 4], SWIFT's 1.25"))
    if get("Gravity", "gradient") != "spectral":
        out.append(Violation("Gravity", "gradient",
                             "with short_range = 'p3m' the filtered mesh force needs the spectral gradient (fd4's "
                             "loss at the filter scale biases the force by 0.27 %, 15 times spectral's); "
                             "allowed: 'spectral'"))
    n = get("Gravity", "mesh_side_length")
    r_cut = get("Gravity", "r_cut_max") * a_smooth
    if a_smooth >= 1.0 and not r_cut < 0.5 * n:
        out.append(Violation("Gravity", "r_cut_max",
                             f"the cut r_cut_max * a_smooth = {r_cut!r} cells must be below half the mesh "
                             f"({0.5 * n!r} cells), so that a pair has one periodic image within it; allowed: "
                             f"r_cut_max < {0.5 * n / a_smooth!r}"))
    return out


def _split_terms_need_prescribed_velocity(get):
    if get("Scheme", "velocity") == "prescribed":
        return None
    for key, value in (("diffusion_integrator", "rkl2"), ("cleaning_integrator", "substeps")):
        if get("MHD", key) == value:
            return Violation("MHD", key,
                             f"{value!r} is implemented for prescribed-velocity scenes (Scheme:velocity = "
                             "'prescribed'), whose step has no momentum or energy equation to split from; "
                             "allowed here: 'explicit'")


def _taylor_ohmic_scope(get):
    op = get("MHD", "ohmic_operator")
    if op not in ("taylor_corrected", "taylor_fourth_order"):
        return None
    if get("Scheme", "velocity") != "prescribed":
        return Violation("MHD", "ohmic_operator",
                         f"{op!r} is implemented for prescribed-velocity scenes (Scheme:velocity = "
                         "'prescribed'): it is not pair-conservative, so the Ohmic heating of an energy equation "
                         "would have no exact partner; allowed here: 'brookshaw'")
    if get("MHD", "resistivity") != "constant":
        return Violation("MHD", "ohmic_operator",
                         f"{op!r} is implemented for MHD:resistivity = 'constant' (here "
                         f"{get('MHD', 'resistivity')!r}); allowed here: 'brookshaw'")


def _cubic_stretching_scope(get):
    if get("MHD", "stretching_gradient") == "cubic_fit" and get("Scheme", "velocity") != "prescribed":
        return Violation("MHD", "stretching_gradient",
                         "'cubic_fit' is implemented for prescribed-velocity scenes (Scheme:velocity = "
                         "'prescribed'), where the fitted gradient of the given flow feeds nothing back; "
                         "allowed here: 'linear_exact'")


def _cosmology_needs_evolved_velocity(get):
    if get("Scheme", "cosmology") and get("Scheme", "velocity") != "evolved":
        return Violation("Scheme", "cosmology",
                         "Scheme:cosmology = true requires Scheme:velocity = 'evolved' (a prescribed flow has no "
                         "comoving form); allowed: false")


def _cosmology_span(get):
    if not get("Scheme", "cosmology"):
        return None
    out = []
    a0, a1 = get("Cosmology", "a_begin"), get("Cosmology", "a_end")
    if not a1 > a0:
        out.append(Violation("Cosmology", "a_end", f"must be greater than Cosmology:a_begin = {a0!r}"))
    if get("TimeIntegration", "time_begin") != 0.0:
        out.append(Violation("TimeIntegration", "time_begin",
                             "not used with Scheme:cosmology = true (the run starts at Cosmology:a_begin); "
                             "leave it out"))
    if get("Snapshots", "time_first") != 0.0:
        out.append(Violation("Snapshots", "time_first",
                             "not used with Scheme:cosmology = true (snapshots start at Cosmology:a_begin); "
                             "leave it out"))
    for section in ("Snapshots", "Statistics"):
        if not get(section, "delta_time") > 1.0:
            out.append(Violation(section, "delta_time",
                                 "with Scheme:cosmology = true it is the ratio of consecutive output scale "
                                 "factors; allowed: float > 1"))
    return out


def _cosmology_time_end_unused(get):
    if get("Scheme", "cosmology") and get("TimeIntegration", "time_end") is not None:
        return Violation("TimeIntegration", "time_end",
                         "not used with Scheme:cosmology = true (the run ends at Cosmology:a_end); leave it out")


def _cosmology_gas_has_baryons(get):
    if get("Scheme", "cosmology") and get("Scheme", "hydro") != "none" and not get("Cosmology", "Omega_b") > 0.0:
        return Violation("Cosmology", "Omega_b", "a cosmological scene with gas needs Omega_b > 0")


def _comoving_softenings(get):
    if not (get("Scheme", "cosmology") and get("Scheme", "gravity") == "pm"):
        return None
    out = []
    if not get("Gravity", "comoving_DM_softening") > 0.0:
        out.append(Violation("Gravity", "comoving_DM_softening",
                             "required (> 0) with Scheme:cosmology = true; allowed: float > 0"))
    if get("Scheme", "hydro") != "none" and not get("Gravity", "comoving_baryon_softening") > 0.0:
        out.append(Violation("Gravity", "comoving_baryon_softening",
                             "required (> 0) with Scheme:cosmology = true and gas; allowed: float > 0"))
    return out


def _cosmology_adiabatic_index(get):
    g = get("EoS", "adiabatic_index")
    if get("Scheme", "cosmology") and abs(g - 5.0 / 3.0) > 1e-12:
        return Violation("EoS", "adiabatic_index",
                         "Scheme:cosmology = true is implemented for gamma = 5/3 only, where the pressure, energy, "
                         "induction and drift terms share the factor a^-2 (docs/comoving.md); allowed: 5/3")


def _time_bins_scope(get):
    if get("TimeBins", "scheme") != "bins":
        return None
    hydro, mhd = get("Scheme", "hydro"), get("Scheme", "mhd")
    gravity_only = (hydro, mhd, get("Scheme", "gravity")) == ("none", "none", "pm")
    if hydro != "sphenix" and not gravity_only:
        return Violation("TimeBins", "scheme",
                         f"'bins' is implemented for Scheme:hydro = 'sphenix' and for gravity-only scenes "
                         f"(hydro and mhd 'none', gravity 'pm'; here hydro {hydro!r}, mhd {mhd!r}; "
                         "docs/time_bins.md lists what the time bins cover); allowed here: 'global'")
    # Read only with MHD: a rule that reads a disabled key is skipped.
    if mhd != "none" and get("MHD", "resistivity") != "constant":
        return Violation("TimeBins", "scheme",
                         f"'bins' is implemented for MHD:resistivity = 'constant' (here "
                         f"{get('MHD', 'resistivity')!r}: the per-particle resistivity relaxes once per "
                         "global step; docs/time_bins.md lists what the time bins cover); allowed here: "
                         "'global'")


RULES = (
    Rule("`InitialConditions:particle_load = \"file\"` requires a non-empty `InitialConditions:file_name`.",
         _file_needs_name, ("InitialConditions",)),
    Rule("`InitialConditions:magnetic_field = \"abc_eigenmode\"` (\"roberts_eigenmode\") requires the prescribed "
         "ABC (Roberts) flow with `k0 = 1`, the 2 pi box and `MHD:resistive_eta > 0`.", _eigenmode_needs_its_flow,
         ("InitialConditions",)),
    Rule("`Snapshots:delta_time` must be positive.", _snapshot_interval_positive, ("Snapshots",)),
    Rule("`TimeIntegration:time_end` must be greater than `TimeIntegration:time_begin`.", _time_order,
         ("TimeIntegration",)),
    Rule("`TimeIntegration:dt_min` must be smaller than `TimeIntegration:dt_max`.", _dt_order, ("TimeIntegration",)),
    Rule("`Scheme:velocity = \"prescribed\"` requires `Scheme:hydro = \"none\"` (a prescribed flow runs no momentum equation).",
         _prescribed_no_hydro, ("Scheme",)),
    Rule("`MHD:diffusion_integrator = \"rkl2\"` and `MHD:cleaning_integrator = \"substeps\"` require "
         "`Scheme:velocity = \"prescribed\"`.",
         _split_terms_need_prescribed_velocity, ("Scheme", "MHD")),
    Rule("`MHD:ohmic_operator = \"taylor_corrected\"` or `\"taylor_fourth_order\"` requires "
         "`Scheme:velocity = \"prescribed\"` and "
         "`MHD:resistivity = \"constant\"`.", _taylor_ohmic_scope, ("Scheme", "MHD")),
    Rule("`MHD:stretching_gradient = \"cubic_fit\"` requires `Scheme:velocity = \"prescribed\"`.",
         _cubic_stretching_scope, ("Scheme", "MHD")),
    Rule("`Scheme:gravity = \"pm\"` requires `Scheme:velocity = \"evolved\"`.", _gravity_needs_evolved_velocity,
         ("Scheme",)),
    Rule("`Gravity:mesh_side_length` must be even.", _mesh_even, ("Gravity",)),
    Rule("`Gravity:short_range = \"p3m\"` needs `a_smooth >= 1`, `gradient = \"spectral\"` and "
         "`r_cut_max * a_smooth` below half `mesh_side_length`.", _p3m_split, ("Gravity",)),
    Rule("`Gravity:max_physical_baryon_softening` is required (> 0) with gas and must be 0 without.",
         _baryon_softening_with_gas, ("Scheme", "Gravity")),
    Rule("`Scheme:cosmology = true` requires `Scheme:velocity = \"evolved\"`.", _cosmology_needs_evolved_velocity,
         ("Scheme",)),
    Rule("With `Scheme:cosmology = true`: `Cosmology:a_end > a_begin`, `TimeIntegration:time_begin` and "
         "`Snapshots:time_first` left out, output `delta_time` ratios > 1.", _cosmology_span,
         ("Scheme", "Cosmology", "TimeIntegration", "Snapshots", "Statistics")),
    Rule("With `Scheme:cosmology = true`, `TimeIntegration:time_end` is left out.", _cosmology_time_end_unused,
         ("Scheme", "TimeIntegration")),
    Rule("A cosmological scene with gas needs `Cosmology:Omega_b > 0`.", _cosmology_gas_has_baryons,
         ("Scheme", "Cosmology")),
    Rule("With `Scheme:cosmology = true` and gravity, `Gravity:comoving_DM_softening` (and, with gas, "
         "`comoving_baryon_softening`) are required (> 0).", _comoving_softenings, ("Scheme", "Gravity")),
    Rule("`Scheme:cosmology = true` needs `EoS:adiabatic_index = 5/3`.", _cosmology_adiabatic_index,
         ("Scheme", "EoS")),
    Rule("`TimeBins:scheme = \"bins\"` requires `Scheme:hydro = \"sphenix\"` (or a gravity-only scene) and "
         "`MHD:resistivity = \"constant\"`.", _time_bins_scope,
         ("TimeBins", "Scheme", "MHD")),
)

# SWIFT sections we know of but do not implement yet: a clearer message than
# "unknown section".
RESERVED_SECTIONS = {
    "FOF": "friends-of-friends halo finding is not part of this code; run a halo finder on the snapshots",
}

# A family is the set of scenes in runs/<family>/; its [Scheme] choices fix
# which sections its scenes may use (see config.family_sections).
FAMILIES = {
    "roberts_flow": {"hydro": "none", "mhd": "direct_induction", "velocity": "prescribed"},
    "abc_flow": {"hydro": "none", "mhd": "direct_induction", "velocity": "prescribed"},
    "mhd_tests": {"hydro": "sphenix", "mhd": "direct_induction", "velocity": "evolved"},
    # Gas and dark matter; the gravity-only scene sets hydro = mhd = 'none' (its keys are a subset).
    "gravity": {"hydro": "sphenix", "mhd": "direct_induction", "velocity": "evolved", "gravity": "pm"},
    # Gas and dark matter in the expanding background (paper section 5).
    "cosmo": {"hydro": "sphenix", "mhd": "direct_induction", "velocity": "evolved", "gravity": "pm",
              "cosmology": True},
}

SCHEMA = Schema(SECTIONS, RULES, scheme_section="Scheme",
                reserved_sections=RESERVED_SECTIONS, families=FAMILIES)
