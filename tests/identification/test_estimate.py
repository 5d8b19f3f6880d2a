"""FRF estimation: H1 recovers a known FRF; the paper's swept sine reproduces the direct FRF."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from chatterlab.dynamics import Structure, frf
from chatterlab.errors import ModelError
from chatterlab.identification import estimate_frf, identify_swept_sine
from chatterlab.simulation import GuidewayFriction, chirp


def three_mode():
    # the calculated frequencies and damping of the paper's Table V at one point
    return Structure.from_modal([118.6, 160.0, 252.0], [0.014, 0.026, 0.026], k=[2e7, 3e7, 1.5e7], directions=("u",))


def test_chirp_is_the_papers_swept_sine():
    c = chirp(50.0, 400.0, 2.5)
    t = np.array([0.0, 0.05, 1.0, 2.5, 3.0])
    assert_allclose(c(t), 50.0 * np.sin(np.pi * 400.0 * t**2) * (t <= 2.5), rtol=1e-12, atol=1e-12)
    assert c.end_freq_hz == pytest.approx(1000.0)
    assert_allclose(c.freq_hz(1.5), 600.0)
    with pytest.raises(ModelError, match="rate_hz_per_s"):
        chirp(50.0, -1.0, 2.5)


def test_h1_recovers_a_known_frf_with_periodic_excitation():
    """A known digital system driven by a random-phase multisine: H1 with one period per segment."""
    rng = np.random.default_rng(7)
    fs, period, n_periods = 2000.0, 1024, 12
    b, a = signal.iirpeak(180.0, 8.0, fs=fs)
    spectrum = np.exp(2j * np.pi * rng.random(period // 2 + 1))  # flat amplitude, random phases
    spectrum[0] = 0.0
    one = np.fft.irfft(spectrum, period)
    one /= np.std(one)
    u = np.tile(one, n_periods)
    y = signal.lfilter(b, a, u)
    y = y + 1e-4 * rng.standard_normal(y.size)  # output noise: H1 stays unbiased
    skip = 2 * period  # drop the transient periods
    est = estimate_frf(u[skip:], y[skip:], fs_hz=fs, method="h1", nperseg=period, noverlap=0, window="boxcar")
    assert est.n_averages == n_periods - 2
    _, h_true = signal.freqz(b, a, worN=est.frf.freq_hz, fs=fs)
    strong = np.abs(h_true) > 0.05
    assert_allclose(est.frf.values[0, 0][strong], h_true[strong], rtol=1e-3)
    assert np.all(est.coherence[strong] > 0.99)


def test_fft_division_of_the_swept_sine_matches_the_direct_frf_within_2_percent():
    """Eq. 26 (A = 50 N, f0 = 400 Hz/s, 0–1000 Hz) on a linear model; band 50–900 Hz."""
    s = three_mode()
    est = identify_swept_sine(
        s, channel="tool.u", amplitude_n=50.0, rate_hz_per_s=400.0, max_freq_hz=1000.0, form="inertance"
    )
    assert est.frf.freq_hz[0] >= 50.0 and est.frf.freq_hz[-1] <= 900.0
    direct = frf(s, est.frf.freq_hz, outputs=["tool.u"], inputs=["tool.u"], form="inertance")
    assert_allclose(np.abs(est.frf.values[0, 0]), np.abs(direct.values[0, 0]), rtol=0.02)
    assert_allclose(est.frf.values[0, 0], direct.values[0, 0], rtol=0.02)


def test_response_kind_and_form_conversions():
    fs = 1000.0
    t = np.arange(4096) / fs
    u = np.sin(2 * np.pi * 50.0 * t)
    est_disp = estimate_frf(u, 2.0 * u, t_s=t, method="fft", form="inertance")
    w = 2 * np.pi * est_disp.frf.freq_hz
    assert_allclose(est_disp.frf.values[0, 0], -(w**2) * 2.0, rtol=1e-9)
    est_acc = estimate_frf(u, 2.0 * u, t_s=t, method="fft", response="acceleration", form="inertance")
    assert_allclose(est_acc.frf.values[0, 0], 2.0, rtol=1e-9)


def test_guideway_friction_makes_the_estimate_depend_on_the_amplitude():
    """Linearisation around the operating point: friction sticks at small forces, slips at large ones."""
    s = Structure.from_modal([120.0], [0.02], k=[2e7], directions=("u",))
    fr = GuidewayFriction("tool.u", normal_load_n=200.0, mu=0.1, mu_static=0.15, regularization_velocity_m_s=1e-3)
    linear = frf(s, [120.0], outputs=["tool.u"], inputs=["tool.u"]).values[0, 0, 0]
    peaks = {}
    for amplitude in (10.0, 50.0, 200.0):
        est = identify_swept_sine(
            s,
            channel="tool.u",
            amplitude_n=amplitude,
            max_freq_hz=300.0,
            forces=[fr],
            dt_s=1.0 / 6000.0,
            ring_down_s=0.3,
        )
        peaks[amplitude] = np.max(np.abs(est.frf.values[0, 0]))
    assert peaks[10.0] < peaks[50.0] < peaks[200.0] < abs(linear)
    assert peaks[10.0] < 0.2 * abs(linear)  # mostly stuck: the guideway carries the load
    assert peaks[200.0] > 0.3 * abs(linear)


def test_bad_estimation_input_is_refused():
    u = np.ones(100)
    with pytest.raises(ModelError, match="same number of samples"):
        estimate_frf(u, np.ones(99), fs_hz=100.0)
    with pytest.raises(ModelError, match="nperseg"):
        estimate_frf(u, u, fs_hz=100.0, nperseg=1000)
    with pytest.raises(ModelError, match="method"):
        estimate_frf(u, u, fs_hz=100.0, method="h2")
    with pytest.raises(ModelError, match="uniformly spaced"):
        estimate_frf(u, u, t_s=np.cumsum(np.linspace(1, 2, 100)))
    with pytest.raises(ModelError, match="fs_hz"):
        estimate_frf(u, u, fs_hz=-5.0)
    with pytest.raises(ModelError, match="t_s: expected 100 times"):
        estimate_frf(u, u, t_s=np.arange(50.0))
    with pytest.raises(ModelError, match="exactly one of fs_hz= .* and t_s="):
        estimate_frf(u, u)
    with pytest.raises(ModelError, match="exactly one of fs_hz= .* and t_s="):
        estimate_frf(u, u, fs_hz=100.0, t_s=np.arange(100) / 100.0)
    with pytest.raises(ModelError, match="window: not a window"):
        estimate_frf(u, u, fs_hz=100.0, method="h1", window="bogus")
