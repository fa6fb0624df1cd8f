"""Seed magnetic fields of cosmological boxes (paper section 5.1): Beltrami fields with a
chosen number of waves across the box, normalised to a target comoving B_rms.

Kinds:

* ``"eq39"``: the paper's eq. 39 (``ics.magnetic.beltrami``) with k = 2 pi n_waves / L,
  i.e. n_waves waves along every axis of a cubic box; curl B = -k B.
* ``"helical"``: one circularly polarised wave along ``axis``,
  B = B0 (sin k s, cos k s) in the two components after ``axis`` (cyclically),
  s the coordinate along ``axis``; curl B = +k B and |B| = B0 everywhere.

The returned field is comoving, B_c = a^2 B (``docs/comoving.md``), in internal units:
the target is given in comoving microgauss (paper: 1e-6 uG) and converted with astropy.
"""
from __future__ import annotations

import math

import numpy as np

from cosmo_spmhd.cosmology.units import COSMO_UNITS, UnitSystem

from .magnetic import beltrami, normalise_rms

__all__ = ["SEED_KINDS", "beltrami_seed", "beltrami_shape"]

SEED_KINDS = ("eq39", "helical")


def _helical(pos, k, axis):
    s = k * pos[:, axis]
    B = np.zeros((pos.shape[0], 3))
    B[:, (axis + 1) % 3] = np.sin(s)
    B[:, (axis + 2) % 3] = np.cos(s)
    return B


def _check(box, n_waves, kind, axis):
    if kind not in SEED_KINDS:
        raise ValueError(f"kind = {kind!r}; allowed: {list(SEED_KINDS)}")
    if not (isinstance(n_waves, (int, np.integer)) and n_waves >= 1):
        raise ValueError(f"n_waves = {n_waves!r} must be an integer >= 1 (periodic box)")
    if axis not in (0, 1, 2):
        raise ValueError(f"axis = {axis!r}; allowed: 0, 1, 2")
    if not (np.isfinite(box) and box > 0.0):
        raise ValueError(f"box = {box!r} must be > 0")


def beltrami_shape(pos, box: float, n_waves: int = 10, kind: str = "eq39", axis: int = 2) -> np.ndarray:
    """The unnormalised field (B0 = 1) with k = 2 pi n_waves / box."""
    _check(box, n_waves, kind, axis)
    pos = np.asarray(pos, dtype=np.float64)
    k = 2.0 * math.pi * n_waves / box
    return beltrami(pos, k, 1.0) if kind == "eq39" else _helical(pos, k, axis)


def beltrami_seed(pos, box: float, n_waves: int = 10, B_rms_comoving_uG: float = 1e-6,
                  kind: str = "eq39", axis: int = 2, volume=None,
                  units: UnitSystem = COSMO_UNITS) -> np.ndarray:
    """Comoving B_c (internal units) at ``pos`` with volume-weighted rms ``B_rms_comoving_uG``.

    ``volume`` (per particle, default equal) weights the rms as ``ics.magnetic`` does; the
    rms is that of the given particles, so B0 depends (slightly) on where they sit.
    """
    B = beltrami_shape(pos, box, n_waves, kind, axis)
    V = np.ones(B.shape[0]) if volume is None else volume
    return normalise_rms(B, V, float(units.magnetic_field_from(B_rms_comoving_uG)))
