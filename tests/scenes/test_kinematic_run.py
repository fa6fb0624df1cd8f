"""End-to-end kinematic runs through the engine: exact decay of a Beltrami field without
flow (eta k^2), restart continuity, snapshot contents through swiftsimio, bad input, the consistent
operators (Taylor-corrected Ohmic term, cubic-fit stretching) through the engine."""
import math
from pathlib import Path

import numpy as np
import pytest

from cosmo_spmhd.analysis.growth import growth_from_output
from cosmo_spmhd.config import SceneError, load_scene, load_scene_text
from cosmo_spmhd.engine import Simulation, SimulationError
from cosmo_spmhd.io.snapshot import read_snapshot
from cosmo_spmhd.io.statistics import read_statistics

BASE = """
[Scheme]
hydro = "none"
mhd = "direct_induction"
velocity = "prescribed"
[MHD]
resistive_eta = {eta}
[PrescribedVelocity]
flow = "roberts"
v0 = {v0}
w0 = {w0}
[TimeIntegration]
time_end = {t_end}
[Snapshots]
delta_time = {snap_dt}
[Statistics]
delta_time = 0.05
[InitialConditions]
particle_load = "lattice"
n_side = {n}
magnetic_field = "beltrami"
"""


def scene(eta=0.1, v0=1.0, w0=math.sqrt(2.0), t_end=1.0, snap_dt=0.5, n=12, overrides=()):
    return load_scene_text(BASE.format(eta=eta, v0=v0, w0=w0, t_end=t_end, snap_dt=snap_dt, n=n),
                           name="test-scene", overrides=overrides)


def test_beltrami_field_without_flow_decays_at_eta_k2(tmp_path):
    """No flow: dB/dt = eta Laplacian B = -eta k^2 B for the k = 1 Beltrami field (eq. 39).

    At fixed neighbour number the SPH Laplacian's relative error is c0 + c2 / n^2: an
    O((k h)^2) truncation term plus a resolution-independent lattice-sum term (the
    kernel's discrete second moment at 48 neighbours; measured ~1 %). The test checks
    the n^-2 law through three resolutions and bounds c0.
    The flow amplitudes are tiny but nonzero so that the equipartition normalisation exists.
    """
    eta = 0.5
    ns = (12, 18, 24)
    err = []
    for n in ns:
        out = tmp_path / str(n)
        Simulation(scene(eta=eta, v0=1e-9, w0=1e-9, t_end=1.0, n=n), out, log=lambda *a: None).run()
        g = growth_from_output(out, (0.2, 1.0))
        assert g.delta_gamma < 1e-3  # a clean exponential
        assert g.gamma < 0
        err.append(abs(g.gamma + eta) / eta)
    inv2 = [1.0 / n ** 2 for n in ns]
    ratio = (err[0] - err[1]) / (err[1] - err[2])
    assert ratio == pytest.approx((inv2[0] - inv2[1]) / (inv2[1] - inv2[2]), rel=0.15)
    c2 = (err[0] - err[1]) / (inv2[0] - inv2[1])
    c0 = err[2] - c2 * inv2[2]
    assert 0 <= c0 < 0.015


def test_restart_continues_the_run(tmp_path):
    full = tmp_path / "full"
    part = tmp_path / "part"
    Simulation(scene(t_end=1.0, snap_dt=0.5), full, log=lambda *a: None).run()
    Simulation(scene(t_end=0.5, snap_dt=0.5), part, log=lambda *a: None).run()
    snap = sorted(part.glob("snapshot_*.hdf5"))[-1]
    sim = Simulation(scene(t_end=1.0, snap_dt=0.5), part, restart=str(snap), log=lambda *a: None)
    sim.run()
    a = read_statistics(full / "statistics.txt")
    b = read_statistics(part / "statistics.txt")
    assert np.array_equal(a["t"], b["t"])
    # The restart rebuilds its neighbour list, so sums run in another order: round-off only.
    assert np.allclose(a["B_rms"], b["B_rms"], rtol=1e-10, atol=0)
    fa = read_snapshot(sorted(full.glob("snapshot_*.hdf5"))[-1])
    fb = read_snapshot(sorted(part.glob("snapshot_*.hdf5"))[-1])
    ia, ib = np.argsort(fa.fields["ids"]), np.argsort(fb.fields["ids"])
    assert np.allclose(fa.fields["B_over_rho"][ia], fb.fields["B_over_rho"][ib], rtol=1e-9, atol=1e-20)


def test_restart_sets_aside_a_per_rank_file_of_other_columns(tmp_path):
    """statistics_ranks.txt written by an earlier version (other wall columns) does not stop
    a restart: it is kept as .before_restart and a new file begins; statistics.txt, whose
    columns are the same, is appended to."""
    from cosmo_spmhd.io.statistics import StatisticsFile

    out = tmp_path / "run"
    Simulation(scene(t_end=0.5, snap_dt=0.5, n=8), out, log=lambda *a: None).run()
    ranks = out / "statistics_ranks.txt"
    old = read_statistics(ranks)
    f = StatisticsFile(ranks, [("t", "U_t", "time"), ("step", "", "step"), ("wall_density", "s", "")])
    f.write({"t": 0.0, "step": 0, "wall_density": 0.0})
    f.close()
    snap = sorted(out.glob("snapshot_*.hdf5"))[-1]
    Simulation(scene(t_end=1.0, snap_dt=0.5, n=8), out, restart=str(snap), log=lambda *a: None).run()
    assert read_statistics(out / "statistics_ranks.txt.before_restart").keys() == \
        ["t", "step", "wall_density"]
    new = read_statistics(ranks)
    assert new.keys() == old.keys() and 0.5 < new["t"][0] < new["t"][-1] == pytest.approx(1.0)
    assert read_statistics(out / "statistics.txt")["t"][0] == 0.0


def test_super_stepped_diffusion_decays_like_the_explicit_run_in_an_eighth_of_the_steps(
        tmp_path):
    """eta = 10 without flow (12^3, k = 1 Beltrami field): the explicit step is held at the
    Ohmic limit, while RKL2 stages (MHD:diffusion_integrator = 'rkl2') let the cleaning CFL
    set it. The decay rates agree to the splitting error (measured: -9.7500 and -9.7383 with
    96 and 12 steps, 108 operator products), both within the 12^3 Laplacian error of eta."""
    gamma, st = {}, {}
    for integ in ("explicit", "rkl2"):
        out = tmp_path / integ
        st[integ] = Simulation(scene(eta=10.0, v0=1e-9, w0=1e-9, t_end=0.3, snap_dt=10.0,
                                     overrides=[f"MHD:diffusion_integrator={integ}"]),
                               out, log=lambda *a: None).run()
        g = growth_from_output(out, (0.05, 0.3))
        assert g.delta_gamma < 1e-6
        gamma[integ] = g.gamma
    assert st["explicit"].criterion == "resistive" and st["rkl2"].criterion == "cfl"
    assert st["rkl2"].step * 6 <= st["explicit"].step
    assert st["explicit"].diffusion_stages == 0 and st["rkl2"].diffusion_stages > 2 * st["rkl2"].step
    assert gamma["rkl2"] == pytest.approx(gamma["explicit"], rel=3e-3)
    assert gamma["rkl2"] == pytest.approx(-10.0, rel=0.04)


def test_substepped_cleaning_follows_the_explicit_run_in_a_third_of_the_steps(tmp_path):
    """Roberts flow, 12^3 lattice, eta = 0.1, t in [0, 2]: with the Dedner terms in Verlet
    substeps (MHD:cleaning_integrator = 'substeps') the flow sets the CFL step instead of
    the cleaning speed. Measured: 117 and 40 steps; B_rms at t = 2 1.41462e-4 and
    1.41538e-4, rms div B h / B 0.05808 and 0.05832."""
    st, stats = {}, {}
    for integ in ("explicit", "substeps"):
        out = tmp_path / integ
        st[integ] = Simulation(scene(eta=0.1, t_end=2.0, snap_dt=10.0,
                                     overrides=[f"MHD:cleaning_integrator={integ}"]),
                               out, log=lambda *a: None).run()
        stats[integ] = read_statistics(out / "statistics.txt")
    assert st["substeps"].step * 2.5 <= st["explicit"].step
    # Two applications of the subsystem per step, each at least one substep (the prediction
    # of the end state extrapolates the first, engine.step).
    assert st["substeps"].cleaning_substeps >= 2 * st["substeps"].step
    a, b = stats["explicit"], stats["substeps"]
    assert b["B_rms"][-1] == pytest.approx(a["B_rms"][-1], rel=2e-3)
    assert b["divB_rel_rms"][-1] == pytest.approx(a["divB_rel_rms"][-1], rel=0.02)
    assert b["R0_mean"][-1] == pytest.approx(a["R0_mean"][-1], rel=0.02)


def test_statistics_without_exact_times_leave_the_step_to_the_physics(tmp_path):
    """Statistics every 0.03 against a flow-limited step of ~0.05 (substepped cleaning):
    landing every line on its time shortens every step to 0.03; with
    Statistics:exact_times = false the lines fall at the first step past their time, the
    step stays the physics', and B_rms at the (exact) end time agrees to the time error.
    Measured (12^3): 67 and 28 steps; B_rms(t = 2) 1.415646e-4 and 1.416205e-4."""
    st, stats = {}, {}
    for exact in ("true", "false"):
        out = tmp_path / exact
        st[exact] = Simulation(scene(eta=0.1, t_end=2.0, snap_dt=10.0, overrides=[
            "MHD:cleaning_integrator=substeps", "Statistics:delta_time=0.03",
            f"Statistics:exact_times={exact}"]), out, log=lambda *a: None).run()
        stats[exact] = read_statistics(out / "statistics.txt")
    a, b = stats["true"], stats["false"]
    assert np.allclose(np.diff(a["t"])[:-1], 0.03)
    gaps = np.diff(b["t"])
    assert gaps.min() >= 0.03 - 1e-9 and st["false"].step * 2 <= st["true"].step
    assert b["t"][-1] == pytest.approx(2.0)
    assert b["B_rms"][-1] == pytest.approx(a["B_rms"][-1], rel=2e-3)


def test_restart_continues_a_super_stepped_run(tmp_path):
    over = ["MHD:diffusion_integrator=rkl2", "MHD:cleaning_integrator=substeps"]
    full, part = tmp_path / "full", tmp_path / "part"
    Simulation(scene(eta=3.0, t_end=0.6, snap_dt=0.3, overrides=over), full,
               log=lambda *a: None).run()
    Simulation(scene(eta=3.0, t_end=0.3, snap_dt=0.3, overrides=over), part,
               log=lambda *a: None).run()
    snap = sorted(part.glob("snapshot_*.hdf5"))[-1]
    Simulation(scene(eta=3.0, t_end=0.6, snap_dt=0.3, overrides=over), part,
               restart=str(snap), log=lambda *a: None).run()
    a = read_statistics(full / "statistics.txt")
    b = read_statistics(part / "statistics.txt")
    assert np.array_equal(a["t"], b["t"])
    assert np.allclose(a["B_rms"], b["B_rms"], rtol=1e-10, atol=0)
    assert a["diffusion_stages"][-1] == b["diffusion_stages"][-1] > 0
    assert a["cleaning_substeps"][-1] == b["cleaning_substeps"][-1] > 0


def test_snapshot_loads_in_swiftsimio_with_the_code_s_B(tmp_path):
    swiftsimio = pytest.importorskip("swiftsimio")
    sim = Simulation(scene(t_end=0.1, snap_dt=0.1), tmp_path, log=lambda *a: None)
    sim.run()
    path = sorted(tmp_path.glob("snapshot_*.hdf5"))[-1]
    data = swiftsimio.load(str(path))
    B_disk = data.gas.magnetic_flux_densities.to_value("T")
    ids = data.gas.particle_ids.to_value()
    order = np.argsort(sim.store.ids)
    ref = sim.store.B[order][np.searchsorted(sim.store.ids[order], ids)]
    # Units are internal cgs-based (1 g, 1 cm, 1 s, 1 A): tesla = kg s^-2 A^-1 = 1e3 g s^-2 A^-1.
    assert np.allclose(B_disk, ref * 1e-3, rtol=2e-7, atol=0)
    assert float(data.metadata.time.to_value("s")) == pytest.approx(sim.state.time)


def test_bad_override_is_refused_before_any_work():
    with pytest.raises(SceneError) as err:
        scene(overrides=["MHD:resistive_eta=-1"])
    msg = str(err.value)
    assert "MHD" in msg and "resistive_eta" in msg and "-1" in msg


def test_runaway_step_stops_with_a_diagnostic(tmp_path):
    with pytest.raises(SimulationError, match=r"particle id \d+"):
        Simulation(scene(t_end=1.0, overrides=["TimeIntegration:dt_min=0.05"]), tmp_path,
                   log=lambda *a: None).run()


def test_unstable_integration_stops_on_the_magnetic_energy_runaway(tmp_path, monkeypatch):
    """With the diffusion stability limit lifted (z = dt lambda ~ 7 on this lattice) the
    Ohmic term's shortest mode grows tenfold per step from round-off while every value
    stays finite; the run must stop, naming the step and a particle."""
    from cosmo_spmhd.mhd import scheme as mhd_scheme

    monkeypatch.setattr(mhd_scheme, "DIFFUSION_STABILITY", 100.0)
    with pytest.raises(SimulationError, match=r"magnetic energy grew by a factor .* at step "
                                              r"\d+.*particle id \d+"):
        Simulation(scene(eta=10.0, t_end=5.0, snap_dt=10.0, overrides=["MHD:diffusion_CFL=1"]),
                   tmp_path, log=lambda *a: None).run()


def _random_field_scene(sigma_h, t_end=1.0, integrator="explicit"):
    return load_scene_text(BASE.format(eta=0.02, v0=1e-9, w0=1e-9, t_end=t_end, snap_dt=t_end,
                                       n=12),
                           name="monopole", overrides=[
                               "InitialConditions:magnetic_field=random_field",
                               f"MHD:hyperbolic_dedner={sigma_h}",
                               f"MHD:parabolic_dedner={1.0 if sigma_h else 0.0}",
                               "EoS:isothermal_internal_energy=100",
                               f"MHD:cleaning_integrator={integrator}"])


@pytest.mark.parametrize("integrator", ["explicit", "substeps"])
def test_dedner_cleaning_removes_an_injected_monopole(tmp_path, integrator):
    """Random B vectors carry a large div B (paper sec. 3.5, Fig. 8): with cleaning the
    divergence measure falls much faster than with the (small) resistivity alone, whether
    the cleaning sits in the step or in its own substeps (there with no flow to set the
    step, TimeIntegration:dt_max and the output times do)."""
    rel = {}
    for sigma in (0.0, 1.0):
        out = tmp_path / f"s{sigma}"
        Simulation(_random_field_scene(sigma, integrator=integrator), out,
                   log=lambda *a: None).run()
        s = read_statistics(out / "statistics.txt")
        rel[sigma] = s["divB_rel_rms"][-1] / s["divB_rel_rms"][0]
    assert rel[1.0] < 0.3 * rel[0.0]
    assert rel[1.0] < 0.2


@pytest.mark.parametrize("eta", [0.0, 10.0])
def test_extreme_resistivities_stay_stable(tmp_path, eta):
    """eta = 0 (ideal) and eta = 10 (stiff, diffusion-limited step): the run stays finite,
    and at eta = 10 the k = 1 field decays at ~eta k^2."""
    sim = Simulation(scene(eta=eta, t_end=0.3 if eta else 2.0, snap_dt=10.0), tmp_path,
                     log=lambda *a: None)
    st = sim.run()
    s = read_statistics(tmp_path / "statistics.txt")
    assert np.all(np.isfinite(s["B_rms"]))
    if eta:
        assert st.criterion == "resistive"
        g = growth_from_output(tmp_path, (0.05, 0.3))
        # The flow's induction is negligible against eta k^2 = 10 at this resistivity.
        assert g.gamma == pytest.approx(-eta, rel=0.06)
    else:
        # Ideal induction grows the field, but no faster than the largest velocity-gradient
        # norm allows (|grad v|_F <= sqrt(6) for Roberts flow I). Without resistivity the
        # field winds down to the 12^3 resolution scale (the paper's overwinding), so the
        # divergence measure grows (0.46 at t = 2, measured) but stays below a monopole.
        assert s["B_rms"][-1] > s["B_rms"][0]
        assert s["B_rms"][-1] < s["B_rms"][0] * np.exp(np.sqrt(6.0) * 2.0)
        assert np.all(s["divB_rel_rms"] < 1.0) and np.all(s["R0c_gt1"] < 0.05)


def _beltrami_decay_rates(tmp_path, eta: float, configs: dict) -> dict:
    """Decay rate over [0.2, 1] of the k = 1 Beltrami field without flow on a perturbed 12^3
    lattice, per named list of overrides."""
    rates = {}
    for name, over in configs.items():
        out = tmp_path / name
        s = scene(eta=eta, v0=1e-9, w0=1e-9, t_end=1.0, n=12,
                  overrides=["InitialConditions:particle_load=perturbed_lattice", *over])
        Simulation(s, out, log=lambda *a: None).run()
        g = growth_from_output(out, (0.2, 1.0))
        assert g.delta_gamma < 1e-3
        rates[name] = g.gamma
    return rates


def test_taylor_corrected_ohmic_term_through_both_integrators(tmp_path):
    """MHD:ohmic_operator = 'taylor_corrected' in a run: the k = 1 Beltrami field without
    flow on a perturbed lattice decays at the same rate whether the term is kicked
    explicitly or integrated by RKL2 stages from the exported pair coefficients, and at
    least as close to eta k^2 as under the Brookshaw form."""
    eta = 0.5
    rates = _beltrami_decay_rates(tmp_path, eta, {
        "taylor": ["MHD:ohmic_operator=taylor_corrected"],
        "taylor_rkl2": ["MHD:ohmic_operator=taylor_corrected", "MHD:diffusion_integrator=rkl2"],
        "brookshaw": []})
    assert rates["taylor_rkl2"] == pytest.approx(rates["taylor"], abs=2e-3 * eta)
    assert abs(rates["taylor"] + eta) <= abs(rates["brookshaw"] + eta) + 1e-3 * eta


def test_fourth_order_ohmic_term_through_both_integrators(tmp_path):
    """MHD:ohmic_operator = 'taylor_fourth_order' in a run: the k = 1 Beltrami field without
    flow on a perturbed 12^3 lattice decays at the same rate kicked explicitly and by RKL2
    stages (two operator products per stage), closer to eta k^2 than under the
    Taylor-corrected form."""
    eta = 0.5
    rates = _beltrami_decay_rates(tmp_path, eta, {
        "taylor": ["MHD:ohmic_operator=taylor_corrected"],
        "fourth": ["MHD:ohmic_operator=taylor_fourth_order"],
        "fourth_rkl2": ["MHD:ohmic_operator=taylor_fourth_order", "MHD:diffusion_integrator=rkl2"]})
    assert rates["fourth_rkl2"] == pytest.approx(rates["fourth"], abs=2e-3 * eta)
    assert abs(rates["fourth"] + eta) < abs(rates["taylor"] + eta)



def test_cubic_fit_stretching_in_the_engine_pass(tmp_path):
    """MHD:stretching_gradient = 'cubic_fit' through the engine's induction pass: on a
    perturbed 12^3 lattice under Roberts flow I the stretching term (grad v) . B / rho it
    gives matches the analytic one far closer than the linear-exact term does (relative rms
    error measured 0.0037 against 0.098); an
    evolved-velocity scene refuses the option before any work."""
    errors = {}
    for name, over in {"linear_exact": [], "cubic_fit": ["MHD:stretching_gradient=cubic_fit"]}.items():
        s = scene(eta=0.0, n=12, overrides=["InitialConditions:particle_load=perturbed_lattice",
                                            "Scheme:metrics=true", *over])
        sim = Simulation(s, tmp_path / name, log=lambda *a: None)
        st = sim.store
        n = st.n
        rng = np.random.default_rng(4)
        st.B_over_rho = rng.normal(size=(n, 3))
        st.vel = sim.flow.velocities(st.pos)
        zero = np.zeros(n)
        sim.mhd.derive(st, st.B_over_rho, zero, sim.hydro.sound_speeds(st))
        sim.induction_pass(zero, with_terms=True)
        exact = np.einsum("aij,aj->ai", sim.flow.velocity_gradient(st.pos), st.B) / st.rho[:, None]
        errors[name] = np.sqrt(np.sum((st.ind_stretching[:n] - exact) ** 2) / np.sum(exact ** 2))
    assert errors["cubic_fit"] < 0.2 * errors["linear_exact"], errors
    with pytest.raises(SceneError, match="stretching_gradient"):
        load_scene(Path(__file__).resolve().parents[2] / "runs" / "mhd_tests" / "brio_wu.toml",
                   overrides=["MHD:stretching_gradient=cubic_fit"])


def test_lagrangian_density_is_the_continuity_equation_s_solution(tmp_path):
    """PrescribedVelocity:density = 'lagrangian'. Roberts flow is solenoidal, so continuity
    gives rho_a(t) = rho_a(0) along each trajectory: after 2 time units (12^3 lattice) every
    particle's rho and h are the first pass's, bitwise, the grad-h factor is 1, and the field
    is B = rho (B/rho) with that rho. The summation density of the same advected lattice
    meanwhile scatters by 39 % (mean up 31 %), which is what the option keeps out of the
    field. A restart from the mid-run snapshot reads rho and h back (state, in double
    precision) and ends as the continued run does."""
    base = dict(t_end=2.0, snap_dt=1.0, n=12)
    lagr = ["PrescribedVelocity:density=lagrangian"]
    runs = {}
    for name, over in (("summation", []), ("lagrangian", lagr)):
        Simulation(scene(overrides=over, **base), tmp_path / name, log=lambda *a: None).run()
        runs[name] = [read_snapshot(p) for p in sorted((tmp_path / name).glob("snapshot_*.hdf5"))]

    def by_id(snap, field):
        return snap.fields[field][np.argsort(snap.fields["ids"])]

    first, last = runs["lagrangian"][0], runs["lagrangian"][-1]
    assert last.header["Time"] == pytest.approx(2.0)
    for f in ("rho", "h"):
        assert np.array_equal(by_id(first, f), by_id(last, f))
    assert np.all(last.fields["omega"] == 1.0)
    # B is the last pass's, from the predicted B/rho: equal to the step's prediction error.
    B_expected = last.fields["rho"][:, None] * last.fields["B_over_rho"]
    miss = np.linalg.norm(last.fields["B"] - B_expected, axis=1)
    assert np.max(miss / np.linalg.norm(B_expected, axis=1)) < 1e-3
    s0, s1 = runs["summation"][0], runs["summation"][-1]
    # The same first pass (the summation run writes rho in single precision).
    assert np.array_equal(by_id(s0, "rho"), by_id(first, "rho").astype(np.float32))
    drift = np.std(s1.fields["rho"]) / np.mean(s1.fields["rho"])
    assert drift > 0.2

    part = tmp_path / "restarted"
    Simulation(scene(overrides=lagr, t_end=1.0, snap_dt=1.0, n=12), part, log=lambda *a: None).run()
    mid = sorted(part.glob("snapshot_*.hdf5"))[-1]
    Simulation(scene(overrides=lagr, **base), part, restart=str(mid), log=lambda *a: None).run()
    end = read_snapshot(sorted(part.glob("snapshot_*.hdf5"))[-1])
    assert np.array_equal(by_id(end, "rho"), by_id(last, "rho"))
    # The restart rebuilds its list, so sums run in another order: round-off only.
    assert np.allclose(by_id(end, "B_over_rho"), by_id(last, "B_over_rho"), rtol=1e-9, atol=1e-20)
