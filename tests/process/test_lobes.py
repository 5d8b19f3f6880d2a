"""Lobe diagrams: SDOF closed forms, two-mode oriented case (modal = matrices), envelope refinement."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import FRF, Point, Structure, frf
from chatterlab.errors import ModelError
from chatterlab.process import LobeDiagram, OrthogonalCut, frequency_grid, lobes

FN, ZETA, K, C0 = 500.0, 0.03, 2.0e7, 1.0e9
B_MIN = 2 * K * ZETA * (1 + ZETA) / C0
F_STAR = FN * np.sqrt(1 + 2 * ZETA)


@pytest.fixture(scope="module")
def sdof():
    return Structure.from_modal([FN], [ZETA], k=[K])


@pytest.fixture(scope="module")
def sdof_diagram(sdof):
    return lobes(sdof, OrthogonalCut.single(C0), speed_rpm=(2000.0, 20000.0), n_speeds=300)


def lobe_minimum_speeds(N):
    r = np.sqrt(1 + 2 * ZETA)
    return 60 * F_STAR / (N + 0.5 + np.arctan(r) / np.pi)


def test_sdof_minimum_and_chatter_frequency(sdof_diagram):
    assert isinstance(sdof_diagram, LobeDiagram)
    assert_allclose(sdof_diagram.b_lim_min_m, B_MIN, rtol=1e-10)
    assert_allclose(sdof_diagram.chatter_freq_hz_at_min, F_STAR, rtol=1e-7)
    assert_allclose(np.min(sdof_diagram.b_lim_envelope_m), B_MIN, rtol=1e-10)


def test_sdof_envelope_touches_minimum_at_lobe_minimum_speeds(sdof_diagram):
    N = np.arange(10)
    speeds = lobe_minimum_speeds(N)
    speeds = speeds[(speeds > 2000) & (speeds < 20000)]
    assert speeds.size == 9
    for speed in speeds:
        at = np.flatnonzero(np.abs(sdof_diagram.speed_rpm / speed - 1) < 1e-7)
        assert at.size == 1, f"lobe minimum at {speed:.2f} rpm not inserted"
        assert_allclose(sdof_diagram.b_lim_envelope_m[at], B_MIN, rtol=1e-10)
    assert_allclose(sdof_diagram.speed_rpm_at_min, lobe_minimum_speeds(1), rtol=1e-7)  # N = 0 is above 20,000 rpm
    # Every requested grid point is kept.
    assert np.all(np.isin(np.linspace(2000, 20000, 300), sdof_diagram.speed_rpm))


def test_sdof_lobes_start_at_vertical_asymptotes(sdof):
    f = np.concatenate([FN * (1 + np.logspace(-8, -1, 400)), np.linspace(1.11 * FN, 3 * FN, 400)])
    d = lobes(sdof, OrthogonalCut.single(C0), speed_rpm=(1000.0, 40000.0), n_speeds=50, freq_hz=f, n_lobes=5)
    for lobe in d.lobes:
        i = np.argmin(lobe.chatter_freq_hz)
        assert_allclose(lobe.speed_rpm[i], 60 * FN / (lobe.N + 1), rtol=1e-6)
        assert lobe.b_lim_m[i] > 1e5 * B_MIN
    assert sorted(lobe.N for lobe in d.lobes) == list(range(6))


def test_measured_frf_minimum_refined_by_interpolation(sdof):
    g = frf(sdof, np.arange(1.0, 1500.0, 2.0))  # 2 Hz steps: about 1/15 of the bandwidth
    raw = np.min(-1 / (2 * C0 * g.values[0, 0].real[g.values[0, 0].real < 0]))
    d = lobes(g, OrthogonalCut.single(C0), speed_rpm=(3000.0, 12000.0), n_speeds=100, point=None)
    assert abs(raw / B_MIN - 1) > 1e-4  # the grid alone misses the minimum ...
    assert_allclose(d.b_lim_min_m, B_MIN, rtol=1e-9)  # ... a local quadratic of 1/G_y finds it
    assert_allclose(d.chatter_freq_hz_at_min, F_STAR, rtol=1e-3)


TWO_FREQ, TWO_ZETA, TWO_K = np.array([260.0, 410.0]), np.array([0.026, 0.04]), np.array([3e7, 5e7])
TWO_DIRS = np.array([[np.cos(0.5), np.sin(0.5)], [np.cos(2.3), np.sin(2.3)]])  # not orthogonal
CUT2 = OrthogonalCut.from_beta(C0, 22.5, normal="x", tangent="y", directions=("x", "y"))


def two_mode_matrices():
    """The same two modes in physical coordinates u = Φ q: M = Φ⁻ᵀ diag(m) Φ⁻¹, etc."""
    omega = 2 * np.pi * TWO_FREQ
    m = TWO_K / omega**2
    c = 2 * TWO_ZETA * np.sqrt(TWO_K * m)
    phi_inv = np.linalg.inv(TWO_DIRS.T)
    dofs = ("x", "y")
    point = Point.from_dofs("tool", {"x": "x", "y": "y"}, dofs)
    return Structure.from_matrices(
        *(phi_inv.T @ np.diag(d) @ phi_inv for d in (m, c, TWO_K)), dofs=dofs, points={"tool": point}
    )


def two_mode_gy(freq_hz):
    r = freq_hz[None, :] / TWO_FREQ[:, None]
    weight = (TWO_DIRS @ CUT2.normal) * (TWO_DIRS @ CUT2.force)
    return np.sum(weight[:, None] / (TWO_K[:, None] * (1 - r**2 + 2j * TWO_ZETA[:, None] * r)), axis=0)


def test_two_mode_oriented_case_modal_equals_matrices():
    modal = Structure.from_modal(TWO_FREQ, TWO_ZETA, k=TWO_K, mode_directions=TWO_DIRS, directions=("x", "y"))
    physical = two_mode_matrices()
    f = np.linspace(50.0, 900.0, 6000)
    speed = np.linspace(1500.0, 15000.0, 400)
    d_modal = lobes(modal, CUT2, speed_rpm=speed, freq_hz=f)
    d_phys = lobes(physical, CUT2, speed_rpm=speed, freq_hz=f)
    d_frf = lobes(frf(modal, f), CUT2, speed_rpm=speed)
    fine = np.linspace(50.0, 900.0, 2_000_001)
    b_exact = np.min(np.where(two_mode_gy(fine).real < 0, -1 / (2 * C0 * two_mode_gy(fine).real), np.inf))
    for d in (d_modal, d_phys, d_frf):
        assert_allclose(d.b_lim_min_m, b_exact, rtol=1e-6)
    assert_allclose(d_phys.envelope_at(speed), d_modal.envelope_at(speed), rtol=1e-7)
    assert_allclose(d_phys.chatter_freq_hz_at_min, d_modal.chatter_freq_hz_at_min, rtol=1e-7)
    assert_allclose(d_frf.envelope_at(speed), d_modal.envelope_at(speed), rtol=1e-4)


def test_envelope_peaks_between_coarse_grid_points_are_found(sdof):
    cut = OrthogonalCut.single(C0)
    coarse = lobes(sdof, cut, speed_rpm=(4000.0, 16000.0), n_speeds=7)
    fine = lobes(sdof, cut, speed_rpm=(4000.0, 16000.0), n_speeds=40000)
    env = fine.b_lim_envelope_m
    peaks = np.flatnonzero((env[1:-1] > env[:-2]) & (env[1:-1] >= env[2:])) + 1
    assert peaks.size >= 3
    for p in peaks:
        near = np.abs(coarse.speed_rpm - fine.speed_rpm[p]) < 2.0
        assert near.any(), f"peak at {fine.speed_rpm[p]:.1f} rpm missed"
        assert_allclose(np.max(coarse.b_lim_envelope_m[near]), env[p], rtol=1e-4)


def test_envelope_is_the_minimum_over_the_lobes(sdof_diagram):
    s = sdof_diagram.speed_rpm
    lowest = np.full(s.size, np.inf)
    for lobe in sdof_diagram.lobes:
        order = np.argsort(lobe.speed_rpm)
        vals = np.interp(s, lobe.speed_rpm[order], lobe.b_lim_m[order], left=np.inf, right=np.inf)
        lowest = np.minimum(lowest, vals)
    inner = (s > 2100) & (s < 19900)
    assert_allclose(sdof_diagram.b_lim_envelope_m[inner], lowest[inner], rtol=1e-6)


def test_frequency_grid_resolves_each_mode():
    s = Structure.from_modal([100.0, 2000.0], [0.001, 0.05], k=[1e7, 1e8])
    grid = frequency_grid(s, points_per_bandwidth=16)
    for fn, zeta in ((100.0, 0.001), (2000.0, 0.05)):
        near = grid[np.abs(grid - fn) <= zeta * fn]
        assert near.size >= 16
    assert grid[-1] == pytest.approx(2.5 * 2000.0)
    assert np.all(np.diff(grid) > 0)


def test_default_lobe_count_reaches_lowest_speed(sdof):
    d = lobes(sdof, OrthogonalCut.single(C0), speed_rpm=(3000.0, 9000.0), n_speeds=50)
    assert np.all(np.isfinite(d.b_lim_envelope_m))
    assert max(lobe.N for lobe in d.lobes) >= int(60 * F_STAR / 3000.0)


def test_to_dict_json_csv_and_plot(sdof_diagram, tmp_path):
    data = sdof_diagram.to_dict()
    for key in ("b_lim_min_m", "chatter_freq_hz_at_min", "speed_rpm", "b_lim_envelope_m", "lobes"):
        assert key in data
    assert set(data["lobes"][0]) >= {"N", "speed_rpm", "b_lim_m", "chatter_freq_hz"}
    assert len(data["speed_rpm"]) == len(data["b_lim_envelope_m"])
    json.dumps(data, allow_nan=False)
    path = tmp_path / "lobes.csv"
    sdof_diagram.to_csv(path)
    table = np.loadtxt(path, delimiter=",")
    assert_allclose(table[:, 0], sdof_diagram.speed_rpm, rtol=1e-8)
    assert_allclose(table[:, 1], sdof_diagram.b_lim_envelope_m, rtol=1e-8)
    ax = sdof_diagram.plot()
    assert ax.get_xlabel() == "spindle speed [rpm]"
    assert any(c.get_hatch() for c in ax.collections)
    assert ax.get_ylim()[1] > 1e3 * B_MIN


def test_bad_input_refused(sdof):
    cut = OrthogonalCut.single(C0)
    with pytest.raises(ModelError, match="c0"):
        OrthogonalCut.single(0.0)
    with pytest.raises(ModelError, match="speed_rpm: must not be empty"):
        lobes(sdof, cut, speed_rpm=[])
    with pytest.raises(ModelError, match="speed_rpm: must be strictly increasing"):
        lobes(sdof, cut, speed_rpm=[3000.0, 2000.0])
    with pytest.raises(ModelError, match="speed_rpm: spindle speeds must be > 0"):
        lobes(sdof, cut, speed_rpm=(0.0, 2000.0), n_speeds=10)
    with pytest.raises(ModelError, match="n_speeds"):
        lobes(sdof, cut, speed_rpm=(1000.0, 2000.0), n_speeds=1)
    with pytest.raises(ModelError, match="n_lobes"):
        lobes(sdof, cut, speed_rpm=[1000.0], n_lobes=-1)
    g = frf(sdof, np.linspace(1, 1000, 100), outputs=["tool.y"], inputs=["tool.y"])
    xy = OrthogonalCut(C0, [1.0, 0.0], [1.0, 0.0], ("x", "y"))
    with pytest.raises(ModelError, match="unknown FRF output 'tool.x'"):
        lobes(g, xy, speed_rpm=[1000.0])
    with pytest.raises(ModelError, match="unknown point 'spindle'"):
        lobes(sdof, cut, speed_rpm=[1000.0], point="spindle")
    positive = FRF(g.freq_hz, np.abs(g.values.real) + 1j * g.values.imag, "receptance", g.outputs, g.inputs)
    with pytest.raises(ModelError, match="Re G_y >= 0 at every frequency"):
        lobes(positive, cut, speed_rpm=[1000.0])
    with pytest.raises(ModelError, match="source"):
        lobes(np.ones(4), cut, speed_rpm=[1000.0])
