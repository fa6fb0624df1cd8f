"""Internal unit system of comoving runs and its conversions (astropy does every one).

Base units: mass 1e10 Msun, length Mpc, velocity km/s, hence time Mpc/(km/s)
(~977.8 Gyr, so H0 = 100 h in internal units), current 1 A, temperature 1 K.

Magnetic fields are held in a rationalised (SI-form) system: the Lorentz force is
(curl B) x B / mu0 and the magnetic energy density B^2 / (2 mu0), with mu0 expressed in
internal units (``UnitSystem.mu0``; ~1.95e-30 for the default units). The unit of B is
then U_M / (U_t^2 U_I) ~ 20.9 T for U_I = 1 A, exactly the dimensions SWIFT's unit
attributes give MagneticFluxDensities (U_M 1, U_t -2, U_I -1), so swiftsimio reads
our B in tesla. Gauss (and microgauss) come from astropy's 1 G = 1e-4 T.

``UnitSystem.cgs_base_units()`` is the ``units`` dict of
``cosmo_spmhd.io.snapshot.SnapshotHeader`` (SWIFT's five base units in cgs, current in
Ampere).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import astropy.constants as const
import astropy.units as u
import numpy as np

__all__ = ["UnitSystem", "COSMO_UNITS", "UNIT_EXPONENTS"]

# Exponents of (U_M, U_L, U_t, U_I, U_T) of quantities the cosmology code converts.
UNIT_EXPONENTS = {
    "length": (0, 1, 0, 0, 0),
    "velocity": (0, 1, -1, 0, 0),
    "time": (0, 0, 1, 0, 0),
    "mass": (1, 0, 0, 0, 0),
    "density": (1, -3, 0, 0, 0),
    "specific_energy": (0, 2, -2, 0, 0),
    "magnetic_field": (1, 0, -2, -1, 0),
    "permeability": (1, 1, -2, -2, 0),
    "diffusivity": (0, 2, -1, 0, 0),
    "gravitational_constant": (-1, 3, -2, 0, 0),
}


def _check_quantity(name, q, physical_type):
    if not isinstance(q, u.Quantity) or q.unit.physical_type != physical_type or not q.value > 0:
        raise ValueError(f"UnitSystem.{name} = {q!r} must be a positive astropy Quantity "
                         f"of physical type {physical_type!r}")


@dataclass(frozen=True)
class UnitSystem:
    mass: u.Quantity = field(default_factory=lambda: 1.0e10 * u.Msun)
    length: u.Quantity = field(default_factory=lambda: 1.0 * u.Mpc)
    velocity: u.Quantity = field(default_factory=lambda: 1.0 * u.km / u.s)
    current: u.Quantity = field(default_factory=lambda: 1.0 * u.A)
    temperature: u.Quantity = field(default_factory=lambda: 1.0 * u.K)

    def __post_init__(self):
        _check_quantity("mass", self.mass, "mass")
        _check_quantity("length", self.length, "length")
        _check_quantity("velocity", self.velocity, "speed")
        _check_quantity("current", self.current, "electrical current")
        _check_quantity("temperature", self.temperature, "temperature")

    @property
    def time(self) -> u.Quantity:
        return (self.length / self.velocity).to(u.s)

    def unit(self, exponents) -> u.Quantity:
        """The internal unit of a quantity with (U_M, U_L, U_t, U_I, U_T) exponents."""
        if len(exponents) != 5:
            raise ValueError(f"exponents = {exponents!r} must have 5 entries (U_M, U_L, U_t, U_I, U_T)")
        eM, eL, et, eI, eT = exponents
        return (self.mass ** eM * self.length ** eL * self.time ** et
                * self.current ** eI * self.temperature ** eT)

    def to_internal(self, q: u.Quantity, exponents) -> np.ndarray | float:
        """Value of the astropy quantity ``q`` in internal units (a ValueError if the
        dimensions do not match ``exponents``)."""
        try:
            return (q / self.unit(exponents)).to_value(u.dimensionless_unscaled)
        except u.UnitConversionError as err:
            raise ValueError(f"quantity {q!r} does not have the dimensions {exponents!r}: {err}") from None

    def from_internal(self, value, exponents) -> u.Quantity:
        return np.asarray(value) * self.unit(exponents)

    def cgs_base_units(self) -> dict[str, float]:
        """SWIFT's /Units attributes: the five base units in cgs (current in Ampere)."""
        return {
            "U_M": float(self.mass.to_value(u.g)),
            "U_L": float(self.length.to_value(u.cm)),
            "U_t": float(self.time.to_value(u.s)),
            "U_I": float(self.current.to_value(u.A)),
            "U_T": float(self.temperature.to_value(u.K)),
        }

    # ------------------------------------------------------------ constants
    @property
    def mu0(self) -> float:
        """Vacuum permeability in internal units."""
        return float(self.to_internal(const.mu0, UNIT_EXPONENTS["permeability"]))

    @property
    def G(self) -> float:
        return float(self.to_internal(const.G, UNIT_EXPONENTS["gravitational_constant"]))

    def boltzmann_over_proton_mass(self) -> float:
        """k_B / m_p in internal specific energy per kelvin."""
        kT = (const.k_B / const.m_p * self.temperature)
        return float(self.to_internal(kT, UNIT_EXPONENTS["specific_energy"]))

    # ------------------------------------------------------------ magnetic fields
    def magnetic_field_to(self, B_internal, target=u.uG) -> np.ndarray:
        """Internal B -> values in ``target`` (default microgauss; tesla and gauss work)."""
        return self.from_internal(B_internal, UNIT_EXPONENTS["magnetic_field"]).to_value(target)

    def magnetic_field_from(self, B, unit=u.uG) -> np.ndarray:
        """Values of B in ``unit`` (default microgauss) -> internal units."""
        return self.to_internal(np.asarray(B) * unit, UNIT_EXPONENTS["magnetic_field"])

    def resistivity_from_cgs(self, eta_cm2_per_s: float) -> float:
        """A (physical) magnetic diffusivity in cm^2/s -> internal units (Mpc km/s)."""
        if not (np.isfinite(eta_cm2_per_s) and eta_cm2_per_s >= 0.0):
            raise ValueError(f"eta = {eta_cm2_per_s!r} cm^2/s must be a finite number >= 0")
        return float(self.to_internal(eta_cm2_per_s * u.cm ** 2 / u.s, UNIT_EXPONENTS["diffusivity"]))


COSMO_UNITS = UnitSystem()
