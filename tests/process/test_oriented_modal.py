"""A structure of uncoupled modes takes G_y in closed form (no eigensolution); it equals the eigensolution's
G_y, derivatives, lobes and minima — the reference is the same structure as a StateSpace, which always
takes the eigensolution."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, _oriented, b_lim_min, lobe_envelope, lobes

MODELS = {
    "1 mode": dict(freq_hz=[500.0], zeta=[0.03], k=[2e7], mode_directions=None, directions=("u",)),
    "2 modes, skew": dict(
        freq_hz=[118.0, 260.0], zeta=[0.028, 0.026], k=[4e7, 6e7],
        mode_directions=[[1.0, 0.3], [0.8, -0.6]], directions=("u", "w"),
    ),
    "5 modes, 3 directions": dict(
        freq_hz=[150.0, 310.0, 320.0, 900.0, 1700.0], zeta=[0.05, 0.02, 0.015, 0.04, 0.3], k=[3e7, 8e7, 5e7, 2e8, 9e8],
        mode_directions=[[1, 0.2, 0], [0.3, -1, 0.5], [0.7, 0.7, 0.1], [0, 0.4, -1], [1, 1, 1]], directions=("u", "v", "w"),
    ),
}  # fmt: skip


def _structure(name: str) -> Structure:
    spec = dict(MODELS[name])
    return Structure.from_modal(spec.pop("freq_hz"), spec.pop("zeta"), **spec)


def _cut(directions) -> OrthogonalCut:
    if len(directions) == 1:
        return OrthogonalCut.single(2e9, factor=0.8, direction=directions[0])
    return OrthogonalCut.from_beta(2e9, 22.5, normal=directions[0], tangent=directions[-1], directions=directions)


def _reference(structure: Structure, cut: OrthogonalCut):
    """The same structure as a StateSpace of the cut's channels: the eigensolution path."""
    channels = cut.channels("tool")
    return structure.to_state_space(inputs=channels, outputs=channels)


def _refuse_eigensolutions(monkeypatch) -> None:
    def refuse(A):
        raise AssertionError("a structure of uncoupled modes needs no eigensolution")

    monkeypatch.setattr(_oriented, "_eigen", refuse)


@pytest.mark.parametrize("name", list(MODELS))
def test_closed_form_equals_the_eigensolution(name):
    structure = _structure(name)
    cut = _cut(MODELS[name]["directions"])
    reference = _oriented.oriented_system(_reference(structure, cut), cut, point="tool")
    closed = _oriented.oriented_system(structure, cut, point="tool")
    # the poles λ = −ζω_n ± jω_n√(1−ζ²) of the modes, in conjugate pairs
    omega, zeta = 2 * np.pi * np.array(MODELS[name]["freq_hz"]), np.array(MODELS[name]["zeta"])
    upper = -zeta * omega + 1j * omega * np.sqrt(1 - zeta**2)
    assert_allclose(closed.poles, np.column_stack([upper, upper.conj()]).ravel(), rtol=1e-14)
    assert_allclose(np.sort_complex(closed.poles), np.sort_complex(reference.poles), rtol=1e-12)
    f = np.linspace(1.0, 2500.0, 3001)
    assert_allclose(closed(2j * np.pi * f), reference(2j * np.pi * f), rtol=1e-12, atol=0)
    for got, want in zip(closed.derivatives_hz(f), reference.derivatives_hz(f)):
        assert_allclose(got, want, rtol=1e-12, atol=0)
    # the state space it carries (the delay equation's full collocation) is the structure's
    assert_allclose(closed.A, reference.A, rtol=1e-14, atol=0)
    assert_allclose(closed.b, reference.b, rtol=1e-14, atol=1e-30)
    assert_allclose(closed.c, reference.c, rtol=1e-14, atol=1e-30)
    assert closed.d == 0.0 and not closed.use_direct


@pytest.mark.parametrize("name", list(MODELS))
def test_lobes_and_minima_without_an_eigensolution(name, monkeypatch):
    structure = _structure(name)
    cut = _cut(MODELS[name]["directions"])
    speed = np.linspace(600.0, 12000.0, 90)
    reference = lobe_envelope(_reference(structure, cut), cut, speed_rpm=speed)
    reference_min = b_lim_min(_reference(structure, cut), cut)
    _refuse_eigensolutions(monkeypatch)
    fast = lobe_envelope(structure, cut, speed_rpm=speed)
    assert_allclose(fast.b_lim_min_m, reference.b_lim_min_m, rtol=1e-12)
    assert_allclose(fast.chatter_freq_hz_at_min, reference.chatter_freq_hz_at_min, rtol=1e-12)
    assert_allclose(fast.b_lim_envelope_m, reference.b_lim_envelope_m, rtol=1e-12)
    assert_allclose(b_lim_min(structure, cut), reference_min, rtol=1e-12)
    assert_allclose(lobes(structure, cut, speed_rpm=speed).envelope_at(speed), reference.b_lim_envelope_m, rtol=1e-12)


def test_other_structures_take_the_eigensolution():
    """An overdamped mode (ζ ≥ 1) or a free one (k = 0) is no pair of closed-form poles: the eigensolution."""
    overdamped = Structure.from_modal([200.0, 900.0], [0.03, 1.5], k=[3e7, 5e7])
    assert _oriented._modal_system(overdamped, OrthogonalCut.single(2e9), ("tool.y",)) is None
    free = Structure.from_matrices(np.eye(1), np.eye(1) * 10.0, np.zeros((1, 1)))
    assert _oriented._modal_system(free, OrthogonalCut.single(2e9), ("q1",)) is None
    osys = _oriented.oriented_system(overdamped, OrthogonalCut.single(2e9), point="tool")
    omega = 2 * np.pi * 900.0  # the overdamped mode's real poles ω(−ζ ± √(ζ²−1))
    assert_allclose(np.sort(osys.poles.real)[:2], omega * (-1.5 + np.array([-1, 1]) * np.sqrt(1.25)), rtol=1e-10)


def test_an_undamped_mode_is_refused():
    undamped = Structure.from_modal([500.0], [0.0], k=[2e7])
    with pytest.raises(ModelError, match="not stable without cutting"):
        lobe_envelope(undamped, OrthogonalCut.single(2e9), speed_rpm=[1000.0, 2000.0])
