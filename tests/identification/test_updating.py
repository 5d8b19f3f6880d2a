"""Model updating against analytic 2-DOF and SDOF cases."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Point, Structure, modes
from chatterlab.errors import ConfigError, ModelError
from chatterlab.identification import BLimTarget, ModeTarget, UpdateParameter, update_model
from chatterlab.identification.updating import b_lim_min, builder_from_data, pair_modes
from chatterlab.paths import set_path
from chatterlab.process import OrthogonalCut


def chain(k1, k2, *, m=1.0, alpha=0.0, beta=0.0):
    """Ground –k1– m –k2– m, Rayleigh damping D = αM + βK."""
    M = np.diag([m, m])
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    tool = Point("tool", ("y",), np.array([[0.0, 1.0]]))
    return Structure(M, alpha * M + beta * K, K, ("x1", "x2"), {"tool": tool})


def chain_freq_hz(k1, k2, m=1.0):
    lam = np.linalg.eigvalsh(np.array([[k1 + k2, -k2], [-k2, k2]]) / m)
    return np.sqrt(lam) / (2 * np.pi)


def test_stiffnesses_recovered_from_two_frequencies():
    f1, f2 = chain_freq_hz(3e6, 1e6)
    params = [UpdateParameter("k1", 1.5e6, 1e5, 1e7, log=True), UpdateParameter("k2", 0.8e6, 5e5, 1.25e6, log=True)]
    # k2 <= 1.25e6 excludes the second solution (k1, k2) = (2e6, 1.5e6) of the same two frequencies.
    result = update_model(lambda p: chain(p["k1"], p["k2"]), params, [ModeTarget(f1), ModeTarget(f2)])
    assert result.success
    assert_allclose([result.values["k1"], result.values["k2"]], [3e6, 1e6], rtol=1e-6)
    assert_allclose(result.freq_hz, [f1, f2], rtol=1e-9)
    assert_allclose(result.residuals, 0.0, atol=1e-9)
    assert result.active_bounds == {}
    assert result.sensitivity.shape == (2, 2)
    assert result.n_evaluations > 2


def test_sensitivity_matches_analytic_derivative():
    # One mass on one spring: f ∝ sqrt(k), so ∂((f - f_t)/f_t)/∂ln k = 1/2 at the optimum.
    def build(p):
        return Structure(np.eye(1), np.zeros((1, 1)), np.array([[p["k"]]]), ("x",))

    f_t = np.sqrt(4e6) / (2 * np.pi)
    result = update_model(build, [UpdateParameter("k", 1e6, 1e5, 1e8, log=True)], [ModeTarget(f_t)])
    assert_allclose(result.values["k"], 4e6, rtol=1e-7)
    assert_allclose(result.sensitivity, [[0.5]], rtol=1e-4)


def test_rayleigh_damping_recovered_from_damping_ratios():
    f = chain_freq_hz(3e6, 1e6)
    w = 2 * np.pi * f
    alpha, beta = 20.0, 4e-5
    zeta = alpha / (2 * w) + beta * w / 2
    targets = [ModeTarget(f[0], zeta[0]), ModeTarget(f[1], zeta[1])]
    params = [UpdateParameter("alpha", 5.0, 0.1, 200.0, log=True), UpdateParameter("beta", 1e-5, 1e-7, 1e-3, log=True)]
    result = update_model(lambda p: chain(3e6, 1e6, alpha=p["alpha"], beta=p["beta"]), params, targets)
    assert_allclose([result.values["alpha"], result.values["beta"]], [alpha, beta], rtol=1e-5)
    assert_allclose(result.zeta, zeta, rtol=1e-7)
    d = result.to_dict()
    assert [m["label"] for m in d["modes"]] == ["mode 1", "mode 2"]
    assert "alpha" in result.table() and "b_lim" not in result.table()


def test_bounds_respected_and_active_bound_reported():
    f1, f2 = chain_freq_hz(3e6, 1e6)
    params = [UpdateParameter("k1", 1.5e6, 1e5, 2.5e6)]
    result = update_model(lambda p: chain(p["k1"], 1e6), params, [ModeTarget(f1), ModeTarget(f2)])
    assert result.values["k1"] <= 2.5e6
    assert_allclose(result.values["k1"], 2.5e6, rtol=1e-6)
    assert result.active_bounds.get("k1") == "upper"
    assert np.linalg.norm(result.residuals) > 1e-4  # the true k1 = 3e6 is out of reach


def test_b_lim_min_of_sdof_is_analytic():
    k, zeta, c0 = 2e7, 0.03, 2e9
    s = Structure.from_modal([150.0], [zeta], k=[k])
    cut = OrthogonalCut.single(c0)
    grid = np.linspace(100.0, 200.0, 20001)
    # min Re G = -1/(4kζ(1+ζ)) for an SDOF receptance, so b_lim,min = 2kζ(1+ζ)/C0.
    assert_allclose(b_lim_min(s, cut, grid, point="tool"), 2 * k * zeta * (1 + zeta) / c0, rtol=1e-6)


def test_stiffness_fitted_to_a_b_lim_target():
    zeta, c0 = 0.03, 2e9
    target = 2 * 3e7 * zeta * (1 + zeta) / c0
    grid = np.linspace(100.0, 200.0, 4001)
    b_target = BLimTarget(target, OrthogonalCut.single(c0), grid)
    result = update_model(
        lambda p: Structure.from_modal([150.0], [zeta], k=[p["k"]]),
        [UpdateParameter("k", 1e7, 1e6, 1e8, log=True)],
        [],
        b_lim=b_target,
    )
    assert_allclose(result.values["k"], 3e7, rtol=1e-4)
    assert_allclose(result.b_lim_m, target, rtol=1e-6)


def test_pairing_by_direction_mac_and_frequency():
    s = Structure.from_modal(
        [100.0, 110.0], [0.02, 0.02], k=[1e7, 1e7], mode_directions=[[1.0, 0.0], [0.0, 1.0]], directions=("u", "w")
    )
    by_dir = pair_modes(s, [ModeTarget(101.0, direction="w")])
    by_freq = pair_modes(s, [ModeTarget(101.0)])
    by_mac = pair_modes(s, [ModeTarget(101.0, shape=[0.1, 1.0], shape_channels=("tool.u", "tool.w"))])
    assert by_dir.tolist() == [1] and by_freq.tolist() == [0] and by_mac.tolist() == [1]
    # No mode is used twice: the second target near 100 Hz gets the other mode.
    assert pair_modes(s, [ModeTarget(100.0), ModeTarget(100.5)]).tolist() == [0, 1]
    assert_allclose(modes(s).freq_hz, [100.0, 110.0], rtol=1e-12)


def test_set_path_and_builder_from_data():
    data = {"structure": {"bodies": [{"mass": 1.0}, {"mass": 2.0}]}}
    changed = set_path(data, {"structure.bodies.1.mass": 5.0})  # "bodies.1" = "bodies[1]"
    assert changed["structure"]["bodies"][1]["mass"] == 5.0 and data["structure"]["bodies"][1]["mass"] == 2.0
    build = builder_from_data({"k": 1.0}, lambda d: Structure.from_modal([10.0], [0.01], k=[d["k"]]))
    assert_allclose(build({"k": 4.0}).K, [[4.0]])
    with pytest.raises(ConfigError, match="no key 'masses'"):
        set_path(data, {"structure.masses": 1.0})
    with pytest.raises(ConfigError, match="has 2 entries, no index 7"):
        set_path(data, {"structure.bodies.7.mass": 1.0})


def test_bad_input_is_rejected():
    with pytest.raises(ModelError, match="outside its bounds"):
        UpdateParameter("k", 10.0, 1.0, 5.0)
    with pytest.raises(ModelError, match="lower > 0"):
        UpdateParameter("k", 1.0, 0.0, 5.0, log=True)
    with pytest.raises(ModelError, match="lower < upper"):
        UpdateParameter("k", 1.0, 1.0, 1.0)
    with pytest.raises(ModelError, match="freq_hz"):
        ModeTarget(-5.0)
    with pytest.raises(ModelError, match="shape_channels"):
        ModeTarget(5.0, shape=[1.0, 2.0], shape_channels=("tool.u",))
    build = lambda p: chain(p["k1"], 1e6)  # noqa: E731
    with pytest.raises(ModelError, match="at least one parameter"):
        update_model(build, [], [ModeTarget(100.0)])
    with pytest.raises(ModelError, match="unique"):
        update_model(build, [UpdateParameter("k1", 1e6, 1e5, 1e7)] * 2, [ModeTarget(100.0)])
    with pytest.raises(ModelError, match="fewer than the 3 targets"):
        update_model(build, [UpdateParameter("k1", 1e6, 1e5, 1e7)], [ModeTarget(100.0)] * 3)
    with pytest.raises(ModelError, match="not one of"):
        pair_modes(chain(1e6, 1e6), [ModeTarget(100.0, direction="z")])
