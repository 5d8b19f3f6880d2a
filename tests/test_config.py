"""The one TOML table checker (chatterlab._config) and the unit table it reads units with."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import chatterlab
from chatterlab import units
from chatterlab._config import Table, finite_number, quantity, unit_factor
from chatterlab.errors import ConfigError
from chatterlab.models.cross_slide import FILE_UNITS, unit_scale, value


def test_messages_name_the_file_the_table_and_the_key():
    data = {"structure": {"modes": [{"freq_hz": 100.0}, {"freq_hz": -5}]}}
    root = Table(data, "m.toml", "", ("structure",))
    modes = root.table("structure", ("modes",)).tables("modes", ("freq_hz",))
    assert_allclose(modes[0].number("freq_hz", minimum=0.0, unit="Hz"), 100.0, rtol=0, atol=0)
    located = r"^m\.toml: \[structure\.modes\]\[1\]\.freq_hz: expected a number > 0 Hz, got -5$"
    with pytest.raises(ConfigError, match=located):
        modes[1].number("freq_hz", minimum=0.0, unit="Hz")
    with pytest.raises(ConfigError, match=r"^m\.toml: unknown key 'cutting'; allowed keys are \['structure'\]$"):
        Table({"cutting": {}}, "m.toml", "", ("structure",))
    with pytest.raises(ConfigError, match=r"^m\.toml: \[structure\]: missing required key 'kind'$"):
        root.table("structure", ("modes", "kind")).string("kind")


def test_a_table_named_by_its_caller_and_every_unknown_key():
    where = "m.toml: [structure] bodies[2] ('carriage')"
    with pytest.raises(
        ConfigError,
        match=r"bodies\[2\] \('carriage'\): unknown key\(s\) \['colour', 'size'\]; "
        r"allowed keys are \['mass', 'name'\]",
    ):
        Table.at_location({"name": "c", "size": 1, "colour": "red"}, where, ("name", "mass"), all_unknown=True)
    body = Table.at_location(
        {"mass": True, "inertia": [1.0, 2.0], "n": 2.5, "beam": {"E": 1}}, where, ("mass", "inertia", "n", "beam")
    )
    with pytest.raises(ConfigError, match=r"\('carriage'\)\.mass: expected a finite number, got True"):
        body.number("mass")
    with pytest.raises(ConfigError, match=r"\('carriage'\)\.inertia: expected an array of shape \(3,\)"):
        body.array("inertia", (3,))
    with pytest.raises(ConfigError, match=r"\('carriage'\)\.n: expected an integer >= 1, got 2\.5"):
        body.integer("n", minimum=1)
    with pytest.raises(ConfigError, match=r"\('carriage'\)\.beam: unknown key 'E'"):
        body.table("beam", ("rho",))
    assert body.number("missing", default=None) is None
    with pytest.raises(ConfigError, match=r"^\[\[parameters\]\]\[0\]\.low: expected a number, got nan$"):
        finite_number(float("nan"), "[[parameters]][0].low", "a number")


def test_electrical_units_and_percent_are_in_the_unit_table():
    # The drive's constants: V·s/rad and N·m/A are one dimension (K_E = K_T in SI), Ω = V/A, H = Ω·s.
    for unit, factor, equal in [
        ("V·s/rad", 1.0, "N·m/(A·rad)"),
        ("Ohm", 1.0, "V/A"),
        ("mH", 1e-3, "Ohm·ms"),
        ("A·s/rad", 1.0, "A/(rad/s)"),
        ("%", 1e-2, "cm/m"),
        ("-", 1.0, "m/m"),
    ]:
        got_factor, dimension = units.parse_unit(unit)
        assert_allclose(got_factor, factor, rtol=1e-15, atol=0)
        assert dimension == units.parse_unit(equal)[1]
        assert_allclose(units.parse_unit(equal)[0], factor, rtol=1e-15, atol=0)
    assert units.parse_unit("V/A")[1] == (2, 1, -3, 0, 0, -2)
    assert units.parse_unit("N·m/A")[1] != units.parse_unit("N·m")[1]
    assert units.parse_unit("kg·m^2")[1] == (2, 1, 0, 0, 0)  # mechanical units keep five exponents


def test_the_cross_slide_reads_its_units_from_the_unit_table():
    assert_allclose(value({"value": 13.3, "unit": "mH", "source": "paper"}, "drive.L_s"), 13.3e-3, rtol=1e-15)
    assert_allclose(value({"value": [20.0, 25.0], "unit": "%", "source": "assumed"}, "zeta"), [0.2, 0.25], rtol=1e-15)
    assert_allclose(value({"value": 30.0, "unit": "deg", "source": "paper"}, "cut.beta_deg"), 30.0, rtol=0)  # *_deg
    for unit in FILE_UNITS:
        expected = 1.0 if unit == "deg" else units.parse_unit(unit)[0]
        assert_allclose(unit_scale(unit, "x"), expected, rtol=0, atol=0)
    with pytest.raises(ConfigError, match=r"drive\.J: unit 'kg·cm\^2' is not one of"):
        unit_scale("kg·cm^2", "drive.J")
    with pytest.raises(ConfigError, match=r"^x: unknown unit 'furlong'$"):
        unit_factor("furlong", "x")
    with pytest.raises(ConfigError, match=r"^seating\.stiffness: value must be finite"):
        quantity({"value": float("inf"), "unit": "N/m"}, "seating.stiffness")
    assert_allclose(quantity({"value": [1.0, 2.0], "unit": "mm"}, "nodes"), np.array([1e-3, 2e-3]), rtol=1e-15)


def test_one_table_checker_remains():
    # No module but chatterlab._config defines a table checker class, nor its own unit-factor table.
    root = Path(chatterlab.__file__).parent
    checkers = []
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef) and node.name.lstrip("_").endswith("Table"):
                checkers.append(f"{path.relative_to(root)}: class {node.name}")
            names = [getattr(t, "id", "") for t in node.targets] if isinstance(node, ast.Assign) else []
            if any(name in ("_SCALE", "_SI_UNITS") for name in names):
                checkers.append(f"{path.relative_to(root)}: a unit table of its own")
    assert checkers == ["_config.py: class Table"]
    assert not (root / "io" / "_fields.py").exists()
