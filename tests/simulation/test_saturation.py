"""Drive current and voltage limits in the time domain (the drive's SaturationLimits)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.drive import PMSM, Cascade, FeedDrive, SaturationLimits, couple
from chatterlab.dynamics import Point, Structure
from chatterlab.errors import ModelError
from chatterlab.simulation import simulate
from chatterlab.simulation.saturation import DriveSaturation

LEAD = 0.005  # m/rev
DT = 5e-5
STEP_M = 1e-3  # position command step


def axis_structure() -> Structure:
    """Rotor (θ) — nut spring on x − (p/2π)θ — slide x — tool spring — tool t."""
    a = LEAD / (2 * np.pi)
    nut = np.array([[a * a, -a, 0], [-a, 1, 0], [0, 0, 0.0]])
    tool = np.array([[0, 0, 0], [0, 1, -1], [0, -1, 1.0]])
    M = np.diag([1.2e-3, 40.0, 5.0])
    return Structure.from_matrices(
        M,
        2e3 * nut + 1e3 * tool,
        4e8 * nut + 2e8 * tool,
        dofs=("rotor.rz", "slide.x", "tool.x"),
        points={"tool": Point("tool", ("u",), np.array([[0, 0, 1.0]]))},
    )


def run(limits: SaturationLimits, *, with_limits: bool = True):
    drive = FeedDrive("U", PMSM.paper_table_iv(), Cascade.paper_table_iv(limits=limits), "rotor.rz", "tool.u", LEAD)
    ss = couple(axis_structure(), [drive])
    forces = [DriveSaturation(drive)] if with_limits else []
    ref = np.full(int(round(0.2 / DT)) + 1, STEP_M)
    return drive, simulate(ss, duration_s=0.2, dt_s=DT, inputs={"U.position_ref": ref}, forces=forces)


def test_without_limits_the_run_is_the_linear_one():
    _, linear = run(SaturationLimits(), with_limits=False)
    _, limited = run(SaturationLimits())
    assert np.all(limited["U.saturated"] == 0.0)
    for name in ("tool.u", "U.current", "U.position"):
        assert_allclose(limited[name], linear[name], rtol=0, atol=1e-9 * np.max(np.abs(linear[name])))
    assert_allclose(limited["U.voltage_limited"], linear["U.voltage"], rtol=1e-9, atol=1e-12)


def test_the_current_command_is_clipped_and_the_current_follows():
    _, linear = run(SaturationLimits(), with_limits=False)
    _, limited = run(SaturationLimits(current_a=1.0))
    assert np.max(np.abs(linear["U.current"])) > 1.5  # the unlimited step needs more
    assert np.max(np.abs(limited["U.current_command_limited"])) <= 1.0 + 1e-12
    assert np.max(np.abs(limited["U.current"])) < 1.0
    assert 0.01 < np.mean(limited["U.saturated"]) < 0.5
    # the limited axis still gets there, later
    assert_allclose(limited["U.position"][-1], linear["U.position"][-1], rtol=0.1)


@pytest.mark.parametrize("anti_windup, tracking", [("clamping", None), ("back_calculation", 0.01)])
def test_the_voltage_is_clipped_and_drives_the_coil(anti_windup, tracking):
    drive, r = run(SaturationLimits(voltage_v=3.0, anti_windup=anti_windup, tracking_time_s=tracking))
    volt = r["U.voltage_limited"]
    assert np.max(np.abs(volt)) <= 3.0 + 1e-12 and np.mean(r["U.saturated"]) > 0.01
    # coil: L di/dt = U − R i − K_E ω with the limited voltage (central differences)
    m = drive.motor
    i, w = r["U.current"], r["U.rotor_speed"]
    lhs = m.L_s * (i[2:] - i[:-2]) / (2 * DT)
    rhs = (volt - m.R_s * i - m.K_E * w)[1:-1]
    assert_allclose(lhs, rhs, rtol=0, atol=0.02 * np.max(np.abs(rhs)))


def test_limits_need_the_coupled_system():
    drive = FeedDrive(
        "U",
        PMSM.paper_table_iv(),
        Cascade.paper_table_iv(limits=SaturationLimits(current_a=1.0)),
        "rotor.rz",
        "tool.u",
        LEAD,
    )
    with pytest.raises(ModelError, match="no state 'U.current'"):
        simulate(axis_structure(), duration_s=0.01, dt_s=DT, forces=[DriveSaturation(drive)])
    with pytest.raises(ModelError, match="FeedDrive"):
        DriveSaturation("U")


def test_chatter_of_the_drive_coupled_axis_grows_at_the_exact_root():
    """Structure + feed drive (coupled state space): time-domain growth vs the exact characteristic root."""
    from chatterlab.process import OrthogonalCut, characteristic_roots, lobes
    from chatterlab.simulation import simulate_chatter

    drive = FeedDrive("U", PMSM.paper_table_iv(), Cascade.paper_table_iv(), "rotor.rz", "tool.u", LEAD)
    ss = couple(axis_structure(), [drive])
    cut = OrthogonalCut.single(2e9, direction="u")
    speed = 4800.0
    b = 1.2 * lobes(ss, cut, speed_rpm=(4000.0, 5000.0), n_speeds=201).envelope_at(speed)
    root = characteristic_roots(ss, cut, speed_rpm=speed, width_m=b, point="tool").roots[0]
    run = simulate_chatter(
        ss,
        cut,
        speed_rpm=speed,
        width_m=b,
        feed_m=1e-4,
        duration_s=1.0,
        dt_s=2e-5,
        loss_of_contact=False,
        drives=(drive,),
        resolve_hz=3000.0,
    )
    assert root.real > 0 and not run.stable
    # the next root (474 Hz) is 1.6 1/s to the left: one second lets the rightmost one dominate
    assert_allclose(run.growth.growth_rate_per_s, root.real, rtol=0, atol=0.1)
    assert_allclose(run.growth.freq_hz, abs(root.imag) / (2 * np.pi), rtol=2e-3)
