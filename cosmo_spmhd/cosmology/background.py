"""Background cosmology for comoving runs: a(t), the leapfrog drift and kick factors,
linear growth factors.

The expansion history comes from astropy (``FlatLambdaCDM``, ``Flatw0waCDM`` or the
non-flat classes; radiation optional, massless neutrinos only, see
``make_astropy_cosmology``). Everything here is in the internal unit system of
``cosmo_spmhd.units`` (Mpc, km/s, 1e10 Msun), so times are in Mpc/(km/s) and the
Hubble rate in km/s/Mpc.

Leapfrog convention (derived in ``docs/comoving.md``): comoving positions x = r / a and
canonical momenta p = a^2 dx/dt = a u (u the peculiar velocity). Then

    dx/dt = p / a^2,           drift factor  D(t0, t1) = int dt / a^2 ,
    dp/dt = -grad Phi_c / a,   kick factor   K(t0, t1) = int dt / a ,

with grad^2 Phi_c = 4 pi G (rho_c - mean rho_c) the comoving potential. The induction,
Ohmic and energy equations in comoving variables carry 1/a^2 (they integrate with the
drift factor), the Lorentz force 1/a (kick factor), the pressure force a^(3 - 3 gamma)
(``hydro_kick_factor``). The factors are integrals over ln a,

    int dt / a^n = int dln a / (a^n H(a)),

done once per table interval with an 8-point Gauss-Legendre rule (exact to round-off
for these smooth integrands) and interpolated with cubic Hermite splines that use the
exact integrands as derivatives, so a lookup costs one spline evaluation and agrees with
adaptive quadrature to ~1e-12 (``tests/cosmology/test_background.py``).

Growth: D1 solves D'' + (2 + dlnH/dlna) D' = 3/2 Omega_m(a) D (primes d/dln a) from
the Meszaros growing mode D = a + 2 a_eq / 3 deep in the radiation era, and the
second-order (2LPT) factor D2 solves the same operator with source -3/2 Omega_m(a) D1^2
(D2 -> -3/7 D1^2 in matter domination). ``growth_factor`` is normalised to D(a)/a -> 1
in the matter era (the normalisation the A_s amplitude relation uses); divide by
``growth_factor(1)`` for D(a=1) = 1. Radiation is smooth here (no radiation
perturbations) and all matter clusters like CDM. For LambdaCDM it agrees with the integral form
D = 5/2 Omega_m E(a) int_0^a da' / (a' E)^3 (test).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import astropy.units as u
import numpy as np
from astropy import cosmology as apc
from scipy import integrate, interpolate, special

from .units import COSMO_UNITS, UnitSystem

__all__ = ["Cosmology", "make_astropy_cosmology", "FLAMINGO", "flamingo"]


@dataclass(frozen=True)
class CosmologyParameters:
    """The parameters a run file names; ``Omega_lambda=None`` means flat."""

    h: float
    Omega_cdm: float
    Omega_b: float
    Omega_lambda: float | None = None
    w0: float = -1.0
    wa: float = 0.0
    T_cmb: float = 2.7255  # K; 0 switches radiation off
    N_eff: float = 3.044  # massless neutrino species counted as radiation
    n_s: float = 0.967
    A_s: float | None = None  # primordial curvature amplitude at k_pivot
    sigma_8: float | None = None
    k_pivot: float = 0.05  # 1/Mpc

    @property
    def Omega_m(self) -> float:
        return self.Omega_cdm + self.Omega_b


# Schaye et al. (2023) as quoted in the paper's section 5.1: Omega_cdm includes the
# 0.06 eV neutrino (treated as cold here); 2.0308 massless species plus photons make
# Omega_r = 7.79e-5, so that flatness gives Omega_lambda = 0.693922 as quoted.
FLAMINGO = CosmologyParameters(h=0.681, Omega_cdm=0.2574, Omega_b=0.0486, Omega_lambda=None,
                               T_cmb=2.7255, N_eff=2.0308, n_s=0.967, A_s=2.099e-9)
FLAMINGO_OMEGA_LAMBDA = 0.693922


def _check_positive(name, value, allow_zero=False):
    ok = value >= 0.0 if allow_zero else value > 0.0
    if not (np.isfinite(value) and ok):
        raise ValueError(f"{name} = {value!r} must be a finite number "
                         f"{'>= 0' if allow_zero else '> 0'}")


def make_astropy_cosmology(p: CosmologyParameters, radiation: bool = True):
    """The astropy background for ``p``.

    Flat unless ``Omega_lambda`` is given; w0-wa dark energy when (w0, wa) != (-1, 0).
    ``radiation=False`` (or T_cmb = 0) drops photons and neutrinos entirely.
    """
    _check_positive("h", p.h)
    _check_positive("Omega_cdm", p.Omega_cdm, allow_zero=True)
    _check_positive("Omega_b", p.Omega_b, allow_zero=True)
    _check_positive("T_cmb", p.T_cmb, allow_zero=True)
    _check_positive("N_eff", p.N_eff, allow_zero=True)
    if not p.Omega_m > 0.0:
        raise ValueError(f"Omega_cdm + Omega_b = {p.Omega_m!r} must be > 0")
    T = p.T_cmb if radiation else 0.0
    common = dict(H0=100.0 * p.h, Om0=p.Omega_m, Ob0=p.Omega_b, Tcmb0=T, Neff=p.N_eff,
                  m_nu=0.0 * u.eV)
    lcdm = (p.w0, p.wa) == (-1.0, 0.0)
    if p.Omega_lambda is None:
        return apc.FlatLambdaCDM(**common) if lcdm else apc.Flatw0waCDM(w0=p.w0, wa=p.wa, **common)
    _check_positive("Omega_lambda", p.Omega_lambda, allow_zero=True)
    if lcdm:
        return apc.LambdaCDM(Ode0=p.Omega_lambda, **common)
    return apc.w0waCDM(Ode0=p.Omega_lambda, w0=p.w0, wa=p.wa, **common)


_GL_X, _GL_W = special.roots_legendre(8)


class Cosmology:
    """Tabulated background on ln a in [ln a_min, ln a_max] (internal units).

    ``a_min`` should be below the starting scale factor of the run (default z = 999);
    lookups outside the table raise a ValueError naming the scale factor.
    """

    def __init__(self, params: CosmologyParameters, *, radiation: bool = True,
                 units: UnitSystem = COSMO_UNITS, a_min: float = 1.0e-3, a_max: float = 1.0,
                 n_table: int = 4096):
        _check_positive("a_min", a_min)
        if not a_max > a_min:
            raise ValueError(f"a_max = {a_max!r} must be > a_min = {a_min!r}")
        if n_table < 16:
            raise ValueError(f"n_table = {n_table!r} must be >= 16")
        self.params = params
        self.units = units
        self.astropy = make_astropy_cosmology(params, radiation)
        self.H0 = float((self.astropy.H0 * units.time).to(u.dimensionless_unscaled))
        self.a_min, self.a_max = float(a_min), float(a_max)
        self._lna = np.linspace(math.log(a_min), math.log(a_max), n_table)
        self._build_time_tables()
        self._build_growth_tables()

    # ---------------------------------------------------------------- background
    def E(self, a):
        """H(a) / H0 from astropy."""
        return self.astropy.efunc(1.0 / np.asarray(a, dtype=np.float64) - 1.0)

    def H(self, a):
        """Hubble rate in internal units (km/s/Mpc)."""
        return self.H0 * self.E(a)

    def dlnH_dlna(self, a):
        """-(1/2) sum_i (3 (1 + w_i)) Omega_i(a): exact for massless neutrinos."""
        z = 1.0 / np.asarray(a, dtype=np.float64) - 1.0
        c = self.astropy
        rad = c.Ogamma(z) + c.Onu(z)
        return -0.5 * (4.0 * rad + 3.0 * c.Om(z) + 2.0 * c.Ok(z)
                       + 3.0 * (1.0 + c.w(z)) * c.Ode(z))

    def Omega_m(self, a):
        return self.astropy.Om(1.0 / np.asarray(a, dtype=np.float64) - 1.0)

    def integrand(self, a, n: float):
        """d/dln a of int dt / a^n = 1 / (a^n H)."""
        a = np.asarray(a, dtype=np.float64)
        return 1.0 / (a ** n * self.H(a))

    def _interval_integrals(self, n: float) -> np.ndarray:
        """int dt / a^n over each table interval (8-point Gauss-Legendre in ln a)."""
        lo, hi = self._lna[:-1], self._lna[1:]
        half = 0.5 * (hi - lo)
        nodes = (0.5 * (hi + lo))[:, None] + half[:, None] * _GL_X[None, :]
        vals = self.integrand(np.exp(nodes), n)
        return half * (vals @ _GL_W)

    def _hermite(self, n: float, start: float = 0.0):
        cum = np.concatenate(([start], start + np.cumsum(self._interval_integrals(n))))
        return interpolate.CubicHermiteSpline(self._lna, cum, self.integrand(np.exp(self._lna), n))

    def _build_time_tables(self):
        # t(a_min) from a = 0: the integrand 1/(a H) -> a (radiation) or a^(1/2) (matter).
        t0, _ = integrate.quad(lambda a: 1.0 / (a * self.H(a)), 0.0, self.a_min,
                               epsabs=0.0, epsrel=1e-13, limit=200)
        self._t = self._hermite(0.0, start=t0)
        self._drift = self._hermite(2.0)
        self._kick = self._hermite(1.0)
        t_nodes = self._t(self._lna)
        self._lna_of_t = interpolate.CubicHermiteSpline(t_nodes, self._lna,
                                                        self.H(np.exp(self._lna)))
        self._hydro_kick = {}

    def _lna_checked(self, a, name="a"):
        a = np.asarray(a, dtype=np.float64)
        bad = ~((a >= self.a_min * (1 - 1e-12)) & (a <= self.a_max * (1 + 1e-12)))
        if np.any(bad):
            raise ValueError(f"{name} = {a[bad].ravel()[:3].tolist()} outside the table "
                             f"[{self.a_min!r}, {self.a_max!r}]; build Cosmology with a "
                             f"smaller a_min or larger a_max")
        return np.log(a)

    def time(self, a):
        """Cosmic time since the big bang, internal units."""
        return self._t(self._lna_checked(a))

    def scale_factor(self, t):
        """a(t), the inverse of ``time``."""
        t = np.asarray(t, dtype=np.float64)
        lo, hi = self._t(self._lna[0]), self._t(self._lna[-1])
        if np.any((t < lo * (1 - 1e-12)) | (t > hi * (1 + 1e-12))):
            raise ValueError(f"t = {t!r} outside the table [{lo!r}, {hi!r}] (internal units)")
        return np.exp(self._lna_of_t(t))

    def drift_factor(self, a0, a1):
        """int_{t(a0)}^{t(a1)} dt / a^2: Delta x = p * drift_factor."""
        return self._drift(self._lna_checked(a1, "a1")) - self._drift(self._lna_checked(a0, "a0"))

    def kick_factor(self, a0, a1):
        """int dt / a: Delta p = -grad Phi_c * kick_factor (gravity, Lorentz force)."""
        return self._kick(self._lna_checked(a1, "a1")) - self._kick(self._lna_checked(a0, "a0"))

    def hydro_kick_factor(self, a0, a1, gamma: float):
        """int dt a^(3 - 3 gamma): the pressure-gradient kick in comoving variables."""
        if not gamma > 1.0:
            raise ValueError(f"gamma = {gamma!r} must be > 1")
        key = float(gamma)
        if key not in self._hydro_kick:
            self._hydro_kick[key] = self._hermite(3.0 * key - 3.0)
        spline = self._hydro_kick[key]
        return spline(self._lna_checked(a1, "a1")) - spline(self._lna_checked(a0, "a0"))

    # ---------------------------------------------------------------- growth
    def _a_eq(self) -> float:
        c = self.astropy
        return float((c.Ogamma0 + c.Onu0) / c.Om0)

    def _growth_rhs(self, lna, y):
        a = math.exp(lna)
        D1, dD1, D2, dD2 = y
        om = 1.5 * float(self.Omega_m(a))
        drag = 2.0 + float(self.dlnH_dlna(a))
        return [dD1, om * D1 - drag * dD1, dD2, om * (D2 - D1 * D1) - drag * dD2]

    def _build_growth_tables(self):
        a_eq = self._a_eq()
        if a_eq > 0.0:
            # Meszaros growing mode D1 = a + 2 a_eq / 3 (exact for matter + smooth
            # radiation); D2 starts from rest deep in the radiation era, where its source
            # 3/2 Omega_m D1^2 vanishes as a / a_eq. The missed particular solution seeds
            # a growing-mode error of relative size ~ a_i / a_eq: D2(z = 63) changes by
            # 1.5e-3 between a_i = 1e-2 a_eq and 1e-4 a_eq, by 3.5e-6 from 1e-5 to 1e-6.
            a_i = 1.0e-6 * a_eq
            y0 = [a_i + 2.0 * a_eq / 3.0, a_i, 0.0, 0.0]
        else:
            # Matter era: D1 = a, D2 = -3/7 a^2; curvature corrects these at relative
            # order Omega_k a / Omega_m (~1e-9 here), Lambda at (a / a_Lambda)^3.
            a_i = 1.0e-8
            y0 = [a_i, a_i, -3.0 / 7.0 * a_i * a_i, -6.0 / 7.0 * a_i * a_i]
        if a_i >= self.a_min:
            raise ValueError(f"a_min = {self.a_min!r} must be above the growth start {a_i!r}")
        sol = integrate.solve_ivp(self._growth_rhs, (math.log(a_i), self._lna[-1]), y0,
                                  method="DOP853", t_eval=self._lna, rtol=1e-12, atol=1e-30)
        if not sol.success:
            raise RuntimeError(f"growth ODE failed: {sol.message}")
        D1, dD1, D2, dD2 = sol.y
        self._D1 = interpolate.CubicHermiteSpline(self._lna, D1, dD1)
        self._D2 = interpolate.CubicHermiteSpline(self._lna, D2, dD2)
        self._dD1, self._dD2 = (interpolate.CubicSpline(self._lna, dD1),
                                interpolate.CubicSpline(self._lna, dD2))

    def growth_factor(self, a):
        """Linear growing mode D1(a), normalised to D1 / a -> 1 in the matter era."""
        return self._D1(self._lna_checked(a))

    def growth_rate(self, a):
        """f = dln D1 / dln a."""
        lna = self._lna_checked(a)
        return self._dD1(lna) / self._D1(lna)

    def second_order_growth_factor(self, a):
        """D2(a) of 2LPT, the same normalisation as ``growth_factor`` squared (-3/7 D^2 in EdS)."""
        return self._D2(self._lna_checked(a))

    def second_order_growth_rate(self, a):
        lna = self._lna_checked(a)
        return self._dD2(lna) / self._D2(lna)

    # ---------------------------------------------------------------- metadata
    def swift_attributes(self, a: float, a_begin: float, a_end: float) -> dict:
        """The ``/Cosmology`` group of a SWIFT-layout snapshot (names as SWIFT writes them)."""
        c = self.astropy
        w0 = float(getattr(c, "w0", -1.0))
        wa = float(getattr(c, "wa", 0.0))
        return {
            "Cosmological run": 1,
            "H0 [internal units]": self.H0,
            "h": float(c.h),
            "Omega_m": float(c.Om0),
            "Omega_b": float(c.Ob0),
            "Omega_cdm": float(c.Om0 - c.Ob0),
            "Omega_lambda": float(c.Ode0),
            "Omega_r": float(c.Ogamma0 + c.Onu0),
            "Omega_k": float(c.Ok0),
            "w_0": w0,
            "w_a": wa,
            "w": w0,
            "T_CMB_0 [K]": float(c.Tcmb0.to_value(u.K)),
            # swiftsimio rebuilds the radiation from these: all species massless.
            "N_eff": float(c.Neff),
            "N_ur": float(c.Neff),
            "Redshift": 1.0 / a - 1.0,
            "Scale-factor": float(a),
            "a_beg": float(a_begin),
            "a_end": float(a_end),
        }

    def snapshot_header_fields(self, a: float, a_begin: float, a_end: float) -> dict:
        """Keyword arguments of ``cosmo_spmhd.io.snapshot.SnapshotHeader`` for a snapshot at
        scale factor ``a``: time, scale factor, redshift, the five base units in cgs and
        the ``/Cosmology`` attributes."""
        return {
            "time": float(self.time(a)),
            "scale_factor": float(a),
            "redshift": 1.0 / float(a) - 1.0,
            "units": self.units.cgs_base_units(),
            "cosmology": self.swift_attributes(a, a_begin, a_end),
        }


def flamingo(**kwargs) -> Cosmology:
    """The paper's cosmology (section 5.1, footnote 4) as a tabulated ``Cosmology``."""
    return Cosmology(FLAMINGO, **kwargs)
