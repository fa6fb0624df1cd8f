"""Initial conditions: lattices, glass, magnetic fields (paper section 3.1, eq. 26, 39, 40)."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from cosmo_spmhd.kernels import Kernel
from ics.glass import glass, glass_path, load_quality, sph_density
from ics.lattice import cubic_lattice, perturbed_lattice, random_positions
from ics.magnetic import (KINDS, beltrami, equipartition_field, make_magnetic_field,
                          normalise_rms, random_field, random_potential_field,
                          random_vector_potential, sph_curl, volume_mean, volume_rms)

L = 2.0 * math.pi
N_GLASS = 12
CUBIC = Kernel.from_name("cubic_spline")


@pytest.fixture(scope="module")
def cache_env(tmp_path_factory):
    d = tmp_path_factory.mktemp("ics_cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("COSMO_SPMHD_CACHE", str(d))
        yield d


@pytest.fixture(scope="module")
def glass12(cache_env):
    t = time.perf_counter()
    pos = glass(N_GLASS, L)
    return pos, time.perf_counter() - t


@pytest.fixture(scope="module")
def glass12_state(glass12):
    pos, _ = glass12
    return pos, sph_density(pos, L)


# ---------------------------------------------------------------- lattices

def test_cubic_lattice_counts_and_bounds():
    pos = cubic_lattice(5, L)
    assert pos.shape == (125, 3) and pos.dtype == np.float64
    assert np.all(pos >= 0.0) and np.all(pos < L)
    d = L / 5
    np.testing.assert_allclose(np.unique(pos[:, 0]), (np.arange(5) + 0.5) * d)
    assert len({tuple(p) for p in np.round(pos / d - 0.5).astype(int)}) == 125
    box = np.array([1.0, 2.0, 3.0])
    p = cubic_lattice(4, box)
    assert np.all(p < box) and np.all(p > 0.0)


def test_perturbed_lattice():
    a = perturbed_lattice(8, L, 0.3, seed=7)
    b = perturbed_lattice(8, L, 0.3, seed=7)
    c = perturbed_lattice(8, L, 0.3, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.shape == (512, 3) and np.all(a >= 0.0) and np.all(a < L)
    off = a - cubic_lattice(8, L)
    off -= L * np.round(off / L)
    d = L / 8
    assert np.abs(off).max() <= 0.3 * d * (1 + 1e-12)
    assert np.abs(off).max() > 0.25 * d
    np.testing.assert_array_equal(perturbed_lattice(4, L, 0.0, 1), cubic_lattice(4, L))
    with pytest.raises(ValueError):
        cubic_lattice(0, L)


# ------------------------------------------------------------------- glass

def test_glass_quality(glass12):
    """Glass vs a 0.05-perturbed lattice and a Poisson load (n_side = 12, cubic, eta 1.2348).

    Measured (n_side 12): rho_rms 3.3e-3 (glass), 1.5e-2 (lattice + 0.05), 0.37 (random);
    min separation 0.78 spacing (0.9, 0.055); mean |<grad 1>| h 2.3e-3 (3.1e-2, 0.39);
    S(G_lattice) 0.67 (1.7e3, 1.7). 16^3 - 64^3 give the same figures (rho_rms 3.2-3.3e-3).
    """
    pos, _ = glass12
    assert pos.shape == (N_GLASS ** 3, 3) and np.all(pos >= 0.0) and np.all(pos < L)
    g = load_quality(pos, L)
    pl = load_quality(perturbed_lattice(N_GLASS, L, 0.05, 1), L)
    rnd = load_quality(random_positions(N_GLASS ** 3, L, 1), L)
    assert g["rho_rms"] < 0.5 * pl["rho_rms"]
    assert g["rho_rms"] < 0.02 * rnd["rho_rms"]
    assert g["rho_rms"] < 6e-3
    assert g["min_sep"] > 0.6
    assert g["grad1_h"] < 0.3 * pl["grad1_h"]
    # no lattice memory: S(G) is O(1) (Poisson ~ 1), not ~N as for the lattice
    assert g["S_lattice"] < 20.0 < 0.5 * pl["S_lattice"]


def test_glass_cache_hit(glass12, cache_env):
    pos, t_gen = glass12
    path = glass_path(N_GLASS)
    assert path.parent == cache_env / "glass" and path.exists()
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]
    t = time.perf_counter()
    again = glass(N_GLASS, L)
    dt = time.perf_counter() - t
    np.testing.assert_array_equal(again, pos)
    assert dt < 0.05, f"cache hit took {dt:.3f} s (generation {t_gen:.2f} s)"
    # the unit glass serves every box size
    unit = glass(N_GLASS, 1.0)
    np.testing.assert_allclose(unit * L, pos, rtol=0, atol=1e-12)


def test_glass_cache_corrupt_entry_regenerated(cache_env, monkeypatch):
    """A wrong-shaped or unreadable entry is regenerated (generator stubbed to stay fast)."""
    import ics.glass as gm

    calls = []
    fake = cubic_lattice(8, 1.0)

    def fake_generate(n_side, kernel, eta, seed):
        calls.append(n_side)
        return fake.copy(), {"iterations": 0}

    monkeypatch.setattr(gm, "generate_glass", fake_generate)
    path = glass_path(8, seed=99)
    np.testing.assert_array_equal(glass(8, 1.0, seed=99), fake)
    assert calls == [8] and np.load(path).shape == (512, 3)
    glass(8, 1.0, seed=99)
    assert calls == [8]                       # hit
    np.save(path, np.zeros((3, 3)))           # wrong shape
    np.testing.assert_array_equal(glass(8, 1.0, seed=99), fake)
    path.write_bytes(b"not an npy file")      # unreadable
    np.testing.assert_array_equal(glass(8, 1.0, seed=99), fake)
    assert calls == [8, 8, 8] and np.load(path).shape == (512, 3)
    glass(8, 1.0, seed=99, cache=False)
    assert calls == [8, 8, 8, 8]


# --------------------------------------------------------- magnetic fields

def test_equipartition():
    assert equipartition_field(1.0, 1.0, 1.0) == 1.0
    assert math.isclose(equipartition_field(2.0, rho=4.0, mu0=1.0), 4.0)
    assert math.isclose(equipartition_field(1.0, rho=1.0, mu0=4 * math.pi), math.sqrt(4 * math.pi))


def _num_curl_div(f, x, eps=1e-5):
    J = np.empty((x.shape[0], 3, 3))  # J[:, i, j] = d f_i / d x_j
    for j in range(3):
        e = np.zeros(3)
        e[j] = eps
        J[:, :, j] = (f(x + e) - f(x - e)) / (2 * eps)
    curl = np.stack([J[:, 2, 1] - J[:, 1, 2], J[:, 0, 2] - J[:, 2, 0], J[:, 1, 0] - J[:, 0, 1]], axis=1)
    return curl, J[:, 0, 0] + J[:, 1, 1] + J[:, 2, 2]


@pytest.mark.parametrize("k", [1.0, 2.0, 3.0])
def test_beltrami_analytic(k):
    """Eq. 39 as printed: div B = 0 and curl B = -k B; k -> -k gives curl B = +|k| B."""
    x = np.random.default_rng(0).uniform(0, L, (200, 3))
    B0 = 0.7
    B = beltrami(x, k, B0)
    curl, div = _num_curl_div(lambda p: beltrami(p, k, B0), x)
    scale = k * np.abs(B).max()
    assert np.abs(div).max() < 1e-8 * scale
    np.testing.assert_allclose(curl, -k * B, rtol=0, atol=1e-8 * scale)
    curl_m, _ = _num_curl_div(lambda p: beltrami(p, -k, B0), x)
    np.testing.assert_allclose(curl_m, k * beltrami(x, -k, B0), rtol=0, atol=1e-8 * scale)
    # analytic rms over the periodic box: sqrt(3) B0
    g = cubic_lattice(16, L)
    assert math.isclose(np.sqrt((beltrami(g, 1.0, B0) ** 2).sum(1).mean()), math.sqrt(3) * B0,
                        rel_tol=1e-12)


def _state(n, amp=0.02):
    pos = perturbed_lattice(n, L, amp, seed=3)
    return pos, sph_density(pos, L)


def test_sph_curl_sign_and_convergence():
    """Eq. 26 with r_ab = r_a - r_b gives +curl A: A = (0, 0, sin x) -> B = (0, -cos x, 0).

    Measured rms errors on a 0.02-perturbed lattice: 0.042 (12^3), 0.016 (24^3);
    on the glass: 0.034 (12^3), 0.0095 (24^3).
    """
    errs = []
    for n in (12, 24):
        pos, st = _state(n)
        A = np.zeros_like(pos)
        A[:, 2] = np.sin(pos[:, 0])
        B = sph_curl(pos, st.mass, st.rho, st.h, A, st.pairs, "cubic_spline", L)
        exact = np.zeros_like(pos)
        exact[:, 1] = -np.cos(pos[:, 0])
        errs.append(np.sqrt(((B - exact) ** 2).sum(1).mean()))
        # the sign: B_y correlates with -cos x, not +cos x
        assert np.corrcoef(B[:, 1], exact[:, 1])[0, 1] > 0.99
    assert errs[0] < 0.06
    assert errs[1] < 0.5 * errs[0], errs


def _sph_div(pos, st, B, box=L, gamma=CUBIC.gamma):
    """Independent numpy SPH divergence: sum_b V_b (B_b - B_a) . grad_a W_ab(h_a), cubic spline."""
    pl = st.pairs
    n = pos.shape[0]
    a = np.repeat(np.arange(n), np.diff(pl.offsets))
    b = pl.nbr.astype(np.int64)
    d = pos[a] - pos[b]
    d -= box * np.round(d / box)
    r = np.sqrt((d * d).sum(1))
    H = gamma * st.h[a]
    m = (r < H) & (r > 0)
    a, b, d, r, H = a[m], b[m], d[m], r[m], H[m]
    q = r / H
    dw = np.where(q < 0.5, -12 * q + 18 * q * q, -6 * (1 - q) ** 2) * (8 / np.pi) / H ** 4
    grad = (st.mass[b] / st.rho[b] * dw / r)[:, None] * d
    return np.bincount(a, ((B[b] - B[a]) * grad).sum(1), minlength=n)


def test_random_fields_divergence_and_normalisation(glass12_state):
    """Measured on the 12^3 glass: h rms(div B) / B_rms = 0.047 (curl of random A) vs 0.38 (random B)."""
    pos, st = glass12_state
    V = st.mass / st.rho
    target = 1e-4 * equipartition_field(1.0)
    ratio = {}
    for kind in ("random_potential", "random_potential_no_bulk", "random_field", "beltrami"):
        B = make_magnetic_field(kind, pos, st.mass, st.rho, st.h, st.pairs, "cubic_spline", L,
                                k=1.0, B_rms_target=target, seed=5)
        assert B.shape == pos.shape and B.dtype == np.float64
        assert math.isclose(volume_rms(B, V), target, rel_tol=1e-12)
        div = _sph_div(pos, st, B)
        ratio[kind] = np.sqrt(np.sum(V * div ** 2) / V.sum()) * st.h.mean() / target
    assert ratio["random_potential"] < 0.1
    assert ratio["random_potential"] < 0.25 * ratio["random_field"]
    assert ratio["beltrami"] < 0.02
    # bulk subtraction: zero volume-averaged field
    Bnb = make_magnetic_field("random_potential_no_bulk", pos, st.mass, st.rho, st.h, st.pairs,
                              "cubic_spline", L, B_rms_target=target, seed=5)
    assert np.abs(volume_mean(Bnb, V)).max() < 1e-12 * target
    Bb = random_potential_field(pos, st.mass, st.rho, st.h, st.pairs, "cubic_spline", L, 5,
                                subtract_bulk=False)
    assert np.abs(volume_mean(Bb, V)).max() > 0.0
    assert np.array_equal(make_magnetic_field("none", pos, st.mass, st.rho, None, None, None, L,
                                              B_rms_target=target), np.zeros_like(pos))


def test_random_vectors():
    pos = np.zeros((20000, 3))
    A = random_vector_potential(pos, 2.0, seed=1)
    n = np.sqrt((A * A).sum(1))
    assert n.max() <= 2.0 and abs(n.mean() - 1.0) < 0.03
    assert np.abs(A.mean(0)).max() < 0.03          # isotropic
    np.testing.assert_array_equal(A, random_vector_potential(pos, 2.0, seed=1))
    assert not np.array_equal(random_field(pos, 1), random_field(pos, 2))


def test_normalise_and_errors():
    B = np.ones((10, 3))
    V = np.full(10, 0.5)
    np.testing.assert_allclose(volume_rms(normalise_rms(B, V, 3.0), V), 3.0)
    assert np.array_equal(normalise_rms(B, V, 0.0), np.zeros_like(B))
    with pytest.raises(ValueError):
        normalise_rms(np.zeros((4, 3)), 1.0, 1.0)
    pos = cubic_lattice(4, L)
    m = np.ones(len(pos))
    with pytest.raises(ValueError, match=r"'bogus'.*beltrami"):
        make_magnetic_field("bogus", pos, m, m, None, None, None, L, B_rms_target=1.0)
    with pytest.raises(ValueError, match="periodic"):
        make_magnetic_field("beltrami", pos, m, m, None, None, None, L, k=1.5, B_rms_target=1.0)
    with pytest.raises(ValueError, match="needs the resistivity eta"):
        make_magnetic_field("abc_eigenmode", pos, m, m, None, None, None, L, B_rms_target=1.0)
    assert set(KINDS) == {"beltrami", "random_potential", "random_potential_no_bulk",
                          "random_field", "abc_eigenmode", "roberts_eigenmode", "none"}


def test_tube_field_width_gives_a_tanh_reversal_at_both_interfaces(tmp_path):
    """write_tube_ics(field_width=w): B_y follows (1 + tanh(d / w)) / 2 between the states,
    d the signed distance from the nearer interface (x = L/2 and its mirror x = 0), with
    B_x, density and pressure untouched; w = 0 keeps the jump."""
    import h5py

    from ics.shock_tube import TubeState, write_tube_ics

    left = TubeState(rho=1.0, P=1.0, B=(0.75, 1.0, 0.0))
    right = TubeState(rho=0.125, P=0.1, B=(0.75, -1.0, 0.0))
    w = 0.02
    fields = {}
    for width in (0.0, w):
        path = tmp_path / f"tube_{width}.hdf5"
        write_tube_ics(path, 24, left, right, 2.0, particle_load="lattice", field_width=width)
        with h5py.File(path, "r") as f:
            fields[width] = (f["PartType0/Coordinates"][:, 0], f["PartType0/MagneticFluxDensities"][:],
                             f["PartType0/InternalEnergies"][:])
    x, B, u = fields[w]
    x0, B0, u0 = fields[0.0]
    assert np.array_equal(x, x0) and np.array_equal(u, u0)
    assert np.all(B[:, 0] == 0.75) and np.all(B[:, 2] == 0.0)
    assert set(np.unique(B0[:, 1])) == {-1.0, 1.0}
    d = np.where(x >= 1.0, np.minimum(x - 1.0, 2.0 - x), -np.minimum(1.0 - x, x))
    assert np.allclose(B[:, 1], 1.0 - (1.0 + np.tanh(d / w)), atol=1e-12)
    # Far from both interfaces the states are unchanged.
    far = np.abs(d) > 10 * w
    assert np.array_equal(B[far, 1], B0[far, 1])
    with pytest.raises(ValueError, match="field_width"):
        write_tube_ics(tmp_path / "bad.hdf5", 24, left, right, 2.0, particle_load="lattice",
                       field_width=-1.0)


def test_balanced_tube_keeps_total_pressure_through_the_smoothed_reversal(tmp_path):
    """write_tube_ics(balance_pressure=True): inside the tanh reversal the thermal pressure
    takes up the magnetic-pressure well, so P + B^2 / 2 keeps each state's value; u carries
    P at the same SPH density, so u_balanced / u = 1 + (B_state^2 - B^2) / (2 P_state)."""
    import h5py

    from ics.shock_tube import TubeState, write_tube_ics

    left = TubeState(rho=1.0, P=1.0, B=(0.75, 1.0, 0.0))
    right = TubeState(rho=0.125, P=0.1, B=(0.75, -1.0, 0.0))
    out = {}
    for balance in (False, True):
        path = tmp_path / f"tube_{balance}.hdf5"
        write_tube_ics(path, 24, left, right, 2.0, particle_load="lattice", field_width=0.02,
                       balance_pressure=balance)
        with h5py.File(path, "r") as f:
            out[balance] = (f["PartType0/Coordinates"][:, 0],
                            f["PartType0/MagneticFluxDensities"][:],
                            f["PartType0/InternalEnergies"][:])
    x, B, u_bal = out[True]
    u = out[False][2]
    P_state = np.where((x > 0.0) & (x < 1.0), left.P, right.P)
    expected = 1.0 + 0.5 * (1.0 - B[:, 1] ** 2) / P_state  # |B_state|^2 - |B|^2 = 1 - B_y^2
    assert np.allclose(u_bal / u, expected, rtol=1e-6)  # B is stored in single precision
    assert (u_bal / u).max() > 1.25  # the right-state particles nearest the reversal: +30 %


def test_equal_spacing_tube_carries_any_density_ratio_in_the_masses(tmp_path):
    """write_tube_ics(equal_spacing=True): one lattice for both states, a density ratio that
    is no integer cube (2.011, the Brio-Wu slow shock), carried by the masses; the SPH
    density away from the interfaces is each state's and the pressure is exact."""
    import h5py

    from ics.shock_tube import TubeState, load_density, write_tube_ics

    left = TubeState(rho=0.2353, P=0.5154, v=(0.598, -1.5827, 0.0), B=(0.75, -0.5342, 0.0))
    right = TubeState(rho=0.1170, P=0.0876, v=(-0.2405, -0.1674, 0.0), B=(0.75, -0.9022, 0.0))
    with pytest.raises(ValueError, match="perfect cube"):
        write_tube_ics(tmp_path / "no.hdf5", 24, left, right, 2.0, particle_load="lattice")
    path = tmp_path / "tube.hdf5"
    write_tube_ics(path, 24, left, right, 2.0, particle_load="lattice", equal_spacing=True)
    with h5py.File(path, "r") as f:
        pos = f["PartType0/Coordinates"][:]
        m = f["PartType0/Masses"][:]
        u = f["PartType0/InternalEnergies"][:]
        v = f["PartType0/Velocities"][:]
        box = f["Header"].attrs["BoxSize"]
        h = f["PartType0/SmoothingLengths"][:]
    x = pos[:, 0]
    # One spacing: the same number of particles per unit length on both sides.
    assert np.sum(x < 1.0) == np.sum(x >= 1.0)
    rho, _ = load_density(pos, m, np.asarray(box, float), h)
    d = np.where(x >= 1.0, np.minimum(x - 1.0, 2.0 - x), -np.minimum(1.0 - x, x))
    far = np.abs(d) > 0.3
    for side, st in ((d < 0, left), (d > 0, right)):
        assert abs(rho[side & far].mean() / st.rho - 1.0) < 1e-6
        assert np.allclose(v[side], st.v)
    P = (2.0 - 1.0) * rho * u
    assert np.allclose(P[d < 0], left.P) and np.allclose(P[d > 0], right.P)
