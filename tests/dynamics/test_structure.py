"""Structure, Point and StateSpace: construction, validation, channels."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Point, StateSpace, Structure, frf
from chatterlab.errors import ModelError


def two_dof():
    M = np.diag([2.0, 1.0])
    K = np.array([[3e6, -1e6], [-1e6, 1e6]])
    D = 1e-4 * K
    pts = {"tool": Point.from_dofs("tool", {"x": "x2"}, ("x1", "x2"))}
    return Structure.from_matrices(M, D, K, dofs=("x1", "x2"), points=pts)


def test_arrays_are_read_only_and_replace_returns_new_object():
    s = two_dof()
    with pytest.raises(ValueError):
        s.K[0, 0] = 1.0
    from dataclasses import replace

    s2 = replace(s, K=2 * s.K)
    assert_allclose(s2.K, 2 * s.K, rtol=0, atol=0)
    assert s2.points["tool"] is s.points["tool"]


@pytest.mark.parametrize(
    "M, D, K, match",
    [
        (np.eye(2), np.eye(2), np.array([[1.0, 2.0], [0.0, 1.0]]), r"K: not symmetric: K\[0,1\]"),
        (np.diag([1.0, -1.0]), np.eye(2), np.eye(2), "M: must be positive definite"),
        (np.eye(2), np.diag([1.0, -1.0]), np.eye(2), "D: must be positive semi-definite"),
        (np.eye(2), np.eye(2), np.diag([1.0, -3.0]), "K: must be positive semi-definite"),
        (np.eye(2), np.eye(3), np.eye(2), r"D: expected shape \(2, 2\)"),
        (np.eye(2), np.eye(2), np.array([[1.0, np.nan], [np.nan, 1.0]]), "K: contains NaN"),
        (np.ones((2, 3)), np.eye(2), np.eye(2), "M: expected a square matrix"),
    ],
)
def test_bad_matrices_are_refused_with_the_matrix_named(M, D, K, match):
    with pytest.raises(ModelError, match=match):
        Structure(M, D, K)


def test_bad_dofs_and_points():
    with pytest.raises(ModelError, match="dofs: expected 2 labels"):
        Structure(np.eye(2), np.zeros((2, 2)), np.eye(2), dofs=("a",))
    with pytest.raises(ModelError, match="repeated"):
        Structure(np.eye(2), np.zeros((2, 2)), np.eye(2), dofs=("a", "a"))
    with pytest.raises(ModelError, match="expected 2 columns"):
        Structure(np.eye(2), np.zeros((2, 2)), np.eye(2), points={"p": Point("p", ("x",), [[1.0, 0.0, 0.0]])})
    with pytest.raises(ModelError, match="unknown DOF 'z'"):
        Point.from_dofs("p", {"x": "z"}, ("a", "b"))
    with pytest.raises(ModelError, match="unknown channel"):
        two_dof().selection(["nowhere"])
    with pytest.raises(ModelError, match="unknown point 'spindle'"):
        two_dof().selection(["spindle.x"])
    with pytest.raises(ModelError, match="unknown direction 'y'"):
        two_dof().selection(["tool.y"])


def test_from_modal_builds_the_textbook_receptance():
    f_n, zeta, k = np.array([120.0, 300.0]), np.array([0.02, 0.05]), np.array([2e7, 5e7])
    dirs = np.array([[1.0, 0.0], [0.6, 0.8]])
    s = Structure.from_modal(f_n, zeta, k=k, mode_directions=dirs, directions=("x", "y"))
    f = np.linspace(10, 500, 50)
    g = frf(s, f, method="direct")
    r = f[None, :] / f_n[:, None]
    expected = np.einsum("ma,mb,mf->abf", dirs, dirs, 1.0 / (k[:, None] * (1 - r**2 + 2j * zeta[:, None] * r)))
    assert_allclose(g.values, expected, rtol=1e-12, atol=0)
    assert g.outputs == ("tool.x", "tool.y")


def test_from_modal_with_modal_mass_equals_with_modal_stiffness():
    a = Structure.from_modal([200.0], [0.03], k=[4e7])
    m = 4e7 / (2 * np.pi * 200.0) ** 2
    b = Structure.from_modal([200.0], [0.03], m=[m])
    assert_allclose(a.K, b.K, rtol=1e-12)
    assert_allclose(a.D, b.D, rtol=1e-12)


def test_from_modal_bad_input():
    with pytest.raises(ModelError, match="exactly one of k"):
        Structure.from_modal([100.0], [0.1])
    with pytest.raises(ModelError, match="freq_hz: natural frequencies must be > 0"):
        Structure.from_modal([-1.0], [0.1], k=[1.0])
    with pytest.raises(ModelError, match="zeta"):
        Structure.from_modal([100.0], [-0.1], k=[1.0])
    with pytest.raises(ModelError, match=r"mode_directions: expected shape \(1, 2\)"):
        Structure.from_modal([100.0], [0.1], k=[1.0], mode_directions=[[1.0, 0, 0]], directions=("x", "y"))
    with pytest.raises(ModelError, match="zero direction"):
        Structure.from_modal([100.0], [0.1], k=[1.0], mode_directions=[[0.0, 0.0]], directions=("x", "y"))


def test_state_space_matches_structure_and_validates():
    s = two_dof()
    ss = s.to_state_space(inputs=["tool.x"], outputs=["tool.x", "x1"])
    f = np.linspace(1, 400, 37)
    assert_allclose(
        frf(ss, f).values, frf(s, f, inputs=["tool.x"], outputs=["tool.x", "x1"]).values, rtol=1e-10, atol=0
    )
    sub = ss.select(outputs=["x1"])
    assert sub.outputs == ("x1",) and sub.C.shape == (1, 4)
    with pytest.raises(ModelError, match="B: expected 2 rows"):
        StateSpace(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), np.zeros((1, 1)))
    with pytest.raises(ModelError, match=r"D: expected shape \(1, 1\)"):
        StateSpace(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), np.zeros((2, 1)))
    with pytest.raises(ModelError, match="unknown output 'z'"):
        ss.select(outputs=["z"])


def test_from_modal_refuses_lists_of_the_wrong_length():
    with pytest.raises(ModelError, match=r"zeta: expected one value per mode \(2\)"):
        Structure.from_modal([150.0, 200.0], [0.03], k=[2e7, 3e7])
    with pytest.raises(ModelError, match=r"k: expected one value per mode \(2\)"):
        Structure.from_modal([150.0, 200.0], [0.03, 0.02], k=[2e7, 3e7, 1e7])
    s = Structure.from_modal([150.0, 200.0], 0.03, k=2e7)  # scalars apply to every mode
    assert_allclose(np.diag(s.K), [2e7, 2e7], rtol=0)


def test_from_modal_does_not_check_the_matrices_it_built_again(monkeypatch):
    """The diagonal M, D, K of checked modal values are valid by construction: no symmetric / definite checks."""
    from chatterlab import _validation

    expected = Structure(np.diag([2.0, 0.5]), np.diag([3.0, 0.4]), np.diag([8.0, 2.0]))
    for check in ("symmetric", "positive_definite", "positive_semidefinite"):
        monkeypatch.setattr(_validation, check, lambda *args, name=check: pytest.fail(f"{name} was called"))
    omega = np.sqrt([8.0 / 2.0, 2.0 / 0.5])
    zeta = np.array([3.0, 0.4]) / (2.0 * np.sqrt([16.0, 1.0]))
    s = Structure.from_modal(omega / (2 * np.pi), zeta, m=[2.0, 0.5])
    for got, want in zip((s.M, s.D, s.K), (expected.M, expected.D, expected.K)):
        assert_allclose(got, want, rtol=1e-15, atol=0)
        assert not got.flags.writeable
    assert s.dofs == ("mode1", "mode2") and s.point("tool").directions == ("y",)


def test_from_modal_values_that_overflow_are_still_refused():
    with pytest.raises(ModelError, match="^M: "), np.errstate(over="ignore"):  # m = k/ω² = inf
        Structure.from_modal([1e-160], [0.02], k=[1e300])
