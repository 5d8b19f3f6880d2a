"""Closed-loop transfer (eq. 6) and the stability verdict at (speed, b)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure, frf
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, is_stable, lobes, regenerative_loop

FN, ZETA, K, C0 = 500.0, 0.03, 2.0e7, 1.0e9
CUT = OrthogonalCut.single(C0)


@pytest.fixture(scope="module")
def sdof():
    return Structure.from_modal([FN], [ZETA], k=[K])


def test_closed_loop_matches_hand_computation(sdof):
    f = np.array([100.0, 480.0, 515.0, 900.0])
    b, speed = 1.0e-3, 6000.0
    g = regenerative_loop(sdof, CUT, speed_rpm=speed, width_m=b, freq_hz=f)
    r = f / FN
    gy = 1.0 / (K * (1 - r**2 + 2j * ZETA * r))
    regen = 1.0 - np.exp(-2j * np.pi * f * 60.0 / speed)  # 1 - e^{-jωT}
    expected = -C0 * b * gy / (1.0 + C0 * b * gy * regen)
    assert g.values.shape == (1, 1, 4)
    assert_allclose(g.values[0, 0], expected, rtol=1e-12)
    # The same from a measured FRF of the structure.
    measured = regenerative_loop(frf(sdof, f), CUT, speed_rpm=speed, width_m=b)
    assert_allclose(measured.values, g.values, rtol=1e-10)


def test_closed_loop_vanishes_without_cut_and_peaks_at_the_limit(sdof):
    f = np.linspace(480.0, 560.0, 20001)
    assert_allclose(regenerative_loop(sdof, CUT, speed_rpm=6000.0, width_m=0.0, freq_hz=f).values, 0.0, atol=0.0)
    d = lobes(sdof, CUT, speed_rpm=[6000.0])
    b_env = float(d.b_lim_envelope_m[0])
    low = np.max(np.abs(regenerative_loop(sdof, CUT, speed_rpm=6000.0, width_m=0.5 * b_env, freq_hz=f).values))
    near = np.max(np.abs(regenerative_loop(sdof, CUT, speed_rpm=6000.0, width_m=0.999 * b_env, freq_hz=f).values))
    assert near > 50 * low


@pytest.mark.parametrize("speed", [3300.0, 7400.0, 15000.0])
def test_verdict_from_roots_and_from_envelope_agree(sdof, speed):
    measured = frf(sdof, np.linspace(1.0, 1500.0, 6000))
    b_env = float(lobes(sdof, CUT, speed_rpm=[speed]).b_lim_envelope_m[0])
    for factor, expected in ((0.9, True), (1.1, False)):
        assert is_stable(sdof, CUT, speed_rpm=speed, width_m=factor * b_env) is expected
        assert is_stable(measured, CUT, speed_rpm=speed, width_m=factor * b_env, point=None) is expected


def test_bad_input_refused(sdof):
    with pytest.raises(ModelError, match="width_m: expected a number >= 0"):
        regenerative_loop(sdof, CUT, speed_rpm=3000.0, width_m=-1.0)
    with pytest.raises(ModelError, match="speed_rpm: expected a number > 0"):
        regenerative_loop(sdof, CUT, speed_rpm=-3000.0, width_m=1e-3)
    with pytest.raises(ModelError, match="width_m: expected a number >= 0"):
        is_stable(sdof, CUT, speed_rpm=3000.0, width_m=-1e-3)
    with pytest.raises(ModelError, match="speed_rpm: expected a number > 0"):
        is_stable(sdof, CUT, speed_rpm=0.0, width_m=1e-3)
    with pytest.raises(ModelError, match="source"):
        is_stable([1.0, 2.0], CUT, speed_rpm=3000.0, width_m=1e-3)
    with pytest.raises(ModelError, match="freq_hz: applies to a Structure or StateSpace"):
        regenerative_loop(frf(sdof, [100.0, 200.0]), CUT, speed_rpm=3000.0, width_m=1e-3, freq_hz=[100.0])
