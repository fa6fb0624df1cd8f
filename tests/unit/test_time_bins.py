"""The time line, the hierarchy's rules and the limiter of cosmo_spmhd/time_bins.py against
hand-worked answers (SWIFT's timestep.h and timestep_limiter.h for the rules), and the
TimeBins parameters' errors."""
import numpy as np
import pytest

from cosmo_spmhd.config import SceneError, load_scene_text
from cosmo_spmhd.neighbours import brute_force_pairs, build_pair_list
from cosmo_spmhd.particles import FieldSpec
from cosmo_spmhd.time_bins import (DEPTH, TOP, BinCounters, StaticFactors, TimeLine,
                                   binned_field_specs, bins_for_steps, gather_rows, hierarchy_bins,
                                   max_partner_excess, min_partner_bins, wake_partners,
                                   woken_steps)


def test_bins_are_the_largest_power_of_two_fraction_not_above_the_step():
    top = 0.3
    dt = np.array([np.inf, 1.0, 0.3, 0.15, 0.15 * (1 + 1e-15), np.nextafter(0.15, 0.0),
                   0.3 * 2.0 ** -40, np.nextafter(0.075, 0.0)])
    assert list(bins_for_steps(dt, top) - DEPTH) == [0, 0, 0, -1, -1, -2, -40, -3]
    # Below the tick the bin is negative: the caller refuses it.
    assert bins_for_steps(np.array([0.3 * 2.0 ** -60]), top)[0] == DEPTH - 60
    b = bins_for_steps(np.geomspace(1e-9, 1.0, 500), top)
    step = np.ldexp(top, b - DEPTH)
    assert np.all(step <= np.geomspace(1e-9, 1.0, 500)) and np.all(
        (2.0 * step > np.geomspace(1e-9, 1.0, 500)) | (b == DEPTH))


def test_a_particle_grows_by_one_bin_and_only_where_the_longer_step_starts():
    old = np.array([3, 3, 3, 3, 5])
    wanted = np.array([6, 4, 4, 2, 9])
    # Tick 16 is a multiple of 2^4 but not of 2^6: the first one may only double.
    b, rule = hierarchy_bins(wanted, old, 16)
    assert list(b) == [4, 4, 4, 2, 5] and list(rule) == [True, False, False, False, True]
    # Tick 8 starts no step of 2^4 ticks: the longer bin waits.
    b, rule = hierarchy_bins(wanted, old, 8)
    assert list(b) == [3, 3, 3, 2, 5] and list(rule) == [True, True, True, False, True]


def test_a_woken_particle_restarts_on_the_new_bins_grid():
    # Old step [0, 64) in bin 6, woken at tick 40 to bin 2 (steps of 4): [40, 44).
    begin, end, begin_old = woken_steps(np.array([64]), np.array([6]), np.array([2]), 40)
    assert (begin[0], end[0], begin_old[0]) == (40, 44, 0)
    # Old step [64, 96) in bin 5, woken at tick 78 to bin 3 (steps of 8): the new step
    # started at 72, the last multiple of 8 not after now (SWIFT).
    begin, end, _ = woken_steps(np.array([96]), np.array([5]), np.array([3]), 78)
    assert (begin[0], end[0]) == (72, 80)


def _chain_list(n=12):
    """Particles on a line in a periodic box, each seeing two neighbours either side."""
    pos = np.zeros((n, 3))
    pos[:, 0] = np.arange(n) + 0.5
    box = np.array([float(n), 40.0, 40.0])
    return pos, box, build_pair_list(pos, np.full(n, 2.5), box, skin=0.0)


def test_gather_rows_keeps_each_rows_partners_in_list_order():
    pos, box, pairs = _chain_list()
    rows = np.array([7, 2, 3])
    members, off, nbr = gather_rows(pairs.offsets, pairs.nbr, rows, pos.shape[0])
    assert list(members[:3]) == [7, 2, 3] and len(set(members)) == len(members)
    for a, i in enumerate(rows):
        assert list(members[nbr[off[a]:off[a + 1]]]) == list(pairs.nbr[pairs.offsets[i]:pairs.offsets[i + 1]])
    assert set(members) == set(rows) | {j for i in rows for j in brute_force_pairs(pos, np.full(12, 2.5), box)[i]}
    # Every row: the list itself, renumbered by nothing.
    members, off, nbr = gather_rows(pairs.offsets, pairs.nbr, np.arange(12), 12)
    assert np.array_equal(members, np.arange(12)) and np.array_equal(off, pairs.offsets) \
        and np.array_equal(nbr, pairs.nbr)


def test_the_limiter_wakes_partners_until_no_row_has_a_slow_neighbour():
    # Rows 0 and 1 (bins 2 and 9) and partners 2, 3 (bins 9, 8); 0 sees 1 and 2, 1 sees 3.
    offsets = np.array([0, 2, 3])
    nbr = np.array([1, 2, 3], dtype=np.int32)
    bins = np.array([2, 9, 9, 8])
    assert list(min_partner_bins(offsets, nbr, bins)) == [2, 8]
    wake_partners(offsets, nbr, bins, 2)
    # Row 1 drops to 4, and as a row it then wakes its partner 3 to 6.
    assert list(bins) == [2, 4, 4, 6]
    assert max_partner_excess(offsets, nbr, bins) == 2


def test_time_line_ends_a_top_step_on_the_sum_of_the_global_step():
    tl = TimeLine()
    assert tl.top_done
    tl.start_top(0.1, 0.3)
    tl.ti_current = TOP
    assert tl.time() == 0.1 + 0.3 and tl.top_done
    tl.ti_current = TOP // 4
    assert tl.time() == 0.1 + 0.075
    assert list(tl.steps(np.array([DEPTH, DEPTH - 2]))) == [0.3, 0.075]


def test_static_factors_are_the_global_steps_halves():
    """Points in half ticks: a step of 2^b ticks has the half-kick 0.5 dt_top 2^(b - 52) of
    the global step exactly, and a kicked value (the step's middle) is dt/2 from its end."""
    tl = TimeLine()
    tl.start_top(0.1, 0.3)
    fh, fg = StaticFactors.over(tl, np.array([0, TOP]), np.array([TOP, TOP + TOP // 2]))
    assert list(fh) == [0.5 * 0.3, 0.5 * 0.15] and list(fg) == list(fh)
    back, _ = StaticFactors.over(tl, TOP, 0)
    assert float(back) == -0.15


def test_comoving_factors_are_the_global_steps_integrals():
    """On the ln a time line the halves of a top step are ComovingIntegration.factors bit for
    bit (same scale factors, same table look-ups); a shorter step's halves add up to the
    whole to the tables' accuracy, and a reversed interval changes sign."""
    import math

    from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology
    from cosmo_spmhd.cosmology.bins import ComovingFactors
    from cosmo_spmhd.cosmology.step import ComovingIntegration

    cosmo = Cosmology(FLAMINGO)
    integ = ComovingIntegration(cosmo, 1 / 64, 1.0)
    lna, dlna = math.log(0.05), 0.01
    f = integ.factors(lna, dlna)
    tl = TimeLine()
    tl.start_top(lna, dlna)
    factors = ComovingFactors(cosmo)
    D, K = factors.over(tl, np.array([0, TOP, 0]), np.array([TOP, 2 * TOP, 2 * TOP]))
    assert list(D) == [f.drift_first, f.drift_second, f.drift]
    assert list(K[:2]) == [f.kick_first, f.kick_second]
    assert K[2] == pytest.approx(f.kick_first + f.kick_second, rel=1e-12)
    quarters, _ = factors.over(tl, np.array([0, TOP // 2]), np.array([TOP // 2, TOP]))
    assert quarters.sum() == pytest.approx(f.drift_first, rel=1e-10)
    rev, _ = factors.over(tl, TOP, 0)
    assert float(rev) == -f.drift_first
    tl.ti_current = TOP
    assert factors.scale_factor(tl) == f.a1


def test_time_line_round_trips_through_a_header():
    tl = TimeLine(0.25, 0.01, 12345, BinCounters(updates=7, woken=3, jump_max=2, criterion="cfl"), 2)
    back = TimeLine.from_header(tl.header_fields(), "file", 2)
    assert back == tl
    with pytest.raises(ValueError, match="lacks the time-bin header attributes"):
        TimeLine.from_header({"Step": 1}, "restart file x", 2)


def test_binned_fields_are_all_restart_state():
    specs = binned_field_specs([FieldSpec("vel", "f8", 3, (0, 1, -1, 0, 0), 0.0, "Velocities", "v",
                                          state=True, output_dtype="f4"),
                                FieldSpec("u", "f8", 1, (0, 2, -2, 0, 0), 0.0, "InternalEnergies", "u"),
                                FieldSpec("B_over_rho", "f8", 3, (0, 3, -2, -1, 0), 0.0, "B", "B/rho"),
                                FieldSpec("psi_hat", "f8", 1, (0, 0, 0, 0, 0), 0.0, "P", "psi"),
                                FieldSpec("psi", "f8", 1, (0, 0, 0, 0, 0), 0.0, None, "psi")])
    by = {s.name: s for s in specs}
    assert by["vel"].state and by["vel"].output_dtype is None and by["u"].state
    assert by["psi"].snapshot_name == "DednerScalars" and by["psi"].state
    assert by["vel_pred"].snapshot_name is None and not by["vel_pred"].state
    assert {"time_bin", "ti_end", "ti_force", "dt_wanted", "pos_build", "h_build"} <= set(by)
    with pytest.raises(ValueError, match="'mystery' has no snapshot name"):
        binned_field_specs([FieldSpec("mystery", "f8", 1, (0, 0, 0, 0, 0), 0.0, None, "?")])


_EVOLVED = """
[Scheme]
hydro = "sphenix"
velocity = "evolved"
{scheme}
[TimeIntegration]
time_end = 1.0
[InitialConditions]
particle_load = "file"
file_name = "ics.hdf5"
{extra}
"""


def test_time_bins_parameters_are_checked():
    scene = load_scene_text(_EVOLVED.format(scheme="", extra="[TimeBins]\nscheme = 'bins'\n"))
    assert scene["TimeBins"].scheme == "bins" and scene["TimeBins"].neighbour_max_delta_bin == 2
    with pytest.raises(SceneError, match=r"\[TimeBins\] scheme = 'bin': value not allowed; allowed: "
                                         r"str, one of 'global', 'bins'"):
        load_scene_text(_EVOLVED.format(scheme="", extra="[TimeBins]\nscheme = 'bin'\n"))
    with pytest.raises(SceneError, match=r"neighbour_max_delta_bin = 0: out of range"):
        load_scene_text(_EVOLVED.format(scheme="", extra="[TimeBins]\nneighbour_max_delta_bin = 0\n"))


def test_time_bins_cover_gravity_and_cosmology_and_refuse_the_rest():
    cosmo = _EVOLVED.format(scheme="cosmology = true", extra="[TimeBins]\nscheme = 'bins'\n"
                            "[Cosmology]\nh = 0.7\nOmega_cdm = 0.25\nOmega_b = 0.05\n"
                            "Omega_lambda = 0.7\na_begin = 0.1\na_end = 1.0\n[Snapshots]\n"
                            "delta_time = 1.1\n[Statistics]\ndelta_time = 1.1\n"
                            ).replace("time_end = 1.0\n", "")
    assert load_scene_text(cosmo)["TimeBins"].scheme == "bins"
    gravity_only = ("[Scheme]\nhydro = 'none'\nmhd = 'none'\nvelocity = 'evolved'\ngravity = 'pm'\n"
                    "[Gravity]\nmesh_side_length = 16\nmax_physical_DM_softening = 0.01\n"
                    "[TimeIntegration]\ntime_end = 1.0\n[InitialConditions]\nparticle_load = 'file'\n"
                    "file_name = 'ics.hdf5'\n[TimeBins]\nscheme = 'bins'\n")
    assert load_scene_text(gravity_only)["TimeBins"].scheme == "bins"
    with pytest.raises(SceneError, match=r"\[TimeBins\] scheme = 'bins': 'bins' is implemented for "
                                         r"Scheme:hydro = 'sphenix' and for gravity-only scenes"):
        load_scene_text(_EVOLVED.format(scheme="", extra="[TimeBins]\nscheme = 'bins'\n").replace(
            'hydro = "sphenix"', 'hydro = "none"'))
    with pytest.raises(SceneError, match=r"MHD:resistivity = 'constant' \(here 'ow_adaptive'"):
        load_scene_text(_EVOLVED.format(scheme="", extra="[TimeBins]\nscheme = 'bins'\n[MHD]\n"
                                        "resistivity = 'ow_adaptive'\n"))
    # Prescribed flows keep the global step: the section is not theirs.
    with pytest.raises(SceneError, match=r"section \[TimeBins\] is only allowed when "
                                         r"Scheme:velocity == 'evolved'"):
        load_scene_text("[TimeIntegration]\ntime_end = 1.0\n[TimeBins]\nscheme = 'bins'\n")
