"""Ziegler–Nichols: ultimate gain and period on plants with known values, the ZN table, the cascade."""

import numpy as np
import pytest
from drive_axis import axis_structure, table_iv_drive
from numpy.testing import assert_allclose
from scipy import optimize

from chatterlab.drive import (
    PI,
    PID,
    P,
    UltimateGain,
    compare_with_table_iv,
    couple,
    loop_plant,
    tune_cascade,
    ultimate_gain,
    ziegler_nichols,
)
from chatterlab.drive.loops import siso_response
from chatterlab.dynamics import StateSpace, modes
from chatterlab.errors import ModelError


def _third_order():
    """1/(s+1)³ in controllable canonical form."""
    A = np.array([[-3.0, -3.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return StateSpace(A, [[1.0], [0.0], [0.0]], [[0.0, 0.0, 1.0]], [[0.0]])


def test_ultimate_gain_of_third_order_lag():
    # 1/(1 + jω)³ is real and negative at ω = √3, where it equals -1/8: K_u = 8, T_u = 2π/√3.
    result = ultimate_gain(_third_order())
    assert_allclose(result.K_u, 8.0, rtol=1e-10)
    assert_allclose(result.T_u_s, 2 * np.pi / np.sqrt(3.0), rtol=1e-10)
    assert_allclose(result.omega_u, np.sqrt(3.0), rtol=1e-10)


def test_ultimate_gain_with_loop_delay():
    # e^{-sτ}/(s+1): phase -atan ω - ωτ = -π at ω_u, and K_u = sqrt(1 + ω_u²).
    tau = 0.1
    lag = StateSpace([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    w_u = optimize.brentq(lambda w: np.arctan(w) + w * tau - np.pi, 1.0, 100.0, xtol=1e-14)
    result = ultimate_gain(lag, delay_s=tau)
    assert_allclose(result.K_u, np.sqrt(1 + w_u**2), rtol=1e-9)
    assert_allclose(result.T_u_s, 2 * np.pi / w_u, rtol=1e-9)
    with pytest.raises(ModelError, match="no finite K_u"):
        ultimate_gain(lag)


def test_ziegler_nichols_table():
    u = UltimateGain(K_u=8.0, T_u_s=2.4)
    assert ziegler_nichols(u, "P") == P(4.0)
    pi = ziegler_nichols(u, "PI")
    assert_allclose([pi.K, pi.T_i], [3.6, 2.0], rtol=1e-14)
    pid = ziegler_nichols(u, "PID", N=12.0)
    assert isinstance(pid, PID)
    assert_allclose([pid.K, pid.T_i, pid.T_d, pid.N], [4.8, 1.2, 0.3, 12.0], rtol=1e-14)
    with pytest.raises(ModelError, match="kind"):
        ziegler_nichols(u, "PD")


def test_cascade_tuning_inside_out_on_the_coupled_axis():
    s, drives = axis_structure(), [table_iv_drive()]
    tau = 2.5e-4
    tuning = tune_cascade(s, drives, "U", delay_s=tau)
    assert isinstance(tuning.cascade.current, PI) and isinstance(tuning.cascade.position, P)
    # each K_u puts its loop exactly on the critical point: K_u·G(jω_u)·e^{-jω_u τ} = -1, with
    # the loops inside it tuned and closed
    for loop in ("current", "speed", "position"):
        u = tuning.ultimate[loop]
        plant = loop_plant(s, [table_iv_drive(tuning.cascade.opened_from(loop))], "U", loop)
        G = siso_response(plant, 1j * u.omega_u)
        assert_allclose(u.K_u * G * np.exp(-1j * u.omega_u * tau), -1.0, rtol=1e-8, atol=1e-8)
    assert tuning.stable == (modes(couple(s, [table_iv_drive(tuning.cascade)])).max_real_part < 0)


def test_position_loop_ultimate_gain_separates_stable_from_unstable():
    s = axis_structure()
    drives = [table_iv_drive()]
    u = ultimate_gain(loop_plant(s, drives, "U", "position"))
    for factor, stable in ((0.97, True), (1.03, False)):
        drive = table_iv_drive(drives[0].cascade.with_controller("position", P(factor * u.K_u)))
        assert modes(couple(s, [drive])).stable is stable


def test_ideal_current_loop_has_no_ultimate_gain():
    with pytest.raises(ModelError, match="current loop.*no finite K_u"):
        tune_cascade(axis_structure(), [table_iv_drive()], "U")


def test_comparison_with_table_iv_lists_every_constant():
    rows = compare_with_table_iv(axis_structure(), [table_iv_drive()], "U", delay_s=2.5e-4)
    assert [(r["loop"], r["constant"]) for r in rows] == [
        ("current", "K"), ("current", "T_i"), ("speed", "K"), ("speed", "T_i"), ("position", "K"),
    ]  # fmt: skip
    assert [r["table_iv"] for r in rows] == [0.8, 0.004, 0.75, 0.05, 5.0]
    for r in rows:
        assert_allclose(r["ratio"], r["ziegler_nichols"] / r["table_iv"], rtol=1e-14)
    assert_allclose(rows[0]["ziegler_nichols"], 0.45 * rows[0]["K_u"], rtol=1e-14)
    assert_allclose(rows[1]["ziegler_nichols"], rows[1]["T_u_s"] / 1.2, rtol=1e-14)
    assert_allclose(rows[4]["ziegler_nichols"], 0.5 * rows[4]["K_u"], rtol=1e-14)


def test_bad_tuning_arguments():
    with pytest.raises(ModelError, match="delay_s"):
        ultimate_gain(_third_order(), delay_s=-1.0)
    with pytest.raises(ModelError, match="kinds"):
        tune_cascade(axis_structure(), [table_iv_drive()], "U", kinds={"torque": "PI"}, delay_s=1e-4)
    two_in = StateSpace(np.eye(2) * -1.0, np.eye(2), np.eye(2), np.zeros((2, 2)))
    with pytest.raises(ModelError, match="one-input"):
        ultimate_gain(two_in)
    assert PI(1.0, 1.0).dc_gain == np.inf
