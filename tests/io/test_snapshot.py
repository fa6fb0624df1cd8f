"""SWIFT-layout snapshots: swiftsimio reads them, our reader round-trips them bitwise.

Expected answers come from /work/shared/SNAPSHOT_FORMAT.md (layout, attribute shapes,
unit exponents) and from unyt (1 g s^-2 A^-1 = 1e-3 T).
"""
import os

import h5py
import numpy as np
import pytest

from cosmo_spmhd.io.snapshot import (SnapshotHeader, SnapshotWriter, finalize_snapshot,
                                     read_snapshot, write_snapshot)
from cosmo_spmhd.particles import GAS_CORE_FIELDS, FieldSpec, ParticleStore

swiftsimio = pytest.importorskip("swiftsimio")

B_UNITS = (1, 0, -2, -1, 0)
EXTRA_FIELDS = (
    FieldSpec("B", "f8", 3, B_UNITS, -2.0, "MagneticFluxDensities",
              "Co-moving magnetic flux densities (B_comoving = a^2 B_physical)", state=True),
    FieldSpec("div_B", "f8", 1, (1, -1, -2, -1, 0), -3.0, "MagneticDivergences",
              "Co-moving divergence of B", output_dtype="f4"),
    FieldSpec("psi_over_ch", "f8", 1, B_UNITS, -2.0, "DednerScalarsOverCleaningSpeeds",
              "Dedner scalar divided by the cleaning speed", state=True),
    FieldSpec("dB_dt", "f8", 3, (1, 0, -3, -1, 0), -2.0, None, "internal: not written"),
)
SPECS = list(GAS_CORE_FIELDS) + list(EXTRA_FIELDS)
N = 257
BOX = 2.0 * np.pi


def make_store(n=N, seed=1):
    rng = np.random.default_rng(seed)
    store = ParticleStore.allocate(n, SPECS)
    for name, arr in store.arrays.items():
        if arr.dtype.kind == "u":
            arr[...] = rng.permutation(n).astype(arr.dtype) + 1
        else:
            arr[...] = rng.normal(size=arr.shape)
    store.pos = rng.uniform(0.0, BOX, size=(n, 3))
    store.mass = rng.uniform(0.5, 1.5, size=n)
    store.h = rng.uniform(0.1, 0.3, size=n)
    store.B = rng.normal(size=(n, 3)) * 1e-3
    return store


def make_header(**kw):
    args = dict(box_size=[BOX] * 3, time=12.345678901234567, run_name="test run",
                parameters={"SPH:resolution_eta": "1.2348", "MHD:resistive_eta": "0.1"},
                unused_parameters={"Snapshots:subdir": "."},
                hydro_scheme={"adiabatic_index": 5.0 / 3.0, "scheme": "None (kinematic)",
                              "mhd_scheme": "Direct induction", "kernel_function": "Wendland C2",
                              "kernel_eta": 1.2348, "kernel_gamma": 1.936492},
                extra={"Step": 42, "TimeStep": 1.5e-3, "TimeStepCriterion": "CFL"})
    args.update(kw)
    return SnapshotHeader(**args)


@pytest.fixture
def written(tmp_path):
    store = make_store()
    path = tmp_path / "snap_0000.hdf5"
    write_snapshot(path, store, make_header())
    return path, store


def test_swiftsimio_loads_fields_units_and_metadata(written):
    path, store = written
    data = swiftsimio.load(str(path))
    assert np.array_equal(data.gas.coordinates.value, store.pos)
    assert str(data.gas.coordinates.units) == "cm"  # U_L = 1 cm
    # U_M = 1 g, U_t = 1 s, U_I = 1 A: B is in g s^-2 A^-1 = 1e-3 T.
    B_T = data.gas.magnetic_flux_densities.to("T").value
    np.testing.assert_allclose(B_T, store.B * 1e-3, rtol=1e-12, atol=0)
    np.testing.assert_allclose(data.gas.masses.value, store.mass, rtol=0, atol=0)
    np.testing.assert_array_equal(data.gas.particle_ids.value, store.ids)
    np.testing.assert_allclose(data.gas.densities.value, store.rho.astype("f4"), rtol=0)
    np.testing.assert_allclose(data.gas.dedner_scalars_over_cleaning_speeds.to("T").value,
                               store.psi_over_ch * 1e-3, rtol=1e-12)
    np.testing.assert_allclose(data.metadata.boxsize.to("cm").value, [BOX] * 3, rtol=1e-15)
    assert float(data.metadata.time.to("s").value) == pytest.approx(12.345678901234567, rel=1e-15)
    assert data.metadata.n_gas == N
    assert data.metadata.run_name == "test run"
    assert not hasattr(data.gas, "d_b_dt")


def test_swiftsimio_cosmological_units_and_a_exponents(tmp_path):
    """Astrophysical units and a = 0.5: comoving -> physical uses the a-scale exponents.

    swiftsimio rounds the base units to 5 significant figures (find_nearest_base_unit),
    hence rtol 1e-4 on conversions to SI.
    """
    store = make_store(n=64)
    units = dict(U_M=1.98841e43, U_L=3.08567758149e24, U_t=3.08567758149e19, U_I=1.0, U_T=1.0)
    cosmo = {"H0 [internal units]": 70.0, "Omega_m": 0.3, "Omega_b": 0.05,
             "Omega_lambda": 0.7, "Omega_r": 0.0, "w_0": -1.0, "w_a": 0.0,
             "a_beg": 0.01, "a_end": 1.0, "T_CMB_0 [K]": 2.7255}
    path = tmp_path / "cosmo.hdf5"
    write_snapshot(path, store, make_header(scale_factor=0.5, redshift=1.0, units=units,
                                            cosmology=cosmo))
    data = swiftsimio.load(str(path))
    assert data.metadata.scale_factor == 0.5
    assert data.metadata.cosmology is not None
    assert data.metadata.cosmology.Om0 == pytest.approx(0.3)
    assert data.metadata.cosmology.H0.value == pytest.approx(70.0, rel=1e-4)  # km/s/Mpc
    x = data.gas.coordinates
    np.testing.assert_allclose(x.to_physical().value, 0.5 * store.pos, rtol=1e-12)
    B = data.gas.magnetic_flux_densities
    np.testing.assert_allclose(B.to_physical().value, B.value / 0.5 ** 2, rtol=1e-12)
    tesla_per_internal = units["U_M"] * 1e-3 / units["U_t"] ** 2  # kg s^-2 A^-1
    np.testing.assert_allclose(B.to("T").value, store.B * tesla_per_internal, rtol=1e-4)
    snap = read_snapshot(path)
    assert snap.cosmology["h"] == pytest.approx(0.7, rel=1e-9)
    assert snap.cosmology["Omega_cdm"] == pytest.approx(0.25)
    assert snap.units == units


def test_validate_file_and_attribute_shapes(written):
    path, _ = written
    assert swiftsimio.validate_file(str(path)) is True
    with h5py.File(path, "r") as f:
        assert sorted(f["Units"].attrs) == sorted([
            "Unit mass in cgs (U_M)", "Unit length in cgs (U_L)", "Unit time in cgs (U_t)",
            "Unit current in cgs (U_I)", "Unit temperature in cgs (U_T)"])
        for g in ("Header", "Units", "Code", "HydroScheme", "Parameters", "UnusedParameters",
                  "Policy", "RuntimePars", "SubgridScheme"):
            assert g in f
        assert "Cosmology" not in f
        objs = [f[g] for g in f] + list(f["PartType0"].values())
        for obj in objs:
            for name in obj.attrs:
                tid = obj.attrs.get_id(name)
                dt = tid.dtype
                if dt.kind == "S":
                    info = h5py.check_string_dtype(dt)
                    assert info is not None and info.length is not None, (obj.name, name)
                else:
                    assert tid.shape is not None and len(tid.shape) == 1, (obj.name, name)
        d = f["PartType0/MagneticFluxDensities"]
        assert [d.attrs[f"{u} exponent"][0] for u in ("U_M", "U_L", "U_t", "U_I", "U_T")] \
            == [1.0, 0.0, -2.0, -1.0, 0.0]
        assert d.attrs["a-scale exponent"][0] == -2.0
        assert d.attrs["h-scale exponent"][0] == 0.0
        assert d.attrs["Value stored as physical"][0] == 0
        assert d.attrs["Property can be converted to comoving"][0] == 1
        assert d.attrs["Field name"] == b"B"
        assert d.dtype == np.dtype("f8") and d.shape == (N, 3)
        assert f["PartType0/Velocities"].dtype == np.dtype("f8")  # state: in-memory dtype
        assert f["PartType0/Densities"].dtype == np.dtype("f4")  # output_dtype
        assert f["PartType0/Coordinates"].attrs["a-scale exponent"][0] == 1.0
        assert f["Header"].attrs["NumPart_ThisFile"][0] == N
        assert f["Code"].attrs["Code"] == b"SWIFT"
        # /Header Code is the format identity yt checks; the producer is named apart.
        assert f["Header"].attrs["Code"] == b"SWIFT"
        assert f["Header"].attrs["Producer"].decode().startswith("cosmo_spmhd ")
        assert f["Code"].attrs["Code name"] == b"cosmo_spmhd"
        assert f["HydroScheme"].attrs["MHD Scheme"] == b"Direct induction"


def test_read_snapshot_round_trips_state_bitwise(written):
    path, store = written
    snap = read_snapshot(path)
    for spec in SPECS:
        if spec.snapshot_name is None:
            assert spec.name not in snap.fields
            continue
        got = snap.fields[spec.name]
        assert got is snap.by_snapshot_name[spec.snapshot_name]
        if spec.state:
            assert got.dtype == np.dtype(spec.dtype), spec.name
            assert got.tobytes() == store.arrays[spec.name].tobytes(), spec.name
        else:
            assert np.array_equal(got, store.arrays[spec.name].astype(spec.output_dtype))
    assert snap.header["Step"] == 42 and snap.header["TimeStepCriterion"] == "CFL"
    assert snap.header["TimeStep"] == 1.5e-3
    assert snap.time == 12.345678901234567
    assert snap.n == N
    assert snap.parameters["MHD:resistive_eta"] == "0.1"
    assert snap.unused_parameters == {"Snapshots:subdir": "."}
    assert snap.hydro_scheme["Kernel gamma"] == 1.936492
    restored = snap.to_store(SPECS)
    for spec in SPECS:
        if spec.state:
            assert restored.arrays[spec.name].tobytes() == store.arrays[spec.name].tobytes()


def test_exception_inside_with_leaves_nothing(tmp_path):
    store = make_store()
    path = tmp_path / "snap.hdf5"
    specs = [s for s in SPECS if s.snapshot_name]
    with pytest.raises(RuntimeError, match="boom"):
        with SnapshotWriter(path, n_total=N, specs=specs, header=make_header()) as w:
            w.write_slice(0, {s.name: store.arrays[s.name] for s in specs})
            raise RuntimeError("boom")
    assert not path.exists()
    assert not os.path.exists(str(path) + ".tmp")
    assert os.listdir(tmp_path) == []


def test_incomplete_snapshot_is_refused(tmp_path):
    store = make_store()
    path = tmp_path / "snap.hdf5"
    specs = [s for s in SPECS if s.snapshot_name]
    with pytest.raises(ValueError, match="rows written"):
        with SnapshotWriter(path, n_total=N, specs=specs, header=make_header()) as w:
            w.write_slice(0, {s.name: store.arrays[s.name][:10] for s in specs})
    assert os.listdir(tmp_path) == []


def _datasets(path):
    with h5py.File(path, "r") as f:
        return {k: (v[...], dict(v.attrs)) for k, v in f["PartType0"].items()}


def _assert_same_datasets(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert a[k][0].dtype == b[k][0].dtype and a[k][0].tobytes() == b[k][0].tobytes(), k
        assert a[k][1].keys() == b[k][1].keys()
        for name in a[k][1]:
            assert np.array_equal(a[k][1][name], b[k][1][name]), (k, name)


def test_two_slices_equal_one_slice(tmp_path):
    store = make_store()
    specs = [s for s in SPECS if s.snapshot_name]
    one, two, ranks = tmp_path / "one.hdf5", tmp_path / "two.hdf5", tmp_path / "ranks.hdf5"
    write_snapshot(one, store, make_header())
    cut = 100
    with SnapshotWriter(two, n_total=N, specs=specs, header=make_header()) as w:
        w.write_slice(cut, {s.name: store.arrays[s.name][cut:] for s in specs})
        w.write_slice(0, {s.name: store.arrays[s.name][:cut] for s in specs})
    _assert_same_datasets(_datasets(one), _datasets(two))

    # Rank-by-rank hand-over through the temporary file (the MPI path, run serially).
    w = SnapshotWriter(ranks, n_total=N, specs=specs, header=make_header())
    w.write_slice(0, {s.name: store.arrays[s.name][:cut] for s in specs})
    w.detach()
    w1 = SnapshotWriter.attach(ranks)
    w1.write_slice(cut, {s.name: store.arrays[s.name][cut:] for s in specs})
    w1.detach()
    assert not ranks.exists()
    finalize_snapshot(ranks)
    assert not os.path.exists(str(ranks) + ".tmp")
    _assert_same_datasets(_datasets(one), _datasets(ranks))


def test_write_slice_rejects_bad_input(tmp_path):
    specs = [s for s in SPECS if s.snapshot_name]
    w = SnapshotWriter(tmp_path / "s.hdf5", n_total=10, specs=specs, header=make_header())
    try:
        with pytest.raises(KeyError, match="dB_dt"):
            w.write_slice(0, {"dB_dt": np.zeros((10, 3))})
        with pytest.raises(ValueError, match="outside"):
            w.write_slice(5, {"mass": np.zeros(6)})
        with pytest.raises(TypeError, match="losslessly"):
            w.write_slice(0, {"ids": np.zeros(10, dtype="f8")})
    finally:
        w.abort()
    assert os.listdir(tmp_path) == []


def test_missing_unit_attribute_raises(written):
    path, _ = written
    with h5py.File(path, "r+") as f:
        del f["PartType0/MagneticFluxDensities"].attrs["U_I exponent"]
    with pytest.raises(ValueError, match="MagneticFluxDensities.*U_I exponent"):
        read_snapshot(path)
