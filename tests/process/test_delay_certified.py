"""Exact roots without an eigenproblem growing with the delay (issue 16, item 3).

The winding count of χ against closed-form root counts (Lambert W, the SDOF below b_lim,min and
just above it at the lobe minimum), the default path against the collocation of the full system
(computed here, at many nodes), and the continuation along a lobe — including a root that the
followed roots miss and the count must catch.
"""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import lambertw

from chatterlab.dynamics import Point, StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, characteristic_roots, characteristic_roots_along, lobes
from chatterlab.process._chi import Chi, conjugate_count
from chatterlab.process._oriented import oriented_system

FN, ZETA, K, C0 = 500.0, 0.03, 2.0e7, 1.0e9
B_MIN = 2 * K * ZETA * (1 + ZETA) / C0
CUT = OrthogonalCut.single(C0)


@pytest.fixture(scope="module")
def sdof():
    return Structure.from_modal([FN], [ZETA], k=[K])


def chi_of(system, width_m, speed_rpm):
    osys = oriented_system(system, CUT, point="tool")
    coupled = np.abs(osys.residues) > 1e-12 * np.max(np.abs(osys.residues))  # as characteristic_roots
    return Chi(osys.poles, osys.residues, coupled, C0 * width_m, 60.0 / speed_rpm)


def first_order(pole, residue):
    """G_y = r/(s − p): χ = 0 is the scalar DDE x' = (p − kr) x + kr x(t − T), solved by Lambert W."""
    return StateSpace(
        np.array([[pole]]),
        np.array([[1.0]]),
        np.array([[residue]]),
        np.zeros((1, 1)),
        inputs=["tool.y"],
        outputs=["tool.y"],
    )


def lambert_roots(pole, kr, T, branches=60):
    a, c = pole - kr, kr
    return np.array([a + lambertw(c * T * np.exp(-a * T), n) / T for n in range(-branches, branches + 1)])


def test_winding_count_equals_the_lambert_w_roots_right_of_each_line():
    pole, residue, width, speed = -20.0, 6e-8, 1e-3, 6000.0  # k r = 60 1/s, T = 10 ms
    exact = lambert_roots(pole, C0 * width * residue, 60.0 / speed)
    chi = chi_of(first_order(pole, residue), width, speed)
    real = np.sort(exact.real)[::-1]
    lines = 0.5 * (real[:-1] + real[1:])[np.diff(real) < -1e-3][:6]  # between distinct real parts
    assert lines.size == 6
    for sigma in lines:
        assert chi.zeros_right_of(sigma) == np.count_nonzero(exact.real > sigma)
    # The default path finds those roots (Im >= 0) to machine precision.
    roots = characteristic_roots(first_order(pole, residue), CUT, speed_rpm=speed, width_m=width, n_roots=4)
    upper = exact[exact.imag >= -1e-9]
    expected = upper[np.argsort(-upper.real)][:4]
    assert_allclose(roots.roots, expected, rtol=1e-12)
    assert np.isfinite(roots.certified_right_of)


def test_winding_count_of_the_sdof_below_b_lim_min_and_above_it_at_the_lobe_minimum(sdof):
    # Below b_lim,min = 2kζ(1+ζ)/C0 the cut is stable at every speed: no zero right of the axis.
    for speed in (1500.0, 4000.0, 9000.0, 25000.0):
        assert chi_of(sdof, 0.9 * B_MIN, speed).zeros_right_of(0.0) == 0
    # At the speed of the first lobe's minimum a pair crosses the axis just above b_lim,min.
    r = np.sqrt(1 + 2 * ZETA)
    speed = 60 * FN * r / (1 + 0.5 + np.arctan(r) / np.pi)
    assert chi_of(sdof, 1.02 * B_MIN, speed).zeros_right_of(0.0) == 2
    # The two poles are the only zeros right of a line just left of them at a tiny width.
    sigma = -ZETA * 2 * np.pi * FN - 1.0
    assert chi_of(sdof, 1e-4 * B_MIN, speed).zeros_right_of(sigma) == 2


def chain(n=8, seed=1):
    """A mass-spring chain with non-proportional damping, tool at the free end."""
    rng = np.random.default_rng(seed)
    ks = rng.uniform(2e7, 6e7, n)
    K = np.diag(ks + np.append(ks[1:], 0.0)) - np.diag(ks[1:], 1) - np.diag(ks[1:], -1)
    D = 4e-4 * K + np.diag(rng.uniform(50.0, 300.0, n))
    dofs = [f"q{i}" for i in range(n)]
    point = Point.from_dofs("tool", {"y": f"q{n - 1}"}, dofs)
    return Structure.from_matrices(np.diag(rng.uniform(5.0, 15.0, n)), D, K, dofs=dofs, points={"tool": point})


@pytest.mark.parametrize("speed", [1500.0, 7000.0, 20000.0])
@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_default_path_gives_the_full_collocation_roots(speed, factor):
    s = chain()
    env = float(lobes(s, CUT, speed_rpm=[speed]).b_lim_envelope_m[0])
    new = characteristic_roots(s, CUT, speed_rpm=speed, width_m=factor * env)
    old = characteristic_roots(s, CUT, speed_rpm=speed, width_m=factor * env, method="full", n_nodes=240)
    assert new.method == "phase" and new.n_nodes == 0 and new.converged
    assert_allclose(new.roots, old.roots, rtol=1e-10)
    assert new.stable == old.stable == (factor < 1)
    # The line certified lies between the 6th root and the next one.
    assert new.roots[-1].real > new.certified_right_of


def test_continuation_along_a_lobe_across_the_stability_boundary(sdof):
    speeds = np.linspace(5000.0, 12000.0, 40)
    width = 1.5 * B_MIN
    path = characteristic_roots_along(sdof, CUT, speed_rpm=speeds, width_m=width)
    envelope = lobes(sdof, CUT, speed_rpm=speeds).envelope_at(speeds)
    stable = np.array([r.stable for r in path])
    assert np.count_nonzero(np.diff(stable)) >= 2  # in and out of a lobe
    margin = np.abs(width / envelope - 1) > 0.02  # off the boundary itself, where the grid decides
    assert np.array_equal(stable[margin], (width < envelope)[margin])
    assert sum(r.method == "continued" for r in path) >= 35
    for r, speed in zip(path, speeds, strict=True):
        old = characteristic_roots(sdof, CUT, speed_rpm=speed, width_m=width, method="full", n_nodes=120)
        assert_allclose(r.roots, old.roots, rtol=1e-10)
        assert r.converged and r.speed_rpm == speed


def test_a_root_the_followed_roots_miss_is_caught_by_the_count(sdof):
    """From 1000 to 1500 rpm the rightmost root is no member of the families followed from 1000 rpm."""
    width = 1.5 * B_MIN
    first, second = characteristic_roots_along(sdof, CUT, speed_rpm=[1000.0, 1500.0], width_m=width, n_roots=1)
    truth = characteristic_roots(sdof, CUT, speed_rpm=1500.0, width_m=width, n_roots=1, method="full")
    assert_allclose(second.roots, truth.roots, rtol=1e-10)
    assert first.method == "phase" and second.method == "phase"  # the continuation was refused
    # What the continuation alone would have returned: its rightmost root is not the rightmost.
    before, after = chi_of(sdof, width, 1000.0), chi_of(sdof, width, 1500.0)
    tracked = characteristic_roots(sdof, CUT, speed_rpm=1000.0, width_m=width, n_roots=6)
    followed, _ = after.newton(after.followed(before, tracked.roots))
    assert np.min(np.abs(followed - truth.roots[0])) > 1e-3 * abs(truth.roots[0])
    sigma = 0.5 * (followed[0].real + followed[1].real)
    assert after.zeros_right_of(sigma) > conjugate_count(followed[followed.real > sigma])


def test_path_follows_the_width_too_and_refuses_bad_shapes(sdof):
    widths = np.linspace(0.5, 1.5, 6) * B_MIN
    path = characteristic_roots_along(sdof, CUT, speed_rpm=6000.0, width_m=widths)
    for r, b in zip(path, widths, strict=True):
        assert_allclose(r.roots, characteristic_roots(sdof, CUT, speed_rpm=6000.0, width_m=b).roots, rtol=1e-10)
    assert [r.b_m for r in path] == list(widths)
    with pytest.raises(ModelError, match=r"speed_rpm, width_m: expected numbers or 1-D arrays of one length"):
        characteristic_roots_along(sdof, CUT, speed_rpm=[3000.0, 4000.0], width_m=[1e-3, 2e-3, 3e-3])
    with pytest.raises(ModelError, match=r"speed_rpm\[1\]: expected a number > 0"):
        characteristic_roots_along(sdof, CUT, speed_rpm=[3000.0, -1.0], width_m=1e-3)
    with pytest.raises(ModelError, match=r"width_m\[0\]: expected a number >= 0"):
        characteristic_roots_along(sdof, CUT, speed_rpm=3000.0, width_m=[-1e-3])


def test_a_mode_the_cut_barely_sees_counts_as_a_pole_zero_pair():
    """Mode 3 (y-component 1e-6 of its shape) is coupled, but its zero of χ lies within rounding of its pole."""
    s = Structure.from_modal(
        [500.0, 420.0, 610.0],
        [0.03, 0.001, 0.0005],
        k=[2e7, 1e7, 1e7],
        mode_directions=[[1.0, 0.0], [3e-7, 1.0], [1e-6, 1.0]],
        directions=("y", "z"),
    )
    new = characteristic_roots(s, CUT, speed_rpm=3000.0, width_m=0.5e-3)
    old = characteristic_roots(s, CUT, speed_rpm=3000.0, width_m=0.5e-3, method="full")
    assert new.method == "phase" and np.isfinite(new.certified_right_of)
    assert_allclose(new.roots, old.roots, rtol=1e-10)
    chi = chi_of(s, 0.5e-3, 3000.0)
    weak = chi.unresolved_poles(new.roots)
    pole_3 = -0.0005 * 2 * np.pi * 610.0
    assert_allclose(weak.real, [pole_3, pole_3], rtol=1e-9)  # the pair and its conjugate
    # The weakly damped, barely seen mode 3 is the rightmost of what the roots leave out.
    assert_allclose(new.uncoupled_max_real, pole_3, rtol=1e-9)
    assert new.stable


def test_a_wide_cut_has_its_rightmost_roots_far_above_the_mode():
    """b = 1 m on a 150 Hz SDOF: the roots that grow fastest are near 1.5 kHz, where |k G_y| ~ 1."""
    s = Structure.from_modal([150.0], [0.03], k=[2e7])
    cut = OrthogonalCut.single(2e9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        new = characteristic_roots(s, cut, speed_rpm=3380.0, width_m=1.0)
    old = characteristic_roots(s, cut, speed_rpm=3380.0, width_m=1.0, method="full")
    assert new.converged and np.isfinite(new.certified_right_of)
    assert_allclose(new.roots, old.roots, rtol=1e-10)
    assert new.chatter_freq_hz > 1400.0


def test_to_dict_holds_the_certified_line(sdof):
    res = characteristic_roots(sdof, CUT, speed_rpm=6000.0, width_m=B_MIN)
    out = res.to_dict()
    assert out["certified_right_of_per_s"] == res.certified_right_of < res.roots[-1].real
    assert characteristic_roots(sdof, CUT, speed_rpm=6000.0, width_m=0.0).to_dict()["certified_right_of_per_s"] is None
