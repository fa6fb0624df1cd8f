"""Initial conditions written by swiftsimio's IC writer (``swiftsimio.Writer``, 12.x) are
read as given: a non-cosmological gas box and a cosmological box of gas and dark matter.

Known answers: the values handed to the writer, converted with unyt from the writer's
unit system to the scene's [InternalUnitSystem]; for the cosmological box a physical
internal energy (a-scale exponent 0) becomes our comoving u_c = a^2 u (docs/comoving.md,
a-exponent -2); a missing SmoothingLength becomes the engine's guess eta L / N; a file
without Coordinates is refused naming the HDF5 dataset.
"""
from pathlib import Path

import h5py
import numpy as np
import pytest

from cosmo_spmhd.config import load_scene
from cosmo_spmhd.io.snapshot import read_snapshot
from cosmo_spmhd.particles import DARK_MATTER
from ics.lattice import cubic_lattice

swiftsimio = pytest.importorskip("swiftsimio")
unyt = pytest.importorskip("unyt")
from ics.swiftsimio_writer import cosmo_array, write_cosmo_ics  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
ALFVEN = ROOT / "runs" / "mhd_tests" / "alfven.toml"  # evolved MHD, cgs internal units
COSMO = ROOT / "runs" / "cosmo" / "cosmo_2x16.toml"  # gas + dark matter, Mpc / 1e10 Msun / km/s
N_SIDE = 8
# A unit system unlike the scene's, so that every field needs converting.
KPC_MSUN_MYR = unyt.UnitSystem("cosmo_spmhd_ic_test", "kpc", "Msun", "Myr")


def gas_box(seed=0, box=1.0):
    """8^3 lattice of uniform gas, small random velocities, u for P = 0.1 at rho = 1."""
    rng = np.random.default_rng(seed)
    pos = cubic_lattice(N_SIDE, box)
    n = pos.shape[0]
    return dict(box=box, pos=pos, vel=1e-3 * rng.normal(size=(n, 3)),
                mass=np.full(n, box ** 3 / n), u=np.full(n, 0.15) * (1 + 0.01 * rng.random(n)),
                ids=rng.permutation(n) + 1)


def write_gas_ics(path, g, unit_system, units, *, smoothing=True):
    """``units``: unyt unit names of length, velocity, mass, specific energy of ``g``."""
    L, V, M, U = units
    w = swiftsimio.Writer(unit_system=unit_system, boxsize=cosmo_array([g["box"]] * 3, L, exponent=1.0))
    w.gas.coordinates = cosmo_array(g["pos"], L, exponent=1.0)
    w.gas.velocities = cosmo_array(g["vel"], V)
    w.gas.masses = cosmo_array(g["mass"], M)
    w.gas.internal_energy = cosmo_array(g["u"], U)
    w.gas.particle_ids = g["ids"]
    if smoothing:
        w.gas.generate_smoothing_lengths()
    else:
        w.gas.smoothing_lengths = cosmo_array(np.full(len(g["mass"]), 1.0), L, exponent=1.0)
    w.write(str(path))
    if not smoothing:
        with h5py.File(path, "r+") as f:
            for name in ("SmoothingLength", "SmoothingLengths"):
                del f[f"PartType0/{name}"]


def alfven_scene(ics, *extra):
    return load_scene(ALFVEN, overrides=[f"InitialConditions:file_name={ics}",
                                         "TimeIntegration:max_steps=3", *extra])


def test_swiftsimio_writes_what_the_reader_expects(tmp_path):
    """The layout the mapping relies on (swiftsimio 12.x): singular IC names with plural
    links, /Units, per-dataset unit exponents, no magnetic field."""
    path = tmp_path / "ics.hdf5"
    write_gas_ics(path, gas_box(), "cgs", ("cm", "cm/s", "g", "cm**2/s**2"))
    with h5py.File(path, "r") as f:
        names = set(f["PartType0"])
        assert {"Coordinates", "Velocities", "Masses", "ParticleIDs", "InternalEnergy",
                "SmoothingLengths"} <= names
        assert "MagneticFluxDensities" not in names
        assert set(f["Units"].attrs) >= {"Unit length in cgs (U_L)", "Unit mass in cgs (U_M)"}
        assert f["PartType0/InternalEnergy"].attrs["U_L exponent"][0] == 2.0
        assert "Field name" not in f["PartType0/Coordinates"].attrs


def test_gas_ics_in_other_units_are_converted(tmp_path):
    g = gas_box(seed=1)
    path = tmp_path / "kpc.hdf5"
    write_gas_ics(path, g, KPC_MSUN_MYR, ("kpc", "km/s", "Msun", "km**2/s**2"))
    scene = alfven_scene(path)  # internal units: cm, g, s
    snap = read_snapshot(path, scene=scene)
    assert not snap.native
    f = snap.fields
    cm = unyt.kpc.get_conversion_factor(unyt.cm)[0]
    np.testing.assert_allclose(snap.box_size, [cm] * 3, rtol=1e-14)
    np.testing.assert_allclose(f["pos"], g["pos"] * cm, rtol=1e-13)
    np.testing.assert_allclose(f["vel"], g["vel"] * 1e5, rtol=1e-12)
    np.testing.assert_allclose(f["mass"], (g["mass"] * unyt.Msun).to_value("g"), rtol=1e-12)
    np.testing.assert_allclose(f["u"], g["u"] * 1e10, rtol=1e-12)
    assert np.array_equal(f["ids"], g["ids"])
    # generate_smoothing_lengths: twice the mean spacing.
    np.testing.assert_allclose(f["h"], 2.0 * cm / N_SIDE, rtol=1e-13)
    assert "B" not in f  # the engine then starts from B = 0
    assert snap.sources["u"] == "/PartType0/InternalEnergy"
    # Without a scene the values stay in the file's units.
    raw = read_snapshot(path)
    np.testing.assert_allclose(raw.fields["pos"], g["pos"], rtol=1e-13)
    np.testing.assert_allclose(raw.box_size, [1.0] * 3)


def test_missing_smoothing_lengths_get_the_engine_guess(tmp_path):
    path = tmp_path / "no_h.hdf5"
    write_gas_ics(path, gas_box(), "cgs", ("cm", "cm/s", "g", "cm**2/s**2"), smoothing=False)
    scene = alfven_scene(path)
    snap = read_snapshot(path, scene=scene, rows=slice(10, 20))
    eta = scene["SPH"].resolution_eta
    np.testing.assert_allclose(snap.fields["h"], eta * 1.0 / N_SIDE, rtol=1e-14)
    assert snap.fields["pos"].shape == (10, 3)
    assert snap.sources["h"].startswith("generated")


def test_short_run_starts_from_swiftsimio_ics(tmp_path):
    """Written in the scene's units (cgs), so the engine's read, which does not pass the
    scene to read_snapshot, needs no conversion; no SmoothingLength, no B in the file."""
    from cosmo_spmhd.engine import Simulation

    g = gas_box(seed=2)
    path = tmp_path / "ics.hdf5"
    write_gas_ics(path, g, "cgs", ("cm", "cm/s", "g", "cm**2/s**2"), smoothing=False)
    sim = Simulation(alfven_scene(path), tmp_path / "run", log=lambda *a, **k: None)
    s = sim.store
    order = np.argsort(s.ids)
    back = np.argsort(g["ids"])
    np.testing.assert_array_equal(s.ids[order], g["ids"][back])
    np.testing.assert_allclose(s.pos[order], g["pos"][back], rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.vel[order], g["vel"][back], rtol=1e-15)
    np.testing.assert_allclose(s.mass[order], g["mass"][back], rtol=1e-15)
    np.testing.assert_allclose(s.u[order], g["u"][back], rtol=1e-15)
    assert np.all(s.B == 0.0)
    np.testing.assert_allclose(s.rho, 1.0, rtol=0.02)  # the density pass settled h
    sim.run()
    assert sim.state.step == 3
    assert np.all(np.isfinite(sim.store.u)) and np.all(np.isfinite(sim.store.pos))
    assert sorted((tmp_path / "run").glob("snapshot_*.hdf5"))


def test_missing_coordinates_are_named(tmp_path):
    from cosmo_spmhd.engine import Simulation

    path = tmp_path / "broken.hdf5"
    write_gas_ics(path, gas_box(), "cgs", ("cm", "cm/s", "g", "cm**2/s**2"))
    with h5py.File(path, "r+") as f:
        del f["PartType0/Coordinates"]
    with pytest.raises(ValueError, match=r"/PartType0/Coordinates missing in file .*broken"
                                         r"\.hdf5.*allowed: SWIFT initial conditions"):
        read_snapshot(path)
    with pytest.raises((ValueError, RuntimeError), match=r"/PartType0/Coordinates missing"):
        Simulation(alfven_scene(path), tmp_path / "run", log=lambda *a, **k: None)
    with h5py.File(path, "r+") as f:
        del f["PartType0/InternalEnergy"]
        del f["PartType0/InternalEnergies"]
        f["PartType0/Coordinates"] = np.zeros((N_SIDE ** 3, 3))
        for k, v in f["PartType0/Velocities"].attrs.items():
            f["PartType0/Coordinates"].attrs[k] = v  # velocity exponents on a position
    with pytest.raises(ValueError, match=r"/PartType0/Coordinates in file .* unit exponents"):
        read_snapshot(path)
    with h5py.File(path, "r+") as f:
        f["PartType0/Coordinates"].attrs["U_t exponent"] = np.array([0.0])
    with pytest.raises(ValueError, match=r"/PartType0/InternalEnergy missing in file .*sphenix"):
        read_snapshot(path, scene=alfven_scene(path))


# ------------------------------------------------------------------ cosmological box

@pytest.fixture(scope="module")
def cosmo_ics():
    from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
    from ics.cosmological import ICParameters, make_cosmological_ics

    a = load_scene(COSMO)["Cosmology"].a_begin
    cosmo = Cosmology(FLAMINGO)  # the scene's background (runs/cosmo/make_ics.py)
    ics = make_cosmological_ics(cosmo, ICParameters(box=150.0, n=N_SIDE, seed=5))
    assert ics.a == pytest.approx(a, rel=1e-14)
    return ics


def _unyt_factors(scene):
    """unyt's Mpc, 1e10 Msun and Mpc/(km/s) in the scene's internal units."""
    iu = scene["InternalUnitSystem"]
    length = unyt.Mpc.get_conversion_factor(unyt.cm)[0] / iu.UnitLength_in_cgs
    mass = float((1e10 * unyt.Msun).to_value("g")) / iu.UnitMass_in_cgs
    time = length / ((unyt.km / unyt.s).get_conversion_factor(unyt.cm / unyt.s)[0]
                     / iu.UnitVelocity_in_cgs)
    return length, mass, time


def test_cosmological_ics_read_in_internal_units(tmp_path, cosmo_ics):
    """unyt's Mpc and Msun (those of swiftsimio's cosmo_units) differ from the scene's
    IAU values by 1.7e-10 and 3.0e-6: the expected values carry those ratios."""
    ics = cosmo_ics
    path = tmp_path / "cosmo_ics.hdf5"
    write_cosmo_ics(path, ics, physical_u=True)
    scene = load_scene(COSMO, overrides=[f"InitialConditions:file_name={path}"])
    length, mass, time = _unyt_factors(scene)
    assert abs(mass - 1.0) > 1e-6  # a conversion the test can see
    gas = read_snapshot(path, scene=scene)
    dm = read_snapshot(path, scene=scene, part_type=DARK_MATTER)
    np.testing.assert_allclose(gas.box_size, [ics.box * length] * 3, rtol=1e-14)
    for snap, s in ((gas, ics.gas), (dm, ics.dark_matter)):
        np.testing.assert_allclose(snap.fields["pos"], s.pos * length, rtol=1e-13)
        np.testing.assert_allclose(snap.fields["vel"], s.vel * length / time, rtol=1e-12)
        np.testing.assert_allclose(snap.fields["mass"], s.mass * mass, rtol=1e-12)
        np.testing.assert_array_equal(snap.fields["ids"], s.ids)
    # physical u (a-exponent 0) -> comoving u_c = a^2 u
    np.testing.assert_allclose(gas.fields["u"], ics.gas.internal_energy * (length / time) ** 2,
                               rtol=1e-12)
    np.testing.assert_allclose(gas.fields["h"], ics.gas.smoothing_length * length, rtol=1e-13)
    np.testing.assert_allclose(gas.fields["B"], ics.gas.magnetic_field * mass / time ** 2,
                               rtol=1e-12)
    assert set(dm.fields) == {"pos", "vel", "mass", "ids"}
    # A file for another epoch is refused, naming the header attribute.
    other = load_scene(COSMO, overrides=["Cosmology:a_begin=0.02"])
    with pytest.raises(ValueError, match=r"/Header Scale-factor = 0.015625 .*a_begin = 0.02"):
        read_snapshot(path, scene=other)


def test_cosmological_run_starts_from_swiftsimio_ics(tmp_path, cosmo_ics):
    """Two steps of the 2 x 8^3 box (gas, dark matter, PM gravity); the engine's start-up
    checks the masses against [Cosmology]."""
    from cosmo_spmhd.engine import Simulation

    ics = cosmo_ics
    path = tmp_path / "cosmo_ics.hdf5"
    write_cosmo_ics(path, ics, physical_u=False)
    scene = load_scene(COSMO, overrides=[f"InitialConditions:file_name={path}",
                                         f"Gravity:mesh_side_length={N_SIDE}",
                                         "TimeIntegration:max_steps=2"])
    sim = Simulation(scene, tmp_path / "run", log=lambda *a, **k: None)
    assert sim.store.n == N_SIDE ** 3 and sim.dm.n == N_SIDE ** 3
    dm, gas = ics.dark_matter, ics.gas
    length, _, time = _unyt_factors(scene)
    np.testing.assert_allclose(sim.dm.pos[np.argsort(sim.dm.ids)],
                               dm.pos[np.argsort(dm.ids)] * length, rtol=1e-13)
    np.testing.assert_allclose(sim.store.u[np.argsort(sim.store.ids)],
                               gas.internal_energy[np.argsort(gas.ids)] * (length / time) ** 2,
                               rtol=1e-12)
    sim.run()
    assert sim.state.step == 2
    assert np.all(np.isfinite(sim.store.pos)) and np.all(np.isfinite(sim.dm.vel))
