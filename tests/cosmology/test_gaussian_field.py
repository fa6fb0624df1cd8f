"""Gaussian random fields and the power spectrum of the generated ICs.

Known answers: Hermitian symmetry F(-k) = conj F(k) to the last bit; the shell-averaged
power of a realisation scatters about the input with relative standard deviation
sqrt(2 / n_modes) per shell (Gaussian field, n_modes wavevectors counting mirrors);
particles displaced by the Zel'dovich field at z = 63 carry, after CIC deposit and
window correction, the same realisation's power times D(a)^2 at k well below Nyquist.
"""
import math

import numpy as np
import pytest
from scipy import fft

from cosmo_spmhd.analysis.power_spectrum import particle_power_spectrum, shell_average
from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
from ics.cosmological import ICParameters, make_cosmological_ics
from ics.gaussian_field import GridSpec, band_limited, gaussian_field
from ics.power_spectrum import LinearPowerSpectrum

N, BOX = 32, 150.0
EDGES = 2.0 * math.pi / BOX * (np.arange(1, N // 2 + 1) - 0.5)  # shells of width k_f


@pytest.fixture(scope="module")
def setup():
    cosmo = Cosmology(FLAMINGO)
    return cosmo, LinearPowerSpectrum(cosmo), GridSpec(N, BOX)


def test_hermitian_symmetry_is_exact(setup):
    _, P, grid = setup
    d = gaussian_field(grid, P, seed=7, zero_nyquist=False)
    idx = (-np.arange(N)) % N
    for iz in (0, N // 2):
        plane = d[:, :, iz]
        assert np.array_equal(plane, np.conj(plane[idx][:, idx]))
    # The completed full spectrum transforms to a real field (up to FFT round-off) equal
    # to the real inverse transform of the half spectrum.
    full = np.concatenate([d, np.conj(d[idx][:, idx][:, :, N // 2 - 1:0:-1])], axis=2)
    field = fft.ifftn(full)
    scale = np.abs(field.real).max()
    assert np.abs(field.imag).max() < 1e-14 * scale
    assert np.abs(field.real - fft.irfftn(d, s=(N,) * 3)).max() < 1e-14 * scale
    assert d[0, 0, 0] == 0.0


def test_seed_reproducible(setup):
    _, P, grid = setup
    assert np.array_equal(gaussian_field(grid, P, 3), gaussian_field(grid, P, 3))
    assert not np.allclose(gaussian_field(grid, P, 3), gaussian_field(grid, P, 4))
    with pytest.raises(ValueError, match="seed"):
        gaussian_field(grid, P, -1)


def _expected_shell_power(P, grid):
    """Mean of P over the wavevectors of each shell (what the estimator targets)."""
    k = np.sqrt(grid.k_squared())
    amp = np.sqrt(P(k) * grid.n ** 6 / grid.box ** 3)
    amp[grid.nyquist_mask()] = 0.0
    return shell_average(amp, grid.box, grid.n)


def test_realisation_power_within_cosmic_variance(setup):
    _, P, grid = setup
    _, P_exp, n_modes, rel = _expected_shell_power(P, grid)
    chi = []
    for seed in range(4):  # four independent realisations: 4 x 15 shells
        _, P_meas, _, _ = shell_average(gaussian_field(grid, P, seed), BOX, N)
        chi.append((P_meas / P_exp - 1.0) / rel)
    chi = np.concatenate(chi)
    # Unit-variance deviates (approximately normal for n_modes >> 1).
    assert abs(chi.mean()) < 4.0 / math.sqrt(chi.size)
    assert 0.6 < chi.std() < 1.4
    assert np.abs(chi).max() < 4.0


def test_ic_particles_carry_the_realisation(setup):
    cosmo, P, grid = setup
    p = ICParameters(box=BOX, n=N, z_start=63.0, seed=11, lpt_order=1, gas=False)
    ics = make_cosmological_ics(cosmo, p)
    # Deposit on a mesh twice as fine as the lattice: CIC aliasing at k < k_Nyq / 2 drops
    # from ~9 % (mesh = lattice) to the level below.
    k, P_part, n_modes, rel = particle_power_spectrum(ics.dark_matter.pos, BOX, 2 * N, k_edges=EDGES)
    _, P_grid, _, _ = shell_average(gaussian_field(grid, P, 11), BOX, N)
    D = ics.extra["D1"]
    low = k < 0.5 * grid.k_nyquist
    ratio = P_part[low] / (D * D * P_grid[low])
    assert np.all(np.abs(ratio - 1.0) < 0.05), ratio
    # And so the particles match the input spectrum within cosmic variance.
    _, P_exp, _, _ = _expected_shell_power(P, grid)
    chi = (P_part[low] / (D * D * P_exp[low]) - 1.0) / rel[low]
    assert np.abs(chi).max() < 4.0


def test_band_limited_realisation_is_the_fine_field_low_passed(setup):
    """The coarse field holding the fine realisation's modes equals, on the coarse grid's
    points, the fine field with every mode at or above the coarse Nyquist frequency removed."""
    _, P, fine = setup
    coarse = GridSpec(N // 2, BOX)
    dk = gaussian_field(fine, P, 5)
    low = dk.copy()
    h = coarse.n // 2
    kx = np.abs(np.rint(fine.kx / fine.k_fundamental))
    kz = np.rint(fine.kz / fine.k_fundamental)
    low[(kx[:, None, None] >= h) | (kx[None, :, None] >= h) | (kz[None, None, :] >= h)] = 0.0
    on_fine = fft.irfftn(low, s=(N,) * 3)[::2, ::2, ::2]
    on_coarse = fft.irfftn(band_limited(fine, dk, coarse), s=(coarse.n,) * 3)
    assert np.max(np.abs(on_coarse - on_fine)) < 1e-12 * np.max(np.abs(on_fine))
    with pytest.raises(ValueError, match="share the box"):
        band_limited(fine, dk, GridSpec(N // 2, 2 * BOX))
