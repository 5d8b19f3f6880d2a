"""The compiled step loop against the numpy reference, and the delayed surface's second-order read.

The numpy loop (``engine="numpy"``) is the reference: the compiled one (numba) must give the same
signals to 1e-12 of each signal's peak on a stable and a growing linear cut, loss of contact,
friction with FOH and ZOH inputs, and both drive limits.  The read of ``s(t − T_d)`` is checked
against a tight ``solve_ivp`` solution of the delay equation (method of steps, the delayed term
from the dense output of the previous revolution).
"""

import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad, solve_ivp

from chatterlab.drive import PMSM, Cascade, FeedDrive, SaturationLimits, couple
from chatterlab.dynamics import Structure
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut
from chatterlab.simulation import GuidewayFriction, RegenerativeCut, _compiled, simulate, simulate_chatter
from chatterlab.simulation.discretize import centred_quadratic_columns
from chatterlab.simulation.saturation import DriveSaturation

pytest.importorskip("numba")

CUT = OrthogonalCut.single(2e9)
F_N, ZETA, K = 100.0, 0.02, 1e7
SPEED_RPM, B_LIM_M = 2700.0, 0.7991e-3  # the SDOF's lobe at 2700 rpm (docs/time-domain.md)


def sdof(direction="y"):
    return Structure.from_modal([F_N], [ZETA], k=[K], directions=(direction,))


def kick(structure, velocity_m_s):
    """Initial state at rest position with a velocity along the tool's only direction."""
    ss = structure.to_state_space()
    return np.array([0.0, velocity_m_s / ss.C[0, 0]])


def linear_cut(factor, interpolation="linear"):
    return RegenerativeCut(CUT, factor * B_LIM_M, SPEED_RPM, loss_of_contact=False, interpolation=interpolation)


def stick_slip_slide():
    from chatterlab.dynamics import Point

    m, k = 10.0, 1e5
    return Structure.from_matrices(
        [[m]],
        [[2 * 0.01 * np.sqrt(k * m)]],
        [[k]],
        dofs=("x",),
        points={"slide": Point("slide", ("u",), np.array([[1.0]]))},
    )


def stribeck(channel):
    return GuidewayFriction(
        channel,
        normal_load_n=1000.0,
        mu=0.10,
        mu_static=0.15,
        stribeck_velocity_m_s=1e-3,
        regularization_velocity_m_s=2e-4,
    )


def saturated_axis(limits):
    """The axis of test_saturation (rotor, nut, slide, tool) with the Table IV drive, stepped by 1 mm."""
    from chatterlab.dynamics import Point

    lead = 0.005
    a = lead / (2 * np.pi)
    nut = np.array([[a * a, -a, 0], [-a, 1, 0], [0, 0, 0.0]])
    tool = np.array([[0, 0, 0], [0, 1, -1], [0, -1, 1.0]])
    structure = Structure.from_matrices(
        np.diag([1.2e-3, 40.0, 5.0]),
        2e3 * nut + 1e3 * tool,
        4e8 * nut + 2e8 * tool,
        dofs=("rotor.rz", "slide.x", "tool.x"),
        points={"tool": Point("tool", ("u",), np.array([[0, 0, 1.0]]))},
    )
    drive = FeedDrive("U", PMSM.paper_table_iv(), Cascade.paper_table_iv(limits=limits), "rotor.rz", "tool.u", lead)
    return couple(structure, [drive]), DriveSaturation(drive)


def _runs():
    """name → keyword arguments of simulate (each run small: the numpy loop takes ~10 µs a step)."""
    ramp = lambda t: 1e5 * 5e-3 * t  # noqa: E731 - a spring pulled at 5 mm/s
    current_limited, current_limit = saturated_axis(SaturationLimits(current_a=1.0))
    voltage_limited, voltage_limit = saturated_axis(
        SaturationLimits(voltage_v=3.0, anti_windup="back_calculation", tracking_time_s=1e-3)
    )
    ref = np.full(4001, 1e-3)
    return {
        "stable cut": dict(system=sdof(), duration_s=0.2, dt_s=2e-5, forces=[linear_cut(0.9)], x0=kick(sdof(), 1e-3)),
        "growing cut, cubic read": dict(
            system=sdof(), duration_s=0.2, dt_s=2e-5, forces=[linear_cut(1.5, "cubic")], x0=kick(sdof(), 1e-3)
        ),
        "friction, FOH input": dict(
            system=stick_slip_slide(), duration_s=0.2, dt_s=1e-5, inputs={"slide.u": ramp}, forces=[stribeck("slide.u")]
        ),
        "friction and a cut, ZOH input": dict(
            system=sdof("u"),
            duration_s=0.1,
            dt_s=1e-5,
            hold="zoh",
            inputs={"tool.u": lambda t: 300.0 * np.sin(2 * np.pi * 80.0 * t)},
            forces=[stribeck("tool.u"), RegenerativeCut(OrthogonalCut.single(2e9, direction="u"), 1e-3, 2700.0, 1e-5)],
        ),
        "current limit, clamping": dict(
            system=current_limited,
            duration_s=0.2,
            dt_s=5e-5,
            inputs={"U.position_ref": ref},
            forces=[current_limit],
        ),
        "voltage limit, back calculation": dict(
            system=voltage_limited,
            duration_s=0.2,
            dt_s=5e-5,
            inputs={"U.position_ref": ref},
            forces=[voltage_limit],
        ),
    }


RUNS = _runs()


@pytest.mark.parametrize("name", list(RUNS))
def test_the_compiled_loop_gives_the_numpy_loop_s_signals(name):
    kwargs = dict(RUNS[name])
    system = kwargs.pop("system")
    reference = simulate(system, engine="numpy", **kwargs)
    compiled = simulate(system, engine="compiled", **kwargs)
    assert (reference.info["engine"], compiled.info["engine"]) == ("numpy", "compiled")
    assert compiled.info["coordinates"] == "dense"  # a small model keeps the dense form
    assert compiled.names == reference.names
    for signal, expected, actual in zip(reference.names, reference.values, compiled.values):
        peak = np.max(np.abs(expected))
        assert_allclose(actual, expected, rtol=0, atol=1e-12 * peak, err_msg=signal)
    if "limit" in name:  # the runs do what they are meant to exercise
        assert 0.0 < np.mean(compiled["U.saturated"]) < 1.0
    if "friction" in name:  # the guideway both sticks and slips
        velocity = next(row for signal, row in zip(compiled.names, compiled.values) if signal.endswith("velocity_m_s"))
        assert np.min(np.abs(velocity)) < 1e-4 < np.max(np.abs(velocity))


def test_loss_of_contact_agrees_across_engines():
    """Wide cut, feed smaller than the disturbance: the tool leaves the cut at once and repeatedly."""
    runs = {
        engine: simulate_chatter(
            sdof(),
            CUT,
            speed_rpm=SPEED_RPM,
            width_m=3 * B_LIM_M,
            duration_s=0.3,
            feed_m=2e-6,
            disturbance_m=5e-6,
            dt_s=2e-5,
            engine=engine,
        )
        for engine in ("numpy", "compiled")
    }
    reference, compiled = runs["numpy"].response, runs["compiled"].response
    assert 0.05 < runs["compiled"].fraction_out_of_cut < 0.95
    for signal, expected, actual in zip(reference.names, reference.values, compiled.values):
        assert_allclose(actual, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)), err_msg=signal)


def test_without_numba_auto_falls_back_and_compiled_is_refused(monkeypatch):
    simulate_module = sys.modules["chatterlab.simulation.simulate"]  # the module, not the function it exports
    monkeypatch.setattr(simulate_module, "numba_available", lambda: False)
    monkeypatch.setattr(_compiled, "numba_available", lambda: False)
    kwargs = dict(duration_s=0.01, dt_s=2e-5, forces=[linear_cut(0.9)], x0=kick(sdof(), 1e-3))
    assert simulate(sdof(), **kwargs).info["engine"] == "numpy"
    with pytest.raises(ModelError, match=r"engine: 'compiled' needs numba \(pip install 'chatterlab\[fast\]'\)"):
        simulate(sdof(), engine="compiled", **kwargs)
    with pytest.raises(ModelError, match="engine: expected 'auto', 'compiled' or 'numpy', got 'fast'"):
        simulate(sdof(), engine="fast", **kwargs)


def test_the_compiled_loop_reports_progress():
    calls = []
    simulate(
        sdof(),
        duration_s=0.05,
        dt_s=2e-5,
        forces=[linear_cut(0.9)],
        x0=kick(sdof(), 1e-3),
        engine="compiled",
        progress=lambda stage, done, total: calls.append((stage, done, total)),
    )
    assert len(calls) == 100 and calls[0] == ("time steps", 0, 2501)
    assert all(b[1] > a[1] for a, b in zip(calls, calls[1:]))


def test_importing_the_simulation_does_not_import_numba():
    code = "import sys, chatterlab.simulation; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_quadratic_read_columns_integrate_a_parabola_exactly():
    """∫₀ʰ e^{a(h−s)} u(s) ds for u(s) = 1, s, s² (through u(−h), u(0), u(h)) against quadrature."""
    a, h = -300.0 + 0.0, 1e-3
    w_prev, w_now, w_next = (float(w[0]) for w in centred_quadratic_columns([[a]], [1.0], h))
    for power in (0, 1, 2):
        exact = quad(lambda s, p=power: np.exp(a * (h - s)) * s**p, 0.0, h, epsabs=0, epsrel=1e-13)[0]
        read = w_prev * (-h) ** power + w_now * 0.0**power + w_next * h**power
        assert_allclose(read, exact, rtol=1e-11, atol=0)


def delay_reference(structure, cut, x0, t):
    """Tight solution (DOP853, rtol 1e-10) of the linear delay equation: one solve per revolution.

    In the cut ``x' = (A − C0·b·b_f c_nᵀ) x + b_f C0·b·y(t − T_d)``, the delayed displacement from
    the dense output of the revolution before (zero before t = 0: the history of a run at rest).
    """
    ss = structure.to_state_space()
    b_f, c_n, k_c, delay = ss.B[:, 0], ss.C[0], cut.stiffness_n_m, cut.delay_s
    A_cut = ss.A - k_c * np.outer(b_f, c_n)
    revolutions, x, start = [], np.asarray(x0, float), 0.0
    while start < t[-1]:
        end = min(start + delay, t[-1])
        before = revolutions[-1].sol if revolutions else None

        def rhs(time, state, before=before):
            delayed = 0.0 if before is None else float(c_n @ before(time - delay))
            return A_cut @ state + b_f * (k_c * delayed)

        sol = solve_ivp(rhs, (start, end), x, method="DOP853", rtol=1e-10, atol=1e-22, dense_output=True)
        revolutions.append(sol)
        x, start = sol.y[:, -1], end
    which = np.minimum((t // delay).astype(int), len(revolutions) - 1)
    return np.array([c_n @ revolutions[j].sol(time) for j, time in zip(which, t)])


@pytest.mark.parametrize("start", ["velocity kick", "displaced"])
def test_the_second_order_read_follows_solve_ivp_in_a_growing_cut(start):
    """Chatter growing 5-fold in 0.6 s: drift ≤ 1e-4 of the peak at dt = 50 µs, falling as h³.

    The linear-in-time read (FOH of the delayed surface) drifted 1.7e-3 here from the velocity
    kick, falling as h².  Displaced by 1 µm from the (resting) history, the surface jumps at
    t = 0; read across the jump the drift was 1.3e-3, falling as h (first order).
    """
    cut = linear_cut(1.1, "cubic")
    ss = sdof().to_state_space()
    x0 = kick(sdof(), 1e-3) if start == "velocity kick" else np.array([1e-6 / ss.C[0, 0], 0.0])
    coarse, fine = (
        simulate(sdof(), duration_s=0.6, dt_s=dt, forces=[cut], x0=x0, engine="compiled")["tool.y"]
        for dt in (5e-5, 2.5e-5)
    )
    t = np.arange(coarse.size) * 5e-5
    reference = delay_reference(sdof(), cut, x0, t)
    peak = np.max(np.abs(reference))
    assert peak > 4 * np.max(np.abs(reference[t < 0.05]))  # it grows
    drift_coarse = np.max(np.abs(coarse - reference)) / peak
    drift_fine = np.max(np.abs(fine[::2] - reference)) / peak
    assert drift_coarse < 1e-4
    assert drift_coarse / drift_fine > 5.5  # here 6.2, approaching h³'s 8; FOH's h² gave 4.0
