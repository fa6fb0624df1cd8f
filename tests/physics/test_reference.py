"""Tests of the spectral kinematic-dynamo reference (cosmo_spmhd.reference_solver, through
cosmo_spmhd.analysis.reference, which re-exports it and adds the command line).

Fast tests (the default selection) take ~30-60 s in total on one core; the
``slow`` ones tighten the truncation and locate the second ABC window.
Literature sources are named in each test's docstring.  "Ours" means the
paper's units (v_rms = 1, k0 = 1, box 2*pi, Rm = 1/eta); "ref" means the
A = B = C = 1 ABC literature units (Rm_ref = Rm / sqrt(3),
gamma_ref = sqrt(3) * gamma).
"""

import contextlib
import io
import math

import numpy as np
import pytest

from cosmo_spmhd.analysis import reference as ref

SQRT3 = math.sqrt(3.0)


# ---------------------------------------------------------------------------
# helpers: an independent pseudo-spectral evaluation of the induction equation
# ---------------------------------------------------------------------------

def _pseudospectral_rhs(kint, kphys, bvec, vfunc, eta, ngrid, dims):
    """curl(v x B) + eta Lap B by FFTs on a grid, returned at the modes kint.

    ``dims`` = 3: B(r) = sum b_k exp(i k.r) on a 3-D grid.  ``dims`` = 2: the
    field is b(x, y) exp(i kz z) with kz = kphys[:, 2] (all equal); only x, y
    are gridded and d/dz -> i kz.
    """
    shape = (ngrid,) * dims
    x = 2 * np.pi * np.arange(ngrid) / ngrid
    grids = list(np.meshgrid(*([x] * dims), indexing="ij"))
    if dims == 2:
        grids = grids + [np.zeros_like(grids[0])]
    v = np.array(vfunc(*grids), dtype=float) * np.ones((3,) + shape)
    idx = tuple((kint[:, d] % ngrid) for d in range(dims))
    bhat = np.zeros((3,) + shape, dtype=complex)
    for c in range(3):
        bhat[c][idx] = bvec[:, c]
    npts = ngrid ** dims
    B = np.array([np.fft.ifftn(bhat[c]) * npts for c in range(3)])
    w = np.cross(v, B, axis=0)                       # v x B in real space
    what = np.array([np.fft.fftn(w[c]) / npts for c in range(3)])
    wk = what[(slice(None),) + idx].T                # (N, 3) at the modes
    return 1j * np.cross(kphys, wk) - eta * np.sum(kphys ** 2, axis=1)[:, None] * bvec


def _check_operator(mat, kint, kphys, vfunc, eta, ngrid, dims, seed=1):
    rng = np.random.default_rng(seed)
    n = kint.shape[0]
    x = rng.normal(size=2 * n) + 1j * rng.normal(size=2 * n)
    e1, e2 = ref.solenoidal_basis(kphys)
    bvec = x[0::2, None] * e1 + x[1::2, None] * e2        # solenoidal field
    rhs = _pseudospectral_rhs(kint, kphys, bvec, vfunc, eta, ngrid, dims)
    # the induction term is a curl: nothing along k (div B stays 0) ...
    khat = kphys / np.linalg.norm(kphys, axis=1)[:, None]
    assert np.abs(np.sum(rhs * khat, axis=1)).max() < 1e-11
    # ... and its e1/e2 components are what the Galerkin matrix gives (the
    # grid is alias-free for the product of the truncated field and v)
    y = mat @ x
    for a, e in enumerate((e1, e2)):
        proj = np.einsum("ij,ij->i", rhs, e)
        assert np.allclose(y[a::2], proj, rtol=0, atol=1e-11)


# ---------------------------------------------------------------------------
# Roberts flow I
# ---------------------------------------------------------------------------

def test_roberts_operator_matches_pseudospectral_evaluation():
    """The Galerkin matrix equals an FFT evaluation of curl(v x B) + eta Lap B
    (Roberts flow I, kz = 1) on every retained mode, and the
    induction term has no component along k (div B = 0 is preserved)."""
    nmax, eta, kz = 5, 0.13, 1.0
    mat = ref.roberts_operator(eta, kz=kz, nmax=nmax)
    r = np.arange(-nmax, nmax + 1)
    m, n = [a.ravel() for a in np.meshgrid(r, r, indexing="ij")]
    kint = np.stack([m, n, np.zeros_like(m)], axis=1)
    kphys = np.stack([m, n, np.full(m.size, kz)], axis=1).astype(float)
    _check_operator(mat, kint, kphys, ref.roberts_velocity(1.0, math.sqrt(2)),
                    eta, ngrid=2 * nmax + 4, dims=2)


def test_roberts_growth_rate_at_eta_0p1():
    """Roberts flow I, kz = 1, eta = 0.1 (Rm = 10): gamma = 0.1005 within 1e-3.

    Source: Tilgner & Brandenburg (2008, MNRAS 391, 1477) growth-rate curve,
    as reproduced by the PENCIL CODE runs of Fig. 2 of the paper
    (Shchutskyi et al. 2025, MNRAS 541, 3427); value quoted in the brief.
    """
    ev = ref.roberts_eigenvalues(0.1, kz=1, n_modes=2)
    assert abs(ev[0].real - 0.1005) < 1e-3
    assert ev[0].imag == 0.0                     # non-oscillatory alpha^2 mode
    assert ev[1].real < 0.0                      # next mode decays
    assert abs(ref.roberts_growth_rate(0.1) - ev[0].real) < 1e-12


def test_roberts_shift_invert_agrees_with_dense():
    """The certified shift-invert Arnoldi path (default for nmax >= 9) gives
    the same leading eigenvalues as complete dense diagonalisation."""
    for eta in (0.05, 0.1, 0.2):
        a = ref.roberts_eigenvalues(eta, nmax=12, n_modes=6, dense_below=0)
        b = ref.roberts_eigenvalues(eta, nmax=12, n_modes=6,
                                    dense_below=10 ** 6)
        assert np.allclose(a, b, rtol=0, atol=1e-10)


def test_roberts_critical_eta():
    """Dynamo onset of Roberts flow I at kz = 1: eta_crit = 0.1811, i.e.
    Rm_crit = 5.52, within 0.5 per cent.

    Source: Tilgner & Brandenburg (2008, MNRAS 391, 1477), quoted in
    section 3.2 of the paper (Shchutskyi et al. 2025).
    """
    eta_c = ref.roberts_critical_eta(kz=1, nmax=10, xtol=1e-8)
    assert abs(eta_c / 0.1811 - 1) < 5e-3
    assert abs((1 / eta_c) / 5.52 - 1) < 5e-3
    # brackets: growing below, decaying above
    assert ref.roberts_growth_rate(0.98 * eta_c, nmax=10) > 0
    assert ref.roberts_growth_rate(1.02 * eta_c, nmax=10) < 0


@pytest.mark.parametrize("eta", [0.1, 0.2])
def test_roberts_spectral_convergence(eta):
    """Exponential (spectral) convergence in the truncation: the leading
    eigenvalue at nmax = 12 and nmax + 4 = 16 agree to 1e-6 (measured:
    3e-8 at eta = 0.1).  Source: property of the Fourier-Galerkin method
    for an analytic flow (brief requirement)."""
    a = ref.roberts_eigenvalues(eta, nmax=12, n_modes=1)[0]
    b = ref.roberts_eigenvalues(eta, nmax=16, n_modes=1)[0]
    assert abs(a - b) < 1e-6


@pytest.mark.parametrize("kz", [1, 2])
def test_roberts_large_eta_is_pure_decay(kz):
    """eta -> infinity: the flow is irrelevant and the slowest mode decays
    at -eta kmin^2 with kmin = kz (here B ~ exp(i kz z)); the flow only
    adds an O(v^2/eta) correction.  Source: the diffusion equation."""
    for eta in (10.0, 100.0):
        lam = ref.roberts_eigenvalues(eta, kz=kz, nmax=6, n_modes=1)[0]
        assert abs(lam.real / eta + kz ** 2) < 0.5 / eta ** 2
        assert lam.real < -eta * kz ** 2 * 0.99


def test_roberts_no_spurious_modes():
    """div B = 0 by construction: exactly two unknowns per Fourier mode, no
    eigenvalue near 0 for a decaying case (eta = 0.2 > eta_crit), and the
    trace equals the pure-diffusion trace -2 eta sum |k|^2 (the induction
    couplings are off-diagonal), so no longitudinal mode is hiding in the
    spectrum.  Source: construction of the solenoidal Galerkin basis."""
    nmax, eta = 6, 0.2
    full = ref.roberts_operator(eta, kz=1, nmax=nmax)
    nk = (2 * nmax + 1) ** 2
    assert full.shape == (2 * nk, 2 * nk)
    ev = ref.dense_eigenvalues(full)
    assert np.min(np.abs(ev)) > 1e-2
    assert ev[0].real < 0
    r = np.arange(-nmax, nmax + 1)
    k2 = (r[:, None] ** 2 + r[None, :] ** 2 + 1.0).sum()
    assert abs(ev.sum().real + 2 * eta * k2) < 1e-8 * eta * k2
    # the parity split is exact: the blocks reproduce the full spectrum
    blocks = np.concatenate([ref.dense_eigenvalues(
        ref.roberts_operator(eta, kz=1, nmax=nmax, parity=p)) for p in (0, 1)])
    assert np.allclose(np.sort(blocks.real), np.sort(ev.real), atol=1e-10)


def test_roberts_kz0_has_no_dynamo_and_no_mean_field():
    """kz = 0: z-independent fields cannot be maintained by any flow
    (Zeldovich's anti-dynamo theorem for fields independent of one
    coordinate), so every mode decays; the uniform k = 0 field is excluded
    from the basis, so no spurious neutral eigenvalue is reported.
    Source: Zeldovich (1957); Moffatt (1978), ch. 6."""
    lam = ref.roberts_eigenvalues(0.1, kz=0, nmax=10, n_modes=4)
    assert np.all(lam.real < -0.1)


# ---------------------------------------------------------------------------
# ABC flow
# ---------------------------------------------------------------------------

def _beltrami_seed(x, y, z):
    return (np.sin(y) + np.sin(z), np.cos(x) - np.cos(z), np.sin(x) + np.cos(y))


def test_roberts_initial_value_without_flow_is_resistive_decay():
    """v = 0: every |k| = 1 component of the Beltrami seed decays as exp(-eta t)."""
    t = np.linspace(0.0, 10.0, 21)
    B = ref.roberts_initial_value_brms(_beltrami_seed, 0.3, t, nmax=6, v0=0.0, w0=0.0)
    np.testing.assert_allclose(B, math.sqrt(3.0) * np.exp(-0.3 * t), rtol=1e-10)


def test_roberts_initial_value_approaches_the_eigenvalue():
    """The exact run from the Beltrami seed: B_rms(0) = sqrt(3) (Parseval), the late-time
    slope of ln B_rms is the leading eigenvalue, and the early slope is lower (the kz = 0
    half of the seed decays)."""
    eta = 0.15
    t = np.linspace(0.0, 60.0, 241)
    B = ref.roberts_initial_value_brms(_beltrami_seed, eta, t, nmax=12)
    assert B[0] == pytest.approx(math.sqrt(3.0), rel=1e-12)
    gamma = ref.roberts_growth_rate(eta, nmax=12)
    late = t >= 40.0
    slope = np.polyfit(t[late], np.log(B[late]), 1)[0]
    assert slope == pytest.approx(gamma, abs=2e-4)
    early = (t >= 4.0) & (t <= 10.0)
    assert np.polyfit(t[early], np.log(B[early]), 1)[0] < gamma - 0.02


def test_beltrami_window_growth_includes_the_transient():
    """Eq. 42 on the exact run: [15, 40] is the eigenvalue within 1e-3 at eta = 0.1, the
    default scene's [8, 20] is lower by the decaying kz = 0 half of the seed."""
    g = ref.roberts_growth_rate(0.1, nmax=12)
    assert ref.roberts_beltrami_window_growth(0.1, (15.0, 40.0)) == pytest.approx(g, abs=1e-3)
    assert ref.roberts_beltrami_window_growth(0.1, (8.0, 20.0)) < g - 0.005


def test_roberts_initial_value_rejects_bad_input():
    t = np.linspace(0.0, 1.0, 3)
    with pytest.raises(ValueError, match="mean"):
        ref.roberts_initial_value_brms(lambda x, y, z: (1.0 + 0 * x, 0 * x, 0 * x), 0.1, t)
    with pytest.raises(ValueError, match="solenoidal"):
        ref.roberts_initial_value_brms(lambda x, y, z: (np.sin(x), 0 * x, 0 * x), 0.1, t)
    with pytest.raises(ValueError, match="increasing"):
        ref.roberts_initial_value_brms(_beltrami_seed, 0.1, t[::-1])


def test_abc_operator_matches_pseudospectral_evaluation():
    """ABC operator (A = B = C = 1/sqrt 3) equals an FFT evaluation of
    curl(v x B) + eta Lap B on every mode of the truncated cube, and the
    induction term keeps div B = 0."""
    nmax, eta = 4, 0.07
    mat = ref.abc_operator(eta, nmax=nmax, truncation="cube")
    kint = ref.abc_lattice(nmax, "cube")
    _check_operator(mat, kint, kint.astype(float),
                    ref.abc_velocity(*(3 * [1 / SQRT3])), eta,
                    ngrid=2 * nmax + 4, dims=3)


def test_abc_beltrami_flow_is_exact_eigenmode():
    """B = v is an exact eigenmode with eigenvalue -eta: v x v = 0 and the
    ABC flow is a k = 1 Beltrami field (Lap v = -v).  Source: Arnold (1965);
    Dombre et al. (1986)."""
    eta = 0.05
    mat = ref.abc_operator(eta, nmax=3)
    lat = ref.abc_lattice(3, "sphere")
    q, vq = ref.fourier_coefficients(ref.abc_velocity(*(3 * [1 / SQRT3])))
    e1, e2 = ref.solenoidal_basis(lat.astype(float))
    x = np.zeros(2 * lat.shape[0], dtype=complex)
    for qq, vv in zip(q, vq):
        i = np.nonzero((lat == qq).all(axis=1))[0][0]
        x[2 * i], x[2 * i + 1] = vv @ e1[i], vv @ e2[i]
    assert np.allclose(mat @ x, -eta * x, atol=1e-14)
    lam, sec, _ = ref.abc_spectrum(eta, nmax=8, n_modes=4)
    assert np.any(np.isclose(lam, -eta, atol=1e-12) & (sec == "A1"))


def test_abc_symmetry_reduction_reproduces_full_spectrum():
    """The 24 symmetries of the 1:1:1 ABC flow (rotations of the cube
    combined with translations by multiples of pi/2; Arnold 1984, Dombre et
    al. 1986) block-diagonalise the operator: the irreps A1, A2, E, T1, T2
    with their degeneracies (1, 1, 2, 3, 3) reproduce the complete dense
    spectrum of the unreduced operator, and every reduced block is real."""
    nmax, eta = 5, 1 / 30.0
    els = ref.flow_symmetries(ref.abc_velocity(*(3 * [1 / SQRT3])))
    assert len(els) == 24
    lat = ref.abc_lattice(nmax, "sphere")
    red = ref.SymmetryReduction(lat, els)
    assert sorted(d for d, _, _, _ in red.sectors) == [1, 1, 2, 3, 3]
    full = ref.abc_operator(eta, nmax=nmax)
    evfull = ref.dense_eigenvalues(full)
    parts, dim = [], 0
    for isec, (d, _, _, real) in enumerate(red.sectors):
        m = red.reduce(full, isec)
        assert real and not np.iscomplexobj(m.data)
        dim += d * m.shape[0]
        parts.append(np.repeat(ref.dense_eigenvalues(m), d))
    assert dim == full.shape[0]
    evsec = np.concatenate(parts)
    for part in (lambda z: z.real, lambda z: z.imag):
        assert np.allclose(np.sort(part(evsec)), np.sort(part(evfull)),
                           atol=1e-10)


def test_abc_shift_invert_agrees_with_dense():
    """The certified shift-invert Arnoldi path returns the same leading
    eigenvalues as complete dense diagonalisation of every sector (nmax = 8,
    Rm = 20 and 60 in v_rms = 1 units)."""
    for rm in (20.0, 60.0):
        dense = ref.abc_spectrum(1 / rm, nmax=8, n_modes=6, dense_below=10 ** 6)
        arnoldi = ref.abc_spectrum(1 / rm, nmax=8, n_modes=6, dense_below=0)
        assert np.allclose(dense[0], arnoldi[0], atol=1e-9)
        assert list(dense[1]) == list(arnoldi[1])


def test_abc_no_dynamo_below_onset_and_mean_field_excluded():
    """Rm = 10 (< first-window onset 15.5): every zero-mean mode decays.  The
    three uniform-field eigenvalues (exactly 0, since <curl(v x B)> = 0) are
    not part of the zero-mean problem, so the reported leading eigenvalue is
    the (negative) dynamo mode and not a spurious neutral one.
    Source: Arnold & Korkina (1983); Galloway & Frisch (1986)."""
    lam = ref.abc_eigenvalues(0.1, nmax=10, n_modes=4)
    assert lam[0].real < -1e-3
    assert np.min(np.abs(lam)) > 1e-3


def test_abc_first_window_growth_at_rm20():
    """Rm = 20 (v_rms = 1; Rm_ref = 11.5) lies in the first ABC window:
    gamma is small and positive, 0.0046 (ref units 0.0080), the mode is
    oscillatory (omega = 0.358) and belongs to the non-degenerate A2 sector.
    Sources: first window 8.9 < Rm_ref < 17.5 (Arnold & Korkina 1983;
    Galloway & Frisch 1986; Bouya & Dormy 2013, Phys. Fluids 25, 037103),
    i.e. "a positive region for Rm in [15, 30]" in v_rms = 1 units (paper,
    section 3.6, with B&D's curve rescaled in its Fig. 9)."""
    lam, sec, deg = ref.abc_spectrum(1 / 20.0, n_modes=2)
    gamma, omega = ref.abc_growth_rate_and_frequency(1 / 20.0)
    assert 0.0 < gamma < 0.01
    assert abs(gamma - 0.004625) < 2e-5
    assert abs(omega - 0.35783) < 1e-4
    assert sec[0] == "A2" and deg[0] == 1


def test_abc_unit_conversion():
    """gamma_ours = gamma_ref / sqrt(3) at Rm_ours = sqrt(3) Rm_ref: the A=B=C=1
    problem at eta_ref = sqrt(3)/Rm is the v_rms = 1 problem at eta = 1/Rm
    with time rescaled by sqrt(3) (paper, section 3.6)."""
    g, w = ref.abc_growth_rate_and_frequency(1 / 20.0, nmax=10)
    gr, wr = ref.abc_growth_rate_and_frequency(SQRT3 / 20.0, A=1.0, B=1.0,
                                               C=1.0, nmax=10)
    assert abs(gr - SQRT3 * g) < 1e-10 and abs(wr - SQRT3 * w) < 1e-10


def test_abc_first_window_onset():
    """The first ABC dynamo window opens at Rm_ref = 8.9 (A = B = C = 1 units;
    Arnold & Korkina 1983, Galloway & Frisch 1986, Bouya & Dormy 2013), i.e.
    Rm = 15.5 in v_rms = 1 units (table 1 of Brandenburg & Chen 2020, as
    quoted in section 3.6 of the paper).  Measured: 15.474 (Rm_ref 8.934)."""
    rm1 = ref.abc_window_onset(bracket=(14.0, 17.0), xtol=1e-4, nmax=10)
    assert abs(rm1 / 15.5 - 1) < 0.01
    assert abs(rm1 / SQRT3 / 8.9 - 1) < 0.01
    assert abs(rm1 - 15.4738) < 2e-3


def test_abc_second_window_mode_is_oscillatory_at_rm60():
    """Rm = 60 (Rm_ref = 34.6) is in the second window: gamma = 0.0131 > 0
    and the leading mode oscillates (omega = 0.0675, a triply degenerate T1
    mode, B_rms oscillating at 2 omega).  Sources: section 3.6 and Fig. 9 of
    the paper ("positive region ... Rm > 40", "in all runs, we observe
    oscillatory growth"; B&D 2013 growth rates and frequencies rescaled to
    v_rms = 1, with the frequency step at the mode switch)."""
    lam, sec, deg = ref.abc_spectrum(1 / 60.0, nmax=14, n_modes=2)
    assert abs(lam[0].real - 0.01306) < 2e-4
    assert lam[0].real > 0
    assert abs(abs(lam[0].imag) - 0.0675) < 1e-3
    assert np.isclose(lam[1], np.conj(lam[0]), rtol=0, atol=1e-12)
    assert sec[0] == "T1" and deg[0] == 3


def test_cli_tables():
    """python -m cosmo_spmhd.analysis.reference {roberts,abc} print tables."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        ref.main(["roberts", "--eta", "0.1", "0.2"])
        ref.main(["abc", "--rm", "20", "--nmax", "8"])
    text = out.getvalue()
    assert "0.10048" in text and "-0.02295" in text
    assert "A2" in text


# ---------------------------------------------------------------------------
# slow: tight truncation and the second window
# ---------------------------------------------------------------------------

@pytest.mark.slow
def test_abc_truncation_convergence_up_to_rm100():
    """Convergence of the leading ABC growth rate in the spherical truncation
    |k| <= nmax: the default abc_default_nmax(Rm) is within 1e-4 (measured
    < 4e-5) of nmax = 24 at Rm = 60 and 100."""
    for rm in (60.0, 100.0):
        g0 = ref.abc_spectrum(1 / rm, n_modes=2, sectors=("T1", "A2"))[0][0]
        g1 = ref.abc_spectrum(1 / rm, nmax=24, n_modes=2,
                              sectors=("T1", "A2"))[0][0]
        assert abs(g0.real - g1.real) < 1e-4
        assert abs(abs(g0.imag) - abs(g1.imag)) < 1e-4


@pytest.mark.slow
def test_abc_first_window_close_and_second_window():
    """First window closes at Rm_ref = 17.5 (Arnold & Korkina 1983; Galloway &
    Frisch 1986), i.e. Rm = 30.3 here (measured 30.406 = 17.555 x sqrt 3).
    The leading mode switches from the A2 branch (omega ~ 0.31) to the T1
    branch (omega ~ 0.075) at Rm = 41.68 (Rm_ref 24.06), inside the
    reference transition range [41.65, 41.74] quoted from Bouya & Dormy
    (2013) in section 3.6 / Fig. 9 of the paper; both modes still decay
    there, and the second window opens only when the T1 branch crosses zero
    at Rm = 44.26 (Rm_ref 25.55)."""
    rm_close = ref.abc_window_close(bracket=(28.0, 33.0), xtol=1e-4, nmax=14)
    assert abs(rm_close / SQRT3 / 17.5 - 1) < 0.01
    g = {}
    for rm in (41.5, 41.9):
        lam, sec, _ = ref.abc_spectrum(1 / rm, nmax=16, n_modes=2)
        g[rm] = (lam[0], sec[0])
    assert g[41.5][1] == "A2" and g[41.9][1] == "T1"
    assert g[41.5][0].real < 0 and g[41.9][0].real < 0
    assert abs(ref.abc_mode_transition(nmax=16) - 41.68) < 0.02
    rm2 = ref.abc_window_onset(bracket=(43.0, 46.0), xtol=1e-4, nmax=16)
    assert abs(rm2 - 44.26) < 0.02
