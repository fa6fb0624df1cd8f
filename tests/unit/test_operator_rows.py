"""Compacted operator rows: the pairs with a nonzero coefficient, each row's in its order."""
import numpy as np

from cosmo_spmhd.mhd.operator_rows import compact


def test_compact_keeps_each_row_s_nonzero_pairs_in_order():
    rng = np.random.default_rng(1)
    counts = rng.integers(0, 9, size=50)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    m = int(offsets[-1])
    nbr = rng.integers(0, 50, size=m).astype(np.int64)
    vec = rng.normal(size=(m, 3)) * (rng.random((m, 1)) < 0.4)
    other = rng.normal(size=(m, 3)) * (rng.random((m, 1)) < 0.4)
    sca = rng.normal(size=m) * (rng.random(m) < 0.5)
    keep2 = (vec != 0).any(axis=1) | (other != 0).any(axis=1)
    off2, nbr2, vec2, other2 = compact(offsets, nbr, vec, other)
    off1, nbr1, sca1 = compact(offsets, nbr, sca)
    assert off2[-1] == keep2.sum() and off1[-1] == (sca != 0).sum()
    for a in range(50):
        sl = slice(offsets[a], offsets[a + 1])
        k2, k1 = keep2[sl], sca[sl] != 0
        assert np.array_equal(nbr2[off2[a]:off2[a + 1]], nbr[sl][k2])
        assert np.array_equal(vec2[off2[a]:off2[a + 1]], vec[sl][k2])
        assert np.array_equal(other2[off2[a]:off2[a + 1]], other[sl][k2])
        assert np.array_equal(nbr1[off1[a]:off1[a + 1]], nbr[sl][k1])
        assert np.array_equal(sca1[off1[a]:off1[a + 1]], sca[sl][k1])
