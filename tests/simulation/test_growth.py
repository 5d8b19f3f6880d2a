"""Envelope growth rate and dominant frequency of synthetic vibrations; TimeResponse writers."""

import json

import matplotlib
import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure
from chatterlab.errors import ModelError
from chatterlab.simulation import dominant_frequency, fit_growth, simulate

matplotlib.use("Agg")


@pytest.mark.parametrize("sigma", [-8.0, -0.5, 0.0, 3.0])
def test_growth_rate_and_frequency_of_a_damped_sinusoid(sigma):
    t = np.arange(40001) * 5e-5  # 2 s
    y = 1e-6 * np.exp(sigma * t) * np.cos(2 * np.pi * 113.7 * t + 0.3)
    fit = fit_growth(t, y)
    assert_allclose(fit.growth_rate_per_s, sigma, rtol=0, atol=2e-3)
    assert_allclose(fit.freq_hz, 113.7, rtol=1e-4)
    assert fit.window_s[0] >= 1.0
    assert_allclose(fit.envelope_end_m, 1e-6 * np.exp(sigma * fit.window_s[1]), rtol=1e-2)


def test_growth_survives_decades_of_decay():
    """Twelve decades over the window: a local (extremum) envelope does not leak like a Hilbert one."""
    t = np.arange(60001) * 5e-5
    y = np.exp(-10.0 * t) * np.sin(2 * np.pi * 90.0 * t)
    assert_allclose(fit_growth(t, y).growth_rate_per_s, -10.0, rtol=1e-3)


def test_dominant_frequency_picks_the_stronger_line():
    t = np.arange(20000) * 1e-4
    y = np.sin(2 * np.pi * 50.0 * t) + 3.0 * np.sin(2 * np.pi * 237.4 * t)
    assert_allclose(dominant_frequency(t, y, start_fraction=0.0), 237.4, rtol=1e-4)


def test_bad_growth_input_is_refused():
    t = np.arange(100) * 1e-3
    with pytest.raises(ModelError, match="start_fraction"):
        fit_growth(t, np.sin(t), start_fraction=1.0)
    with pytest.raises(ModelError, match="samples"):
        fit_growth(t, np.sin(t[:50]))
    with pytest.raises(ModelError, match="extrema"):
        fit_growth(t, np.zeros(100))


def test_time_response_writers_and_lookup(tmp_path):
    s = Structure.from_modal([50.0], [0.05], k=[1e6], directions=("u",))
    r = simulate(s, duration_s=0.05, dt_s=1e-3, x0=[1e-6, 0.0])
    path = r.to_csv(tmp_path / "run.csv")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert_allclose(data[:, 0], r.t, rtol=1e-9)
    assert_allclose(data[:, 1], r["tool.u"], rtol=1e-9, atol=1e-20)
    assert path.read_text().splitlines()[0] == "t [s],tool.u [m]"
    d = json.loads(json.dumps(r.to_dict()))
    assert d["units"] == {"tool.u": "m"} and len(d["signals"]["tool.u"]) == r.t.size
    assert r.dt_s == pytest.approx(1e-3)
    axes = r.plot()
    assert len(axes) == 1
    with pytest.raises(ModelError, match="unknown signal 'tool.v'"):
        r["tool.v"]
