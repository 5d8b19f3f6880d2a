"""The eigendecomposition of A behind the oriented form G_y is computed once per system for all its cuts,
and the kept one gives exactly what a fresh eigensolution gives."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy import linalg

from chatterlab.dynamics import Point, Structure
from chatterlab.process import OrthogonalCut, _oriented, b_lim_min

C0 = 2.0e9
CUTS = (
    OrthogonalCut(C0, np.array([1.0, 0.0]), np.array([0.8, 0.6]), ("x", "y")),
    OrthogonalCut(C0, np.array([0.0, 1.0]), np.array([0.6, 0.8]), ("x", "y")),
)


@pytest.fixture(autouse=True)
def _no_kept_eigensolutions():
    _oriented._EIGEN.clear()


def _two_mode(k2: float, freq2_hz: float = 800.0) -> Structure:
    """Two modes in coupled coordinates ``q = T p`` (a modal structure's diagonal M, D, K take the closed form,
    no eigensolution: tests/process/test_oriented_modal.py)."""
    modal = Structure.from_modal(
        [300.0, freq2_hz], [0.03, 0.04], k=[4e7, k2], mode_directions=[[1.0, 0.3], [0.4, 1.0]], directions=("x", "y")
    )
    T = np.array([[1.0, 0.5], [0.0, 1.0]])
    M, D, K = (T.T @ X @ T for X in (modal.M, modal.D, modal.K))
    tool = Point("tool", ("x", "y"), modal.point("tool").matrix @ T)
    return Structure.from_matrices(M, D, K, points={"tool": tool})


def _counting_eig(monkeypatch) -> list:
    calls = []
    plain = linalg.eig

    def eig(a, *args, **kwargs):
        calls.append(a.shape)
        return plain(a, *args, **kwargs)

    monkeypatch.setattr(_oriented.linalg, "eig", eig)
    return calls


def test_two_cuts_of_one_system_take_one_eigensolution(monkeypatch):
    s = _two_mode(3.1e7)
    calls = _counting_eig(monkeypatch)
    kept = [_oriented.oriented_system(s, cut, point="tool") for cut in CUTS]
    assert len(calls) == 1  # one per cut before
    assert kept[0].poles is kept[1].poles and not kept[0].poles.flags.writeable
    _oriented._EIGEN.clear()
    fresh = [_oriented.oriented_system(s, cut, point="tool") for cut in CUTS]
    assert len(calls) == 2
    for a, b in zip(kept, fresh):
        assert_array_equal(a.poles, b.poles)
        assert_array_equal(a.residues, b.residues)
    # The poles are those of the modes, and the limit widths are the same either way.
    assert_allclose(np.sort(np.abs(kept[0].poles)) / (2 * np.pi), [300.0, 300.0, 800.0, 800.0], rtol=1e-12)
    widths = [b_lim_min(s, cut, point="tool") for cut in CUTS]
    _oriented._EIGEN.clear()
    assert widths == [b_lim_min(s, cut, point="tool") for cut in CUTS]


def test_the_key_is_the_matrix_a(monkeypatch):
    calls = _counting_eig(monkeypatch)
    a = _oriented.oriented_system(_two_mode(3.2e7), CUTS[0], point="tool")
    b = _oriented.oriented_system(_two_mode(3.2e7, freq2_hz=810.0), CUTS[0], point="tool")
    assert len(calls) == 2  # another A: solved again
    assert_allclose(np.sort(np.abs(b.poles))[2:] / (2 * np.pi), [810.0, 810.0], rtol=1e-12)
    # Another system object with the same A (built again from the same data): kept λ, V, and the
    # residues of its own B and C (another cut) as a fresh eigensolution gives them.
    again = _two_mode(3.2e7)
    c = _oriented.oriented_system(again, CUTS[1], point="tool")
    assert len(calls) == 2 and c.poles is a.poles
    _oriented._EIGEN.clear()
    fresh = _oriented.oriented_system(again, CUTS[1], point="tool")
    assert len(calls) == 3
    assert_array_equal(c.residues, fresh.residues)
