"""Tap-test processing against synthetic impact tests of known modal systems."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.errors import ModelError
from chatterlab.identification import exponential_window_tau_s, fit_modes, process_tap_test

FS_HZ = 25_600.0
ONE_MODE = ([500.0], [0.03], [2e7])
TWO_MODES = ([500.0, 800.0], [0.03, 0.02], [2e7, 3e7])


def receptance(freq_hz, modes, shift_rad_s: float = 0.0):
    """Analytic receptance Σ 1/(m_r(s² + 2ζω s + ω²)), m/N; ``shift_rad_s`` moves every pole by −shift."""
    s = 2j * np.pi * np.asarray(freq_hz)
    g = np.zeros(s.shape, complex)
    for f_n, zeta, k in zip(*modes, strict=True):
        w = 2 * np.pi * f_n
        pole = -zeta * w + 1j * w * np.sqrt(1 - zeta**2) - shift_rad_s
        residue = 1 / (2j * (k / w**2) * w * np.sqrt(1 - zeta**2))
        g += residue / (s - pole) + np.conj(residue) / (s - np.conj(pole))
    return g


def half_sine(t_s, t0_s, width_s, peak_n):
    x = (t_s - t0_s) / width_s
    return np.where((x >= 0) & (x <= 1), peak_n * np.sin(np.pi * np.clip(x, 0, 1)), 0.0)


def tap_record(modes, hits, *, duration_s=2.0, kind="acceleration", force_noise=0.0, response_noise=0.0, seed=0):
    """Force (N) and response of ``modes`` to half-sine hits ``[(t0_s, width_s, peak_n), ...]``.

    The response is the exact circular convolution on the DFT grid of a record padded by 1 s (the
    response has rung down), so its DFT on that grid is the analytic FRF times the force DFT.
    """
    n = round(duration_s * FS_HZ)
    n_pad = n + round(FS_HZ)
    t = np.arange(n_pad) / FS_HZ
    force = sum(half_sine(t, *hit) for hit in hits)
    f = np.fft.rfftfreq(n_pad, 1 / FS_HZ)
    power = {"displacement": 0, "velocity": 1, "acceleration": 2}[kind]
    g = receptance(f, modes) * (2j * np.pi * f) ** power
    response = np.fft.irfft(np.fft.rfft(force) * g, n_pad)[:n]
    force = force[:n]
    rng = np.random.default_rng(seed)
    force_noisy = force + force_noise * np.abs(force).max() * rng.standard_normal(n)
    response_noisy = response + response_noise * np.abs(response).max() * rng.standard_normal(n)
    return force_noisy, response_noisy


def band_values(result, modes, lo_hz, hi_hz, shift_rad_s):
    f = result.frf.freq_hz
    sel = (f >= lo_hz) & (f <= hi_hz)
    return result.frf.values[0, 0, sel], receptance(f[sel], modes, shift_rad_s)


def test_single_mode_noise_free_recovers_the_windowed_receptance_exactly():
    force, acc = tap_record(ONE_MODE, [(0.1, 0.3e-3, 500.0), (0.6, 0.3e-3, 400.0), (1.1, 0.3e-3, 450.0)])
    result = process_tap_test(force, acc, fs_hz=FS_HZ, record_s=0.25, exp_decay=0.1)
    assert len(result.accepted) == 3 and not result.rejected
    tau = exponential_window_tau_s(0.25, 0.1)
    assert_allclose(result.exp_window_tau_s, tau, rtol=1e-12)
    est, ref = band_values(result, ONE_MODE, 50.0, 3000.0, 1 / tau)
    # the record ends with the response at 10 %·e^{-ζωT} of its start: truncation is below 0.5 %
    assert_allclose(est, ref, rtol=5e-3, atol=5e-3 * np.abs(ref).max())
    assert_allclose(result.coherence[0, (result.frf.freq_hz > 50) & (result.frf.freq_hz < 3000)], 1.0, atol=1e-6)
    lo, hi = result.usable_band_hz
    # half-sine of width T: |F(f)/F(0)| = |cos(πfT)/(1 − 4f²T²)|, 20 dB (power) down at 0.1
    f = np.linspace(1.0, 1.5 / 0.3e-3, 100_000)  # to the first zero, avoiding the removable 0/0 at 1/(2T)
    ratio = np.abs(np.cos(np.pi * f * 0.3e-3) / (1 - 4 * (f * 0.3e-3) ** 2))
    assert lo == 4.0  # the first bin above 0 Hz, 1/record_s
    assert_allclose(hi, f[np.argmax(ratio < 0.1)], rtol=0.01)  # 1 %: the sampled pulse's spectrum differs a little


def test_two_modes_with_noise_fit_and_damping_corrected_for_the_exponential_window():
    hits = [
        (0.05 + 0.3 * i, w, p)
        for i, (w, p) in enumerate(
            zip([0.2e-3, 0.3e-3, 0.4e-3, 0.5e-3, 0.3e-3, 0.25e-3], [300, 500, 400, 350, 450, 600])
        )
    ]
    force, acc = tap_record(TWO_MODES, hits, force_noise=0.002, response_noise=0.01, seed=1)
    result = process_tap_test(force, acc, fs_hz=FS_HZ, record_s=0.25, exp_decay=0.1)
    assert len(result.accepted) == 6
    tau = result.exp_window_tau_s
    for f_n in (500.0, 800.0):
        est, ref = band_values(result, TWO_MODES, f_n - 30, f_n + 30, 1 / tau)
        assert_allclose(est, ref, rtol=0.02, atol=0.02 * np.abs(ref).max())
    fit = fit_modes(result.frf, freq_range_hz=(300.0, 1100.0), n_modes=2)
    windowed_zeta = fit.zeta.copy()
    corrected = result.corrected_modes(fit)
    assert_allclose(corrected.freq_hz, [500.0, 800.0], rtol=2e-3)
    assert_allclose(corrected.zeta, [0.03, 0.02], rtol=0.05)
    # the uncorrected fit carries the window's damping 1/(τ ω_n): +10 % and +9 % here
    assert_allclose(windowed_zeta, [0.03, 0.02] + 1 / (tau * 2 * np.pi * np.array([500.0, 800.0])), rtol=0.05)
    assert np.all(np.abs(corrected.zeta - [0.03, 0.02]) < np.abs(windowed_zeta - [0.03, 0.02]))


def test_double_hit_and_overload_are_rejected_with_their_reasons():
    hits = [
        (0.1, 0.3e-3, 500.0),  # good
        (0.6, 0.3e-3, 500.0),  # double hit: a second pulse 20 ms later, inside the record
        (0.62, 0.3e-3, 200.0),
        (1.1, 0.3e-3, 900.0),  # over the 800 N full scale
        (1.6, 0.3e-3, 450.0),  # good
    ]
    force, acc = tap_record(ONE_MODE, hits, duration_s=2.2, force_noise=0.001, response_noise=0.005)
    result = process_tap_test(force, acc, fs_hz=FS_HZ, record_s=0.25, overload_n=800.0, trigger_n=50.0)
    assert [h.accepted for h in result.hits] == [True, False, False, True]
    assert_allclose([h.time_s for h in result.hits], [0.1, 0.6, 1.1, 1.6], atol=2 / FS_HZ)
    assert result.hits[1].reason.startswith("double hit")
    assert result.hits[2].reason.startswith("overload: force")


def test_clipped_force_is_an_overload():
    force, acc = tap_record(ONE_MODE, [(0.1, 0.4e-3, 500.0), (0.6, 0.4e-3, 500.0)], duration_s=1.0)
    force[round(0.6 * FS_HZ) :] = np.minimum(force[round(0.6 * FS_HZ) :], 400.0)  # flat top at 400 N
    result = process_tap_test(force, acc, fs_hz=FS_HZ, record_s=0.25, trigger_n=50.0)
    assert [h.accepted for h in result.hits] == [True, False]
    assert "clipped" in result.hits[1].reason


def test_h1_is_unbiased_by_response_noise_h2_by_force_noise():
    hits = [(0.05 + 0.3 * i, 0.3e-3, 500.0) for i in range(12)]
    f0 = 500.0
    # response noise: H1 right at resonance, H2 biased upward (|H2| ≥ |H1| always)
    force, acc = tap_record(ONE_MODE, hits, duration_s=3.7, response_noise=0.2, seed=3)
    h1 = process_tap_test(force, acc, fs_hz=FS_HZ, estimator="H1", exp_decay=0.1)
    h2 = process_tap_test(force, acc, fs_hz=FS_HZ, estimator="H2", exp_decay=0.1)
    far = (h1.frf.freq_hz > 2000) & (h1.frf.freq_hz < 2500)  # off resonance: little signal, low γ²
    assert np.median(h1.coherence[0, far]) < 0.9
    reliable = h1.reliable_frf(0.8)
    expected = h1.frf.freq_hz[(h1.coherence[0] >= 0.8) & (h1.frf.freq_hz <= h1.usable_band_hz[1])]
    assert_allclose(reliable.freq_hz, expected, rtol=0)
    assert 500.0 in reliable.freq_hz and reliable.freq_hz.size < 0.8 * np.count_nonzero(
        h1.frf.freq_hz <= h1.usable_band_hz[1]
    )
    assert np.all(np.abs(h2.frf.values[0, 0]) >= np.abs(h1.frf.values[0, 0]) * (1 - 1e-9))
    ratio_h1 = np.median(
        np.abs(h1.frf.values[0, 0, far]) / np.abs(receptance(h1.frf.freq_hz[far], ONE_MODE, 1 / h1.exp_window_tau_s))
    )
    ratio_h2 = np.median(
        np.abs(h2.frf.values[0, 0, far]) / np.abs(receptance(h2.frf.freq_hz[far], ONE_MODE, 1 / h2.exp_window_tau_s))
    )
    assert abs(ratio_h1 - 1) < 0.1 and ratio_h2 > 1.2
    i = int(np.argmin(np.abs(h1.frf.freq_hz - f0)))
    assert h1.coherence[0, i] > 0.95


def test_per_record_input_velocity_to_mobility_and_no_hit_message():
    hits = [(0.002, 0.3e-3, 500.0)]
    records = [tap_record(ONE_MODE, hits, duration_s=0.25, kind="velocity", seed=s) for s in range(3)]
    force = np.array([r[0] for r in records])
    vel = np.array([r[1] for r in records])[None]
    result = process_tap_test(force, vel, fs_hz=FS_HZ, response_kind="velocity", form="mobility", exp_decay=0.1)
    assert len(result.accepted) == 3 and result.frf.form == "mobility"
    f = result.frf.freq_hz
    sel = (f > 400) & (f < 600)
    ref = receptance(f[sel], ONE_MODE, 1 / result.exp_window_tau_s) * 2j * np.pi * f[sel]
    assert_allclose(result.frf.values[0, 0, sel], ref, rtol=5e-3, atol=5e-3 * np.abs(ref).max())
    with pytest.raises(ModelError, match="no hit accepted.*no sample reaches the trigger level 1000 N"):
        process_tap_test(force[0], vel[:, 0], fs_hz=FS_HZ, trigger_n=1000.0)


def test_bad_options_are_named():
    force, acc = tap_record(ONE_MODE, [(0.1, 0.3e-3, 500.0)], duration_s=0.5)
    with pytest.raises(ModelError, match="responses: expected shape"):
        process_tap_test(force, acc[:-1], fs_hz=FS_HZ)
    with pytest.raises(ModelError, match="response_kind: expected one of"):
        process_tap_test(force, acc, fs_hz=FS_HZ, response_kind="strain")
    with pytest.raises(
        ModelError, match=r"exp_decay: expected 0 < exp_decay <= 1 \(1: no exponential window\), got 1.5"
    ):
        process_tap_test(force, acc, fs_hz=FS_HZ, exp_decay=1.5)


def test_to_dict_and_plot():
    import json

    force, acc = tap_record(
        ONE_MODE, [(0.1, 0.3e-3, 500.0), (0.6, 0.3e-3, 500.0), (0.62, 0.3e-3, 200.0)], duration_s=1.0
    )
    result = process_tap_test(force, acc, fs_hz=FS_HZ, trigger_n=50.0, exp_decay=0.1)
    data = json.loads(json.dumps(result.to_dict()))
    assert [h["accepted"] for h in data["hits"]] == [True, False]
    assert data["hits"][1]["reason"].startswith("double hit")
    assert_allclose(data["exp_window_tau_s"], 0.25 / np.log(10), rtol=1e-12)
    axes = result.plot()
    assert len(axes) == 3 and axes[1].get_ylabel() == "force spectrum [N²]"
    import matplotlib.pyplot as plt

    plt.close("all")


def test_clipped_response_and_incomplete_record_are_rejected():
    force, acc = tap_record(
        ONE_MODE, [(0.1, 0.3e-3, 500.0), (0.6, 0.3e-3, 500.0), (0.9, 0.3e-3, 500.0)], duration_s=1.0
    )
    second = slice(round(0.6 * FS_HZ), round(0.85 * FS_HZ))
    acc[second] = np.clip(acc[second], -0.5 * np.abs(acc).max(), 0.5 * np.abs(acc).max())  # accelerometer saturated
    result = process_tap_test(force, acc, fs_hz=FS_HZ, record_s=0.25, trigger_n=50.0, exp_decay=0.1)
    assert [h.accepted for h in result.hits] == [True, False, False]
    assert result.hits[1].reason == "overload: response channel 1 is clipped (flat top)"
    assert result.hits[2].reason == "incomplete: the record runs past the end of the data"


def test_no_exponential_window_by_default_and_a_warning_when_the_response_rings():
    # ζ = 3 % at 500 Hz dies out within 0.25 s: no window, and the FRF is the structure's own, no warning.
    force, acc = tap_record(ONE_MODE, [(0.1, 0.3e-3, 500.0), (0.6, 0.3e-3, 400.0)], duration_s=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = process_tap_test(force, acc, fs_hz=FS_HZ, record_s=0.25)
    assert result.exp_window_tau_s is None
    # A record too short for the response to die out is said.
    with pytest.warns(UserWarning, match=r"the response still rings at the end of the 0\.01 s record"):
        process_tap_test(force, acc, fs_hz=FS_HZ, record_s=0.01, pretrigger_s=0.001)
