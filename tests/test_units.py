"""chatterlab.units: the unit table, the expression parser, dimension checks and the range warning."""

import argparse
import math
import warnings

import pytest
from numpy.testing import assert_allclose

from chatterlab import units
from chatterlab.errors import ConfigError


@pytest.mark.parametrize(
    ("text", "kind", "unit", "expected"),
    [
        ("2000N/mm^2", units.CUTTING_FORCE_CONSTANT, "N/m^2", 2e9),
        ("2000 N/mm²", units.CUTTING_FORCE_CONSTANT, "N/m^2", 2e9),
        ("2000N/mm2", units.CUTTING_FORCE_CONSTANT, "N/m^2", 2e9),
        ("2GPa", units.CUTTING_FORCE_CONSTANT, "N/m^2", 2e9),
        ("1500 MPa", units.CUTTING_FORCE_CONSTANT, "N/m^2", 1.5e9),
        ("2e9", units.CUTTING_FORCE_CONSTANT, "N/m^2", 2e9),  # a bare number stays SI
        ("2mm", units.CHIP_WIDTH, "m", 2e-3),
        ("2 µm", units.CHIP_WIDTH, "m", 2e-6),
        ("2 μm", units.CHIP_WIDTH, "m", 2e-6),  # Greek mu as well as the micro sign
        ("2um", units.CHIP_WIDTH, "m", 2e-6),
        ("0.002m", units.CHIP_WIDTH, "mm", 2.0),
        ("2", units.CHIP_WIDTH, "mm", 2.0),  # a bare number is in the unit the flag is named for
        ("3000rpm", units.SPINDLE_SPEED, "rpm", 3000.0),
        ("50 rev/s", units.SPINDLE_SPEED, "rpm", 3000.0),
        ("1e-5s", units.TIME, "s", 1e-5),
        ("10us", units.TIME, "s", 1e-5),
        ("2min", units.TIME, "s", 120.0),
        ("2kHz", units.FREQUENCY, "Hz", 2000.0),
        ("0.4 kHz/s", units.SWEEP_RATE, "Hz/s", 400.0),
        ("0.05kN", units.FORCE, "N", 50.0),
        ("-3 mm", units.CHIP_WIDTH, "m", -3e-3),  # the sign is for the option's own check
    ],
)
def test_quantities_parse_to_exact_values(text, kind, unit, expected):
    assert_allclose(units.parse_quantity(text, kind, unit=unit, where="--x"), expected, rtol=1e-15, atol=0)


def test_an_angle_in_radians_reads_as_degrees():
    assert_allclose(
        units.parse_quantity(f"{math.pi / 8!r}rad", units.ANGLE, unit="deg", where="--beta"), 22.5, rtol=1e-14, atol=0
    )


@pytest.mark.parametrize(
    ("unit", "factor", "dimension"),
    [
        ("N/mm^2", 1e6, (-1, 1, -2, 0, 0)),
        ("m/(s^2*N)", 1.0, (0, -1, 0, 0, 0)),
        ("(m/s²)/N", 1.0, (0, -1, 0, 0, 0)),
        ("mm/s/N", 1e-3, (0, -1, 1, 0, 0)),  # left-associative: mm/(s·N)
        ("N·s/m", 1.0, (0, 1, -1, 0, 0)),
        ("1/s", 1.0, (0, 0, -1, 0, 0)),
        ("rpm", 1 / 60, (0, 0, -1, 0, 1)),  # revolutions are their own base: rpm is not Hz
        ("deg", math.pi / 180, (0, 0, 0, 1, 0)),
    ],
)
def test_unit_expressions(unit, factor, dimension):
    got_factor, got_dimension = units.parse_unit(unit)
    assert_allclose(got_factor, factor, rtol=1e-15, atol=0)
    assert got_dimension == dimension


@pytest.mark.parametrize(
    ("text", "kind", "message"),
    [
        (
            "2mm",
            units.CUTTING_FORCE_CONSTANT,
            r"--x: '2mm' is not a cutting force constant in N/m\^2, N/mm\^2, Pa, MPa, GPa \(the unit 'mm' has another dimension\)",
        ),
        ("3000Hz", units.SPINDLE_SPEED, r"--x: '3000Hz' is not a spindle speed in rpm"),  # rpm is not Hz
        (
            "2 furlong",
            units.CHIP_WIDTH,
            r"--x: unknown unit 'furlong' in '2 furlong'; expected a chip width in m, mm, um",
        ),
        ("N/mm^2", units.CUTTING_FORCE_CONSTANT, r"--x: expected a cutting force constant in .*, got 'N/mm\^2'"),
        ("nan", units.CHIP_WIDTH, r"--x: expected a chip width in m, mm, um, e\.g\. 2mm, got 'nan'"),
        ("2 mm^", units.CHIP_WIDTH, r"--x: unknown unit 'mm\^'"),
    ],
)
def test_wrong_dimension_or_unknown_unit_is_refused_naming_the_flag(text, kind, message):
    with pytest.raises(ConfigError, match=message):
        units.parse_quantity(text, kind, unit=kind.units[0], where="--x")


def test_option_type_raises_argparse_error_without_repeating_the_flag():
    to_c0 = units.option(units.CUTTING_FORCE_CONSTANT, "N/m^2", flag="--c0")
    with pytest.raises(argparse.ArgumentTypeError, match=r"^'2mm' is not a cutting force constant in N/m\^2"):
        to_c0("2mm")


def test_c0_in_n_per_mm2_written_as_si_warns_with_the_likely_mistake():
    to_c0 = units.option(units.CUTTING_FORCE_CONSTANT, "N/m^2", flag="--c0")
    with pytest.warns(UserWarning, match=r"^--c0 2000 N/m\^2 is 1e6 times below steel; did you mean 2000N/mm\^2\?$"):
        assert to_c0("2000") == 2000.0  # warned, not changed


def test_width_far_above_a_chip_warns_and_a_plausible_one_does_not():
    to_width = units.option(units.CHIP_WIDTH, "mm", flag="--width-mm")
    with pytest.warns(UserWarning, match=r"^--width-mm 2 m is 2e3 times above a 1 mm chip; did you mean 2000um\?$"):
        assert to_width("2000") == 2000.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert to_width("1.2") == 1.2
        assert_allclose(units.option(units.CUTTING_FORCE_CONSTANT, "N/m^2", flag="--c0")("2000N/mm^2"), 2e9, rtol=1e-15)


def test_library_range_check_warns_outside_and_returns_the_value():
    with pytest.warns(UserWarning, match=r"^C0 = 5e\+12 N/m\^2 is 2\.5e3 times above steel; check the unit"):
        assert units.check_range(5e12, units.CUTTING_FORCE_CONSTANT, where="C0 =") == 5e12


def test_range_option_reads_each_part_with_its_unit_and_checks_the_order():
    to_grid = units.range_option(units.FREQUENCY, "Hz", flag="--freq-hz", with_step=True)
    assert to_grid("0:2kHz:0.5") == (0.0, 2000.0, 0.5)
    assert units.range_option(units.SPINDLE_SPEED, "rpm", flag="--speed-rpm")("1000:50rps") == (1000.0, 3000.0)
    with pytest.raises(argparse.ArgumentTypeError, match=r"expected 0 <= MIN < MAX, got '2kHz:1000'"):
        units.range_option(units.FREQUENCY, "Hz", flag="--range-hz")("2kHz:1000")
    with pytest.raises(argparse.ArgumentTypeError, match=r"expected MIN:MAX:STEP, got '0:100'"):
        to_grid("0:100")


def test_a_kind_without_reference_warns_with_its_plausible_range():
    stroke = units.Kind("stroke", ("m", "mm"), plausible=(1e-3, 2.0))
    with pytest.warns(
        UserWarning, match=r"^--stroke 5 m is outside the plausible 0\.001–2 m of a stroke; did you mean 5mm\?$"
    ):
        units.check_range(5.0, stroke, where="--stroke")
