"""The exact continuation of a run's field (analysis/initial_value.py): the particle Fourier
projection, pure diffusion, and the initial rate of change of the energy against a grid
evaluation of curl(v x B) + eta Lap B that shares nothing with the Galerkin operator."""
import math

import numpy as np
import pytest

from cosmo_spmhd.analysis.initial_value import abc_continuation, particle_fourier_coefficients
from cosmo_spmhd.reference_solver import SQRT3, abc_lattice
from ics.lattice import cubic_lattice

L = 2.0 * math.pi


def _lattice_points(n):
    return cubic_lattice(n, L), np.full(n ** 3, (L / n) ** 3)


def _field(p):
    """A mean field, a Beltrami wave along z and a (1, 2, 0) wave: solenoidal, |k| <= 3."""
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    B = np.empty(p.shape)
    B[..., 0] = 0.3 + np.sin(z) + 0.5 * np.sin(x + 2 * y) * 2.0
    B[..., 1] = -0.2 + np.cos(z) - 0.5 * np.sin(x + 2 * y)
    B[..., 2] = 0.1 + 0.4 * np.cos(2 * x - y)
    return B


def test_projection_of_a_lattice_field_recovers_its_fourier_coefficients():
    pos, vol = _lattice_points(12)
    lattice = abc_lattice(4, "sphere")
    bk = particle_fourier_coefficients(pos, _field(pos), vol, lattice, L)
    want = np.zeros_like(bk)
    idx = {tuple(k): i for i, k in enumerate(lattice)}
    want[idx[(0, 0, 1)]] = [-0.5j, 0.5, 0.0]
    want[idx[(0, 0, -1)]] = [0.5j, 0.5, 0.0]
    want[idx[(1, 2, 0)]] = [-0.5j, 0.25j, 0.0]
    want[idx[(-1, -2, 0)]] = [0.5j, -0.25j, 0.0]
    want[idx[(2, -1, 0)]] = [0.0, 0.0, 0.2]
    want[idx[(-2, 1, 0)]] = [0.0, 0.0, 0.2]
    assert np.abs(bk - want).max() < 1e-12


def test_without_flow_a_beltrami_wave_decays_at_eta_k_squared():
    pos, vol = _lattice_points(10)
    B = np.stack([np.sin(2 * pos[:, 2]), np.cos(2 * pos[:, 2]), 0 * pos[:, 2]], axis=1)
    t = np.linspace(3.0, 8.0, 6)
    c = abc_continuation(pos, B, vol, 0.05, t, A=0.0, Bc=0.0, C=0.0, nmax=4)
    assert np.abs(c.B_rms / c.B_rms[0] - np.exp(-0.05 * 4 * (t - t[0]))).max() < 1e-10
    assert c.longitudinal_fraction < 1e-20
    assert abs(c.projected_rms - 1.0) < 1e-12 and abs(c.particle_rms - 1.0) < 1e-12



def test_initial_energy_rate_matches_the_induction_equation_on_a_grid():
    """d<B^2>/dt = 2 <B . (curl(v x B) + eta Lap B)>, with the mean field's coupling to the
    flow included; the grid side uses second-order periodic central differences on a
    96^3 grid (relative error ~ (k dx)^2 / 6, below 1e-3 for these |k| <= 3 modes)."""
    eta, a = 0.05, 1.0 / SQRT3
    pos, vol = _lattice_points(12)
    t = np.array([0.0, 1e-3, 2e-3])
    c = abc_continuation(pos, _field(pos), vol, eta, t, nmax=6)
    rate = (c.B_rms[1] ** 2 - c.B_rms[0] ** 2) / 1e-3
    rate2 = (c.B_rms[2] ** 2 - 2 * c.B_rms[1] ** 2 + c.B_rms[0] ** 2) / 1e-6
    rate0 = rate - 0.5 * rate2 * 1e-3
    n = 96
    x = np.arange(n) * L / n
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    P = np.stack([X, Y, Z], axis=-1)
    B = _field(P)
    v = np.stack([a * np.sin(Z) + a * np.cos(Y), a * np.sin(X) + a * np.cos(Z),
                  a * np.sin(Y) + a * np.cos(X)], axis=-1)
    d = L / n

    def periodic_grad(f, axis):
        return (np.roll(f, -1, axis) - np.roll(f, 1, axis)) / (2 * d)

    def curl(F):
        g = [[periodic_grad(F[..., i], j) for j in range(3)] for i in range(3)]
        return np.stack([g[2][1] - g[1][2], g[0][2] - g[2][0], g[1][0] - g[0][1]], axis=-1)

    lap = sum((np.roll(B, -1, j) - 2 * B + np.roll(B, 1, j)) / d ** 2 for j in range(3))
    rhs = curl(np.cross(v, B)) + eta * lap
    want = 2.0 * float(np.mean(np.sum(B * rhs, axis=-1)))
    assert abs(rate0 - want) < 5e-3 * max(abs(want), 0.1), (rate0, want)


def _galerkin_residual(lattice, b, lam, velocity, eta, inside, n=32):
    """max |curl(v x f_r) + eta Lap f_r - (gamma f_r - omega f_i)| over the truncation ``inside``
    (a function of the grid wavevectors), relative to the largest coefficient, by FFT on an
    n^3 grid, which is exact for band-limited fields whose v x B fits the grid."""
    from ics.magnetic import fourier_field

    assert abs(np.einsum("ij,ij->i", b, lattice).max()) < 1e-12  # solenoidal
    pos = cubic_lattice(n, L) - 0.5 * L / n  # grid points j L / n
    fr = fourier_field(pos, lattice, b, L).reshape(n, n, n, 3)
    fi = fourier_field(pos, lattice, -1j * b, L).reshape(n, n, n, 3)
    x = np.arange(n) * L / n
    assert np.allclose(pos.reshape(n, n, n, 3)[:, 0, 0, 0], x)
    v = velocity(*np.meshgrid(x, x, x, indexing="ij"))
    k1 = np.fft.fftfreq(n, 1.0 / n)
    K = np.stack(np.meshgrid(k1, k1, k1, indexing="ij"), axis=-1)
    K2 = (K ** 2).sum(-1)

    def spectral(F):
        return np.stack([np.fft.fftn(F[..., i]) for i in range(3)], axis=-1)

    E = spectral(np.cross(v, fr))
    rhs = 1j * np.cross(K, E) - eta * K2[..., None] * spectral(fr)
    want = spectral(lam.real * fr - lam.imag * fi)
    keep = inside(K)
    return np.abs(rhs - want)[keep].max() / np.abs(want).max()


def test_abc_eigenmode_seed_is_an_eigenfield_of_the_induction_equation():
    """The sampled eigenmode (ics.magnetic.fourier_field of analysis.reference.abc_leading_mode)
    against curl(v x B) + eta Lap B (|k| <= 12, v x B <= 13 < 16): with f = f_r + i f_i the
    eigenfunction, the operator maps f_r to gamma f_r - omega f_i inside |k| <= 12."""
    from cosmo_spmhd.analysis.reference import abc_leading_mode

    eta, a = 0.05, 1.0 / SQRT3
    lattice, b, lam = abc_leading_mode(eta)

    def velocity(X, Y, Z):
        return np.stack([a * np.sin(Z) + a * np.cos(Y), a * np.sin(X) + a * np.cos(Z),
                         a * np.sin(Y) + a * np.cos(X)], axis=-1)

    res = _galerkin_residual(lattice, b, lam, velocity, eta, lambda K: (K ** 2).sum(-1) <= 144.0)
    assert res < 1e-8, res


def test_roberts_eigenmode_seed_is_an_eigenfield_with_the_leading_growth_rate():
    """roberts_leading_mode: kz = 1, |m|, |n| <= 12, a real eigenvalue equal to the reference's
    growth rate, and an eigenfield of the induction equation inside the square truncation."""
    from cosmo_spmhd.analysis.reference import roberts_growth_rate, roberts_leading_mode

    eta = 0.15
    lattice, b, lam = roberts_leading_mode(eta)
    assert np.all(lattice[:, 2] == 1) and np.abs(lattice[:, :2]).max() == 12
    assert lam.imag == 0.0 and abs(lam.real - roberts_growth_rate(eta)) < 1e-12
    assert abs(lam.real - 0.0384) < 5e-5  # docs/reference_solver.md

    def velocity(X, Y, Z):
        return np.stack([np.sin(X) * np.cos(Y), -np.cos(X) * np.sin(Y),
                         math.sqrt(2.0) * np.sin(X) * np.sin(Y)], axis=-1)

    res = _galerkin_residual(lattice, b, lam, velocity, eta,
                             lambda K: (np.abs(K[..., 0]) <= 12) & (np.abs(K[..., 1]) <= 12))
    assert res < 1e-8, res


@pytest.mark.parametrize("flow", ["roberts", "abc"])
def test_adjoint_mode_gives_the_first_order_eigenvalue_shift(flow):
    """With the adjoint mode w (normalised <w, v> = 1) first-order perturbation theory must
    give d lam / d eta = <w, Lap v> / <w, v> exactly in the Galerkin space: the weight that
    analysis.mode_rates applies to the scheme's operator error on particles."""
    from cosmo_spmhd.analysis import reference as R
    from cosmo_spmhd.analysis.mode_rates import first_order_shift

    if flow == "roberts":
        eta, de = 0.15, 1e-4
        lattice, b, lam, w = R.roberts_leading_mode(eta, adjoint=True)

        def lam_of(e):
            return complex(R.roberts_eigenvalues(e, n_modes=1)[0])
    else:
        eta, de = 0.0625, 1e-5
        lattice, b, lam, w = R.abc_leading_mode(eta, adjoint=True)

        def lam_of(e):
            return complex(R.abc_eigenvalues(e, n_modes=2)[0])
    assert abs(np.sum(np.conj(w) * b) - 1.0) < 1e-12
    k2 = (lattice ** 2).sum(axis=1)[:, None]
    predicted = first_order_shift(w, -k2 * b, b, np.ones(len(b)))
    measured = (lam_of(eta + de) - lam_of(eta - de)) / (2 * de)
    assert abs(predicted - measured) < 1e-6 * abs(measured), (predicted, measured)
