"""Growth-rate and frequency measurement (paper eq. 41-42, section 3.6) on synthetic
signals whose gamma and omega are known by construction."""
import numpy as np
import pytest

from cosmo_spmhd.analysis.growth import (OscillatoryResult, best_frequency, growth_from_output,
                                         growth_rate, instantaneous_growth, main_growth,
                                         oscillatory_growth)
from cosmo_spmhd.io.statistics import StatisticsFile

DT = 0.05  # the paper's output interval (section 3.2)


def test_instantaneous_growth_exact_exponential():
    t = np.linspace(0.0, 10.0, 201)
    tm, g = instantaneous_growth(t, 3.0 * np.exp(0.37 * t))
    np.testing.assert_allclose(tm, 0.5 * (t[1:] + t[:-1]))
    np.testing.assert_allclose(g, 0.37, rtol=1e-10)


def test_growth_rate_noisy_exponential():
    """B = exp(gamma t) (1 + eps n), n ~ N(0, 1): gamma_i = gamma + (n_k+1 - n_k) eps / dt,
    so <gamma_i> -> gamma and delta gamma -> 2 sqrt(2) eps / dt."""
    rng = np.random.default_rng(3)
    gamma, eps = 0.1, 1e-3
    t = np.arange(0.0, 100.0 + DT / 2, DT)
    B = 1e-4 * np.exp(gamma * t) * (1.0 + eps * rng.normal(size=t.size))
    res = growth_rate(t, B, window=(30.0, 70.0))
    assert res.n_samples == 800
    assert res.window == (30.0, 70.0)
    # gamma telescopes to [ln B(70) - ln B(30)] / 40: error ~ sqrt(2) eps / 40 = 3.5e-5
    assert res.gamma == pytest.approx(gamma, abs=2e-4)
    assert res.delta_gamma == pytest.approx(2.0 * np.sqrt(2.0) * eps / DT, rel=0.1)


def test_growth_rate_too_few_samples_names_window_and_range():
    t = np.arange(0.0, 10.0, 1.0)
    with pytest.raises(ValueError, match=r"\[20\.0, 30\.0\].*t = \[0\.0, 9\.0\]"):
        growth_rate(t, np.exp(t), window=(20.0, 30.0))
    with pytest.raises(ValueError):
        growth_rate(t, np.exp(t), window=(2.0, 4.5))  # only 2 pairs inside


def two_mode_brms(t, g1, w1, g2, w2, amp2=3.0, n_points=400, seed=0):
    """B_rms of B(x, t) = Re[e^{(g1 + i w1) t} b(x)] + amp2 Re[e^{(g2 + i w2) t} c(x)]
    with random complex spatial patterns b, c sampled at n_points (|Re b| != |Im b|, so
    B_rms oscillates at 2 w1)."""
    rng = np.random.default_rng(seed)
    br, bi = rng.normal(size=n_points), 0.5 * rng.normal(size=n_points)
    cr, ci = rng.normal(size=n_points), rng.normal(size=n_points)
    z1 = np.exp((g1 + 1j * w1) * t)[:, None]
    z2 = amp2 * np.exp((g2 + 1j * w2) * t)[:, None]
    B = z1.real * br - z1.imag * bi + z2.real * cr - z2.imag * ci
    return np.sqrt(np.mean(B ** 2, axis=1))


@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test_oscillatory_mode_with_decaying_second_mode(noise):
    """Growing oscillatory mode (gamma 0.05, omega 0.3) plus a mode decaying at -0.1
    that starts 3x stronger; by t = 60 it is down by 3 e^{-9} and no longer matters.
    Maxima of B_rms are pi/omega = 10.47 apart: 18 of them in [60, 250]."""
    g1, w1 = 0.05, 0.3
    t = np.arange(0.0, 300.0, DT)
    B = two_mode_brms(t, g1, w1, -0.1, 0.7)
    if noise:
        B = B * (1.0 + noise * np.random.default_rng(5).normal(size=t.size))
    res = oscillatory_growth(t, B, window=(60.0, 250.0))
    assert res.n_peaks == 18
    # noise of 1e-3 moves the broad maxima by up to ~0.2 in t
    spacing_tol = 0.01 if noise == 0 else 0.4
    assert np.all(np.abs(np.diff(res.peak_times) - np.pi / w1) < spacing_tol)
    tol_g, tol_w = (1e-6, 1e-6) if noise == 0 else (2e-4, 3e-3)
    assert res.gamma == pytest.approx(g1, abs=tol_g)
    assert abs(res.gamma - g1) <= 5 * res.gamma_err + 1e-7
    assert res.omega_peaks == pytest.approx(w1, abs=tol_w)
    # FFT: stated error is half a bin, pi / (2 T) with T ~ 190
    assert res.omega_fft_err == pytest.approx(np.pi / (2 * 190.0), rel=0.01)
    assert abs(res.omega_fft - w1) < res.omega_fft_err
    omega, err, method = best_frequency(res)
    assert method == "peaks" and omega == res.omega_peaks and err < res.omega_fft_err


def test_oscillatory_too_few_maxima_raises():
    t = np.arange(0.0, 50.0, DT)
    with pytest.raises(ValueError, match="maxima"):
        oscillatory_growth(t, np.exp(0.1 * t), window=(10.0, 40.0))


def test_best_frequency_picks_smaller_error():
    base = dict(gamma=0.1, gamma_err=0.01, n_peaks=4, peak_times=np.zeros(4))
    r = OscillatoryResult(omega_peaks=0.31, omega_peaks_err=0.05, omega_fft=0.30,
                          omega_fft_err=0.01, **base)
    assert best_frequency(r) == (0.30, 0.01, "fft")
    r = OscillatoryResult(omega_peaks=0.31, omega_peaks_err=np.nan, omega_fft=0.30,
                          omega_fft_err=0.01, **base)
    assert best_frequency(r)[2] == "fft"


def write_statistics(path, t, B):
    cols = [("t", "U_t", "time"), ("step", "", "step"),
            ("B_rms", "U_M U_t^-2 U_I^-1", "rms B")]
    with StatisticsFile(path, cols) as f:
        for k, (tk, Bk) in enumerate(zip(t, B)):
            f.write({"t": tk, "step": k, "B_rms": Bk})


def test_growth_from_output_and_cli(tmp_path, capsys):
    t = np.arange(0.0, 300.0, DT)
    write_statistics(tmp_path / "statistics.txt", t, 1e-4 * np.exp(0.2 * t))
    res = growth_from_output(tmp_path, (30.0, 70.0))
    assert res.gamma == pytest.approx(0.2, rel=1e-9) and res.delta_gamma < 1e-9
    assert main_growth([str(tmp_path), "--window", "30", "70"]) == 0
    out = capsys.readouterr().out
    assert "gamma" in out and "delta gamma" in out and "samples" in out and "800" in out

    write_statistics(tmp_path / "statistics.txt", t, two_mode_brms(t, 0.05, 0.3, -0.1, 0.7))
    res = growth_from_output(tmp_path, (60.0, 250.0), oscillatory=True)
    assert res.omega_peaks == pytest.approx(0.3, abs=1e-5)
    assert main_growth([str(tmp_path), "--window", "60", "250", "--oscillatory"]) == 0
    out = capsys.readouterr().out
    assert "omega peaks" in out and "omega FFT" in out and "(peaks;" in out
    with pytest.raises(KeyError, match="nope"):
        growth_from_output(tmp_path, (60.0, 250.0), column="nope")


def test_analyse_growth_refuses_a_window_without_enough_maxima(tmp_path, capsys):
    """`cosmo-spmhd analyse growth` on a window too short for the peak fit: a one-line error
    naming the window and the data's span, exit code 2, no traceback."""
    from cosmo_spmhd.cli import main

    t = np.arange(0.0, 100.0, DT)
    write_statistics(tmp_path / "statistics.txt", t, two_mode_brms(t, 0.05, 0.3, -0.1, 0.7))
    assert main(["analyse", "growth", str(tmp_path), "--window", "50", "60", "--oscillatory"]) == 2
    err = capsys.readouterr().err
    assert "maxima of B_rms in window [50.0, 60.0]" in err and "Traceback" not in err
