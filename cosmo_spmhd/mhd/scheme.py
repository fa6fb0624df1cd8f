"""The direct-induction MHD module as the engine sees it: parameters, fields, hooks.

Parameters are resolved once from the scene into this frozen object; the numba
pass in ``direct_induction`` receives plain numbers and arrays.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kernels import Kernel
from ..particles import ParticleStore
from .consistent_ohmic import (fourth_order_bound_factor, laplacian_coefficients,
                               quartic_moments)
from .cubic_gradient import cubic_fit_gradient, stretching_rate
from .direct_induction import EMPTY1, EMPTY3, induction_pass
from .fields import (ADAPTIVE_RESISTIVITY_FIELDS, DIRECT_INDUCTION_FIELDS,
                     FOURTH_ORDER_OHMIC_FIELDS, INDUCTION_TERM_FIELDS)
from .metrics import METRIC_FIELDS
from .resistivity import OWAdaptiveResistivity
from .super_step import gershgorin_rows, pair_rate

_DEDNER_OFF = (EMPTY3, EMPTY3, EMPTY3)
# dt max|lambda| the resistive criterion allows (the kick-drift-kick needs it below 1).
DIFFUSION_STABILITY = 0.9
# The Ohmic operators without the Brookshaw form's first-order Taylor term.
TAYLOR_OPERATORS = ("taylor_corrected", "taylor_fourth_order")


@dataclass(frozen=True)
class DirectInduction:
    kernel: Kernel
    mu0: float
    eta: float
    sigma_h: float
    sigma_divv: float
    sigma_p: float
    alpha_B: float
    diffusion_cfl: float
    corrected_gradients: bool
    omega_floor: float
    normalised_laplacian: bool
    keep_terms: bool
    tensile_correction: bool = True
    volume_weighted_stretching: bool = False
    # A prescribed flow makes the field passive: the induction equation is linear in B, so
    # nothing may depend on its amplitude. The Alfven speed then stays out of the cleaning
    # and signal speeds (with it, a growing dynamo field drove the CFL step of a kinematic
    # run down by a factor 500 once B_rms passed B_eq, and the run's answer depended on the
    # arbitrary seed amplitude).
    passive_field: bool = False
    # MHD:diffusion_integrator = 'rkl2': the Ohmic term leaves the kick-drift-kick and is
    # integrated by Runge-Kutta-Legendre stages (super_step.py), which lift its h^2 / eta
    # step limit; the engine drives them with the operator each pass exports.
    super_step: bool = False
    # MHD:cleaning_integrator = 'substeps': the Dedner terms leave the kick-drift-kick and
    # are integrated in Verlet substeps (cleaning_substeps.py) with the operator each pass
    # exports, so the cleaning speed no longer limits the step.
    cleaning_substeps: bool = False
    # MHD:resistivity = 'ow_adaptive': a per-particle resistivity eta_a (store field eta_ohm)
    # that the engine relaxes after every pass toward OW = target (resistivity.py); None: the
    # constant eta above.
    adaptive: OWAdaptiveResistivity | None = None
    # MHD:ohmic_operator = 'taylor_corrected': the Ohmic Laplacian without the first-order
    # Taylor term that a disordered load leaves in the Brookshaw form (consistent_ohmic.py);
    # 'brookshaw': the pair-symmetric form of the induction pass; 'taylor_fourth_order': the
    # Taylor-corrected operator with its h^2 error removed by a deferred correction.
    ohmic_operator: str = "brookshaw"
    # MHD:stretching_gradient = 'cubic_fit': the stretching term's velocity gradient from a
    # weighted cubic fit (cubic_gradient.py) in place of the pass's linear-exact one.
    stretching_gradient: str = "linear_exact"

    @classmethod
    def from_scene(cls, scene, keep_terms: bool = False) -> "DirectInduction":
        m = scene["MHD"]
        return cls(kernel=Kernel.from_name(scene["SPH"].kernel),
                   mu0=scene["PhysicalConstants"].vacuum_permeability,
                   eta=m.resistive_eta, sigma_h=m.hyperbolic_dedner,
                   sigma_divv=m.hyperbolic_dedner_divv, sigma_p=m.parabolic_dedner,
                   alpha_B=m.artificial_resistivity_alpha, diffusion_cfl=m.diffusion_CFL,
                   corrected_gradients=m.corrected_gradients, omega_floor=m.grad_h_floor,
                   normalised_laplacian=m.normalised_laplacian, keep_terms=keep_terms,
                   tensile_correction=m.tensile_correction,
                   volume_weighted_stretching=m.volume_weighted_stretching,
                   passive_field=scene["Scheme"].velocity == "prescribed",
                   super_step=m.diffusion_integrator == "rkl2" and (
                       m.resistive_eta > 0.0 or m.resistivity == "ow_adaptive"),
                   cleaning_substeps=m.cleaning_integrator == "substeps",
                   adaptive=(OWAdaptiveResistivity.from_section(m)
                             if m.resistivity == "ow_adaptive" else None),
                   ohmic_operator=m.ohmic_operator, stretching_gradient=m.stretching_gradient)

    @property
    def fields(self):
        return DIRECT_INDUCTION_FIELDS + (INDUCTION_TERM_FIELDS + METRIC_FIELDS
                                          if self.keep_terms else ()) + \
            (ADAPTIVE_RESISTIVITY_FIELDS if self.adaptive is not None else ()) + \
            (FOURTH_ORDER_OHMIC_FIELDS if self.fourth_order_ohmic else ())

    @property
    def fourth_order_ohmic(self) -> bool:
        return self.ohmic_operator == "taylor_fourth_order"

    @property
    def resistivity_ghost_fields(self) -> tuple[str, ...]:
        """What a pass with the Ohmic pair terms (induction, heating) reads at neighbours
        beyond its own fields."""
        return ("eta_ohm",) if self.adaptive is not None else ()

    @property
    def ghost_fields(self) -> tuple[str, ...]:
        """Fields the induction pass reads at neighbours: what ghosts must hold for it."""
        return ("pos", "vel", "mass", "h", "rho", "omega", "B", "psi", "c_h") + \
            self.resistivity_ghost_fields

    def resistivity(self, store):
        """The ``eta`` argument of the passes: the constant eta, or the per-particle values of
        ``store`` (a view with the ghosts appended)."""
        return self.eta if self.adaptive is None else store.eta_ohm

    @property
    def exports_ohmic_coefficients(self) -> bool:
        """Whether the induction pass writes pair coefficients of the Ohmic term: the RKL2
        operator's, or the unit-resistivity ones a per-particle eta is applied to."""
        return self.super_step or self.adaptive is not None

    # Evolved variables and their rates, in the order the integrator kicks them.
    evolved = (("B_over_rho", "dB_over_rho_dt"), ("psi_hat", "dpsi_hat_dt"))

    def set_initial_field(self, store: ParticleStore, B: np.ndarray) -> None:
        store.B_over_rho = B / store.rho[:, None]
        store.psi_hat = 0.0
        if self.adaptive is not None:
            store.eta_ohm = self.eta

    def derive(self, store: ParticleStore, B_over_rho: np.ndarray, psi_hat: np.ndarray,
               c_s: np.ndarray) -> np.ndarray:
        """B, the cleaning speed and psi (into the store) from the (predicted) evolved
        variables."""
        B = store.B
        np.multiply(B_over_rho, store.rho[:, None], out=B)
        if self.passive_field:
            store.c_h[...] = c_s
        else:
            vA2 = np.einsum("ij,ij->i", B, B) / (self.mu0 * store.rho)
            np.sqrt(c_s * c_s + vA2, out=store.c_h)
        np.multiply(psi_hat, store.c_h, out=store.psi)

    def force(self, store: ParticleStore, box: np.ndarray, pairs, psi_hat: np.ndarray,
              with_terms: bool = True, ohm_coef: np.ndarray | None = None,
              dedner_operator: tuple | None = None, extend=None) -> None:
        """The induction pass: rates of B/rho and psi_hat, div B, curl B, <grad 1>, v_sig;
        with ``with_terms`` (and the metrics on) also the separate source terms, the
        magnetic force and the Laplacian of B, which only outputs need.

        ``store`` holds (or views, under MPI with ghosts appended) the ``ghost_fields``
        for every particle the pair list names; psi and B come from ``derive``.

        With ``super_step`` the Ohmic term stays out of the rates and its pair coefficients
        go to ``ohm_coef`` (one entry per pair of ``pairs``; with ``adaptive`` those of unit
        resistivity, in either integrator, and ``store.ow_eta`` is written); with
        ``cleaning_substeps`` the Dedner terms stay out and their operator goes to
        ``dedner_operator`` = (ded_self, ded_pair, div_pair), arrays of n x 3 and (pairs) x 3.
        ``extend(owned)``: a per-particle array of the owned rows followed by the ghosts'
        (the domain's exchange), which the fourth-order Ohmic term needs under MPI."""
        k = self.kernel
        if self.exports_ohmic_coefficients:
            if ohm_coef is None or ohm_coef.shape[0] != pairs.nbr.shape[0]:
                raise ValueError("the super-stepped or per-particle Ohmic term needs a coefficient "
                                 "array with one entry per pair of the list")
        else:
            ohm_coef = EMPTY1
        if self.cleaning_substeps:
            if dedner_operator is None or dedner_operator[1].shape[0] != pairs.nbr.shape[0]:
                raise ValueError("the substepped cleaning needs operator arrays with one row per "
                                 "pair of the list")
        else:
            dedner_operator = _DEDNER_OFF
        if self.keep_terms and with_terms:
            terms = (store.ind_stretching, store.ind_dedner, store.ind_ohmic, store.ind_artificial)
            extra = (store.f_mag, store.lapB)
        else:
            terms = (EMPTY3,) * 4
            extra = (EMPTY3, EMPTY3)
        # With eta = 0 there is no Ohmic term: the pass's own (zero) one stands.
        taylor = self.ohmic_operator in TAYLOR_OPERATORS and self.eta > 0.0
        stretch = self._cubic_stretching(store, box, pairs) if self.stretching_gradient == "cubic_fit" \
            else EMPTY3
        induction_pass(k.kid, k.gamma, store.pos, store.vel, store.mass, store.h, store.rho,
                       store.omega, store.B, store.psi, store.c_h, psi_hat, box, pairs.offsets,
                       pairs.nbr, 0.0 if taylor else self.resistivity(store), self.alpha_B, self.sigma_h,
                       self.sigma_divv, self.sigma_p, self.corrected_gradients,
                       store.dB_over_rho_dt, store.dpsi_hat_dt, store.divB, store.curlB,
                       store.divv, store.dh_dt, store.grad1, store.v_sig,
                       store.diff_rate, *terms, self.mu0, *extra,
                       self.omega_floor, self.normalised_laplacian, self.volume_weighted_stretching,
                       EMPTY1 if taylor else ohm_coef, not self.super_step, *dedner_operator,
                       not self.cleaning_substeps,
                       store.ow_eta if self.adaptive is not None else EMPTY1, stretch)
        if taylor:
            self._taylor_ohmic(store, box, pairs, ohm_coef, keep=self.keep_terms and with_terms,
                               extend=extend)

    def _cubic_stretching(self, store, box, pairs) -> np.ndarray:
        """(grad v) . B_a / rho_a with the cubic-fit gradient; NaN where the fit falls back
        (the pass then keeps its own term there)."""
        k = self.kernel
        n = pairs.offsets.shape[0] - 1
        grad = np.zeros((n, 3, 3))
        fallback = np.zeros(n, dtype=np.int8)
        cubic_fit_gradient(k.kid, k.gamma, store.pos, store.vel, store.h, box, pairs.offsets,
                           pairs.nbr, grad, fallback)
        out = stretching_rate(grad, store.B, store.rho)
        out[fallback == 1] = np.nan
        return out

    def _taylor_ohmic(self, store, box, pairs, ohm_coef, keep: bool, extend=None) -> None:
        """The Ohmic term with the Taylor-corrected operator (consistent_ohmic.py), after a
        pass run with eta = 0: into the rates and the Gershgorin rows, or as the RKL2
        operator's coefficients; the Laplacian of B for the metrics (OW, eq. 52). The
        fourth-order form also leaves its quartic moments in ``store.ohm_quartic``."""
        k = self.kernel
        offsets, nbr = pairs.offsets, pairs.nbr
        n = offsets.shape[0] - 1
        rho = store.rho
        kappa = np.empty(nbr.shape[0])
        # The rate of B/rho as the other Ohmic forms write it: sum_b c_ab (B_a - B_b), with
        # c_ab = -eta kappa_ab / rho_a; with RKL2 straight into the exported operator.
        coef = ohm_coef if self.super_step else np.empty(nbr.shape[0])
        fallback = np.empty(n, dtype=np.int8)
        laplacian_coefficients(k.kid, k.gamma, store.pos, store.mass, store.h, rho, box,
                               offsets, nbr, -self.eta / rho[:n], kappa, coef, fallback)
        quartic = None
        if self.fourth_order_ohmic:
            quartic = store.ohm_quartic
            quartic_moments(store.pos, box, offsets, nbr, kappa, quartic)
        if not (keep or not self.super_step):
            return
        rate = pair_rate(offsets, nbr, coef, store.B, rho, quartic, self.eta, extend)
        if keep:
            np.multiply(rate, rho[:n, None] / self.eta, out=store.lapB[:n])
            store.ind_ohmic[:n] = rate
        if self.super_step:
            return
        store.dB_over_rho_dt[:n] += rate
        rows = np.empty(n)
        gershgorin_rows(offsets, nbr, coef, rho, rows)
        if quartic is not None:
            rows *= fourth_order_bound_factor(quartic[:n], float(rows.max()) if n else 0.0,
                                              self.eta)
        store.diff_rate[:n] += rows

    def timestep_candidates(self, store: ParticleStore, cfl: float) -> dict[str, np.ndarray]:
        """Per-particle limits beyond the CFL one: Ohmic diffusion and Dedner damping/waves."""
        h = store.h
        out = {}
        explicit_ohmic = (self.eta > 0.0 or self.adaptive is not None) and not self.super_step
        if explicit_ohmic or self.alpha_B > 0.0:
            # The explicit diffusion is stable for dt |lambda| < 1; diff_rate bounds |lambda|
            # row by row (with super_step it holds the artificial resistivity's rows alone:
            # the Ohmic term then sets the RKL2 stage count, not the step). h^2 / eta alone
            # let a clump of particles (a chaotic prescribed flow gathers them: 7 within
            # 0.13 h of each other at 48^3, ABC, t = 62) reach dt |lambda| = 1.19 and blow
            # the field up by 1e15 in five time units.
            limit = np.full(h.shape, np.inf)
            np.divide(DIFFUSION_STABILITY, store.diff_rate, out=limit, where=store.diff_rate > 0.0)
            if explicit_ohmic and self.adaptive is not None:
                # eta_a is the one the next pass uses (the engine relaxes it before the choice,
                # and corrects diff_rate for it).
                eta = store.eta_ohm
                h2_limit = np.full(h.shape, np.inf)
                np.divide(self.diffusion_cfl * h * h, eta, out=h2_limit, where=eta > 0.0)
                np.minimum(limit, h2_limit, out=limit)
            elif explicit_ohmic:
                np.minimum(limit, self.diffusion_cfl * h * h / self.eta, out=limit)
            out["resistive"] = limit
        if self.cleaning_substeps:
            return out  # waves and damping set the substeps instead
        if self.sigma_h > 0.0:
            # Dedner waves travel at sqrt(sigma_h) c_h; same Courant form as the CFL limit.
            out["cleaning"] = cfl * self.kernel.gamma * h / (math.sqrt(self.sigma_h) * store.c_h)
        if self.sigma_p > 0.0:
            # Parabolic damping rate sigma_p c_h / h; the two-stage scheme is stable below 2.
            out["damping"] = 0.5 * h / (self.sigma_p * store.c_h)
        return out
