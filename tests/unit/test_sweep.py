"""Sweep files: validation names every problem before any run; the grid expands as declared."""
import pytest

from cosmo_spmhd.sweep import SweepError, load_sweep

SCENE = "../../runs/roberts_flow/roberts_beltrami.toml"


def _write(tmp_path, text):
    from pathlib import Path

    scene = (Path(__file__).parent / SCENE).resolve()
    p = tmp_path / "sweep.toml"
    p.write_text(text.replace("SCENE", str(scene)))
    return p


GOOD = """
[Sweep]
scene = "SCENE"
output = "out"
report = "rep"
error = "growth_rate"
set = ["MHD:resistive_eta=0.15"]
[Grid]
"InitialConditions:n_side" = [16, 24]
"SPH:CFL_condition" = [0.1, 0.2]
"""


def test_grid_is_the_cartesian_product(tmp_path):
    sw = load_sweep(_write(tmp_path, GOOD))
    runs = sw.runs()
    assert [r.name for r in runs] == ["n_side16_CFL_condition0.1", "n_side16_CFL_condition0.2",
                                      "n_side24_CFL_condition0.1", "n_side24_CFL_condition0.2"]
    assert runs[3].overrides == ["MHD:resistive_eta=0.15", "InitialConditions:n_side=24",
                                 "SPH:CFL_condition=0.2"]
    assert all(r.ranks == 1 for r in runs)
    assert sw.output == (tmp_path / "out").resolve()


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.replace('error = "growth_rate"', 'error = "speed"'), ["error", "speed", "divergence"]),
    (lambda t: t.replace("[Grid]", "colour = 3\n[Grid]"), ["colour", "unknown key"]),
    (lambda t: t.replace('report = "rep"\n', ""), ["report", "missing"]),
    (lambda t: t + "ranks = [0]\n", ["ranks", "positive"]),
    (lambda t: t + '"n_side" = [8]\n', ["n_side", "Section:key"]),
    (lambda t: t + '"SPH:CFL_condition2" = []\n', ["non-empty"]),
    (lambda t: t.replace("[16, 24]", "[16, -3]"), ["n_side24_CFL".replace("24", "-3"), "n_side"]),
])
def test_bad_sweep_files_are_refused_with_the_key_and_value(tmp_path, edit, words):
    with pytest.raises(SweepError) as err:
        load_sweep(_write(tmp_path, edit(GOOD)))
    for w in words:
        assert w in str(err.value)


def test_critical_rm_convergence_recovers_a_power_law(tmp_path):
    """Rm_crit(N) = Rm (1 + c N^-0.75) at four resolutions: the fitted slope of the deviation
    from the exact value is -0.75 (zero standard error), and the table lists every N."""
    from cosmo_spmhd.analysis.work_precision import N_SIDE, critical_rm_convergence

    rm_exact = 5.5218
    crit = [({N_SIDE: n}, n ** 3, rm_exact * (1.0 + 3.0 * (n ** 3) ** -0.75)) for n in (16, 24, 32, 48)]
    lines = critical_rm_convergence(crit, rm_exact, tmp_path)
    text = "\n".join(lines)
    assert "deviation from exact ~ N^-0.750 +/- 0.000 over 4 resolutions" in text
    assert "deviation from the highest resolution" in text
    for n in (16, 24, 32, 48):
        assert f"| {n}^3 |" in text
    assert (tmp_path / "critical_rm.png").exists()
