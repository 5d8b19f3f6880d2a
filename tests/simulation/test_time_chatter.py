"""Regenerative chatter in time against the frequency domain: lobes (eqs. 7–8) and exact roots."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure
from chatterlab.process import OrthogonalCut, characteristic_roots, lobes
from chatterlab.simulation import RegenerativeCut, fit_growth, simulate
from chatterlab.simulation.chatter import simulate_chatter

CUT = OrthogonalCut.single(2e9)
SPEEDS_RPM = (1500.0, 2000.0, 2700.0, 3500.0, 4400.0)
# For the growth rate the rightmost root must dominate within the run: at these speeds the next
# root is more than 1 1/s to its left (at 1500 rpm, 0.9·b_lim, two roots lie 0.11 1/s apart).
GROWTH_SPEEDS_RPM = (2000.0, 2700.0, 3100.0, 3500.0, 4400.0)
F_N, ZETA, K = 100.0, 0.02, 1e7


def sdof():
    return Structure.from_modal([F_N], [ZETA], k=[K], directions=("y",))


def two_mode():
    return Structure.from_modal([100.0, 160.0], [0.02, 0.03], k=[1e7, 1.5e7], directions=("y",))


def envelope(structure, speeds=SPEEDS_RPM):
    diagram = lobes(structure, CUT, speed_rpm=(1000.0, 5000.0), n_speeds=4001, point="tool")
    return diagram.envelope_at(np.array(speeds))


def newton_rightmost_root(b, speed_rpm):
    """Rightmost root of m λ² + c λ + k + C0 b (1 − e^{−λT}) = 0 by Newton from many starts."""
    wn = 2 * np.pi * F_N
    m = K / wn**2
    c = 2 * ZETA * np.sqrt(K * m)
    T = 60.0 / speed_rpm
    kc = CUT.c0 * b
    best = None
    for w0 in np.linspace(0.5 * wn, 2.0 * wn, 40):
        lam = complex(0.0, w0)
        for _ in range(80):
            step = (m * lam**2 + c * lam + K + kc * (1 - np.exp(-lam * T))) / (
                2 * m * lam + c + kc * T * np.exp(-lam * T)
            )
            lam -= step
            if abs(step) < 1e-12 * abs(lam):
                break
        if abs(step) < 1e-9 * abs(lam) and (best is None or lam.real > best.real):
            best = lam
    return complex(best.real, abs(best.imag))  # of a conjugate pair, the one with Im λ > 0


def linear_run(structure, b, speed_rpm, dt_s, duration_s=1.5):
    regen = RegenerativeCut(CUT, b, speed_rpm, loss_of_contact=False, interpolation="cubic")
    x0 = np.zeros(2 * structure.n_dof)
    x0[0] = 1e-6 / np.linalg.norm(structure.point("tool").matrix[0]) if structure.n_dof == 1 else 1e-6
    r = simulate(structure, duration_s=duration_s, dt_s=dt_s, forces=[regen], x0=x0)
    return fit_growth(r.t, r["tool.y"])


@pytest.mark.parametrize("factory", [sdof, two_mode], ids=["sdof", "two-mode"])
def test_linear_runs_decay_below_and_grow_above_the_lobes(factory):
    structure = factory()
    b_lim = envelope(structure)
    assert np.all(np.isfinite(b_lim))
    for speed, b in zip(SPEEDS_RPM, b_lim):
        below = linear_run(structure, 0.9 * b, speed, dt_s=2e-4)
        above = linear_run(structure, 1.1 * b, speed, dt_s=2e-4)
        assert below.growth_rate_per_s < -0.1, (speed, below)
        assert above.growth_rate_per_s > 0.1, (speed, above)


def test_sdof_growth_rate_matches_the_rightmost_characteristic_root():
    b_lim = envelope(sdof(), GROWTH_SPEEDS_RPM)
    for speed, b_l in zip(GROWTH_SPEEDS_RPM, b_lim):
        for factor in (0.9, 1.1):
            b = factor * b_l
            roots = characteristic_roots(sdof(), CUT, speed_rpm=speed, width_m=b, point="tool").roots
            # conjugate pairs: compare the root with Im λ > 0
            root = complex(roots[0].real, abs(roots[0].imag))
            assert root.real - roots[1].real > 1.0
            check = newton_rightmost_root(b, speed)
            assert_allclose(root, check, rtol=1e-8)
            fit = linear_run(sdof(), b, speed, dt_s=1e-4)
            assert_allclose(fit.growth_rate_per_s, root.real, rtol=0, atol=0.05)
            assert_allclose(fit.freq_hz, root.imag / (2 * np.pi), rtol=2e-3)


def test_the_step_error_of_the_growth_rate_shrinks_with_the_step():
    b = 1.1 * envelope(sdof())[2]
    root = newton_rightmost_root(b, SPEEDS_RPM[2]).real
    errors = [abs(linear_run(sdof(), b, SPEEDS_RPM[2], dt_s=h).growth_rate_per_s - root) for h in (4e-4, 2e-4, 1e-4)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] / errors[2] > 2.5  # close to second order


def test_with_loss_of_contact_an_unstable_cut_settles_to_bounded_chatter():
    b = 1.1 * envelope(sdof())[2]
    linear = simulate_chatter(
        sdof(), CUT, speed_rpm=SPEEDS_RPM[2], width_m=b, feed_m=1e-4, duration_s=3.0, loss_of_contact=False
    )
    bounded = simulate_chatter(sdof(), CUT, speed_rpm=SPEEDS_RPM[2], width_m=b, feed_m=1e-4, duration_s=3.0)
    assert linear.growth.growth_rate_per_s > 3.0 and not linear.stable
    assert not bounded.stable
    assert abs(bounded.growth.growth_rate_per_s) < 0.05  # a limit cycle
    assert 0.05 < bounded.fraction_out_of_cut < 0.5
    # the tool leaves the cut once the vibration exceeds the chip: amplitude of the order of the feed
    assert 1e-4 * 0.3 < bounded.chatter_amplitude_m < 1e-4 * 3
    assert bounded.max_amplitude_m < 0.01 * linear.max_amplitude_m
    summary = bounded.to_dict()
    for key in ("growth_rate_per_s", "chatter_freq_hz", "stable", "max_amplitude_m", "fraction_out_of_cut"):
        assert key in summary


def test_a_stable_cut_stays_stable_with_loss_of_contact():
    b = 0.9 * envelope(sdof())[2]
    run = simulate_chatter(sdof(), CUT, speed_rpm=SPEEDS_RPM[2], width_m=b, feed_m=1e-4, duration_s=1.5)
    assert run.stable and run.fraction_out_of_cut == 0.0
    assert run.growth.growth_rate_per_s < 0


def test_a_run_that_dies_out_into_rounding_is_judged_before_it_did():
    """A strongly damped cut decays to rounding noise long before the end of a long run."""
    b = 0.3 * envelope(sdof())[2]
    short = simulate_chatter(sdof(), CUT, speed_rpm=SPEEDS_RPM[2], width_m=b, feed_m=1e-4, duration_s=1.0)
    long = simulate_chatter(sdof(), CUT, speed_rpm=SPEEDS_RPM[2], width_m=b, feed_m=1e-4, duration_s=6.0)
    assert long.stable and short.stable
    assert long.growth.window_s[1] < 3.0
    assert_allclose(long.growth.growth_rate_per_s, short.growth.growth_rate_per_s, rtol=0, atol=0.05)


def test_loss_of_contact_without_a_chip_is_refused():
    from chatterlab.errors import ModelError

    with pytest.raises(ModelError, match="feed_m: loss of contact needs a chip"):
        simulate_chatter(sdof(), CUT, speed_rpm=SPEEDS_RPM[2], width_m=1e-4, feed_m=0.0, duration_s=0.1)
