"""Friction only dissipates; the loss-of-contact and surface-memory logic of the cut; bad input."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut
from chatterlab.simulation import GuidewayFriction, RegenerativeCut, simulate
from chatterlab.simulation.forces import GRAVITY_M_S2, delay_weights

K = 1e7
F_N = 100.0
M = K / (2 * np.pi * F_N) ** 2


def undamped(direction="u"):
    return Structure.from_modal([F_N], [0.0], k=[K], directions=(direction,))


def test_stribeck_curve_values_and_sign():
    fr = GuidewayFriction(
        "tool.u",
        normal_load_n=1000.0,
        mu=0.1,
        mu_static=0.2,
        stribeck_velocity_m_s=1e-3,
        regularization_velocity_m_s=1e-5,
        viscous_n_s_m=50.0,
    )
    assert_allclose(fr.force(1.0), -100.0 - 50.0, rtol=1e-12)  # far above v_St: Coulomb + viscous
    assert_allclose(fr.force(-1.0), 150.0, rtol=1e-12)
    assert_allclose(fr.force(1e-3), -(100.0 + 100.0 * np.exp(-1.0)) - 0.05, rtol=1e-12)
    v = np.linspace(-0.1, 0.1, 20001)
    assert np.all(fr.force(v) * v <= 0.0)
    law = fr.force_law()  # the scalar form used in the step loop
    assert_allclose([law(x) for x in v[::500]], fr.force(v[::500]), rtol=1e-14, atol=1e-12)
    assert fr.max_damping_n_s_m == pytest.approx(200.0 / 1e-5 + 50.0)
    pre = GuidewayFriction.from_preload("tool.u", preload_n=500.0, supported_mass_kg=20.0, mu=0.1)
    assert_allclose(pre.normal_load_n, 500.0 + 20.0 * GRAVITY_M_S2, rtol=1e-15)


def test_friction_only_dissipates_energy():
    """Free vibration of an undamped oscillator with friction: the energy balance closes and never grows."""
    fr = GuidewayFriction("tool.u", normal_load_n=100.0, mu=0.2, mu_static=0.3, regularization_velocity_m_s=1e-3)
    r = simulate(undamped(), duration_s=0.3, dt_s=2e-5, forces=[fr], x0=[20e-6, 0.0])
    x, vel, force = r["tool.u"], r["friction[tool.u].velocity_m_s"], r["friction[tool.u].force_n"]
    energy = 0.5 * M * vel**2 + 0.5 * K * x**2
    # the held force does exactly F_k·(x_{k+1} − x_k) of work over step k
    work = np.concatenate([[0.0], np.cumsum(force[:-1] * np.diff(x))])
    assert_allclose(energy - energy[0], work, rtol=0, atol=1e-9 * energy[0])
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    # Coulomb decay: the amplitude drops by 4 F_C/k per cycle while sliding
    assert energy[-1] < 1e-3 * energy[0]


def test_smooth_coulomb_amplitude_decays_linearly():
    fr = GuidewayFriction("tool.u", normal_load_n=100.0, mu=0.1, regularization_velocity_m_s=1e-5)
    r = simulate(undamped(), duration_s=0.02, dt_s=2e-6, forces=[fr], x0=[20e-6, 0.0], on_coarse="substep")
    x = r["tool.u"]
    trough = np.min(x[r.t < 0.006])  # half a period later
    assert_allclose(trough, -(20e-6 - 2 * fr.coulomb_force_n / K), rtol=2e-3)


def _cut_run(feed_m, loss_of_contact=True):
    cut = OrthogonalCut.single(2e9)
    regen = RegenerativeCut(cut, 1.5e-3, 3000.0, feed_m, loss_of_contact=loss_of_contact)  # T_d = 200 steps
    s = Structure.from_modal([F_N], [0.02], k=[K], directions=("y",))
    # a hard knock away from the workpiece makes the tool leave the cut
    r = simulate(s, duration_s=0.3, dt_s=1e-4, forces=[regen], x0=[0.0, 0.5])
    return regen, r


def test_loss_of_contact_and_the_surface_memory_rule():
    feed = 20e-6
    regen, r = _cut_run(feed)
    y, s, chip, force, contact = (
        r[n] for n in ("tool.y", "cut.surface_m", "cut.chip_thickness_m", "cut.force_n", "cut.in_cut")
    )
    steady = regen.stiffness_n_m * feed / K  # before t = 0: the surface of the steady cut, static deflection
    delayed = np.concatenate([np.full(200, steady), s[:-200]])  # s(t − T_d)
    assert_allclose(chip, -feed + y - delayed, rtol=0, atol=1e-18)
    out = contact < 0.5
    assert 0.05 < np.mean(out) < 0.9
    assert np.all(force[out] == 0.0) and np.all(chip[out] >= 0.0)
    assert_allclose(force[~out], -regen.stiffness_n_m * chip[~out], rtol=1e-12)
    assert np.all(force >= 0.0)  # the cut only pushes
    # surface memory: the tool cuts the surface it passes, or the old one stays (advanced by the feed)
    assert_allclose(s, np.minimum(y, delayed + feed), rtol=0, atol=1e-18)


def test_without_loss_of_contact_the_force_pulls_and_the_surface_is_the_tool_path():
    regen, r = _cut_run(20e-6, loss_of_contact=False)
    assert np.all(r["cut.in_cut"] == 1.0)
    assert np.min(r["cut.force_n"]) < 0.0
    assert_allclose(r["cut.surface_m"], r["tool.y"], rtol=0, atol=0)


def test_delay_stencils_interpolate_exactly():
    """Σ_j w_j s[k − lag − j] reads s at k − T_d/h: exact for lines (linear) and cubics (cubic)."""
    k, D = 50, 10.25
    steps = np.arange(60.0)
    for kind, poly in (("linear", lambda i: 3.0 * i - 2.0), ("cubic", lambda i: 0.01 * i**3 - i**2 + 2.0)):
        lag, w = delay_weights(D, kind)
        samples = poly(steps)
        value = w @ samples[k - lag - np.arange(w.size)]
        assert_allclose(value, poly(k - D), rtol=1e-12)
    assert delay_weights(D, "linear")[0] == 10


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(duration_s=-1.0, dt_s=1e-4), "duration_s"),
        (dict(duration_s=0.1, dt_s=0.0), "dt_s"),
        (dict(duration_s=0.1, dt_s=0.2), "longer than duration_s"),
        (dict(duration_s=0.1, dt_s=1e-4, inputs={"spindle.u": np.zeros(1001)}), "unknown input 'spindle.u'"),
        (dict(duration_s=0.1, dt_s=1e-4, inputs={"tool.u": np.zeros(10)}), "expected 1001 samples"),
        (dict(duration_s=0.1, dt_s=1e-4, x0=[0.0]), "x0: expected 2 states"),
        (dict(duration_s=0.1, dt_s=1e-4, hold="cubic"), "hold"),
    ],
)
def test_bad_simulation_input_is_refused(kwargs, match):
    with pytest.raises(ModelError, match=match):
        simulate(undamped(), **kwargs)


def test_bad_force_elements_are_refused():
    cut = OrthogonalCut.single(2e9, direction="u")
    with pytest.raises(ModelError, match="speed_rpm"):
        RegenerativeCut(cut, 1e-3, -100.0)
    with pytest.raises(ModelError, match="width_m"):
        RegenerativeCut(cut, 0.0, 1000.0)
    with pytest.raises(ModelError, match="mu_static"):
        GuidewayFriction("tool.u", normal_load_n=10.0, mu=0.2, mu_static=0.1)
    with pytest.raises(ModelError, match="unknown input 'spindle.u'"):
        simulate(undamped(), duration_s=0.1, dt_s=1e-4, forces=[RegenerativeCut(cut, 1e-3, 1000.0, point="spindle")])
    with pytest.raises(ModelError, match="unknown output 'slide.u'"):
        simulate(
            undamped(), duration_s=0.1, dt_s=1e-4, forces=[GuidewayFriction("slide.u", normal_load_n=10.0, mu=0.1)]
        )


def test_a_step_too_coarse_is_refused_or_substepped():
    cut = RegenerativeCut(OrthogonalCut.single(2e9, direction="u"), 1e-4, 3000.0)
    # the binding mode is the one in the cut, stiffened by C0·b = 2e5 N/m: f_n·sqrt(1 + C0·b/k) = 100.995 Hz
    with pytest.raises(
        ModelError, match=r"too coarse for the mode at 100.995 Hz \(ζ = 0\) in the cut \(C0·b = 2e\+05 N/m"
    ):
        simulate(undamped(), duration_s=0.1, dt_s=2e-3, forces=[cut])
    with pytest.raises(ModelError, match=r"too coarse for the delay"):
        simulate(undamped(), duration_s=0.1, dt_s=1e-4, forces=[RegenerativeCut(cut.cut, 1e-4, 400000.0)])
    fr = GuidewayFriction("tool.u", normal_load_n=100.0, mu=0.1, regularization_velocity_m_s=1e-6)
    with pytest.raises(ModelError, match=r"explicit friction at 'tool.u'"):
        simulate(undamped(), duration_s=0.01, dt_s=1e-4, forces=[fr])
    with pytest.warns(UserWarning, match="sub-steps"):
        r = simulate(undamped(), duration_s=0.01, dt_s=1e-4, forces=[fr], x0=[1e-6, 0], on_coarse="substep")
    assert r.info["substeps"] > 1 and r.t.size == 101
    # modes above resolve_hz need not be resolved
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(undamped(), duration_s=0.1, dt_s=2e-3, forces=[cut], resolve_hz=50.0)


def test_a_linear_run_takes_any_step():
    """Without force elements the recursion is exact: a step of half a period is accepted."""
    r = simulate(undamped(), duration_s=0.1, dt_s=5e-3, x0=[1e-6, 0.0])
    assert_allclose(r["tool.u"], 1e-6 * np.cos(2 * np.pi * F_N * r.t), rtol=0, atol=1e-15)


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_the_step_loop_holds_external_inputs_as_the_linear_path(hold):
    """A friction element too weak to matter: the nonlinear loop reproduces the exact linear run."""
    s = Structure.from_modal([F_N], [0.02], k=[K], directions=("u",))
    force = 30.0 * np.sin(2 * np.pi * 60.0 * np.arange(1001) * 1e-4)
    linear = simulate(s, duration_s=0.1, dt_s=1e-4, inputs={"tool.u": force}, hold=hold)
    weak = GuidewayFriction("tool.u", normal_load_n=1e-9, mu=1e-3)
    stepped = simulate(s, duration_s=0.1, dt_s=1e-4, inputs={"tool.u": force}, hold=hold, forces=[weak])
    assert_allclose(stepped["tool.u"], linear["tool.u"], rtol=0, atol=1e-9 * np.max(np.abs(linear["tool.u"])))


def test_the_stribeck_dip_drives_stick_slip_and_coulomb_does_not():
    """A slide pulled through a spring whose far end moves at v_d (a ramp force k·v_d·t)."""
    from chatterlab.dynamics import Point

    m, k, v_d = 10.0, 1e5, 5e-3
    s = Structure.from_matrices(
        [[m]],
        [[2 * 0.01 * np.sqrt(k * m)]],
        [[k]],
        dofs=("x",),
        points={"slide": Point("slide", ("u",), np.array([[1.0]]))},
    )
    late = {}
    for mu_static in (0.15, 0.10):
        fr = GuidewayFriction(
            "slide.u",
            normal_load_n=1000.0,
            mu=0.10,
            mu_static=mu_static,
            stribeck_velocity_m_s=1e-3,
            regularization_velocity_m_s=2e-4,
        )
        r = simulate(s, duration_s=0.6, dt_s=1e-5, inputs={"slide.u": lambda t: k * v_d * t}, forces=[fr])
        late[mu_static] = r["friction[slide.u].velocity_m_s"][r.t > 0.3]
    stick_slip, sliding = late[0.15], late[0.10]
    assert np.mean(np.abs(stick_slip) < 0.1 * v_d) > 0.5  # mostly stuck ...
    assert np.max(stick_slip) > 5 * v_d  # ... with fast slips
    assert np.min(sliding) > 0.1 * v_d  # Coulomb alone: the slide keeps sliding
    assert_allclose(np.mean(sliding), v_d, rtol=0.05)
