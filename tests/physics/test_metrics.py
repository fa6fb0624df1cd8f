"""Error metrics (paper eq. 33-37, 52) and the magnetic force they use (eq. 9, 34)."""
import math

import numpy as np
import pytest

from cosmo_spmhd.mhd.metrics import compute_metrics, overwinding, overwinding_factors
from cosmo_spmhd.particle_load import prepare_load
from ics.lattice import cubic_lattice
from ics.magnetic import beltrami, random_field

from .conftest import induction_rates, rel_rms

L = 2 * np.pi


class _Store:
    """The fields compute_metrics reads and writes, from an induction_rates result."""

    def __init__(self, load, B, r):
        self.B, self.h, self.rho = B, load.h, load.rho
        self.grad1, self.divB, self.curlB = r["grad1"], r["divB"], r["curlB"]
        self.f_mag, self.lapB = r["f_mag"], r["lapB"]
        self.ind_stretching, self.ind_dedner = r["str"], r["ded"]
        self.ind_ohmic, self.ind_artificial = r["ohm"], r["ar"]


def _metrics(load, B, v=None, eta=0.1, psi=None):
    r = induction_rates(load, B, np.zeros_like(B) if v is None else v, eta=eta, psi=psi)
    st = _Store(load, B, r)
    compute_metrics(st, 1.0)
    return st, r


def test_magnetic_force_converges_to_j_cross_b():
    """f_mag -> (curl B) x B / (mu0 rho) for a solenoidal field; for B = (0, sin x, 0)
    that is (-sin 2x / 2, 0, 0), a k = 2 mode, so the error is ~4x that of a k = 1
    derivative at the same resolution. Second order on a lattice."""
    errs = []
    for n in (12, 24):
        load = prepare_load(cubic_lattice(n, L), L)
        x = load.pos[:, 0]
        B = np.stack([np.zeros_like(x), np.sin(x), np.zeros_like(x)], 1)
        exact = np.stack([-np.sin(x) * np.cos(x), 0 * x, 0 * x], 1) / load.rho[:, None]
        _, r = _metrics(load, B)
        errs.append(rel_rms(r["f_mag"], exact))
    assert errs[1] < 0.06
    assert math.log2(errs[0] / errs[1]) > 1.8


def test_divergence_free_field_has_zero_metrics_and_a_monopole_does_not():
    load = prepare_load(cubic_lattice(12, L), L)
    B = beltrami(load.pos, 1, 1.0)
    st, _ = _metrics(load, B)
    # R0 and R2 divide by |B| and |curl B|: away from the field's nulls they vanish here.
    away = np.linalg.norm(B, axis=1) > 0.2 * np.linalg.norm(B, axis=1).max()
    assert np.abs(st.R0[away]).max() < 1e-10 and np.abs(st.R2[away]).max() < 1e-10
    st, _ = _metrics(load, random_field(load.pos, seed=3))
    # A random-vector field is mostly monopole at the particle scale: R0 ~ 1 (paper sec. 3.5).
    assert np.median(st.R0_cut) > 0.3
    assert np.all(st.R0_cut <= st.R0 + 1e-15)


def test_noise_cut_removes_discretisation_noise_of_a_solenoidal_field():
    """On a perturbed lattice the div B of a smooth solenoidal field is particle noise,
    of the size of <grad 1> . B: the cut zeroes most of it; the raw R0 is not zero."""
    rng = np.random.default_rng(1)
    n = 16
    pos = (cubic_lattice(n, L) + rng.uniform(-0.15, 0.15, (n ** 3, 3)) * L / n) % L
    load = prepare_load(pos, L)
    st, _ = _metrics(load, beltrami(load.pos, 1, 1.0))
    assert np.mean(st.R0) > 1e-3
    assert np.mean(st.R0_cut > 0) < 0.2


def test_overwinding_trigger_term_by_term():
    """Eq. 52 on hand-made sources: opposite sources give the full ratio, aligned ones
    zero, no diffusion gives infinity; the resolution factor is h^2 |Lap B| / (2 |B|)."""
    S = np.array([[2.0, 0, 0], [2.0, 0, 0], [1.0, 0, 0]])
    D = np.array([[-1.0, 0, 0], [1.0, 0, 0], [0.0, 0, 0]])
    lap = np.array([[0, 4.0, 0]] * 3)
    ow = overwinding(S, D, lap, np.full(3, 2.0), np.full(3, 0.5))
    res = 0.25 * 4.0 / 4.0
    assert ow[0] == pytest.approx(2.0 * 1.0 * res)
    assert ow[1] == pytest.approx(0.0)
    assert np.isinf(ow[2])


def test_overwinding_factors_of_a_balanced_field_reduce_to_the_resolution_factor():
    """A field whose induction exactly cancels its diffusion (a steady resolved pattern) has
    ratio 1 and angle 1, so <OW> is h^2 |Lap B| / (2 |B|) = (k h)^2 / 2 for B = sin(k x) y,
    independent of the resistivity; the mean skips particles with no source."""
    k, h, eta = 2.0, 0.3, 0.05
    x = np.linspace(0.1, 1.4, 50)
    B = np.zeros((50, 3))
    B[:, 1] = np.sin(k * x)
    lap = -k * k * B
    S_diff = eta * lap
    S_ind = -S_diff
    S_ind[0] = 0.0
    f = overwinding_factors(S_ind, S_diff, lap, np.abs(B[:, 1]), np.full(50, h), np.ones(50))
    assert f["ratio"] == pytest.approx(1.0)
    assert f["angle"] == pytest.approx(1.0)
    assert f["OW"] == pytest.approx((k * h) ** 2 / 2)
    assert f["resolution"] == pytest.approx((k * h) ** 2 / 2)


def test_overwinding_vanishes_without_induction():
    load = prepare_load(cubic_lattice(10, L), L)
    st, _ = _metrics(load, beltrami(load.pos, 1, 1.0), v=None, eta=0.2)
    assert np.abs(st.OW).max() < 1e-12
