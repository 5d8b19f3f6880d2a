"""The rebuilt machines of the model-data sensitivities are built once per machine, path and value,
shared between cuts, and give exactly what fresh rebuilds give."""

import gc

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.machine import Machine
from chatterlab.process import OrthogonalCut
from chatterlab.why import _parameters, sensitivities

PATHS = ["structure.bodies[1].mass", "structure.connectors[1].k"]


def _counting(monkeypatch) -> list:
    calls = []
    plain = Machine.with_value

    def with_value(self, path, value):
        calls.append((path, value))
        return plain(self, path, value)

    monkeypatch.setattr(Machine, "with_value", with_value)
    return calls


def _two_cuts(machine):
    # The file's cut and one with another C0 (as the cross slide's grooving and turning share a machine).
    return machine.cut, OrthogonalCut(
        0.5 * machine.cut.c0, machine.cut.normal, machine.cut.force, machine.cut.directions
    )


def test_two_cuts_share_the_rebuilds_and_match_fresh_ones(two_mass, monkeypatch):
    machine = two_mass.with_value(PATHS[0], two_mass.data["structure"]["bodies"][1]["mass"])  # a new base: no entries
    calls = _counting(monkeypatch)
    cached = [sensitivities(machine, cut=cut, paths=PATHS) for cut in _two_cuts(machine)]
    assert len(calls) == 2 * len(PATHS)  # ± a step per path, for both cuts together (4 per path before)
    assert len(set(calls)) == len(calls)

    # The plain path: every rebuild fresh.
    monkeypatch.setattr(_parameters, "rebuilt", lambda m, path, x: m.with_value(path, x))
    calls.clear()
    fresh = [sensitivities(machine, cut=cut, paths=PATHS) for cut in _two_cuts(machine)]
    assert len(calls) == 2 * 2 * len(PATHS)
    for a, b in zip(cached, fresh):
        assert [p.name for p in a.parameters] == [p.name for p in b.parameters]
        assert_array_equal([p.d_b_dp for p in a.parameters], [p.d_b_dp for p in b.parameters])
        assert a.b_lim_m == b.b_lim_m


def test_rebuilt_is_with_value_kept_while_the_machine_lives(two_mass):
    machine = two_mass.with_value(PATHS[1], 2.0e7)
    first = _parameters.rebuilt(machine, PATHS[0], 6.0)
    assert _parameters.rebuilt(machine, PATHS[0], 6.0) is first
    other = _parameters.rebuilt(machine, PATHS[0], 6.5)
    assert other is not first
    fresh = machine.with_value(PATHS[0], 6.0)
    for name in ("M", "D", "K"):
        assert_array_equal(getattr(first.structure, name), getattr(fresh.structure, name))
    assert not np.array_equal(other.structure.M, first.structure.M)
    assert machine in _parameters._REBUILT
    n = len(_parameters._REBUILT)
    del machine, first, other
    gc.collect()
    assert len(_parameters._REBUILT) == n - 1  # the entries went with their machine


def test_the_cross_slides_model_data_sensitivities_are_those_of_geometries_computed_afresh(
    cross_slide_machine, monkeypatch
):
    """The rebuilds share the base machine's assembly geometry (J, W, N; a lead's its own): the paper's
    exact sensitivities are the same as with every geometry computed again."""
    from chatterlab.mechanics import _geometry

    paths = ("tool_holder.bolt_stiffness.value", "drive.rotor_inertia.value", "ball_screw.U.lead.value")
    monkeypatch.setattr(_parameters, "rebuilt", lambda m, path, x: m.with_value(path, x))
    cut = cross_slide_machine.cuts["grooving"]
    misses = []
    computed = _geometry.Geometry.__init__

    def counting(self, *args):
        misses.append(1)
        computed(self, *args)

    monkeypatch.setattr(_geometry.Geometry, "__init__", counting)
    monkeypatch.setattr(_geometry, "_CACHE", type(_geometry._CACHE)())
    shared = sensitivities(cross_slide_machine, cut=cut, paths=paths, only_paths=True)
    assert len(misses) == 3  # the first rebuild's and the lead's ± steps: four rebuilds reuse the first's
    monkeypatch.setattr(_geometry, "CACHE_SIZE", 0)
    monkeypatch.setattr(_geometry, "_CACHE", type(_geometry._CACHE)())
    misses.clear()
    afresh = sensitivities(cross_slide_machine, cut=cut, paths=paths, only_paths=True)
    assert len(misses) == 2 * len(paths)
    for path in paths:
        a, b = shared.get(path), afresh.get(path)
        assert_allclose(a.d_b_dp, b.d_b_dp, rtol=1e-12, atol=0)
        assert_allclose(a.d_ln_b_d_ln_p, b.d_ln_b_d_ln_p, rtol=1e-12, atol=0)
