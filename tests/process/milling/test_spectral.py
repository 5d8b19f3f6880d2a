"""Spectral elements: exponential convergence, agreement with the semi-discretisation, pitch, helix, results."""

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from chatterlab.dynamics import Point, Structure
from chatterlab.process.milling import (
    SemiDiscretisation,
    SpectralElements,
    _problem,
    floquet_multipliers,
    milling_stability,
    milling_stability_map,
)
from floquet_cases import (
    REF_1DOF_KIND,
    REF_1DOF_M,
    REF_2DOF_KIND,
    REF_2DOF_M,
    SPEEDS_RPM,
    benchmark_cut,
    delayed_oscillator_boundary,
    mathieu_multipliers,
    one_dof,
    two_dof,
)


def test_undelayed_damped_oscillator_multiplier_is_exact():
    # ε = b = 0: λ = −κ/2 ± i√(δ − κ²/4), so ρ = e^{−κπ} over the period 2π
    mu = mathieu_multipliers(0.5, 0.0, 0.1, 0.0, method="spectral", steps=2, order=12)
    assert_allclose(abs(mu[0]), math.exp(-0.1 * math.pi), rtol=1e-11)


def test_delayed_oscillator_boundary_is_found_to_rounding():
    delta, b = delayed_oscillator_boundary(0.8)
    mu = mathieu_multipliers(delta, 0.0, 0.1, b, method="spectral", steps=4, order=16)
    assert_allclose(abs(mu[0]), 1.0, rtol=0, atol=1e-10)
    assert_allclose(abs(np.angle(mu[0])), 2 * math.pi - 2 * math.pi * 0.8, rtol=0, atol=1e-10)


def test_damped_delayed_mathieu_boundaries_by_both_methods():
    # κ = 0.1, ε = 1, δ = 1 (Insperger & Stépán's chart): unstable without delayed feedback (b = 0, a
    # parametric resonance), stable at b = 0.1, unstable at b = 0.2; both edges of the stable band by each method
    def spectral(b, order=12):
        return abs(mathieu_multipliers(1.0, 1.0, 0.1, b, method="spectral", steps=4, order=order)[0]) - 1.0

    def sdm(b):  # Richardson on steps 100 / 200 (observed order 2)
        coarse = abs(mathieu_multipliers(1.0, 1.0, 0.1, b, method="sdm", steps=100)[0])
        fine = abs(mathieu_multipliers(1.0, 1.0, 0.1, b, method="sdm", steps=200)[0])
        return (4 * fine - coarse) / 3 - 1.0

    assert spectral(0.0) > 0 > spectral(0.1) and spectral(0.2) > 0
    for lo, hi in ((0.0, 0.1), (0.1, 0.2)):
        b_spectral = brentq(spectral, lo, hi, xtol=1e-13)
        assert_allclose(brentq(sdm, lo, hi, xtol=1e-10), b_spectral, rtol=3e-5)
        # p-refinement changes nothing: the spectral boundary is converged to rounding
        assert_allclose(brentq(lambda b: spectral(b, 16), lo, hi, xtol=1e-13), b_spectral, rtol=1e-8)


def test_spectral_multiplier_converges_exponentially_on_the_milling_benchmark():
    mus = [
        floquet_multipliers(
            one_dof(), benchmark_cut(), 12000.0, 0.5e-3, method=SpectralElements(1.0, q), point="tool"
        ).critical
        for q in (4, 8, 12, 16)
    ]
    assert abs(mus[1] - mus[3]) < 1e-3 * abs(mus[0] - mus[3])
    assert abs(mus[2] - mus[3]) < 1e-10


@pytest.mark.parametrize(
    ("model", "ref", "kinds"), [(one_dof, REF_1DOF_M, REF_1DOF_KIND), (two_dof, REF_2DOF_M, REF_2DOF_KIND)]
)
def test_benchmark_limits_agree_with_the_reference(model, ref, kinds):
    r = milling_stability(model(), benchmark_cut(), SPEEDS_RPM, point="tool", method="spectral", rtol=1e-5)
    assert_allclose(r.b_lim_m, ref, rtol=1e-5)
    assert r.bifurcation == kinds
    assert_allclose(np.abs(r.multiplier), 1.0, rtol=0, atol=1e-5)


def test_variable_pitch_path_squares_the_uniform_multipliers():
    # pitch 180 ± 1e-5 deg takes the variable-pitch path: period = one revolution = two tooth periods
    uniform, nearly = benchmark_cut(), benchmark_cut(pitch_deg=[180 + 1e-5, 180 - 1e-5])
    for method in ("sdm", "spectral"):
        a = floquet_multipliers(one_dof(), uniform, 12000.0, 2e-3, method=method, point="tool")
        b = floquet_multipliers(one_dof(), nearly, 12000.0, 2e-3, method=method, point="tool")
        assert_allclose(b.spectral_radius, a.spectral_radius**2, rtol=1e-5)
        assert_allclose(b.period_s, 2 * a.period_s, rtol=1e-12)


def test_variable_pitch_and_helix_limits_agree_between_methods():
    cases = [benchmark_cut(0.5, pitch_deg=[160.0, 200.0]), benchmark_cut(0.05, helix_deg=30.0)]
    for cut in cases:
        sdm = milling_stability(two_dof(), cut, [15000.0], point="tool", method=SemiDiscretisation(24.0), rtol=1e-3)
        spectral = milling_stability(two_dof(), cut, [15000.0], point="tool", method="spectral", rtol=1e-5)
        assert_allclose(sdm.b_lim_m, spectral.b_lim_m, rtol=1e-3)
        # the SDM's estimate of its own error is honest
        assert abs(sdm.b_lim_m[0] / spectral.b_lim_m[0] - 1) < 2 * sdm.estimated_error[0]
        assert sdm.bifurcation == spectral.bifurcation


def test_a_tiny_helix_is_a_straight_tool():
    straight = milling_stability(one_dof(), benchmark_cut(), [9000.0, 15000.0], point="tool", method="spectral")
    helical = milling_stability(
        one_dof(), benchmark_cut(helix_deg=1e-6), [9000.0, 15000.0], point="tool", method="spectral"
    )
    assert_allclose(helical.b_lim_m, straight.b_lim_m, rtol=1e-6)


def test_stability_map_and_result_outputs():
    r = milling_stability(one_dof(), benchmark_cut(), [9000.0, 15000.0], point="tool", method="spectral")
    grid = milling_stability_map(
        one_dof(),
        benchmark_cut(),
        [9000.0, 15000.0],
        [0.0, 0.98 * r.b_lim_m[0], 1.02 * r.b_lim_m[0]],
        method="spectral",
        point="tool",
    )
    assert grid.spectral_radius.shape == (2, 3)
    assert grid.spectral_radius[0, 1] < 1.0 < grid.spectral_radius[0, 2]
    data = json.loads(json.dumps(r.to_dict()))
    assert {"b_lim_min_m", "chatter_freq_hz_at_min", "speed_rpm", "b_lim_envelope_m", "lobes", "bifurcation"} <= set(
        data
    )
    assert data["lobes"] == [] and data["bifurcation"] == ["flip", "hopf"]
    assert_allclose(data["b_lim_min_m"], min(r.b_lim_m), rtol=1e-12)
    assert_allclose(data["chatter_freq_hz_at_min"], r.chatter_freq_hz[1], rtol=1e-12)
    ax = r.plot()
    assert {line.get_label() for line in ax.get_lines()} >= {"hopf lobes", "flip lobes"}
    assert grid.plot() is not None
    json.dumps(grid.to_dict())


def _chains(coupling_n_per_m):
    """Two 8-mass chains joined by a spring; the tool at masses 4 (y) and 5 (x) of the first."""
    n = 8
    chain = np.diag(np.full(n, 2.0e7)) - np.diag(np.full(n - 1, 1.0e7), 1) - np.diag(np.full(n - 1, 1.0e7), -1)
    k = np.kron(np.eye(2), chain)
    k[[n - 1, n], [n - 1, n]] += coupling_n_per_m
    k[[n - 1, n], [n, n - 1]] -= coupling_n_per_m
    m = np.eye(2 * n) * np.repeat([0.05, 0.08], n)
    tool = Point.from_dofs("tool", {"x": "q5", "y": "q4"}, [f"q{i + 1}" for i in range(2 * n)])
    return Structure(m, 2e-5 * k + 5.0 * m, k, points={"tool": tool})


def test_a_large_model_is_reduced_to_the_modes_the_tool_sees(monkeypatch):
    # 32 states each: chains joined weakly (the tool hardly sees the second: its 8 modes are dropped) and
    # strongly (every mode counts, also by its static compliance); the reduced limits are the full ones
    cut = benchmark_cut(0.5)
    weak, strong = _chains(1e-3), _chains(1e7)
    states = _problem.tool_system(weak, cut, "tool").a.shape[0]
    reduced = [milling_stability(s, cut, [12000.0], point="tool", rtol=0.01).b_lim_m for s in (weak, strong)]
    monkeypatch.setattr(_problem, "_MAX_STATES", 1000)
    full = [milling_stability(s, cut, [12000.0], point="tool", rtol=0.01).b_lim_m for s in (weak, strong)]
    assert_allclose(np.concatenate(reduced), np.concatenate(full), rtol=1e-6)
    assert states == 16
