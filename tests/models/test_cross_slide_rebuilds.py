"""Rebuilding the cross slide with one value changed reuses the FE bodies that value does not touch,
and gives exactly the machine a build from scratch gives."""

import importlib

import numpy as np
from numpy.testing import assert_array_equal

from chatterlab.mechanics import FlexibleBody
from chatterlab.models import cross_slide
from chatterlab.models.paper import _with
from chatterlab.paths import set_path

cs = importlib.import_module("chatterlab.models.cross_slide")


def _fe(machine) -> dict:
    return {b.name: b for b in machine.assembly.parts()[0] if isinstance(b, FlexibleBody)}


def _assert_same_structure(a, b) -> None:
    assert a.dofs == b.dofs
    for name in ("M", "D", "K"):
        assert_array_equal(getattr(a, name), getattr(b, name))
    assert_array_equal(a.point("tool").matrix, b.point("tool").matrix)


def test_rebuilds_reuse_the_untouched_fe_bodies_and_equal_fresh_builds():
    base = cross_slide()
    changes = {
        "tool_holder.mass.value": 1.1 * base.data["tool_holder"]["mass"]["value"],  # no FE body
        "fe_bodies.1.mass_scale.value": 1.1 * base.data["fe_bodies"][1]["mass_scale"]["value"],  # the W slide
        "ball_screw.W.nut_distance.value": 150.0,  # moves the bodies the W axis carries
    }
    for path, value in changes.items():
        cs._FE_BODIES.clear()
        base = cross_slide()  # its FE bodies are the ones kept
        kept = _fe(base)
        changed = cross_slide(data=set_path(base.data, {path: value}))
        reused = {name for name, body in _fe(changed).items() if body is kept[name]}
        cs._FE_BODIES.clear()
        fresh = cross_slide(data=set_path(base.data, {path: value}))
        assert not any(body is kept[name] for name, body in _fe(fresh).items())
        _assert_same_structure(changed.structure, fresh.structure)
        _assert_same_structure(changed.locked, fresh.locked)
        carried = {b["name"] for b in base.data["fe_bodies"] if "W" in b.get("carried_by", "")}
        expected = {
            "tool_holder.mass.value": set(kept),
            "fe_bodies.1.mass_scale.value": set(kept) - {base.data["fe_bodies"][1]["name"]},
            "ball_screw.W.nut_distance.value": set(kept) - carried,
        }[path]
        assert reused == expected, path
        assert not np.array_equal(changed.structure.M, base.structure.M), path


def test_content_keys_tell_values_and_types_apart():
    assert cs._content({"a": [1.0, 2]}) == cs._content({"a": [1.0, 2]})
    assert cs._content({"a": [1.0, 2]}) != cs._content({"a": [1.0, 2.0]})
    assert cs._content({"a": 0.0}) != cs._content({"a": -0.0})
    assert cs._content({"a": np.zeros(3)}) is None  # not keyed: built every time


def test_paper_delta_study_reuses_the_model_at_its_own_delta():
    cross_slide_machine = cross_slide()
    delta = cross_slide_machine.data["dovetail"]["U"]["delta"]["value"]
    same = {f"dovetail.{axis}.delta.value": float(delta) for axis in cross_slide_machine.data["dovetail"]}
    assert _with(cross_slide_machine, same) is cross_slide_machine
    other = _with(cross_slide_machine, {"dovetail.U.delta.value": 2.0 * float(delta)})
    assert other is not cross_slide_machine
    assert not np.array_equal(other.structure.D, cross_slide_machine.structure.D)
