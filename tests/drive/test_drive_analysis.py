"""Loop analysis: margins and steps against python-control, bandwidth, static servo stiffness."""

import warnings

import control
import numpy as np
import pytest
from drive_axis import K_NUT, K_TOOL, LEAD, axis_structure, table_iv_drive
from numpy.testing import assert_allclose

from chatterlab.drive import (
    PI,
    Cascade,
    P,
    analyze_loop,
    closed_drive_loop,
    loop_plant,
    static_stiffness,
    step_response,
    to_control,
)
from chatterlab.dynamics import frf
from chatterlab.errors import ModelError

CONTROLLERS = {"speed": control.tf([0.75 * 0.05, 0.75], [0.05, 0]), "position": control.tf(5.0, 1)}


@pytest.mark.parametrize("loop", ["speed", "position"])
def test_margins_equal_python_control(loop):
    s, drives = axis_structure(), [table_iv_drive()]
    result = analyze_loop(s, drives, "U", loop)
    gm, pm, _, w_pc, w_gc, _ = control.stability_margins(
        CONTROLLERS[loop] * to_control(loop_plant(s, drives, "U", loop))
    )
    assert_allclose(result.gain_margin, gm, rtol=1e-7)
    assert_allclose(result.phase_margin_deg, pm, rtol=1e-7)
    assert_allclose(result.phase_crossover_hz, w_pc / (2 * np.pi), rtol=1e-7)
    assert_allclose(result.gain_crossover_hz, w_gc / (2 * np.pi), rtol=1e-7)
    assert result.stable


def test_current_loop_margin_of_a_first_order_loop():
    # Current loop on a voltage-driven axis is nearly R-L: no phase crossover, so GM is infinite.
    result = analyze_loop(axis_structure(), [table_iv_drive()], "U", "current")
    assert result.gain_margin == np.inf and np.isnan(result.phase_crossover_hz)
    L = (
        0.8
        * (1 + 1 / (0.004 * 2j * np.pi * result.gain_crossover_hz))
        * frf(
            loop_plant(axis_structure(), [table_iv_drive()], "U", "current"),
            [result.gain_crossover_hz],
            method="direct",
        ).values[0, 0, 0]
    )
    assert_allclose(abs(L), 1.0, rtol=1e-9)
    assert_allclose(result.phase_margin_deg, 180 + np.degrees(np.angle(L)), rtol=1e-9)


@pytest.mark.parametrize("loop", ["current", "speed", "position"])
def test_bandwidth_is_the_minus_3_db_point(loop):
    s, drives = axis_structure(), [table_iv_drive()]
    result = analyze_loop(s, drives, "U", loop)
    at = [result.freq_hz[0], result.bandwidth_hz]
    T = frf(closed_drive_loop(s, drives, "U", loop), at, method="direct").values[0, 0]
    assert_allclose(abs(T[1]) / abs(T[0]), 1 / np.sqrt(2), rtol=1e-9)
    assert np.all(np.abs(result.closed_loop[result.freq_hz < result.bandwidth_hz]) >= abs(T[0]) / np.sqrt(2))
    coupled = frf(closed_drive_loop(s, drives, "U", loop), result.freq_hz, method="direct").values[0, 0]
    assert_allclose(result.closed_loop, coupled, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("loop, t_end", [("current", 0.05), ("speed", 0.2), ("position", 2.0)])
def test_step_response_equals_python_control(loop, t_end):
    s, drives = axis_structure(), [table_iv_drive()]
    ours = step_response(s, drives, "U", loop, t_end_s=t_end, n_steps=2000)
    ref = control.forced_response(to_control(closed_drive_loop(s, drives, "U", loop)), ours.t_s, np.ones_like(ours.t_s))
    assert_allclose(ours.y, np.squeeze(ref.outputs), rtol=1e-8, atol=1e-10)
    if loop != "current":  # with the speed loop open the rotor accelerates: back-EMF ramps
        assert_allclose(ours.y[-1], 1.0, rtol=2e-2)  # integral action: no steady-state error
    assert ours.rise_time_s > 0


def test_position_step_of_table_iv_is_first_order_like():
    # r_θ = 5 1/s over a speed loop ~50 times faster: x/x* ≈ 1/(1 + s/5), rise time ln(9)/5 s.
    result = step_response(axis_structure(), [table_iv_drive()], "U", "position", t_end_s=3.0)
    assert_allclose(result.rise_time_s, np.log(9) / 5.0, rtol=0.03)
    assert result.overshoot_percent < 1.0


def test_static_stiffness_of_p_loops_matches_the_formula():
    # P speed and P position loops: the rotor sees τ = -K_Tc r_ω r_θ θ at DC (i = i* with the PI
    # current loop), i.e. k_servo = K_Tc r_ω r_θ (2π/p)² on the slide, in series with nut and tool.
    r_w, r_t = 0.75, 5.0
    drive = table_iv_drive(Cascade(PI(0.8, 0.004), P(r_w), P(r_t)))
    k_servo = 1.5 * 0.4054 * r_w * r_t * (2 * np.pi / LEAD) ** 2
    expected = 1.0 / (1 / k_servo + 1 / K_NUT + 1 / K_TOOL)
    result = static_stiffness(axis_structure(), [drive], "tool.u", low_freq_hz=1e-5)
    assert_allclose(result.servo["U"], k_servo, rtol=1e-12)
    assert_allclose(result.formula, expected, rtol=1e-12)
    assert_allclose(result.proportional_formula, expected, rtol=1e-12)
    assert_allclose(result.at_low_freq, expected, rtol=1e-6)


def test_static_stiffness_with_integral_action():
    # PI speed loop: the rotor angle is held at DC; what remains is nut and tool in series.
    result = static_stiffness(axis_structure(), [table_iv_drive()], "tool.u", low_freq_hz=1e-4)
    clamped = 1.0 / (1 / K_NUT + 1 / K_TOOL)
    assert_allclose(result.formula, clamped, rtol=1e-12)
    assert_allclose(result.at_low_freq, clamped, rtol=1e-3)
    k_servo = 1.5 * 0.4054 * 0.75 * 5.0 * (2 * np.pi / LEAD) ** 2
    assert_allclose(result.proportional_formula, 1.0 / (1 / k_servo + 1 / clamped), rtol=1e-12)


def test_static_stiffness_with_a_linear_scale_holds_the_slide():
    drive = table_iv_drive(feedback="scale", scale_channel="slide.u")
    result = static_stiffness(axis_structure(), [drive], "tool.u")
    assert_allclose(result.formula, K_TOOL, rtol=1e-12)


def test_unstable_loop_is_reported():
    unstable = table_iv_drive(Cascade(PI(0.8, 0.004), PI(50.0, 0.05), P(5.0)))
    with pytest.warns(UserWarning, match="closed speed loop is unstable"):
        assert not analyze_loop(axis_structure(), [unstable], "U", "speed").stable
    with pytest.raises(ModelError, match="unstable"):
        static_stiffness(axis_structure(), [unstable], "tool.u")


def test_bad_analysis_arguments():
    s, drives = axis_structure(), [table_iv_drive()]
    with pytest.raises(ModelError, match="unknown drive"):
        analyze_loop(s, drives, "W", "speed")
    with pytest.raises(ModelError, match="loop"):
        analyze_loop(s, drives, "U", "torque")
    with pytest.raises(ModelError, match="t_end_s"):
        step_response(s, drives, "U", "speed", t_end_s=-1.0)


def test_results_serialise_and_plot(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    s, drives = axis_structure(), [table_iv_drive()]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = analyze_loop(s, drives, "U", "position")
    assert set(result.to_dict()) >= {"gain_margin_db", "phase_margin_deg", "bandwidth_hz"}
    assert len(result.plot()) == 2
    step = step_response(s, drives, "U", "position", t_end_s=2.0)
    step.plot().figure.savefig(tmp_path / "step.png")
    assert (tmp_path / "step.png").stat().st_size > 0
