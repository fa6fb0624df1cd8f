"""The Brio-Wu slow shock alone, from its exact jump data (runs/mhd_tests/slow_shock.py), with
the volume-weighted stretching term and its conjugate tension (MHD:volume_weighted_stretching):
the shock keeps the Rankine-Hugoniot speed and the magnetic flux through it. n = 60, ~20 s.

With the paper's stretching form (eq. 17, the default) the same shock runs 5-6 % fast and
integral B_y dx changes 15-17 % faster than its boundary fluxes at n = 60-240
(results/slow_shock.md); that is recorded there, not asserted here."""
import pytest

from .run_scripts import load_script


@pytest.fixture(scope="module")
def conjugate_volume_run(tmp_path_factory):
    ss = load_script("slow_shock")
    return ss.run_slow_shock(60, tmp_path_factory.mktemp("slow_shock"),
                             overrides=["MHD:volume_weighted_stretching=true"],
                             log=lambda *a, **k: None)


def test_slow_shock_speed_and_conservation_with_volume_weighted_stretching(conjugate_volume_run):
    r = conjugate_volume_run
    # Measured at n = 60: speed +2.5 %, flux +0.034, mass +0.011, x-momentum +0.016.
    assert abs(r["speed"] - r["s"]) / r["s"] < 0.03
    assert abs(r["err"]["flux Phi_y"]) < 0.05
    assert abs(r["err"]["mass"]) < 0.02 and abs(r["err"]["x-momentum"]) < 0.03
    # No upstream rarefaction of the size eq. 17 makes (v_x -0.33 against -0.2405).
    assert abs(r["v_ahead"] - r["D"]["v"][0]) < 0.04
