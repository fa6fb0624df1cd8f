"""Gaussian random density fields on a periodic grid, in numpy's rfftn layout.

Fourier convention (numpy's): delta(x_n) = (1/N^3) sum_k delta_k exp(i k x_n), so for a
field with power spectrum P the expected |delta_k|^2 is N^6 P(k) / V (V = L^3).

A realisation is real white noise w (unit variance, seeded PCG64) transformed with rfftn
and multiplied by sqrt(N^3 P(k) / V): since w is real, its transform has Hermitian
symmetry, and ``hermitian_symmetrise`` then makes the two self-conjugate planes
(k_z = 0, and k_z = Nyquist when kept) symmetric to the last bit, so any inverse
transform (real or complex) gives the same real field. The k = 0 mode is zero (the
box has the mean density) and, by default, every Nyquist mode is zero too: a Nyquist
mode has no sign for its wavevector, so its gradient (the displacement) and its half-cell
shift (the gas grid) are not defined. Realisations depend on N and the seed; they are
not nested across resolutions by themselves; ``band_limited`` makes them so, giving the
coarser grid the finer realisation's modes below its own Nyquist frequency (a resolution
study on the same large-scale phases).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import fft

__all__ = ["GridSpec", "white_noise", "gaussian_field", "band_limited", "hermitian_symmetrise",
           "from_real_space"]


class GridSpec:
    """An N^3 periodic grid of side L: wavevector components in rfftn layout."""

    def __init__(self, n: int, box: float):
        if not (isinstance(n, (int, np.integer)) and n >= 2 and n % 2 == 0):
            raise ValueError(f"grid size n = {n!r} must be an even integer >= 2")
        if not (np.isfinite(box) and box > 0.0):
            raise ValueError(f"box = {box!r} must be > 0")
        self.n, self.box = int(n), float(box)
        self.k_fundamental = 2.0 * math.pi / self.box
        self.k_nyquist = math.pi * self.n / self.box
        self.kx = fft.fftfreq(self.n, d=1.0 / self.n) * self.k_fundamental  # full axes
        self.kz = fft.rfftfreq(self.n, d=1.0 / self.n) * self.k_fundamental  # half axis

    def wavevectors(self):
        """Broadcastable (kx, ky, kz) for an rfftn array of shape (n, n, n//2 + 1)."""
        return self.kx[:, None, None], self.kx[None, :, None], self.kz[None, None, :]

    def k_squared(self):
        kx, ky, kz = self.wavevectors()
        return kx * kx + ky * ky + kz * kz

    def nyquist_mask(self):
        """True where any component is at the Nyquist frequency."""
        h = self.n // 2
        m = np.zeros((self.n, self.n, h + 1), dtype=bool)
        m[h, :, :] = True
        m[:, h, :] = True
        m[:, :, h] = True
        return m


def white_noise(grid: GridSpec, seed: int) -> np.ndarray:
    """Unit-variance real white noise on the grid (PCG64, C order)."""
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r} must be a non-negative integer")
    rng = np.random.Generator(np.random.PCG64(int(seed)))
    return rng.standard_normal((grid.n, grid.n, grid.n))


def hermitian_symmetrise(field_k: np.ndarray) -> np.ndarray:
    """F(-k) = conj F(k) exactly on the k_z = 0 and k_z = Nyquist planes (in place)."""
    n = field_k.shape[0]
    idx = (-np.arange(n)) % n
    for iz in (0, field_k.shape[2] - 1):  # k_z = 0 and k_z = Nyquist (n even)
        plane = field_k[:, :, iz]
        mirrored = np.conj(plane[idx][:, idx])
        # (F + conj F(-k)) / 2 is bitwise Hermitian: the sum commutes, the halving is exact.
        field_k[:, :, iz] = 0.5 * (plane + mirrored)
    return field_k


def gaussian_field(grid: GridSpec, power, seed: int, zero_nyquist: bool = True) -> np.ndarray:
    """delta_k (rfftn layout) of a Gaussian field with power spectrum ``power(k)`` (Mpc^3)."""
    w_k = fft.rfftn(white_noise(grid, seed), workers=1)
    k = np.sqrt(grid.k_squared())
    amp = np.sqrt(np.maximum(power(k), 0.0) * grid.n ** 3 / grid.box ** 3)
    delta_k = w_k * amp
    delta_k[0, 0, 0] = 0.0
    if zero_nyquist:
        delta_k[grid.nyquist_mask()] = 0.0
    return hermitian_symmetrise(delta_k)


def band_limited(fine: GridSpec, delta_k: np.ndarray, coarse: GridSpec) -> np.ndarray:
    """The modes of ``delta_k`` (on ``fine``) below the Nyquist frequency of ``coarse`` (same
    box, fewer cells), on ``coarse``: the same continuous field, band-limited. delta_k
    scales as N^3 for a given field (the module's convention), hence the factor."""
    if coarse.box != fine.box or coarse.n > fine.n:
        raise ValueError(f"band_limited: coarse grid {coarse.n}^3 of {coarse.box} must share the box "
                         f"of the fine one ({fine.n}^3 of {fine.box}) and have no more cells")
    n, h = coarse.n, coarse.n // 2
    rows = np.r_[0:h, fine.n - h:fine.n]  # the fine grid's indices of k = -h+1 .. h-1 (and -h)
    out = delta_k[np.ix_(rows, rows, np.arange(h + 1))] * (n / fine.n) ** 3
    out[coarse.nyquist_mask()] = 0.0
    return hermitian_symmetrise(out)


def from_real_space(grid: GridSpec, values: np.ndarray) -> np.ndarray:
    """rfftn of a real grid field, band-limited as ``gaussian_field`` output is (no Nyquist
    modes, exact Hermitian planes): for prescribed fields such as a single mode."""
    values = np.asarray(values, dtype=np.float64)
    if values.shape != (grid.n,) * 3:
        raise ValueError(f"values have shape {values.shape}; the grid is {(grid.n,) * 3}")
    field_k = fft.rfftn(values, workers=1)
    field_k[grid.nyquist_mask()] = 0.0
    return hermitian_symmetrise(field_k)
