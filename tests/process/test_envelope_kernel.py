"""The envelope's values in the compiled loop (numba) equal the numpy path's, bit for bit, and its lobes are the numpy path's."""

import importlib
import sys

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from chatterlab.dynamics import Structure
from chatterlab.process import OrthogonalCut
from chatterlab.process import _envelope as envelope_module
from chatterlab.process._envelope import LobeCurves, envelope, envelope_values, numpy_envelope, numpy_envelope_values

pytest.importorskip("numba")
from chatterlab.process._envelope_kernel import compiled_envelope_values  # noqa: E402

lobes_module = importlib.import_module("chatterlab.process.lobes")


def _curves(seed: int, per_row: bool, nan: bool = False) -> LobeCurves:
    rng = np.random.default_rng(seed)
    n_rows, n_points = 15, 50
    speeds = np.round(rng.uniform(0.0, 100.0, (n_rows, n_points)), 1)  # on grid points and tied
    speeds[:, 5] = speeds[:, 4]  # segments of zero length
    b = rng.uniform(0.1, 1.0, (n_rows, n_points) if per_row else n_points)
    if nan:
        b[..., 7] = np.nan
    joined = rng.uniform(size=(n_rows, n_points - 1) if per_row else n_points - 1) > 0.15
    return LobeCurves(np.arange(n_rows), speeds, b, np.arange(n_points, dtype=float), joined)


@pytest.mark.parametrize("per_row", [False, True])
@pytest.mark.parametrize("nan", [False, True])
def test_compiled_equals_numpy_bit_for_bit(per_row, nan):
    grids = (np.linspace(0.0, 100.0, 201), np.concatenate([np.linspace(5.0, 50.0, 26), np.geomspace(51.0, 90.0, 40)]))
    for seed in range(5):
        curves = _curves(seed, per_row, nan)
        for grid in grids:
            compiled = compiled_envelope_values(curves.speed_rpm, curves.b_lim_m, curves.joined, grid)
            with np.errstate(invalid="ignore"):  # NaN in np.minimum.at
                reference = numpy_envelope_values(curves, grid)
            assert_array_equal(compiled, reference)
            assert_array_equal(envelope_values(curves, grid), compiled)


@pytest.mark.parametrize("per_row", [False, True])
@pytest.mark.parametrize("nan", [False, True])
def test_the_compiled_envelope_picks_the_numpy_envelopes_segments(per_row, nan, monkeypatch):
    """Lobe points on grid points and tied (the speeds rounded to 0.1 rpm): the same tie rule."""
    monkeypatch.setattr(envelope_module, "_BLOCK_POINTS", 101)  # several blocks of rows in numpy
    grid = np.linspace(0.0, 100.0, 201)
    for seed in range(5):
        curves = _curves(seed, per_row, nan)
        with np.errstate(invalid="ignore"):  # NaN in np.minimum.at
            reference = numpy_envelope(curves, grid)
        compiled = envelope(curves, grid)  # numba is loaded: the compiled loops
        for name in ("b_lim_m", "row", "seg", "piece_first", "piece_last"):
            assert_array_equal(getattr(compiled, name), getattr(reference, name), err_msg=f"{name}, seed {seed}")


def test_compiled_equals_numpy_on_real_lobes():
    """Two modes down to 300 rpm (~300 lobes): the values of the numpy path."""
    structure = Structure.from_modal(
        [300.0, 1500.0], [0.03, 0.02], k=[4e7, 3e8], mode_directions=[[1.0, 0.3], [0.4, 1.0]], directions=("x", "y")
    )
    cut = OrthogonalCut(2.0e9, np.array([1.0, 0.0]), np.array([0.8, 0.6]), ("x", "y"))
    points = lobes_module._lobe_points(structure, cut, (300.0, 3000.0), 120, None, "tool", None, None)
    values = envelope_values(points.curves, points.grid)
    assert_array_equal(values, numpy_envelope_values(points.curves, points.grid))
    assert np.isfinite(values).all() and values.min() > 0


def test_without_numba_the_numpy_path(monkeypatch):
    curves = _curves(3, per_row=False)
    grid = np.linspace(0.0, 100.0, 51)
    monkeypatch.setattr(envelope_module, "_numba_available", lambda: False)
    monkeypatch.setattr(envelope_module, "numpy_envelope_values", lambda c, g: np.full(g.size, -1.0))
    assert_array_equal(envelope_values(curves, grid), -1.0)  # the fallback was called


def test_a_process_without_numba_loaded_takes_it_once_the_numpy_path_has_spent_its_import(monkeypatch):
    """A study worker does not pay numba's import for a few cheap envelopes: numpy until it would pay."""
    curves = _curves(4, per_row=False)
    grid = np.linspace(0.0, 100.0, 51)
    expected = numpy_envelope_values(curves, grid)
    monkeypatch.delitem(sys.modules, "numba")  # as in a fresh worker (the kernel module stays loaded)
    monkeypatch.setattr(envelope_module, "_numpy_points", 0)
    monkeypatch.setattr(envelope_module, "_COMPILE_AFTER_POINTS", 2 * curves.speed_rpm.size)
    numpy_calls = []

    def counted(c, g):
        numpy_calls.append(g.size)
        return expected

    monkeypatch.setattr(envelope_module, "numpy_envelope_values", counted)
    for _ in range(4):
        assert_array_equal(envelope_values(curves, grid), expected)
    assert len(numpy_calls) == 2  # two envelopes in numpy, then the compiled loop
