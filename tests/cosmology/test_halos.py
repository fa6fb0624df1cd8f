"""Halo finding and halo expectations (cosmo_spmhd.analysis.halos) against exact answers:
FoF groups of a load built with known groups, an NFW halo's R_Delta and concentration,
Sheth-Tormen's normalisation, the NFW transform against direct quadrature."""
from __future__ import annotations

import math

import numpy as np
from scipy import integrate

from cosmo_spmhd.analysis import halos


def _cube(n, spacing, centre):
    g = (np.arange(n) - 0.5 * (n - 1)) * spacing
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()]) + centre


def test_fof_recovers_built_groups_across_the_periodic_boundary():
    box, b = 10.0, 0.1
    # Clumps on lattices of spacing b / 2 (every member linked), one straddling the corner
    # of the box; background particles 1.0 apart (never linked) away from the clumps.
    clumps = [_cube(6, 0.05, [3.0, 3.0, 3.0]), _cube(5, 0.05, [0.0, 0.0, 0.0]),
              _cube(3, 0.05, [7.0, 2.0, 5.0])]
    bg = _cube(10, 1.0, [5.0, 5.0, 5.0])  # at 0.5, 1.5, ...: >= 0.37 from every clump member
    pos = np.mod(np.concatenate(clumps + [bg]), box)
    labels, sizes = halos.fof_groups(pos, box, b)
    assert sorted(sizes[sizes > 1].tolist()) == [27, 125, 216]
    assert np.sum(sizes == 1) == len(bg)
    # The corner clump is one group although its members sit at both ends of every axis.
    corner = labels[216:216 + 125]
    assert np.all(corner == corner[0])


def _nfw_halo(n, c, R, rng):
    """n particles drawn from an NFW profile of concentration c truncated at R (centre 0)."""
    y = np.linspace(0.0, c, 20001)
    cdf = halos.nfw_enclosed(y) / halos.nfw_enclosed(c)
    r = np.interp(rng.random(n), cdf, y) * (R / c)
    v = rng.normal(size=(n, 3))
    return r[:, None] * v / np.linalg.norm(v, axis=1)[:, None]


def test_spherical_overdensity_radius_and_concentration_of_an_nfw_halo():
    rng = np.random.default_rng(3)
    box, n, c, M = 20.0, 40000, 6.0, 1.0
    rho_ref = 1.0
    R = (3.0 * M / (4.0 * math.pi * 200.0 * rho_ref)) ** (1.0 / 3.0)
    pos = np.mod(_nfw_halo(n, c, R, rng) + [1.0, 19.5, 10.0], box)  # across a face
    labels, sizes = halos.fof_groups(pos, box, 0.2 * R)
    (h,) = [h for h in halos.spherical_overdensity_haloes(pos, M / n, box, labels, sizes,
                                                          rho_ref, 200.0, n_min=1000)]
    assert abs(h.radius / R - 1.0) < 0.01
    assert abs(h.mass / M - 1.0) < 0.01
    assert np.allclose(np.mod(h.centre - [1.0, 19.5, 10.0] + 10.0, box) - 10.0, 0.0, atol=0.02 * R)
    c_meas = halos.concentration_from_half_mass(h.half_mass_radius / h.radius)
    assert abs(c_meas / c - 1.0) < 0.05


def test_half_mass_concentration_round_trip():
    for c in (1.0, 4.0, 10.0, 30.0):
        lo, hi = 0.0, 1.0
        for _ in range(100):  # the half-mass radius of concentration c, by bisection
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if halos.nfw_enclosed(c * mid) < 0.5 * halos.nfw_enclosed(c) else (lo, mid)
        assert abs(halos.concentration_from_half_mass(0.5 * (lo + hi)) / c - 1.0) < 1e-9


def test_sheth_tormen_multiplicity_holds_all_the_mass():
    lnnu = np.linspace(math.log(1e-14), math.log(10.0), 40001)  # f ~ nu^0.4 at small nu
    total = integrate.simpson(halos.sheth_tormen_multiplicity(np.exp(lnnu)), x=lnnu)
    assert abs(total - 1.0) < 1e-3


def test_nfw_fourier_against_direct_quadrature():
    c, R = 5.0, 2.0
    rs = R / c

    def rho(r):
        return 1.0 / ((r / rs) * (1.0 + r / rs) ** 2)
    mass = integrate.quad(lambda r: 4 * math.pi * r * r * rho(r), 0.0, R)[0]
    for k in (1e-4, 0.3, 1.0, 3.0, 10.0):
        direct = integrate.quad(lambda r: 4 * math.pi * r * r * rho(r) * np.sinc(k * r / math.pi),
                                0.0, R, limit=400)[0] / mass
        assert abs(float(halos.nfw_fourier(k, R, c)) - direct) < 1e-6
    assert float(halos.nfw_fourier(0.0, R, c)) == 1.0
