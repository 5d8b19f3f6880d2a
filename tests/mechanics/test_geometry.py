"""The geometry of an assembly is computed once per exact geometry and reused by rebuilds that change only
element values: their matrices equal the closed forms, an independent dense assembly and a build from scratch."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.mechanics import Assembly, Bushing, Marker, Prismatic, RigidBody, SpringDamper, _geometry
from chatterlab.mechanics._constraints import eliminate
from chatterlab.models.cross_slide import build_assembly, load_data
from chatterlab.paths import set_path

X = (1.0, 0.0, 0.0)
SMALL = 1e-3 * np.eye(3)


def _chain(m1: float, m2: float, k1: float, k2: float, c2: float, x2: float = 1.0) -> Assembly:
    bodies = [RigidBody("m1", m1, (0, 0, 0), SMALL), RigidBody("m2", m2, (x2, 0, 0), SMALL)]
    springs = [
        SpringDamper("k1", "frame", "m1", (0, 0, 0), X, k1),
        SpringDamper("k2", "m1", "m2", (x2, 0, 0), X, k2, d=c2),
    ]
    guides = [Prismatic("g1", "frame", "m1", (0, 0, 0), axis=X), Prismatic("g2", "frame", "m2", (x2, 0, 0), axis=X)]
    return Assembly(bodies, springs, guides, {"tool": Marker("m2", (x2, 0, 0))})


@pytest.fixture
def empty_cache(monkeypatch):
    monkeypatch.setattr(_geometry, "_CACHE", type(_geometry._CACHE)())


def test_a_rebuild_with_other_values_reuses_the_geometry_and_has_the_closed_form_matrices(empty_cache):
    first = _chain(2.0, 1.0, 1e6, 5e5, 0.0)
    first.linearize()
    m1, m2, k1, k2, c2 = 3.0, 0.5, 2e6, 7e5, 40.0
    changed = _chain(m1, m2, k1, k2, c2)
    assert changed._geometry() is first._geometry()  # found by its key, not computed again
    s = changed.linearize()
    assert s.dofs == ("m1.x", "m2.x")
    assert_allclose(s.M, np.diag([m1, m2]), rtol=1e-15, atol=0)
    assert_allclose(s.K, [[k1 + k2, -k2], [-k2, k2]], rtol=1e-15, atol=0)
    assert_allclose(s.D, [[c2, -c2], [-c2, c2]], rtol=1e-15, atol=0)


def test_a_moved_spring_or_a_new_bushing_component_is_another_geometry(empty_cache):
    base = _chain(2.0, 1.0, 1e6, 5e5, 0.0)
    moved = _chain(2.0, 1.0, 1e6, 5e5, 0.0, x2=1.5)
    assert moved._geometry() is not base._geometry()

    def bushing(kz: float) -> Assembly:
        body = RigidBody("b", 1.0, (0, 0, 0), SMALL)
        K = np.diag([1e6, 1e6, kz, 1e3, 1e3, 1e3])
        return Assembly([body], [Bushing("mount", "frame", "b", (0, 0, 0), K)])

    # The bushing's W has the rows of the components its K uses: kz = 0 leaves out the z row.
    assert bushing(2e6)._geometry() is bushing(3e6)._geometry()
    assert bushing(0.0)._geometry() is not bushing(2e6)._geometry()
    assert_allclose(bushing(0.0).linearize().K[2, 2], 0.0, atol=0)
    assert_allclose(bushing(3e6).linearize().K[2, 2], 3e6, rtol=1e-15)


def _dense_reference(asm: Assembly) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Nᵀ M N``, ``Nᵀ D N``, ``Nᵀ K N`` assembled densely from the parts, every map computed here."""
    bodies, connectors, joints = asm.parts()
    r = len(asm.coordinates)
    M, D, K = np.zeros((r, r)), np.zeros((r, r)), np.zeros((r, r))
    for body in bodies:
        if body.coordinates:
            cols = asm.body_columns(body.name)
            for full, local in zip((M, D, K), body.matrices()):
                full[cols, cols] += 0.5 * (local + local.T)
    for connector in connectors:
        W, k, d = connector.terms(asm._attach)
        K += W.T @ (0.5 * (k + k.T)) @ W
        D += W.T @ (0.5 * (d + d.T)) @ W
    J = np.vstack([joint.rows(asm._attach)[0] for joint in joints])
    N = eliminate(J, asm._dependency_preference()).N
    return tuple(N.T @ A @ N for A in (M, D, K))


def test_the_cross_slide_rebuilt_with_other_values_equals_a_dense_assembly_and_a_fresh_build(monkeypatch):
    data = load_data()
    changes = {
        "tool_holder.mass.value": 1.3 * data["tool_holder"]["mass"]["value"],
        "dovetail.U.delta.value": 2.0 * data["dovetail"]["U"]["delta"]["value"],
        "ball_screw.W.nut_axial.value": 0.8 * data["ball_screw"]["W"]["nut_axial"]["value"],
    }
    base = build_assembly(data)[0]
    base.linearize()
    changed_data = set_path(data, changes)
    changed = build_assembly(changed_data)[0]
    assert changed._geometry() is base._geometry()
    reused = changed.linearize()
    for got, expected in zip((reused.M, reused.D, reused.K), _dense_reference(changed)):
        assert_allclose(got, expected, rtol=0, atol=1e-13 * np.abs(expected).max())
    monkeypatch.setattr(_geometry, "_CACHE", type(_geometry._CACHE)())
    fresh = build_assembly(changed_data)[0].linearize()  # everything computed again
    for name in ("M", "D", "K"):
        assert_array_equal(getattr(reused, name), getattr(fresh, name))
    assert_array_equal(reused.points["tool"].matrix, fresh.points["tool"].matrix)
    # A value that moves things (the nut's position) is a geometry of its own.
    moved = build_assembly(set_path(data, {"ball_screw.U.nut_distance.value": 0.1}))[0]
    assert moved._geometry() is not base._geometry()


def test_the_kept_geometries_are_bounded_in_number_and_bytes(empty_cache, monkeypatch):
    monkeypatch.setattr(_geometry, "CACHE_SIZE", 2)
    chains = [_chain(2.0, 1.0, 1e6, 5e5, 0.0, x2=x) for x in (1.0, 1.5, 2.0)]
    for chain in chains:
        chain.linearize()
    assert len(_geometry._CACHE) == 2 and chains[0]._geometry() not in _geometry._CACHE.values()
    monkeypatch.setattr(_geometry, "CACHE_BYTES", 1)  # every geometry is larger: only the newest stays
    _chain(2.0, 1.0, 1e6, 5e5, 0.0, x2=2.5).linearize()
    assert len(_geometry._CACHE) == 1
