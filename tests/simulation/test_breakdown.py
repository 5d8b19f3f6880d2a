"""Numerical breakdown of a time simulation: the cut's stiffness must be resolved, overflow is no verdict.

One mode at the tool (examples/sdof_model.toml): f_n = 150 Hz, ζ = 0.03, k = 2e7 N/m, C0 = 2e9 N/m².
In the cut the stiffness C0·b adds to k: the mode moves to f_n·sqrt(1 + C0·b/k) — 4745 Hz at
b = 1e4 mm, 150 kHz at 1e7 mm, 1.5 MHz at 1e9 mm — which the step must resolve.
"""

import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab import _limits
from chatterlab.cli import main
from chatterlab.dynamics import Structure
from chatterlab.errors import ConfigError, ModelError
from chatterlab.process import OrthogonalCut, characteristic_roots
from chatterlab.simulation import RegenerativeCut, simulate
from chatterlab.simulation.chatter import default_step, simulate_chatter

MODEL = Path(__file__).resolve().parents[2] / "examples" / "sdof_model.toml"
F_N, ZETA, K, C0 = 150.0, 0.03, 2e7, 2e9
CUT = OrthogonalCut.single(C0)


def sdof():
    return Structure.from_modal([F_N], [ZETA], k=[K], directions=("y",))


def damped_in_cut_hz(width_m):
    """Damped frequency of the mode with the cut's stiffness added: m ÿ + c ẏ + (k + C0 b) y = 0."""
    wn = 2 * np.pi * F_N
    m = K / wn**2
    c = 2 * ZETA * np.sqrt(K * m)
    w_cut = np.sqrt((K + C0 * width_m) / m)
    zeta_cut = c / (2 * m * w_cut)
    return w_cut * np.sqrt(1 - zeta_cut**2) / (2 * np.pi)


def free_damped_hz():
    return F_N * np.sqrt(1 - ZETA**2)


def test_default_step_resolves_the_mode_in_the_cut():
    for width_m in (5e-4, 10.0):
        regen = RegenerativeCut(CUT, width_m, 3000.0)
        assert_allclose(default_step(sdof(), 3000.0, cut=regen), 1 / (40 * damped_in_cut_hz(width_m)), rtol=1e-9)
    # without the cut: the free mode, as before
    assert_allclose(default_step(sdof(), 3000.0), 1 / (40 * free_damped_hz()), rtol=1e-9)


@pytest.mark.parametrize("width_mm", [1e4, 1e7, 1e9])
def test_absurd_widths_at_the_free_modes_step_are_refused(width_mm):
    """The step that resolves the free mode (the old default) puts the cut's mode above Nyquist."""
    old_default = 1 / (40 * free_damped_hz())
    f_cut = damped_in_cut_hz(1e-3 * width_mm)
    assert f_cut > 0.5 / old_default  # beyond the Nyquist frequency of that step
    expected = (
        rf"--dt {old_default:g} s does not resolve the mode at {f_cut:.4g} Hz in the cut "
        rf"\(C0·b = {C0 * 1e-3 * width_mm:.3g} N/m at --width-mm {width_mm:g}\), above the step's Nyquist "
        rf"frequency {0.5 / old_default:.4g} Hz"
    ).replace("+", r"\+")
    with pytest.raises(ModelError, match=expected):
        simulate_chatter(sdof(), CUT, speed_rpm=3000, width_m=1e-3 * width_mm, duration_s=0.5, dt_s=old_default)


@pytest.mark.filterwarnings("ignore:--width-mm .* times above a 1 mm chip:UserWarning")  # absurd on purpose
@pytest.mark.parametrize("width_mm", [1e7, 1e9])
def test_absurd_widths_at_their_own_step_need_too_many_steps(width_mm, capsys):
    """At a step that resolves the cut, 2 s of a 150 kHz (1.5 MHz) mode is 1.2e7 (1.2e8) steps: refused."""
    f_cut = damped_in_cut_hz(1e-3 * width_mm)
    n_steps = np.ceil(2.0 * 40 * f_cut) + 1
    assert main(["simulate", "--model", str(MODEL), "--speed-rpm", "3000", "--width-mm", f"{width_mm:g}"]) == 2
    err = capsys.readouterr().err
    assert f"40 steps per period of the mode at {f_cut:.4g} Hz in the cut" in err
    assert f"--width-mm {width_mm:g}" in err
    found = float(re.search(r": ([0-9.e+]+) steps ≈", err).group(1))
    assert_allclose(found, n_steps, rtol=1e-3)
    assert found > _limits.STEP_LIMIT


def test_a_wide_cut_at_the_default_step_grows_at_the_characteristic_root():
    """b = 1 m: the cut's mode at 1507 Hz, resolved by the default step, grows at the exact rightmost root.

    (The step of the free mode gave 161.6 1/s instead of 176.4 1/s.)"""
    root = characteristic_roots(sdof(), CUT, speed_rpm=3380, width_m=1.0, point="tool").roots[0]
    run = simulate_chatter(sdof(), CUT, speed_rpm=3380, width_m=1.0, duration_s=0.5, loss_of_contact=False)
    assert_allclose(run.growth.growth_rate_per_s, root.real, rtol=0, atol=0.5)
    assert_allclose(run.growth.freq_hz, abs(root.imag) / (2 * np.pi), rtol=2e-3)


@pytest.mark.filterwarnings("ignore:--width-mm .* times above a 1 mm chip:UserWarning")  # absurd on purpose
def test_overflow_is_a_breakdown_not_a_verdict(capsys):
    """The linear cut at b = 1 m grows at σ = 176.4 1/s from 1 µm: it passes sqrt(float max) ≈ 1.3e154 m
    after ln(1.3e154/1e-6)/σ ≈ 2.09 s — refused then, instead of a growth fit of overflowed numbers."""
    sigma = characteristic_roots(sdof(), CUT, speed_rpm=3380, width_m=1.0, point="tool").roots[0].real
    t_expected = np.log(np.sqrt(np.finfo(float).max) / 1e-6) / sigma
    with pytest.raises(ModelError, match=r"--width-mm 1000 at the default step .*numerical breakdown at t = ") as info:
        simulate_chatter(sdof(), CUT, speed_rpm=3380, width_m=1.0, duration_s=3.0, loss_of_contact=False)
    t_found = float(re.search(r"breakdown at t = ([0-9.]+) s", str(info.value)).group(1))
    assert_allclose(t_found, t_expected, rtol=0.03)
    # the same run through simulate() itself: a ModelError naming the width and the step
    regen = RegenerativeCut(CUT, 1.0, 3380.0, loss_of_contact=False)
    with pytest.raises(ModelError, match=r"numerical breakdown of the cut at width b = 1 m .* with the step 1e-05 s"):
        simulate(sdof(), duration_s=3.0, dt_s=1e-5, forces=[regen], x0=[1e-6, 0.0])
    # on the command line: one line, exit 2
    assert (
        main(
            [
                "simulate",
                "--model",
                str(MODEL),
                "--speed-rpm",
                "3380",
                "--width-mm",
                "1000",
                "--duration",
                "3",
                "--no-loss-of-contact",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert "numerical breakdown" in err and "\n" not in err and "Traceback" not in err


def test_ordinary_widths_keep_their_verdict():
    stable = simulate_chatter(sdof(), CUT, speed_rpm=3000, width_m=0.5e-3, duration_s=0.5)
    chatter = simulate_chatter(sdof(), CUT, speed_rpm=3380, width_m=1.0e-3, duration_s=1.0)
    assert stable.stable and not chatter.stable
    # b = 0.5 mm raises the mode by 2.5 %, so the default step is 2.5 % shorter than the free mode's
    assert_allclose(stable.response.dt_s, 0.5 / np.ceil(0.5 * 40 * damped_in_cut_hz(0.5e-3)), rtol=1e-12)


def test_limits_can_be_switched_off(monkeypatch):
    monkeypatch.setattr(_limits, "STEP_LIMIT", 100)
    with pytest.raises(ConfigError, match=r"--duration 0.05 s at --dt 0.0001 s: 501 steps ≈ .* the limit of 100 steps"):
        simulate_chatter(sdof(), CUT, speed_rpm=3000, width_m=0.5e-3, duration_s=0.05, dt_s=1e-4)
    monkeypatch.setenv("CHATTERLAB_NO_LIMITS", "1")
    run = simulate_chatter(sdof(), CUT, speed_rpm=3000, width_m=0.5e-3, duration_s=0.05, dt_s=1e-4)
    assert run.response.t.size == 501
