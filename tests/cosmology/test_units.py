"""Internal units: mu0 and field conversions against values computed by hand from
SI/cgs definitions (1 G = 1e-4 T, mu0 = 4 pi 1e-7 N/A^2 to CODATA precision)."""
import math

import astropy.constants as const
import astropy.units as u
import numpy as np
import pytest

from cosmo_spmhd.io.snapshot import SnapshotHeader
from cosmo_spmhd.cosmology.units import COSMO_UNITS, UnitSystem

MSUN_G = 1.988409870698051e33  # IAU 2015 nominal solar mass (astropy's), in g
MPC_CM = 3.0856775814913673e24


def test_base_units_in_cgs():
    cgs = COSMO_UNITS.cgs_base_units()
    assert cgs["U_M"] == pytest.approx(1e10 * MSUN_G, rel=1e-14)
    assert cgs["U_L"] == pytest.approx(MPC_CM, rel=1e-14)
    assert cgs["U_t"] == pytest.approx(MPC_CM / 1e5, rel=1e-14)
    assert cgs["U_I"] == 1.0 and cgs["U_T"] == 1.0
    SnapshotHeader(box_size=[1.0, 1.0, 1.0], time=0.0, units=cgs).validate()


def test_mu0_in_internal_units():
    cgs = COSMO_UNITS.cgs_base_units()
    # [mu0] = M L t^-2 I^-2; SI value divided by the internal unit in SI.
    unit_si = (cgs["U_M"] * 1e-3) * (cgs["U_L"] * 1e-2) / cgs["U_t"] ** 2 / cgs["U_I"] ** 2
    assert COSMO_UNITS.mu0 == pytest.approx(const.mu0.si.value / unit_si, rel=1e-13)
    assert const.mu0.si.value == pytest.approx(4e-7 * math.pi, rel=1e-9)
    # A current unit chosen to make mu0 = 1: U_I = sqrt(U_M U_L / (mu0 U_t^2)).
    I1 = math.sqrt(unit_si / const.mu0.si.value)
    assert UnitSystem(current=I1 * u.A).mu0 == pytest.approx(1.0, rel=1e-12)


def test_magnetic_field_conversions():
    cgs = COSMO_UNITS.cgs_base_units()
    tesla_per_unit = (cgs["U_M"] * 1e-3) / cgs["U_t"] ** 2 / cgs["U_I"]  # kg s^-2 A^-1
    assert COSMO_UNITS.magnetic_field_to(1.0, u.T) == pytest.approx(tesla_per_unit, rel=1e-13)
    assert COSMO_UNITS.magnetic_field_to(1.0, u.G) == pytest.approx(1e4 * tesla_per_unit, rel=1e-13)
    # The paper's comoving seed, 1e-6 microgauss = 1e-16 T, and back.
    B = COSMO_UNITS.magnetic_field_from(1e-6)
    assert B == pytest.approx(1e-16 / tesla_per_unit, rel=1e-13)
    assert COSMO_UNITS.magnetic_field_to(np.array([B]))[0] == pytest.approx(1e-6, rel=1e-13)


def test_resistivity_and_G():
    # The paper's eta = 6e27 cm^2/s in Mpc km/s.
    assert COSMO_UNITS.resistivity_from_cgs(6e27) == pytest.approx(6e27 / (MPC_CM * 1e5), rel=1e-13)
    assert COSMO_UNITS.G == pytest.approx(
        const.G.cgs.value * (1e10 * MSUN_G) / MPC_CM / 1e10, rel=1e-13)
    with pytest.raises(ValueError, match="eta"):
        COSMO_UNITS.resistivity_from_cgs(-1.0)
    with pytest.raises(ValueError, match="UnitSystem.length"):
        UnitSystem(length=1.0 * u.s)
