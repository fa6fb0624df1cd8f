"""Pair lists against an O(N^2) search: periodic wrap, strongly mixed h, small grids."""
import numpy as np
import pytest

from cosmo_spmhd.neighbours import brute_force_pairs, build_pair_list


def _lists(pl):
    return [set(pl.nbr[pl.offsets[i]:pl.offsets[i + 1]].tolist()) for i in range(len(pl.offsets) - 1)]


@pytest.mark.parametrize("seed", [0, 1])
def test_pairs_match_brute_force_with_mixed_h(seed):
    rng = np.random.default_rng(seed)
    box = np.array([2.0, 3.0, 2.5])
    n = 700
    pos = rng.uniform(0, 1, (n, 3)) * box
    # Smoothing lengths over a factor 8, the largest near the box corners (wrap).
    H = 0.08 + 0.5 * rng.uniform(0, 1, n) ** 3
    pl = build_pair_list(pos, H, box, skin=0.1)
    ref = brute_force_pairs(pos, pl.Hb, box)
    assert _lists(pl) == ref
    assert pl.n_pairs == sum(len(s) for s in ref)


def test_particles_on_the_periodic_faces_see_each_other():
    box = np.array([1.0, 1.0, 1.0])
    pos = np.array([[0.001, 0.5, 0.5], [0.999, 0.5, 0.5], [0.5, 0.0, 0.999], [0.5, 0.999, 0.001]])
    pl = build_pair_list(pos, np.full(4, 0.05), box, skin=0.0)
    lists = _lists(pl)
    assert lists[0] == {1} and lists[1] == {0}
    assert lists[2] == {3} and lists[3] == {2}


def test_fewer_than_three_cells_per_side_counts_each_pair_once():
    rng = np.random.default_rng(3)
    box = np.array([1.0, 1.0, 1.0])
    pos = rng.uniform(0, 1, (60, 3))
    pl = build_pair_list(pos, np.full(60, 0.4), box, skin=0.1)
    assert _lists(pl) == brute_force_pairs(pos, pl.Hb, box)


def test_list_validity_rule():
    rng = np.random.default_rng(4)
    box = np.ones(3)
    pos = rng.uniform(0, 1, (200, 3))
    H = np.full(200, 0.1)
    pl = build_pair_list(pos, H, box, skin=0.2)
    assert pl.valid(H, 0.0)
    assert pl.valid(H, 0.0099)
    assert not pl.valid(H, 0.0101)
    assert not pl.valid(H * 1.21, 0.0)


def test_support_above_half_box_is_refused():
    with pytest.raises(ValueError, match="half the box"):
        build_pair_list(np.zeros((2, 3)), np.full(2, 0.6), np.ones(3), skin=0.0)


def test_one_pass_build_with_a_capacity_hint_gives_the_same_list():
    rng = np.random.default_rng(9)
    box = np.array([2.0, 2.0, 2.0])
    pos = rng.uniform(0, 2, (900, 3))
    H = 0.15 + 0.2 * rng.uniform(0, 1, 900) ** 2
    ref = build_pair_list(pos, H, box, skin=0.2)
    for hint in (ref.counts(), ref.counts() // 3):  # enough room, and an overflow
        pl = build_pair_list(pos, H, box, skin=0.2, capacity_hint=hint)
        assert np.array_equal(pl.offsets, ref.offsets)
        assert _lists(pl) == _lists(ref)


@pytest.mark.parametrize("flow", ["roberts", "abc"])
def test_flow_gradient_bound_holds_everywhere(flow):
    from cosmo_spmhd.forcing import PrescribedFlow

    f = PrescribedFlow.roberts() if flow == "roberts" else PrescribedFlow.abc(*(3 * [3 ** -0.5]))
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 2 * np.pi, (400, 3))
    eps = 1e-6
    worst = 0.0
    for p in x:
        J = np.empty((3, 3))
        for d in range(3):
            e = np.zeros(3)
            e[d] = eps
            J[:, d] = (f.velocities((p + e)[None]) - f.velocities((p - e)[None]))[0] / (2 * eps)
        worst = max(worst, np.linalg.norm(J, 2))
    assert worst <= f.gradient_bound() * (1 + 1e-6)
    # Not loose by more than the Frobenius-to-operator-norm factor.
    assert worst >= f.gradient_bound() / np.sqrt(3)


def test_strain_bound_covers_pairs_drifted_along_the_flow():
    """The relative displacement of every pair after many midpoint drifts stays below the
    bound the list accumulates, and a list kept by that bound holds every pair that
    interacts (against a brute-force search on the drifted positions)."""
    from cosmo_spmhd.forcing import PrescribedFlow, drift_midpoint

    f = PrescribedFlow.roberts()
    box = np.full(3, 2 * np.pi)
    rng = np.random.default_rng(6)
    pos = rng.uniform(0, 1, (1500, 3)) * box
    H = np.full(len(pos), 0.9)
    pl = build_pair_list(pos, H, box, skin=0.15)
    pos0 = pos.copy()
    dt = 0.02
    steps = 0
    while True:
        trial = pos.copy()
        drift_midpoint(f.fid, f.coeffs, trial, dt, box)
        saved = (pl.strain, pl._growth)
        pl.note_flow_drift(dt, f.gradient_bound())
        if not pl.valid(H, pl.max_displacement(trial, box)):
            pl.strain, pl._growth = saved
            break
        pos = trial
        steps += 1
    # The list outlived what the displacement rule alone allows.
    dmax = pl.max_displacement(pos, box)
    assert steps >= 2 and np.any(H + pl.moved + dmax > pl.Hb)
    d = pos - pos0  # no wrap in the displacement: unwrap it
    d -= box * np.round(d / box)
    i, j = np.triu_indices(len(pos), 1)
    r0 = pos0[i] - pos0[j]
    r0 = np.linalg.norm(r0 - box * np.round(r0 / box), axis=1)
    near = r0 < 3.0
    rel = np.linalg.norm(d[i[near]] - d[j[near]], axis=1)
    assert np.all(rel <= pl.strain * r0[near] * (1 + 1e-9))
    assert all(a >= b for a, b in zip(_lists(pl), brute_force_pairs(pos, H, box)))


def test_list_kept_by_each_particles_own_displacement_holds_every_pair():
    """The validity rule H_i + d_i + dmax <= Hb_i: a few fast particles among slow ones,
    supports spread by a factor 4, moved until the rule fails. While it holds the list has
    every pair a brute-force search finds, long after the fastest particle alone has used
    up the skin of the smallest supports (the rule H + 2 dmax <= Hb)."""
    rng = np.random.default_rng(11)
    box = np.array([2.0, 2.0, 2.0])
    n = 800
    pos = rng.uniform(0, 1, (n, 3)) * box
    H = 0.12 + 0.36 * rng.uniform(0, 1, n) ** 2
    skin = 0.2
    pl = build_pair_list(pos, H, box, skin=skin)
    step = rng.normal(size=(n, 3)) * 2e-5
    fast = np.argsort(H)[-10:]  # the fast ones among the widest supports (a halo's are not)
    step[fast] *= 30.0
    steps = checked_past_old_rule = 0
    while True:
        moved = np.mod(pos + (steps + 1) * step, box)
        dmax = pl.max_displacement(moved, box)
        if not pl.valid(H, dmax):
            break
        steps += 1
        if np.any(H + 2.0 * dmax > pl.Hb):
            checked_past_old_rule += 1
            assert all(a >= b for a, b in zip(_lists(pl), brute_force_pairs(moved, H, box)))
    assert checked_past_old_rule >= 3


def test_list_is_invalid_once_two_displacements_close_a_gap():
    """The dmax term of the rule: a wide slow particle and a narrow one each move within
    their own skin, toward each other, and together close the gap of the wider support.
    The pair is then missing from the list, and the rule says so."""
    box = np.full(3, 10.0)
    pos = np.array([[3.0, 5.0, 5.0], [4.21, 5.0, 5.0]])
    H = np.array([1.0, 0.5])  # Hb 1.2 and 0.6 at skin 0.2: the pair is outside both
    pl = build_pair_list(pos, H, box, skin=0.2)
    assert pl.n_pairs == 0
    moved = pos + np.array([[0.19, 0.0, 0.0], [-0.09, 0.0, 0.0]])  # each below its skin
    assert brute_force_pairs(moved, H, box)[0] == {1}
    assert not pl.valid(H, pl.max_displacement(moved, box))


def test_support_rows_are_the_supported_pairs_in_list_order():
    """After the particles move within the skin, the rows cut to r < max(H_a, H_b) hold
    exactly the brute-force pairs at the new positions, each row in the list's order."""
    rng = np.random.default_rng(5)
    box = np.array([2.0, 2.0, 1.5])
    n = 500
    pos = rng.uniform(0, 1, (n, 3)) * box
    H = 0.15 + 0.2 * rng.uniform(0, 1, n) ** 2
    pl = build_pair_list(pos, H, box, skin=0.3)
    moved = np.mod(pos + rng.normal(scale=0.003, size=pos.shape), box)
    H_now = H * (1.0 + 0.05 * rng.uniform(-1, 1, n))
    assert pl.valid(H_now, pl.max_displacement(moved, box))
    rows = pl.in_support(moved, H_now, box)
    ref = brute_force_pairs(moved, H_now, box)
    for a in range(n):
        full = pl.nbr[pl.offsets[a]:pl.offsets[a + 1]].tolist()
        kept = rows.nbr[rows.offsets[a]:rows.offsets[a + 1]].tolist()
        assert set(kept) == ref[a]
        assert kept == [b for b in full if b in ref[a]]
    assert rows.n_pairs < pl.n_pairs
