"""Evolved MHD shock tests through the engine at low resolution (runs/mhd_tests/), each
against its known answer:

- Brio-Wu (gamma = 2, B_x = 0.75) against the finite-volume reference
  (cosmo_spmhd/analysis/brio_wu.py) at n = 48: the five waves within 2 smoothing lengths
  of their reference positions, with the scene's start (the B_y reversal a tanh one
  left-state smoothing length wide; measured at most 1.34 h, the right fast rarefaction)
  and with the sharp start (measured at most 0.73 h); the smoothed start halves the
  slow-shock error (measured 0.36 h against 0.73 h); the undisturbed left state (sharp
  start: with the smoothed one the rarefaction's head starts two widths ahead and reaches
  into the plateau window at this resolution); R0 small (measured <= 0.0047 over the
  run), energy drift bounded (measured 9.6e-3: the Borve monopole correction, which is not
  energy-conserving, and the cleaning; runs/mhd_tests/results/brio_wu.md);
- Orszag-Tang at 24^2 to t = 0.5: the density map against the finite-volume map of the
  same set-up (measured correlation 0.79, mean difference 0.147 of the mean density),
  R0 below 0.1 with cleaning on (measured 0.058 at t = 0.5, at most 0.069), u > 0, energy
  drift 3.7e-3;
- magnetised blast at plasma beta 2e-3 at 24^2 to t = 0.1: no negative u (measured min
  0.136), no runaway div B (largest particle R0 0.0094), no particle pairing (closest
  pair 0.63 h; the lattice starts at 0.81 h), energy drift -1.5e-3.
"""
import numpy as np
import pytest

from .run_scripts import load_script


def run(script: str, n: int, out, **options) -> dict:
    """The script's own run function (run_<script>) at resolution n, quietly."""
    return getattr(load_script(script), f"run_{script}")(n, out, log=lambda *a, **k: None, **options)


@pytest.fixture(scope="module")
def brio_wu_run(tmp_path_factory):
    return run("brio_wu", 48, tmp_path_factory.mktemp("bw"), reference_cells=2000)


@pytest.fixture(scope="module")
def brio_wu_sharp(tmp_path_factory):
    return run("brio_wu", 48, tmp_path_factory.mktemp("bw0"), reference_cells=2000, field_width=0.0)


WAVES = {"fast rarefaction (left)", "compound wave", "contact", "slow shock", "fast rarefaction (right)"}


@pytest.mark.parametrize("start", ["brio_wu_run", "brio_wu_sharp"])
def test_brio_wu_five_waves_within_two_smoothing_lengths(start, request):
    r = request.getfixturevalue(start)
    assert set(r["err_h"]) == WAVES
    for wave, err in r["err_h"].items():
        assert err < 2.0, (wave, r["pos"][wave], r["ref_pos"][wave])


def test_brio_wu_smoothed_reversal_brings_the_slow_shock_closer(brio_wu_run, brio_wu_sharp):
    # The start-up current sheet's resistive heat pushes the slow shock ahead (README).
    assert brio_wu_run["err_h"]["slow shock"] < 0.7 * brio_wu_sharp["err_h"]["slow shock"]


def test_brio_wu_outer_plateaus_and_divergence(brio_wu_run, brio_wu_sharp):
    for r in (brio_wu_run, brio_wu_sharp):
        # The fast rarefaction's plateau D (the widest).
        assert r["plateaus"]["D"]["By"] == pytest.approx(-0.9022, abs=0.05)
        assert r["R0_mean_max"] < 0.01
        assert r["dE_rel"] < 0.015
    assert brio_wu_sharp["plateaus"]["left"]["rho"] == pytest.approx(1.0, abs=2e-3)


@pytest.fixture(scope="module")
def orszag_tang_run(tmp_path_factory):
    return run("orszag_tang", 24, tmp_path_factory.mktemp("ot"), npix=48)


def test_orszag_tang_morphology_divergence_energy(orszag_tang_run):
    r = orszag_tang_run
    assert r["t"] == pytest.approx(0.5)
    assert r["R0_final"] < 0.1 and r["R0_max"] < 0.1
    assert r["map_corr"] > 0.7 and r["map_L1"] < 0.2
    assert r["u_min"] > 0.0
    assert abs(r["dE_rel"]) < 6e-3


def test_low_beta_blast_stays_stable(tmp_path):
    r = run("blast", 24, tmp_path, beta=2e-3)
    assert r["t"] == pytest.approx(0.1)
    assert r["u_min"] > 0.0
    assert r["R0_max"] < 0.05
    assert r["pair_min"] > 0.5
    assert abs(r["dE_rel"]) < 5e-3
