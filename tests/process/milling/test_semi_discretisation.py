"""First-order semi-discretisation: delayed Mathieu equation, convergence order, milling benchmarks."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from chatterlab.dynamics import StateSpace
from chatterlab.errors import ModelError
from chatterlab.process.milling import SemiDiscretisation, floquet_multipliers, milling_stability
from floquet_cases import (
    FREQ_HZ,
    MASS_KG,
    REF_1DOF_KIND,
    REF_1DOF_M,
    REF_2DOF_KIND,
    REF_2DOF_M,
    SPEEDS_RPM,
    ZETA,
    benchmark_cut,
    delayed_oscillator_boundary,
    mathieu_multipliers,
    one_dof,
    two_dof,
)


def test_delayed_oscillator_boundary_converges_at_second_order():
    # ε = 0: the multipliers are e^{λT}; at the D-subdivision point a pair sits on the unit circle at ±ωT
    delta, b = delayed_oscillator_boundary(0.8)
    errors = []
    for steps in (50, 100, 200):
        mu = mathieu_multipliers(delta, 0.0, 0.1, b, method="sdm", steps=steps)
        errors.append(abs(abs(mu[0]) - 1.0))
    assert_allclose(abs(np.angle(mu[0])), 2 * math.pi - 2 * math.pi * 0.8, rtol=0, atol=1e-3)  # e^{±i·0.8·2π}
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert_allclose(order, 2.0, atol=0.15)
    assert errors[-1] < 1e-4


def test_damped_mathieu_without_delay_matches_the_fundamental_matrix():
    # b = 0: the monodromy is the fundamental matrix of x'' + κx' + (δ + ε cos t)x = 0 over 2π
    delta, eps, kappa = 1.5, 1.0, 0.1

    def rhs(t, z):
        x = z.reshape(2, 2)
        return (np.array([[0.0, 1.0], [-(delta + eps * math.cos(t)), -kappa]]) @ x).ravel()

    fund = solve_ivp(rhs, (0, 2 * math.pi), np.eye(2).ravel(), rtol=1e-12, atol=1e-12).y[:, -1].reshape(2, 2)
    expected = np.sort(np.abs(np.linalg.eigvals(fund)))[::-1]
    mu = mathieu_multipliers(delta, eps, kappa, 0.0, method="sdm", steps=400)
    assert_allclose(np.abs(mu[:2]), expected, rtol=1e-4)


def test_sdm_multiplier_converges_at_second_order_on_the_milling_benchmark():
    ref = floquet_multipliers(one_dof(), benchmark_cut(), 12000.0, 0.5e-3, method="spectral", point="tool", level=2)
    errors = [
        abs(
            floquet_multipliers(
                one_dof(), benchmark_cut(), 12000.0, 0.5e-3, point="tool", method="sdm", level=k
            ).critical
            - ref.critical
        )
        for k in range(4)
    ]
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert_allclose(order, 2.0, atol=0.2)


@pytest.mark.parametrize(
    ("model", "ref", "kinds"), [(one_dof, REF_1DOF_M, REF_1DOF_KIND), (two_dof, REF_2DOF_M, REF_2DOF_KIND)]
)
def test_benchmark_limits_agree_with_the_reference(model, ref, kinds):
    r = milling_stability(
        model(), benchmark_cut(), SPEEDS_RPM, point="tool", method=SemiDiscretisation(32.0), rtol=2e-4
    )
    assert_allclose(r.b_lim_m, ref, rtol=4e-4)
    assert r.bifurcation == kinds
    assert np.all(r.estimated_error <= 2e-4)


def test_default_resolution_keeps_its_promise_of_half_a_percent():
    r = milling_stability(one_dof(), benchmark_cut(), SPEEDS_RPM, point="tool", method="sdm")
    assert np.all(r.estimated_error <= 0.005)
    assert_allclose(r.b_lim_m, REF_1DOF_M, rtol=0.005)


def test_flip_island_at_low_immersion():
    # at 12,236 rpm ρ > 1 on a band of depths (period doubling), stable again above it, then Hopf chatter
    low, mid, high = (
        floquet_multipliers(one_dof(), benchmark_cut(), 12236.0, a, point="tool", method="sdm")
        for a in (4.6e-3, 5.45e-3, 6.3e-3)
    )
    assert (low.bifurcation, mid.stable, high.bifurcation) == ("flip", True, "hopf")
    assert not low.stable and not high.stable
    r = milling_stability(one_dof(), benchmark_cut(), [12236.0], point="tool", method="sdm", rtol=1e-3)
    assert r.bifurcation == ("flip",)
    assert 3.9e-3 < r.b_lim_m[0] < 4.6e-3
    # the chatter of a flip is at an odd multiple of half the tooth-passing frequency
    tooth_hz = 2 * 12236.0 / 60
    waves = r.chatter_freq_hz[0] / tooth_hz - 0.5
    assert_allclose(waves, round(waves), rtol=0, atol=1e-9)


def test_zoa_is_exact_for_four_teeth_slotting():
    # Σ_j H(φ_j) is constant for N ≥ 3 teeth in full immersion, so the lowest limit is the ZOA's closed form
    # b = −2kζ(1 + ζ)/α_yy with α_yy the mean directional coefficient (min Re G_yy = −1/(4kζ(1 + ζ))).
    cut = benchmark_cut(1.0, "slot", teeth=4)
    k = MASS_KG * (2 * math.pi * FREQ_HZ) ** 2
    zoa = -2 * k * ZETA * (1 + ZETA) / cut.mean_directional_matrix()[1, 1]
    r = milling_stability(one_dof(), cut, np.linspace(17500.0, 19500.0, 41), point="tool", rtol=1e-3)
    assert_allclose(r.b_lim_min_m, zoa, rtol=2e-3)
    assert set(r.bifurcation) == {"hopf"}


def test_state_space_model_gives_the_structure_limits():
    ss = one_dof().to_state_space(inputs=["tool.x", "tool.y"], outputs=["tool.x", "tool.y"])
    bare = StateSpace(ss.A, ss.B, ss.C, ss.D, inputs=("x", "y"), outputs=("x", "y"))
    a = milling_stability(bare, benchmark_cut(), SPEEDS_RPM[:2])
    b = milling_stability(one_dof(), benchmark_cut(), SPEEDS_RPM[:2], point="tool")
    assert_allclose(a.b_lim_m, b.b_lim_m, rtol=1e-9)


def test_bad_arguments():
    with pytest.raises(ModelError, match="method: expected 'sdm', 'spectral'"):
        milling_stability(one_dof(), benchmark_cut(), [1e4], point="tool", method="zoa")
    with pytest.raises(ModelError, match="point: a Structure's cut needs the name of its tool point"):
        milling_stability(one_dof(), benchmark_cut(), [1e4])
    with pytest.raises(ModelError, match="speed_rpm: expected spindle speeds > 0 rpm"):
        milling_stability(one_dof(), benchmark_cut(), [-1.0], point="tool")
    with pytest.raises(ModelError, match="cut: expected a MillingCut"):
        milling_stability(one_dof(), "slot", [1e4], point="tool")
    with pytest.raises(ModelError, match="steps_per_period"):
        SemiDiscretisation(0.0)
