"""The study's lean pieces of the lobes: the envelope's values alone and the Newton-refined minima."""

import importlib

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.dynamics import Structure
from chatterlab.process import OrthogonalCut
from chatterlab.process import _envelope as envelope_module
from chatterlab.process._envelope import LobeCurves, envelope, envelope_values
from chatterlab.process._minima import local_minima, refine_minima

lobes_module = importlib.import_module("chatterlab.process.lobes")


def _random_curves(seed: int, per_row: bool) -> LobeCurves:
    rng = np.random.default_rng(seed)
    n_rows, n_points = 12, 40
    speeds = np.round(rng.uniform(0.0, 100.0, (n_rows, n_points)), 1)  # lobe points on grid points, ties
    b = rng.uniform(0.1, 1.0, (n_rows, n_points) if per_row else n_points)
    return LobeCurves(
        np.arange(n_rows), speeds, b, np.arange(n_points, dtype=float), rng.uniform(size=n_points - 1) > 0.15
    )


GRIDS = {
    "evenly spaced": np.linspace(0.0, 100.0, 201),
    "uneven": np.concatenate([np.linspace(0.0, 50.0, 26), np.geomspace(51.0, 100.0, 40)]),
}


@pytest.mark.parametrize("grid_name", list(GRIDS))
@pytest.mark.parametrize("per_row", [False, True])
@pytest.mark.parametrize("block_points", [1, 37, 1 << 16])
def test_values_alone_are_the_envelopes_bit_for_bit(monkeypatch, grid_name, per_row, block_points):
    grid = GRIDS[grid_name]
    monkeypatch.setattr(envelope_module, "_BLOCK_POINTS", block_points)
    for seed in range(4):
        curves = _random_curves(seed, per_row)
        assert_array_equal(envelope_values(curves, grid), envelope(curves, grid).b_lim_m)


def test_values_alone_on_real_lobes():
    """Two modes down to 300 rpm (~300 lobes, most skipped): the values of the full envelope."""
    structure = Structure.from_modal(
        [300.0, 1500.0], [0.03, 0.02], k=[4e7, 3e8], mode_directions=[[1.0, 0.3], [0.4, 1.0]], directions=("x", "y")
    )
    cut = OrthogonalCut(2.0e9, np.array([1.0, 0.0]), np.array([0.8, 0.6]), ("x", "y"))
    points = lobes_module._lobe_points(structure, cut, (300.0, 3000.0), 120, None, "tool", None, None)
    values = envelope_values(points.curves, points.grid)
    assert_array_equal(values, envelope(points.curves, points.grid).b_lim_m)
    assert np.isfinite(values).all()


def _oriented_sdof(fn, zeta, k):
    return lobes_module._oriented(Structure.from_modal([fn], [zeta], k=[k]), OrthogonalCut.single(1e9), "tool", None)


@pytest.mark.parametrize("steps", ["numpy, all minima at once", "python floats, per minimum"])
@pytest.mark.parametrize(("fn", "zeta"), [(500.0, 0.03), (118.0, 0.005), (2600.0, 0.08)])
def test_newton_finds_the_sdof_minimum_of_re_g_exactly(fn, zeta, steps):
    """min Re G_y of an SDOF lies at f_n·√(1 + 2ζ), where Re G_y = −1/(4kζ(1 + ζ))."""
    k = 2.0e7
    o = _oriented_sdof(fn, zeta, k)
    assert o.derivatives_at is not None  # two poles: the lobes take the per-minimum steps
    idx = local_minima(o.gy.real, o.gy.real < 0)
    at = o.derivatives_at if steps.startswith("python") else None
    f, g = refine_minima(o.freq_hz, o.gy, idx, o.exact, derivatives=o.derivatives, derivatives_at=at)
    assert_allclose(f, [fn * np.sqrt(1 + 2 * zeta)], rtol=1e-14)
    assert_allclose(g.real, [-1.0 / (4 * k * zeta * (1 + zeta))], rtol=1e-13)
    # The bounded Brent search (the fallback) stops at sqrt(eps) of f: the same minimum to 1e-7.
    f_brent, g_brent = refine_minima(o.freq_hz, o.gy, idx, o.exact)
    assert_allclose(f_brent, f, rtol=1e-7)
    assert_allclose(g_brent.real, g.real, rtol=1e-12)


def test_newton_per_minimum_in_floats_finds_the_minima_of_numpys_steps():
    """Two coupled directions, two modes (four poles): the same minima of Re G_y both ways, to rounding."""
    structure = Structure.from_modal(
        [118.0, 262.0], [0.028, 0.026], k=[4e7, 6e7], mode_directions=[[1.0, 0.3], [0.8, -0.6]], directions=("u", "w")
    )
    cut = OrthogonalCut.from_beta(2e9, 22.5, normal="u", tangent="w", directions=("u", "w"))
    o = lobes_module._oriented(structure, cut, "tool", None)
    idx = local_minima(o.gy.real, o.gy.real < 0)
    assert idx.size == 2
    f_numpy, g_numpy = refine_minima(o.freq_hz, o.gy, idx, o.exact, derivatives=o.derivatives)
    f_floats, g_floats = refine_minima(o.freq_hz, o.gy, idx, o.exact, derivatives_at=o.derivatives_at)
    assert_allclose(f_floats, f_numpy, rtol=1e-14)
    assert_allclose(g_floats, g_numpy, rtol=1e-13)
    assert np.all(np.abs(f_floats - o.freq_hz[idx]) < np.abs(o.freq_hz[idx + 1] - o.freq_hz[idx - 1]))
