"""Milling in time (simulate_milling): exact lobes, closed-form mean force, SLE, runout, helix, both engines."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import linalg
from scipy.integrate import quad_vec

from chatterlab.dynamics import Structure
from chatterlab.errors import ConfigError, ModelError
from chatterlab.process.milling import MillingCut, MillingTool, floquet_multipliers, milling_stability
from chatterlab.simulation import simulate_milling
from floquet_cases import KN, KT, REF_1DOF_M, REF_2DOF_M, SPEEDS_RPM, benchmark_cut, one_dof, two_dof
from milling_models import BENCHMARK_1DOF

FEED_M = 1e-4
B_LIM = dict(zip(SPEEDS_RPM.tolist(), REF_1DOF_M.tolist()))


def _rigid(freq_hz=2.0e5, zeta=0.05, mass_kg=10.0):
    """A tool point stiff enough (k ≈ 1.6e13 N/m) to cut the nominal chip: deflections ~1e-11 m."""
    return Structure.from_modal(
        [freq_hz, freq_hz], [zeta, zeta], m=[mass_kg, mass_kg], directions=("x", "y"), mode_directions=[[1, 0], [0, 1]]
    )


@pytest.mark.parametrize("ratio", [0.8, 1.25])
@pytest.mark.parametrize("speed_rpm", SPEEDS_RPM.tolist())
def test_multiplier_matches_the_exact_floquet_multiplier(speed_rpm, ratio):
    # the 1-DOF benchmark (a_e/D = 0.05 down milling), the linear cut of the exact methods, at 0.8 and
    # 1.25 times the limit of six speeds (Hopf and flip lobes; 9000 rpm at 0.8: a real positive multiplier)
    depth = ratio * B_LIM[speed_rpm]
    cut = replace(benchmark_cut(), feed_per_tooth=FEED_M)
    exact = floquet_multipliers(one_dof(), cut, speed_rpm, depth, point="tool", method="spectral")
    run = simulate_milling(
        one_dof(), cut, speed_rpm=speed_rpm, axial_depth_m=depth, duration_s=0.3, loss_of_contact=False
    )
    assert run.stable is (ratio < 1) is exact.stable
    assert run.bifurcation == exact.bifurcation
    assert_allclose(run.multiplier, exact.critical, rtol=0, atol=5e-3)
    assert_allclose(run.growth_rate_per_s, math.log(abs(exact.critical)) / run.period_s, rtol=0.02)
    if run.bifurcation == "flip":  # period two: the deviations of successive Poincaré points alternate in sign
        dev = np.diff(run.poincare_m[-40:, 1])
        assert np.all(dev[1:] * dev[:-1] < 0)


def _nearest(mu, exact):
    """The exact multiplier or its conjugate, whichever is nearer ``mu`` (a complex pair has both)."""
    return min((exact, exact.conjugate()), key=lambda e: abs(e - mu))


B_LIM_2DOF = dict(zip(SPEEDS_RPM.tolist(), REF_2DOF_M.tolist()))


@pytest.mark.parametrize("ratio", [0.8, 1.25])
@pytest.mark.parametrize("speed_rpm", [12000.0, 18750.0])
def test_two_dof_multiplier_matches_the_exact_one(speed_rpm, ratio):
    # the same mode along x too: the feed-direction force and its coupling (Hopf at 12000 rpm, flip at 18750)
    depth = ratio * B_LIM_2DOF[speed_rpm]
    cut = replace(benchmark_cut(), feed_per_tooth=FEED_M)
    exact = floquet_multipliers(two_dof(), cut, speed_rpm, depth, point="tool", method="spectral")
    run = simulate_milling(
        two_dof(), cut, speed_rpm=speed_rpm, axial_depth_m=depth, duration_s=0.3, loss_of_contact=False
    )
    assert run.stable is (ratio < 1) is exact.stable
    assert_allclose(run.multiplier, _nearest(run.multiplier, exact.critical), rtol=0, atol=3e-3)


@pytest.fixture(scope="module")
def variable_pitch():
    # 4 teeth at 80°/100°, helix 30°, a_e/D = 0.25 down milling on the 2-DOF tool: four delays, a period of one revolution
    tool = MillingTool(4, 0.02, pitch_deg=[80.0, 100.0, 80.0, 100.0], helix_deg=30.0)
    cut = MillingCut(tool, KT, KN, 0.25 * 0.02, "down", feed_per_tooth=FEED_M)
    return cut, float(milling_stability(two_dof(), cut, [10000.0], point="tool").b_lim_m[0])


@pytest.mark.parametrize("ratio", [0.8, 1.25])
def test_variable_pitch_helical_multiplier_matches_the_exact_one(variable_pitch, ratio):
    cut, limit = variable_pitch
    speed_rpm, depth = 10000.0, ratio * limit
    exact = floquet_multipliers(two_dof(), cut, speed_rpm, depth, point="tool", method="spectral")
    run = simulate_milling(
        two_dof(), cut, speed_rpm=speed_rpm, axial_depth_m=depth, duration_s=0.5, loss_of_contact=False, axial_slices=12
    )
    assert_allclose(run.period_s, 60.0 / speed_rpm, rtol=1e-12)  # the revolution
    assert run.stable is (ratio < 1) is exact.stable
    assert_allclose(run.multiplier, _nearest(run.multiplier, exact.critical), rtol=0, atol=3e-3)


def test_bounded_flip_chatter_with_loss_of_contact_has_two_poincare_points():
    # above the flip limit at 9000 rpm the teeth jump out of the cut: the growth stops on a period-two orbit
    cut = replace(benchmark_cut(), feed_per_tooth=FEED_M)
    run = simulate_milling(one_dof(), cut, speed_rpm=9000.0, axial_depth_m=1.25 * B_LIM[9000.0], duration_s=0.6)
    engaged = run.response["mill.teeth_in_cut"]
    assert not run.stable
    assert run.bifurcation == "flip" and "chatter (bounded, period two)" in run.summary()
    assert np.max(np.abs(run.response["tool.y"])) < 1e-3  # bounded: the linear cut reaches 1 m
    # some passes through the engagement are cut short: less time in the cut than the engagement's share
    share = (math.pi - cut.engagement[0]) / math.pi
    assert np.mean(engaged[engaged.size // 2 :]) < 0.9 * share
    # two clusters of Poincaré points, visited alternately (a period-two orbit, blurred by the sampled contact changes)
    y = run.poincare_m[-40:, 1]
    even, odd = y[::2], y[1::2]
    gap = abs(np.mean(even) - np.mean(odd))
    assert gap > 0.3e-6  # 0.7 µm apart (at 46 µm), each cluster within ±0.03 µm
    assert_allclose(even, np.mean(even), rtol=0, atol=0.15 * gap)
    assert_allclose(odd, np.mean(odd), rtol=0, atol=0.15 * gap)


@pytest.fixture(scope="module")
def stable_run():
    cut = replace(benchmark_cut(), feed_per_tooth=FEED_M)
    depth = 0.5 * B_LIM[12000.0]
    return cut, depth, simulate_milling(one_dof(), cut, speed_rpm=12000.0, axial_depth_m=depth, duration_s=0.5)


def test_mean_force_is_the_closed_form_of_the_static_chip(stable_run):
    # converged to the periodic forced motion the chip is f_z sin φ: the rigid tool's mean force,
    # F̄ = (N a f_z / 8π) [K_t cos 2φ − K_r (2φ − sin 2φ), K_t (2φ − sin 2φ) + K_r cos 2φ] from φ_start to φ_exit
    cut, depth, run = stable_run
    start, exit_ = cut.engagement

    def primitive(phi):
        return np.array(
            [
                KT * math.cos(2 * phi) - KN * (2 * phi - math.sin(2 * phi)),
                KT * (2 * phi - math.sin(2 * phi)) + KN * math.cos(2 * phi),
            ]
        )

    closed = cut.tool.teeth * depth * FEED_M / (8 * math.pi) * (primitive(exit_) - primitive(start))
    assert run.stable
    assert_allclose(closed, depth * cut.mean_directional_matrix() @ [FEED_M, 0.0], rtol=1e-12)  # the ZOA matrix
    assert_allclose(run.mean_force_n, closed, rtol=2e-4)


def test_sle_is_the_periodic_forced_response_at_the_exit(stable_run):
    # the periodic motion of the SDOF under the rigid tool's force F0(t), x = (I − e^{AT})⁻¹ ∫ e^{A(t_e − s)} B F0(s) ds,
    # read at the exit (φ = π, where down milling generates the wall): SLE = u_r(π)ᵀ q = −q_y
    cut, depth, run = stable_run
    ss = one_dof().to_state_space(inputs=["tool.x", "tool.y"], outputs=["tool.x", "tool.y"])
    omega = 12000.0 * 2 * math.pi / 60
    period = math.pi / omega
    start, exit_ = cut.engagement

    def force(phi):
        return (
            depth
            * FEED_M
            * math.sin(phi)
            * np.array([-KT * math.cos(phi) - KN * math.sin(phi), KT * math.sin(phi) - KN * math.cos(phi)])
        )

    t_in = (exit_ - start) / omega
    integral, _ = quad_vec(
        lambda s: linalg.expm(ss.A * (t_in - s)) @ ss.B @ force(start + omega * s),
        0.0,
        t_in,
        epsabs=1e-16,
        epsrel=1e-12,
    )
    x_exit = np.linalg.solve(np.eye(ss.n_states) - linalg.expm(ss.A * period), integral)
    expected = -(ss.C @ x_exit)[1]
    assert_allclose(run.sle_m[-10:], expected, rtol=1e-3)
    assert_allclose(run.surface_location_error_m, expected, rtol=1e-3)


def _rigid_run(runout, loss_of_contact, helix_deg=0.0, axial_slices=None, pitch_deg=None):
    tool = MillingTool(2, 0.02, runout=runout, helix_deg=helix_deg, pitch_deg=pitch_deg)
    cut = MillingCut(tool, KT, KN, 0.5 * 0.02, "down", feed_per_tooth=FEED_M)
    run = simulate_milling(
        _rigid(),
        cut,
        speed_rpm=6000.0,
        axial_depth_m=2e-3,
        duration_s=0.09,
        dt_s=2e-6,
        loss_of_contact=loss_of_contact,
        axial_slices=axial_slices,
    )
    return cut, run


def _rigid_forces(cut, t, chips):
    """The rigid tool's force a Σ_j h_j b(φ_j) at the samples whose whole cell lies in the engagement (else 0), N."""
    omega = 6000.0 * 2 * math.pi / 60
    start, exit_ = cut.engagement
    expected = np.zeros((2, t.size))
    for j, theta in enumerate(cut.tool.tooth_angles):
        phi = omega * t + theta
        rest = np.mod(phi, 2 * math.pi)
        inside = (rest > start + omega * 2e-6) & (rest < exit_ - omega * 2e-6)
        b = np.array([-KT * np.cos(phi) - KN * np.sin(phi), KT * np.sin(phi) - KN * np.cos(phi)])
        expected += np.where(inside, 2e-3 * chips(j, phi) * b, 0.0)
    return expected


def _assert_forces(run, expected):
    late = run.response.t > 0.02  # the first revolution cut the path of the tool at rest
    for row, name in enumerate(("mill.force_x_n", "mill.force_y_n")):
        full = late & (np.abs(expected[row]) > 0)
        assert_allclose(run.response[name][full], expected[row][full], rtol=1e-5, atol=1e-6 * np.max(np.abs(expected)))


def test_variable_pitch_feeds_each_tooth_the_table_advance_of_its_delay():
    # pitch 160°/200°: tooth j's static chip is Δ_j sin φ with Δ_j = f_z N pitch_j / 360°
    cut, run = _rigid_run([0.0, 0.0], True, pitch_deg=[160.0, 200.0])
    advance = FEED_M * 2 * np.array([160.0, 200.0]) / 360.0
    _assert_forces(run, _rigid_forces(cut, run.response.t, lambda j, phi: advance[j] * np.sin(phi)))


@pytest.mark.parametrize("loss_of_contact", [True, False])
def test_runout_changes_each_tooths_static_chip(loss_of_contact):
    # r = (+δ, −δ), 2δ = 1.5 f_z: with loss of contact tooth 1 never cuts and tooth 0 takes 2 f_z sin φ (the envelope);
    # without it tooth j cuts f_z sin φ + r_j − r_{j−1} = f_z sin φ ± 2δ (tooth 1's chip pulls)
    delta = 0.75 * FEED_M
    cut, run = _rigid_run([delta, -delta], loss_of_contact)

    def chips(j, phi):
        if loss_of_contact:
            return 2 * FEED_M * np.sin(phi) if j == 0 else 0.0 * phi
        return FEED_M * np.sin(phi) + 2 * delta * (1 if j == 0 else -1)

    _assert_forces(run, _rigid_forces(cut, run.response.t, chips))


def test_helical_slices_give_the_depth_averaged_directional_matrix():
    # a rigid tool's force is a Σ_j H̄_j(φ) (f_z, 0), H̄ the exact average of g H over the helix lag (tooth_matrices)
    cut, run = _rigid_run([0.0, 0.0], True, helix_deg=30.0, axial_slices=32)
    omega = 6000.0 * 2 * math.pi / 60
    t = run.response.t
    late = t > 0.02
    expected = 2e-3 * np.sum(cut.tooth_matrices(omega * t[late], axial_depth=2e-3) @ [FEED_M, 0.0], axis=1)
    actual = np.vstack([run.response["mill.force_x_n"][late], run.response["mill.force_y_n"][late]]).T
    assert run.info["axial_slices"] == 32
    # the midpoint slices step through the helix lag's entry ramp: 1/64 of the force there
    assert_allclose(actual, expected, rtol=0, atol=0.02 * np.max(np.abs(expected)))


def test_compiled_kernel_matches_the_numpy_loop():
    # variable pitch, helix, runout, a 2-DOF tool point, loss of contact above the limit: every signal to 1e-12
    tool = MillingTool(3, 0.02, pitch_deg=[110.0, 125.0, 125.0], helix_deg=30.0, runout=[5e-6, -3e-6, 0.0])
    cut = MillingCut(tool, KT, KN, 0.3 * 0.02, "up", ka=1e8, feed_per_tooth=FEED_M)
    model = Structure.from_modal(
        [922.0, 1300.0], [0.011, 0.02], m=[0.04, 0.05], directions=("x", "y"), mode_directions=[[1, 0.3], [0.2, 1]]
    )
    runs = [
        simulate_milling(model, cut, speed_rpm=11000.0, axial_depth_m=2e-3, duration_s=0.05, axial_slices=3, engine=e)
        for e in ("numpy", "compiled")
    ]
    a, b = runs[0].response.values, runs[1].response.values
    engaged = a[-1]
    assert 0 < np.mean(engaged) < 1.0 and np.any(np.diff(engaged) != 0)
    for row in range(a.shape[0]):
        assert_allclose(b[row], a[row], rtol=0, atol=1e-12 * np.max(np.abs(a[row])))
    assert_allclose(runs[1].sle_m, runs[0].sle_m, rtol=0, atol=1e-12 * np.max(np.abs(runs[0].sle_m)))
    assert runs[0].info["engine"] == "numpy" and runs[1].info["engine"] == "compiled"


def test_bad_input_is_refused_with_its_reason():
    cut = benchmark_cut()
    with pytest.raises(ModelError, match="dt_s: the step .* half the shortest tooth delay"):
        simulate_milling(one_dof(), cut, speed_rpm=12000.0, axial_depth_m=1e-3, duration_s=0.1, dt_s=3e-3)
    with pytest.raises(ModelError, match="duration_s: the run holds 4 periods"):
        simulate_milling(one_dof(), cut, speed_rpm=12000.0, axial_depth_m=1e-3, duration_s=0.01)
    with pytest.raises(ModelError, match="engine: expected"):
        simulate_milling(one_dof(), cut, speed_rpm=12000.0, axial_depth_m=1e-3, duration_s=0.1, engine="fast")
    with pytest.raises(ConfigError, match="simulate_milling: duration_s = 1e[+]06 s .* exceeds"):
        simulate_milling(one_dof(), cut, speed_rpm=12000.0, axial_depth_m=1e-3, duration_s=1e6)
    with pytest.raises(ModelError, match="axial_slices: expected a whole number"):
        simulate_milling(one_dof(), cut, speed_rpm=12000.0, axial_depth_m=1e-3, duration_s=0.1, axial_slices=0)


def test_cli_simulates_a_milling_cut_of_a_model_file(tmp_path, capsys):
    from chatterlab.cli import main

    path = tmp_path / "mill.toml"
    path.write_text(BENCHMARK_1DOF + "feed_per_tooth = 1.0e-4\n")
    depth = 0.5 * B_LIM[12000.0]
    assert (
        main(
            [
                "simulate",
                "--model",
                str(path),
                "--speed-rpm",
                "12000",
                "--width-mm",
                f"{depth * 1e3}",
                "--duration",
                "0.3",
            ]
        )
        == 0
    )
    line = capsys.readouterr().out
    run = simulate_milling(
        one_dof(),
        replace(benchmark_cut(), feed_per_tooth=FEED_M),
        speed_rpm=12000.0,
        axial_depth_m=depth,
        duration_s=0.3,
    )
    assert f"stable; |μ| {abs(run.multiplier):.4g} per period" in line
    assert f"SLE {run.surface_location_error_m * 1e6:.4g} µm" in line
    out = tmp_path / "run.json"
    args = ["--speed-rpm", "12000", "--width-mm", f"{depth * 1e3}", "--duration", "0.3", "--json", str(out)]
    assert main(["simulate", "--model", str(path), *args, "--plot", str(tmp_path / "run.png")]) == 0
    saved = json.loads(out.read_text())
    assert saved["stable"] is True and saved["bifurcation"] == run.bifurcation
    assert_allclose(saved["multiplier"], [run.multiplier.real, run.multiplier.imag], rtol=1e-12)
    assert_allclose(saved["sle_m"], run.sle_m, rtol=1e-12)
    assert (tmp_path / "run.png").stat().st_size > 0
    assert main(["simulate", "--model", str(path), "--speed-rpm", "12000", "--width-mm", "1", "--dt", "0.01"]) == 2
    assert "--dt: the step" in capsys.readouterr().err


@pytest.mark.parametrize(("speed_rpm", "b_lim"), [(12000.0, B_LIM[12000.0]), (9000.0, B_LIM[9000.0])])
def test_multiplier_converges_at_second_order_in_the_step(speed_rpm, b_lim):
    cut = replace(benchmark_cut(), feed_per_tooth=FEED_M)
    exact = floquet_multipliers(one_dof(), cut, speed_rpm, 1.25 * b_lim, point="tool", method="spectral").critical
    errors = [
        abs(
            simulate_milling(
                one_dof(),
                cut,
                speed_rpm=speed_rpm,
                axial_depth_m=1.25 * b_lim,
                duration_s=0.3,
                dt_s=dt,
                loss_of_contact=False,
            ).multiplier
            - exact
        )
        for dt in (2.5e-5, 1.25e-5)
    ]
    assert_allclose(math.log2(errors[0] / errors[1]), 2.0, atol=0.4)


def test_time_domain_mean_chip_per_tooth_is_the_cuts_static_chip():
    # a rigid tool cuts the nominal chip: |F| = a h sqrt(K_t² + K_r²); its mean over each tooth's pass
    # is f_z N (pitch_j / 2π) (cos φ_start − cos φ_exit) / (φ_exit − φ_start), as MillingCut.static_chip says
    cut, run = _rigid_run([0.0, 0.0], True, pitch_deg=[160.0, 200.0])
    omega = 6000.0 * 2 * math.pi / 60
    start, exit_ = cut.engagement
    t = run.response.t
    chip = np.hypot(run.response["mill.force_x_n"], run.response["mill.force_y_n"]) / (2e-3 * math.hypot(KT, KN))
    closed = FEED_M * 2 * np.array([160.0, 200.0]) / 360.0 * (math.cos(start) - math.cos(exit_)) / (exit_ - start)
    quadrature, _ = quad_vec(cut.static_chip, start, exit_, epsrel=1e-13)
    assert_allclose(quadrature / (exit_ - start), closed, rtol=1e-12)
    for j, theta in enumerate(cut.tool.tooth_angles):
        rest = np.mod(omega * t + theta, 2 * math.pi)
        inside = (t > 0.02) & (rest > start + omega * 2e-6) & (rest < exit_ - omega * 2e-6)
        assert_allclose(np.mean(chip[inside]), closed[j], rtol=2e-3)
