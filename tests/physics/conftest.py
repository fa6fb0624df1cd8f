"""Shared helpers for the physics tests: run the induction pass on a prepared load."""
import numpy as np
import pytest

from cosmo_spmhd.mhd.direct_induction import rates_on_load as induction_rates  # noqa: F401


def rel_rms(a, b):
    return float(np.sqrt(((a - b) ** 2).sum(axis=-1).mean() / (b ** 2).sum(axis=-1).mean()))


@pytest.fixture
def rates():
    return induction_rates


def disordered_load(n_side: int, seed: int):
    """A lattice in the 2 pi box displaced by up to half a spacing (uniform, per axis): the
    kind of strongly disordered load on which an operator's stability bound is tested."""
    from cosmo_spmhd.particle_load import prepare_load

    rng = np.random.default_rng(seed)
    L = 2 * np.pi
    g = (np.arange(n_side) + 0.5) * L / n_side
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos = (pos + rng.uniform(-0.25, 0.25, pos.shape) * L / n_side) % L
    return prepare_load(pos, L, kernel="cubic_spline", eta=1.2348)
