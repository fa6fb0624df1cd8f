"""Our snapshots in outside tools: a plain ``yt.load`` (yt's SWIFT frontend, through the
``yt.frontends`` entry point of cosmo_spmhd/io/yt_frontend.py) and swiftsimio's slice and
projection maps.

Known answers: the values written, in the units of /Units (yt's code units; B through
1 T = 1e4 G with U_I in ampere); a comoving snapshot's positions are a times the
comoving ones in physical units; a projected mass map integrates to the total gas mass
(each particle's kernel integrates to one) and a slice of the mass density through a
uniform load averages to its mean density M / V.
"""
import h5py
import numpy as np
import pytest

from cosmo_spmhd.io.snapshot import SnapshotHeader, write_snapshot
from cosmo_spmhd.mhd.fields import DIRECT_INDUCTION_FIELDS
from cosmo_spmhd.particle_load import prepare_load
from cosmo_spmhd.particles import GAS_CORE_FIELDS, ParticleStore
from ics.lattice import perturbed_lattice

# kpc, 1e10 Msun, kpc / (km/s): units unlike 1, so that yt must apply them.
UNITS = dict(U_M=1.98841e43, U_L=3.08567758149e21, U_t=3.08567758149e16, U_I=1.0, U_T=1.0)
L = 2.0  # box side, internal units
N_SIDE = 12
FIELDS = ("pos", "vel", "mass", "ids", "h", "rho", "B")


def uniform_store(seed=3):
    """A perturbed 12^3 lattice with SPH densities and smoothing lengths (Wendland C2, the
    kernel swiftsimio's maps use, eta = 1.2348) and a field B = (sin 2 pi x / L, 0, 1)."""
    load = prepare_load(perturbed_lattice(N_SIDE, L, 0.1, seed), L, kernel="wendland_c2")
    specs = [s for s in GAS_CORE_FIELDS + DIRECT_INDUCTION_FIELDS if s.name in FIELDS]
    n = load.pos.shape[0]
    store = ParticleStore.allocate(n, specs)
    store.pos, store.mass, store.h, store.rho = load.pos, load.mass, load.h, load.rho
    store.ids = np.random.default_rng(seed).permutation(n) + 1
    store.vel = np.random.default_rng(seed + 1).normal(size=(n, 3))
    store.B = np.stack([np.sin(2 * np.pi * load.pos[:, 0] / L), np.zeros(n), np.ones(n)], 1)
    return store


@pytest.fixture(scope="module")
def snapshot(tmp_path_factory):
    store = uniform_store()
    path = tmp_path_factory.mktemp("outside") / "snapshot_0000.hdf5"
    write_snapshot(path, store, SnapshotHeader(box_size=[L] * 3, time=0.25, units=UNITS,
                                               run_name="outside readers"))
    return path, store


def test_snapshot_names_its_producer_apart_from_the_format(snapshot):
    path, _ = snapshot
    with h5py.File(path, "r") as f:
        assert f["Header"].attrs["Code"] == b"SWIFT"
        assert f["Code"].attrs["Code"] == b"SWIFT"
        assert f["Header"].attrs["Producer"].decode().split()[0] == "cosmo_spmhd"
        assert f["Code"].attrs["Code name"] == b"cosmo_spmhd"
        assert f["Policy"].attrs["cosmological integration"][0] == 0
        assert f["RuntimePars"].attrs["PeriodicBoundariesOn"][0] == 1


def _by_id(ids, values):
    return np.asarray(values)[np.argsort(np.asarray(ids))]


def f4(x):
    """As a float32 dataset holds it, back in float64."""
    return np.asarray(x).astype("f4").astype("f8")


def test_yt_loads_fields_and_units(snapshot, tmp_path):
    yt = pytest.importorskip("yt")
    from yt.frontends.swift.api import SwiftDataset

    path, s = snapshot
    ds = yt.load(str(path))
    assert isinstance(ds, SwiftDataset)
    assert ds.cosmological_simulation == 0
    assert all(ds.periodicity) and ds.dimensionality == 3
    np.testing.assert_allclose(ds.domain_right_edge.to_value("cm"), [L * UNITS["U_L"]] * 3,
                               rtol=1e-14)
    assert float(ds.current_time.to_value("s")) == pytest.approx(0.25 * UNITS["U_t"], rel=1e-14)
    ad = ds.all_data()
    ids = ad["PartType0", "ParticleIDs"].d
    order = np.argsort(s.ids)
    np.testing.assert_array_equal(np.sort(ids), s.ids[order])
    pos = ad["PartType0", "Coordinates"]
    assert str(pos.units) == "code_length"
    np.testing.assert_allclose(_by_id(ids, pos.to_value("cm")), s.pos[order] * UNITS["U_L"],
                               rtol=1e-14)
    rho_cgs = f4(s.rho[order]) * UNITS["U_M"] / UNITS["U_L"] ** 3  # stored as float32
    rho = ad["PartType0", "Densities"]
    assert str(rho.units) == "code_mass/code_length**3"
    np.testing.assert_allclose(_by_id(ids, rho.to_value("g/cm**3")), rho_cgs, rtol=1e-6)
    np.testing.assert_allclose(_by_id(ids, ad["gas", "density"].to_value("g/cm**3")), rho_cgs,
                               rtol=1e-6)
    B = ad["PartType0", "MagneticFluxDensities"]
    assert str(B.units) == "code_magnetic"
    tesla = UNITS["U_M"] * 1e-3 / UNITS["U_t"] ** 2 / UNITS["U_I"]  # kg s^-2 A^-1 per unit
    np.testing.assert_allclose(_by_id(ids, B.to_value("G")), f4(s.B[order]) * tesla * 1e4,
                               rtol=1e-6)
    np.testing.assert_allclose(_by_id(ids, ad["PartType0", "Velocities"].to_value("cm/s")),
                               f4(s.vel[order]) * UNITS["U_L"] / UNITS["U_t"], rtol=1e-6)
    plot = yt.SlicePlot(ds, "z", ("gas", "density"))
    png = plot.save(str(tmp_path / "slice"))[0]
    with open(png, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_yt_reads_a_comoving_snapshot(tmp_path):
    yt = pytest.importorskip("yt")
    from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology

    cosmo = Cosmology(FLAMINGO)
    a = 1.0 / 64.0
    s = uniform_store(seed=5)
    path = tmp_path / "snapshot_0000.hdf5"
    write_snapshot(path, s, SnapshotHeader(box_size=[L] * 3, run_name="comoving",
                                           **cosmo.snapshot_header_fields(a, a, 1.0)))
    ds = yt.load(str(path))
    assert ds.cosmological_simulation == 1
    assert ds.current_redshift == pytest.approx(63.0, rel=1e-12)
    assert ds.hubble_constant == pytest.approx(0.681, rel=1e-12)
    assert ds.omega_matter == pytest.approx(0.306, rel=1e-12)
    assert ds.omega_lambda == pytest.approx(float(cosmo.astropy.Ode0), rel=1e-12)
    ad = ds.all_data()
    ids = ad["PartType0", "ParticleIDs"].d
    order = np.argsort(s.ids)
    pos = ad["PartType0", "Coordinates"]
    # U_L is the IAU Mpc; unyt's Mpc is 1.7e-10 smaller.
    np.testing.assert_allclose(_by_id(ids, pos.to_value("Mpccm")), s.pos[order], rtol=1e-9)
    np.testing.assert_allclose(_by_id(ids, pos.to_value("Mpc")), a * s.pos[order], rtol=1e-9)


def test_swiftsimio_slice_and_projection_maps(snapshot):
    swiftsimio = pytest.importorskip("swiftsimio")
    from swiftsimio.visualisation.projection import project_gas
    from swiftsimio.visualisation.slice import slice_gas

    path, s = snapshot
    data = swiftsimio.load(str(path))
    np.testing.assert_allclose(data.gas.smoothing_lengths.value, s.h, rtol=0)
    res = 64
    pixel_area = (data.metadata.boxsize[0] / res) ** 2
    proj = project_gas(data, resolution=res, project="masses", periodic=True, backend="fast")
    total = (proj.sum() * pixel_area).to(data.gas.masses.units)
    # Measured: 1 + 8e-7 (the kernel's 2-D integral is one; pixels only redistribute).
    assert float(total.value) == pytest.approx(float(s.mass.sum()), rel=1e-3)
    for z in (0.3 * L, 0.5 * L, 0.71 * L):
        sl = slice_gas(data, resolution=res, z_slice=z * data.metadata.boxsize[2] / L,
                       project="masses", periodic=True)
        mean = float(sl.mean().to(data.gas.densities.units).value)
        # Between the particles the interpolated density is the mean density M / V
        # (measured 0.996-1.006); at the particles, with their own kernel's centre,
        # it is 2.4 % higher, which is what our Densities hold.
        assert mean == pytest.approx(float(s.mass.sum()) / L ** 3, rel=0.02), z
        assert np.all(np.isfinite(sl.value)) and float(sl.value.min()) > 0.0


def test_yt_frontend_claims_only_our_files(snapshot, tmp_path):
    """The entry-point frontend takes files whose producer is cosmo_spmhd; any other
    SWIFT file stays with yt's own SWIFT frontend."""
    pytest.importorskip("yt")
    import shutil

    from yt.frontends.swift.api import SwiftDataset

    from cosmo_spmhd.io.yt_frontend import CosmoSpmhdDataset

    path, _ = snapshot
    assert CosmoSpmhdDataset._is_valid(str(path))
    other = tmp_path / "other_swift.hdf5"
    shutil.copy(path, other)
    with h5py.File(other, "r+") as f:
        del f["Header"].attrs["Producer"]
        f["Code"].attrs["Code name"] = np.bytes_(b"SWIFT")
    assert SwiftDataset._is_valid(str(other))
    assert not CosmoSpmhdDataset._is_valid(str(other))
