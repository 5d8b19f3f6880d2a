"""couple(): ports and states, limits (no drive, infinitely stiff drive), python-control references."""

import control
import numpy as np
import pytest
from drive_axis import LEAD, axis_structure, clamped_structure, table_iv_drive
from numpy.testing import assert_allclose

from chatterlab.drive import PI, PMSM, Cascade, FeedDrive, P, closed_drive_loop, couple, loop_plant, to_control
from chatterlab.dynamics import frf, modes
from chatterlab.errors import ModelError

F_HZ = np.logspace(-1, np.log10(3000.0), 80)


def test_ports_and_states_are_named():
    ss = couple(axis_structure(), [table_iv_drive()])
    assert ss.inputs == ("tool.u", "slide.u", "U.position_ref")
    assert ss.outputs == ("tool.u", "slide.u", "U.rotor_speed", "U.current", "U.voltage", "U.position")
    assert ss.states == (
        "rotor.rz", "slide.x", "tool.x", "d(rotor.rz)/dt", "d(slide.x)/dt", "d(tool.x)/dt",
        "U.current", "U.speed.integral", "U.current.integral",
    )  # fmt: skip
    sub = couple(axis_structure(), [table_iv_drive()], inputs=["tool.u"], outputs=["tool.u", "U.current"])
    assert (sub.inputs, sub.outputs) == (("tool.u",), ("tool.u", "U.current"))


def test_without_drives_the_structure_is_reproduced():
    s = axis_structure()
    ours = frf(couple(s, []), F_HZ, method="direct")
    ref = frf(s, F_HZ, method="direct")
    assert ours.inputs == ref.inputs == ("tool.u", "slide.u")
    # the reference solves (K - ω²M + jωD) x = f, ours the first-order (jωI - A) x = B: for this
    # free axis at 0.1 Hz the latter's condition number is ~(ω_max/ω)² ≈ 1e10, hence 1e-8
    assert_allclose(ours.values, ref.values, rtol=1e-8, atol=0)


def _mechanics_ss(s):
    """The axis as python-control system: inputs (F at the tool, rotor torque), outputs (tool, θ, ω)."""
    n = s.n_dof
    Minv = np.linalg.inv(s.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ s.K, -Minv @ s.D]])
    B = np.vstack([np.zeros((n, 2)), Minv @ np.array([[0, 1], [0, 0], [1, 0.0]])])
    C = np.zeros((3, 2 * n))
    C[0, 2], C[1, 0], C[2, n] = 1.0, 1.0, 1.0
    return control.ss(A, B, C, 0, inputs=["F", "tau"], outputs=["ytool", "theta", "omega"], name="mech")


def _pi(K, Ti, inp, out, name):
    return control.tf([K * Ti, K], [Ti, 0], inputs=inp, outputs=out, name=name)


def test_full_cascade_equals_python_control_interconnect():
    """Fig. 2 + Fig. 3 assembled block by block in python-control, independently of couple()."""
    s = axis_structure()
    m = PMSM.paper_table_iv()
    blocks = [
        _mechanics_ss(s),
        control.ss(
            -m.R_s / m.L_s, [[1 / m.L_s, -m.K_E / m.L_s]], 1.0, 0, inputs=["U", "omega"], outputs="i", name="coil"
        ),
        control.tf(m.K_T_total, 1, inputs="i", outputs="tau", name="torque"),
        control.tf(LEAD / (2 * np.pi), 1, inputs="theta", outputs="xm", name="encoder"),
        control.summing_junction(inputs=["xref", "-xm"], output="ex", name="sx"),
        control.tf(5.0 * 2 * np.pi / LEAD, 1, inputs="ex", outputs="wref", name="Cpos"),
        control.summing_junction(inputs=["wref", "-omega"], output="ew", name="sw"),
        _pi(0.75, 0.05, "ew", "iref", "Cspeed"),
        control.summing_junction(inputs=["iref", "-i"], output="ei", name="si"),
        _pi(0.8, 0.004, "ei", "U", "Ccur"),
    ]
    ref = control.interconnect(blocks, inputs=["F", "xref"], outputs=["ytool", "i", "U", "omega"])
    expected = ref.frequency_response(2 * np.pi * F_HZ).complex
    ours = frf(
        couple(s, [table_iv_drive()]),
        F_HZ,
        outputs=["tool.u", "U.current", "U.voltage", "U.rotor_speed"],
        inputs=["tool.u", "U.position_ref"],
    ).values
    for o in range(4):
        for i in range(2):
            scale = np.max(np.abs(expected[o, i]))
            assert_allclose(ours[o, i], expected[o, i], rtol=1e-9, atol=1e-12 * scale)


@pytest.mark.parametrize(
    "loop, controller",
    [
        ("current", control.tf([0.8 * 0.004, 0.8], [0.004, 0])),
        ("speed", control.tf([0.75 * 0.05, 0.75], [0.05, 0])),
        ("position", control.tf(5.0, 1)),
    ],
)
def test_each_closed_loop_equals_python_control_feedback(loop, controller):
    s, drives = axis_structure(), [table_iv_drive()]
    G = to_control(loop_plant(s, drives, "U", loop))
    expected = control.feedback(controller * G, 1).frequency_response(2 * np.pi * F_HZ, squeeze=False).complex[0, 0]
    ours = frf(closed_drive_loop(s, drives, "U", loop), F_HZ, method="direct").values[0, 0]
    assert_allclose(ours, expected, rtol=1e-9, atol=1e-12 * np.max(np.abs(expected)))


def test_to_control_keeps_names_and_response():
    ss = couple(axis_structure(), [table_iv_drive()])
    c = to_control(ss)
    assert c.input_labels == ["tool_u", "slide_u", "U_position_ref"]
    assert c.output_labels == [name.replace(".", "_") for name in ss.outputs]
    expected = c.frequency_response(2 * np.pi * F_HZ).complex
    ours = frf(ss, F_HZ).values
    for o in range(len(ss.outputs)):
        for i in range(len(ss.inputs)):
            assert_allclose(ours[o, i], expected[o, i], rtol=1e-9, atol=1e-9 * np.max(np.abs(expected[o, i])))


def _tool_error(r_current, r_speed, r_position):
    s = axis_structure()
    drive = table_iv_drive(Cascade(P(r_current), P(r_speed), P(r_position)))
    coupled = couple(s, [drive])
    assert modes(coupled).stable
    g = frf(coupled, F_HZ[10:], outputs=["tool.u"], inputs=["tool.u"], method="direct").values[0, 0]
    g0 = frf(clamped_structure(), F_HZ[10:], outputs=["tool.u"], inputs=["tool.u"]).values[0, 0]
    return np.max(np.abs(g - g0) / np.abs(g0))


def test_infinitely_stiff_position_loop_clamps_the_rotor():
    # With fast P loops the drive acts on the rotor as a damper c = K_Tc·r_ω with a spring c·r_θ;
    # the residual rotor motion, hence the tool FRF's deviation from the rotor-clamped structure,
    # falls as 1/r_ω: 6e-5 at r_ω = 1e5 A·s/rad (the nut's torsional stiffness k_n(p/2π)² = 253
    # N·m/rad against c·ω ≈ 4e5 N·m/rad at 1 Hz, times the resonance amplification).
    fine = _tool_error(1e7, 1e5, 1e3)
    coarse = _tool_error(1e6, 1e4, 1e3)
    assert fine < 1e-4
    assert_allclose(coarse / fine, 10.0, rtol=0.05)


def test_table_iv_drive_is_stable_and_softens_the_axis_at_low_frequency():
    s = axis_structure()
    coupled = couple(s, [table_iv_drive()])
    m = modes(coupled)
    assert m.stable and m.n_rigid_body == 0
    g = frf(coupled, [1.0], outputs=["tool.u"], inputs=["tool.u"]).values[0, 0, 0]
    g_clamped = frf(clamped_structure(), [1.0], outputs=["tool.u"], inputs=["tool.u"]).values[0, 0, 0]
    # the servo (≈ 3.6e6 N/m referred to the slide) is far softer than the mechanics (≈ 1.3e8 N/m)
    assert abs(g) > 5 * abs(g_clamped)


def test_unstable_gains_are_flagged_by_modes():
    drive = table_iv_drive(Cascade(PI(0.8, 0.004), PI(50.0, 0.05), P(5.0)))
    assert not modes(couple(axis_structure(), [drive])).stable


def test_scale_feedback_reads_the_slide():
    s = axis_structure()
    drive = table_iv_drive(feedback="scale", scale_channel="slide.u")
    ss = couple(s, [drive], inputs=["tool.u"], outputs=["U.position", "slide.u"])
    g = frf(ss, F_HZ).values
    assert_allclose(g[0, 0], g[1, 0], rtol=1e-13)


@pytest.mark.parametrize(
    "drives, match",
    [
        ([table_iv_drive(), table_iv_drive()], "used twice"),
        ([FeedDrive("U", PMSM.paper_table_iv(), Cascade.paper_table_iv(), "nope", "tool.u", LEAD)], "rotor_dof"),
        ([FeedDrive("U", PMSM.paper_table_iv(), Cascade.paper_table_iv(), "rotor.rz", "tool.w", LEAD)], "axis"),
        (
            [
                table_iv_drive(),
                FeedDrive("W", PMSM.paper_table_iv(), Cascade.paper_table_iv(), "rotor.rz", "tool.u", LEAD),
            ],
            "already driven",
        ),
    ],
)
def test_inconsistent_drives_are_refused(drives, match):
    with pytest.raises(ModelError, match=match):
        couple(axis_structure(), drives)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"lead_m": -0.005}, "lead_m"),
        ({"feedback": "laser"}, "feedback"),
        ({"scale_channel": "slide.u"}, "scale_channel"),
        ({"name": "U.1"}, "name"),
    ],
)
def test_bad_drive_fields_are_refused(kw, match):
    args = dict(
        name="U",
        motor=PMSM.paper_table_iv(),
        cascade=Cascade.paper_table_iv(),
        rotor_dof="rotor.rz",
        axis="tool.u",
        lead_m=LEAD,
    )
    args.update(kw)
    with pytest.raises(ModelError, match=match):
        FeedDrive(**args)


def test_drive_is_transparent_above_its_bandwidth_and_adds_a_servo_mode():
    # Above the ~45 Hz speed-loop bandwidth the rotor is held by its inertia only: the axial mode
    # of the coupled axis is the free-rotor one (472.90 Hz), not the rotor-clamped one (467.4 Hz);
    # below, the closed position/speed loop adds a servo mode on the axis' total reflected inertia.
    coupled = modes(couple(axis_structure(), [table_iv_drive()]))
    free = modes(axis_structure())
    clamped = modes(clamped_structure())
    assert_allclose(coupled.freq_hz[1:], free.freq_hz, rtol=2e-4)
    assert abs(coupled.freq_hz[1] - clamped.freq_hz[0]) > 5.0
    assert 20.0 < coupled.freq_hz[0] < 50.0  # servo mode near the speed-loop bandwidth
