"""PMSM (eq. 9, Table IV), P/PI/PID controllers and the cascade's data."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.drive import PI, PID, PMSM, Cascade, FeedDrive, P, SaturationLimits, couple
from chatterlab.dynamics import Structure, frf
from chatterlab.errors import ModelError


def test_table_iv_values_and_eq9():
    m = PMSM.paper_table_iv()
    assert (m.R_s, m.L_s, m.K_E, m.K_T, m.p_p) == (1.5, 13.3e-3, 0.4444, 0.4054, 3)
    assert_allclose(m.K_T_total, 1.5 * 0.4054, rtol=1e-15)
    assert_allclose(m.electrical_time_constant, 13.3e-3 / 1.5, rtol=1e-15)
    assert_allclose(m.electrical_freq_hz(3000.0), 150.0, rtol=1e-15)  # 3 pole pairs at 50 rev/s


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("R_s", -1.5, "PMSM.R_s"),
        ("L_s", 0.0, "PMSM.L_s"),
        ("J", -1e-4, "PMSM.J"),
        ("p_p", 0, "p_p"),
        ("p_p", 2.5, "p_p"),
    ],
)
def test_bad_motor_parameters_are_refused(field, value, match):
    params = dict(R_s=1.5, L_s=13.3e-3, K_E=0.4444, K_T=0.4054, p_p=3, J=1e-3)
    params[field] = value
    with pytest.raises(ModelError, match=match):
        PMSM(**params)


def _voltage_driven_rotor(J):
    """A free rotor (one DOF) driven by the motor with every loop open: input is the voltage."""
    rotor = Structure.from_matrices([[J]], [[0.0]], [[0.0]], dofs=["rotor.rz"])
    drive = FeedDrive("M", PMSM.paper_table_iv(J=J), Cascade(current=None), "rotor.rz", "rotor.rz", 0.005)
    return couple(rotor, [drive])


def test_motor_transfer_functions_match_hand_derivation():
    # L di/dt = U - R i - K_E ω and J dω/dt = K_Tc i give, with Δ = L J s² + R J s + K_E K_Tc,
    # ω/U = K_Tc/Δ and i/U = J s/Δ.
    J = 2.0e-3
    R, L, KE, KTc = 1.5, 13.3e-3, 0.4444, 1.5 * 0.4054
    f = np.logspace(-1, 4, 60)
    s = 2j * np.pi * f
    delta = L * J * s**2 + R * J * s + KE * KTc
    system = _voltage_driven_rotor(J)
    assert system.inputs == ("rotor.rz", "M.voltage_ref")
    g = frf(system, f, outputs=["M.rotor_speed", "M.current", "M.voltage"], inputs=["M.voltage_ref"], method="direct")
    assert_allclose(g.values[0, 0], KTc / delta, rtol=1e-10)
    assert_allclose(g.values[1, 0], J * s / delta, rtol=1e-10)
    assert_allclose(g.values[2, 0], 1.0, rtol=1e-14)
    w_u, i_u = PMSM.paper_table_iv(J=0.5e-3).voltage_transfer(s, load_inertia=1.5e-3)
    assert_allclose(w_u, KTc / delta, rtol=1e-12)
    assert_allclose(i_u, J * s / delta, rtol=1e-12)


@pytest.mark.parametrize("controller", [P(2.0), PI(0.75, 0.05), PID(1.2, 0.02, 0.004, N=8.0)])
def test_controller_state_space_equals_its_transfer_function(controller):
    A, B, C, D = controller.state_space()
    s = 2j * np.pi * np.array([0.3, 7.0, 150.0, 4000.0])
    ss = np.array([(C @ np.linalg.solve(x * np.eye(A.shape[0]) - A, B) + D)[0, 0] if A.size else D[0, 0] for x in s])
    assert_allclose(ss, controller.response(s), rtol=1e-12)
    assert A.shape[0] == len(controller.state_names)


def test_pid_textbook_form():
    K, Ti, Td, N = 1.2, 0.02, 0.004, 8.0
    s = 2j * np.pi * 50.0
    expected = K * (1 + 1 / (Ti * s) + Td * s / (1 + Td * s / N))
    assert_allclose(PID(K, Ti, Td, N).response(s), expected, rtol=1e-14)
    assert PI(1.0, 1.0).dc_gain == np.inf and P(3.0).dc_gain == 3.0


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda: PI(0.75, 0.0), "PI.T_i"),
        (lambda: PI(-0.75, 0.05), "PI.K"),
        (lambda: PID(1.0, 0.1, 0.0), "PID.T_d"),
        (lambda: P(float("nan")), "P.K"),
        (lambda: Cascade(current=None, speed=PI(1.0, 0.1)), "outer loop"),
        (lambda: Cascade(current="PI"), "Cascade.current"),
        (lambda: SaturationLimits(current_a=-3.0), "current_a"),
        (lambda: SaturationLimits(anti_windup="back_calculation"), "tracking_time_s"),
        (lambda: SaturationLimits(anti_windup="none"), "anti_windup"),
    ],
)
def test_bad_controllers_and_limits_are_refused(build, match):
    with pytest.raises(ModelError, match=match):
        build()


def test_table_iv_cascade_and_limits_as_data():
    c = Cascade.paper_table_iv(limits=SaturationLimits(current_a=20.0, voltage_v=300.0))
    assert c.to_dict()["current"] == {"kind": "PI", "K": 0.8, "T_i": 0.004}
    assert c.to_dict()["speed"] == {"kind": "PI", "K": 0.75, "T_i": 0.05}
    assert c.to_dict()["position"] == {"kind": "P", "K": 5.0}
    assert c.reference_input == "position_ref" and c.opened_from("speed").reference_input == "current_ref"
    d = FeedDrive("U", PMSM.paper_table_iv(), c, "rotor.rz", "tool.u", 0.005)
    limits = d.saturation_limits()
    assert (limits.current_a, limits.voltage_v, limits.anti_windup) == (20.0, 300.0, "clamping")
