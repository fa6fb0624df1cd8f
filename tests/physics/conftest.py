"""Shared helpers for the physics tests: run the induction pass on a prepared load."""
import numpy as np
import pytest

from cosmo_spmhd.mhd.direct_induction import rates_on_load as induction_rates  # noqa: F401


def rel_rms(a, b):
    return float(np.sqrt(((a - b) ** 2).sum(axis=-1).mean() / (b ** 2).sum(axis=-1).mean()))


@pytest.fixture
def rates():
    return induction_rates
