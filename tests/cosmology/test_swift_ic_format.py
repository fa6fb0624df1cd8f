"""SWIFT HDF5 IC files: round trip, swiftsimio loading, Gadget-convention input.

Known answers: values written are read back (bit-exact for f8 coordinates and IDs,
float32 rounding for the rest); swiftsimio reports the same coordinates, masses, scale
factor and cosmology, and B_c in tesla equals ``UnitSystem.magnetic_field_to(B, T)``
(1 T = 1e10 uG); its physical B is (1 + z)^2 times the comoving one (a-exponent -2).
"""
import h5py
import numpy as np
import pytest

from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
from cosmo_spmhd.cosmology.units import COSMO_UNITS
from ics.cosmological import ICParameters, make_cosmological_ics
from ics.swift_ic_format import read_swift_ics, write_swift_ics

swiftsimio = pytest.importorskip("swiftsimio")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    cosmo = Cosmology(FLAMINGO)
    ics = make_cosmological_ics(cosmo, ICParameters(box=150.0, n=8, seed=5))
    path = tmp_path_factory.mktemp("ics") / "ics.hdf5"
    write_swift_ics(path, ics, cosmo)
    return cosmo, ics, path


def test_round_trip(written):
    _, ics, path = written
    back = read_swift_ics(path)
    assert back.box == ics.box and back.a == pytest.approx(ics.a, rel=1e-15)
    for mine, theirs in ((ics.dark_matter, back.dark_matter), (ics.gas, back.gas)):
        assert np.array_equal(theirs.pos, mine.pos)
        assert np.array_equal(theirs.ids, mine.ids)
        for name in ("vel", "mass", "internal_energy", "smoothing_length", "magnetic_field"):
            a, b = getattr(mine, name), getattr(theirs, name)
            if a is None:
                assert b is None
                continue
            np.testing.assert_allclose(b, a, rtol=2 ** -23, atol=0)
    with h5py.File(path) as f:
        hdr = f["Header"].attrs
        assert list(hdr["NumPart_Total"][:2]) == [8 ** 3, 8 ** 3]
        assert hdr["Flag_Entropy_ICs"][0] == 0
        assert set(f["PartType0"]) == {"Coordinates", "Velocities", "Masses", "ParticleIDs",
                                       "InternalEnergy", "SmoothingLength", "MagneticFluxDensities"}
        assert set(f["PartType1"]) == {"Coordinates", "Velocities", "Masses", "ParticleIDs"}
        assert f["PartType0/InternalEnergy"].attrs["a-scale exponent"][0] == pytest.approx(-2.0)


def test_swiftsimio_loads_ic_file(written):
    cosmo, ics, path = written
    data = swiftsimio.load(str(path))
    assert data.metadata.scale_factor == pytest.approx(ics.a, rel=1e-12)
    assert data.metadata.redshift == pytest.approx(63.0, rel=1e-12)
    sw_cosmo = data.metadata.cosmology
    assert sw_cosmo.Om0 == pytest.approx(0.306, rel=1e-12)
    assert sw_cosmo.Ob0 == pytest.approx(0.0486, rel=1e-12)
    assert sw_cosmo.Ode0 == pytest.approx(cosmo.astropy.Ode0, rel=1e-12)
    # swiftsimio rounds its time unit to 977.79 Gyr (2.3e-6 below U_t): 2.3e-6 on H0 and
    # 4.6e-6 (plus float32) on B ~ U_t^-2; hence 1e-5 where the time unit enters.
    assert sw_cosmo.H0.value == pytest.approx(68.1, rel=1e-5)
    np.testing.assert_allclose(data.dark_matter.coordinates.to_value("Mpc"), ics.dark_matter.pos, rtol=1e-6)
    np.testing.assert_allclose(data.gas.masses.to_value("1e10*Msun"), ics.gas.mass, rtol=1e-6)
    B_T = data.gas.magnetic_flux_densities.to_value("T")
    np.testing.assert_allclose(B_T, COSMO_UNITS.magnetic_field_to(ics.gas.magnetic_field, "T"), rtol=1e-5)
    # The comoving rms is the paper's 1e-6 uG; swiftsimio's physical one (1 + z)^2 larger.
    rms_uG = 1e10 * np.sqrt(np.mean(np.sum(B_T ** 2, axis=1)))
    assert rms_uG == pytest.approx(1e-6, rel=1e-5)
    phys = data.gas.magnetic_flux_densities.to_physical().to_value("T")
    np.testing.assert_allclose(phys, B_T * (1.0 / ics.a) ** 2, rtol=1e-6)
    # The base units of /Units (COSMO_UNITS: Mpc, 1e10 Msun, Mpc / (km/s)) ...
    units = data.metadata.units
    assert units.length.to_value("Mpc") == pytest.approx(1.0, rel=1e-12)
    assert units.mass.to_value("Msun") == pytest.approx(1e10, rel=1e-12)
    assert units.time.to_value("Gyr") == pytest.approx(977.79, rel=1e-12)  # rounded, as above
    assert units.current.to_value("A") == 1.0
    # ... and every other field in them, with its a-exponent (u_c = a^2 u, h comoving).
    for mine, theirs in ((ics.gas, data.gas), (ics.dark_matter, data.dark_matter)):
        np.testing.assert_allclose(theirs.velocities.to_value("km/s"), mine.vel, rtol=1e-5)
        assert theirs.velocities.cosmo_factor.a_factor == 1.0  # peculiar velocities
    u = data.gas.internal_energy
    np.testing.assert_allclose(u.to_value("km**2/s**2"), ics.gas.internal_energy, rtol=1e-5)
    np.testing.assert_allclose(u.to_physical().to_value("km**2/s**2"),
                               ics.gas.internal_energy / ics.a ** 2, rtol=1e-5)
    h = data.gas.smoothing_length
    np.testing.assert_allclose(h.to_value("Mpc"), ics.gas.smoothing_length, rtol=1e-6)
    np.testing.assert_allclose(h.to_physical().to_value("Mpc"), ics.a * ics.gas.smoothing_length,
                               rtol=1e-6)


def test_engine_reader_takes_ic_file(written):
    """cosmo_spmhd.io.snapshot.read_snapshot maps the file's SWIFT IC names to the store's
    fields (a file of another writer: no "Field name" attributes); with the cosmological
    scene its units and a-exponents are the scene's, so the values are those written."""
    from pathlib import Path

    from cosmo_spmhd.config import load_scene
    from cosmo_spmhd.io.snapshot import read_snapshot

    _, ics, path = written
    scene = load_scene(Path(__file__).resolve().parents[2] / "runs" / "cosmo" / "cosmo_2x16.toml")
    gas = read_snapshot(path, scene=scene)
    dm = read_snapshot(path, scene=scene, part_type=1)
    assert not gas.native and gas.box_size.tolist() == [ics.box] * 3
    np.testing.assert_allclose(gas.fields["pos"], ics.gas.pos, rtol=1e-15)
    np.testing.assert_allclose(dm.fields["pos"], ics.dark_matter.pos, rtol=1e-15)
    for name, attr in (("vel", "vel"), ("mass", "mass"), ("u", "internal_energy"),
                       ("h", "smoothing_length"), ("B", "magnetic_field")):
        np.testing.assert_allclose(gas.fields[name], getattr(ics.gas, attr), rtol=2 ** -23)
    np.testing.assert_array_equal(dm.fields["ids"], ics.dark_matter.ids)


def test_reads_gadget_convention(tmp_path):
    """A Gadget-style file: Mpc/h, 1e10 Msun/h, sqrt(a) velocities, masses in MassTable."""
    h, a, n = 0.7, 0.02, 4
    pos = np.random.default_rng(0).uniform(0, 70.0, (n, 3))
    vel = np.random.default_rng(1).normal(size=(n, 3))
    path = tmp_path / "gadget.hdf5"
    with h5py.File(path, "w") as f:
        g = f.create_group("Header")
        g.attrs["BoxSize"] = 70.0
        g.attrs["NumPart_ThisFile"] = np.array([0, n, 0, 0, 0, 0])
        g.attrs["MassTable"] = np.array([0.0, 2.5, 0, 0, 0, 0])
        g.attrs["Time"] = a
        g.attrs["HubbleParam"] = h
        g.attrs["NumFilesPerSnapshot"] = 1
        g.attrs["Flag_Entropy_ICs"] = 0
        p = f.create_group("PartType1")
        p["Coordinates"] = pos
        p["Velocities"] = vel
        p["ParticleIDs"] = np.arange(1, n + 1)
    ics = read_swift_ics(path, h_factors=True, gadget_velocities=True)
    assert ics.box == pytest.approx(100.0)
    np.testing.assert_allclose(ics.dark_matter.pos, pos / h, rtol=1e-15)
    np.testing.assert_allclose(ics.dark_matter.vel, vel * np.sqrt(a), rtol=1e-15)
    np.testing.assert_allclose(ics.dark_matter.mass, 2.5 / h, rtol=1e-15)
    assert ics.gas is None


def test_bad_files(tmp_path):
    path = tmp_path / "empty.hdf5"
    with h5py.File(path, "w") as f:
        f.create_group("PartType1")
    with pytest.raises(ValueError, match="Header"):
        read_swift_ics(path)
    with h5py.File(path, "a") as f:
        g = f.create_group("Header")
        g.attrs["BoxSize"] = 1.0
        g.attrs["NumPart_ThisFile"] = np.array([0, 1])
        g.attrs["Flag_Entropy_ICs"] = np.array([1])
    with pytest.raises(ValueError, match="Flag_Entropy_ICs"):
        read_swift_ics(path)
