"""A snapshot written by the existing SWIFT-layout writer with our cosmology and units.

Known answers: swiftsimio reads back the scale factor, redshift and cosmology we wrote;
B_c in tesla times 1e10 is microgauss (1 G = 1e-4 T), and its physical value is
a^-2 B_c (the a-exponent of docs/comoving.md).
"""
import numpy as np
import pytest

from cosmo_spmhd.cosmology.comoving import a_exponents
from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
from cosmo_spmhd.io.snapshot import SnapshotHeader, write_snapshot
from cosmo_spmhd.mhd.fields import DIRECT_INDUCTION_FIELDS
from cosmo_spmhd.particles import GAS_CORE_FIELDS, ParticleStore
from ics.cosmological import ICParameters, make_cosmological_ics

swiftsimio = pytest.importorskip("swiftsimio")


def test_cosmological_snapshot_loads_in_swiftsimio(tmp_path):
    cosmo = Cosmology(FLAMINGO)
    ics = make_cosmological_ics(cosmo, ICParameters(box=150.0, n=8, seed=9))
    gas = ics.gas
    specs = [s for s in GAS_CORE_FIELDS + DIRECT_INDUCTION_FIELDS if s.name in ("pos", "vel", "mass", "ids", "h", "B")]
    store = ParticleStore.allocate(gas.n, specs)
    store.pos[:] = gas.pos
    store.vel[:] = gas.vel
    store.mass[:] = gas.mass
    store.ids[:] = gas.ids
    store.h[:] = gas.smoothing_length
    store.B[:] = gas.magnetic_field
    header = SnapshotHeader(box_size=[150.0] * 3, run_name="metadata test",
                            **cosmo.snapshot_header_fields(ics.a, ics.a, 1.0))
    path = tmp_path / "snap_0000.hdf5"
    write_snapshot(path, store, header)

    data = swiftsimio.load(str(path))
    assert data.metadata.scale_factor == pytest.approx(1.0 / 64.0, rel=1e-12)
    assert data.metadata.redshift == pytest.approx(63.0, rel=1e-12)
    c = data.metadata.cosmology
    assert (c.Om0, c.Ob0) == (pytest.approx(0.306, rel=1e-12), pytest.approx(0.0486, rel=1e-12))
    assert c.Ode0 == pytest.approx(0.693922, abs=2e-7)
    # Radiation rebuilt by swiftsimio from T_CMB_0, N_eff, N_ur matches astropy's here.
    assert c.Ogamma0 + c.Onu0 == pytest.approx(cosmo.astropy.Ogamma0 + cosmo.astropy.Onu0, rel=1e-5)
    B = data.gas.magnetic_flux_densities
    assert B.cosmo_factor.a_factor == pytest.approx(ics.a ** a_exponents()["MagneticFluxDensities"], rel=1e-12)
    B_uG = 1e10 * B.to_value("T")
    np.testing.assert_allclose(B_uG, cosmo.units.magnetic_field_to(store.B), rtol=1e-5)
    rms_phys = 1e10 * np.sqrt(np.mean(np.sum(B.to_physical().to_value("T") ** 2, axis=1)))
    assert rms_phys == pytest.approx(1e-6 * 64.0 ** 2, rel=1e-5)
