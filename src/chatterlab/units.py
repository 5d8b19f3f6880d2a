"""Quantities with units at the boundary: ``"2000N/mm^2"``, ``"2 GPa"``, ``"2mm"``, ``"3000rpm"``.

chatterlab is SI inside (m, kg, s, N, rad); units are read only where people type numbers — the
command line, the unit labels of FRF files and the ``{value, unit}`` entries of model files
(:func:`chatterlab._config.quantity`).  This module holds the one table of units they use
and a small parser of unit expressions (``N/mm^2``, ``N/mm²``, ``m/(s^2*N)``, ``(m/s)/N``, ``N·s/m``,
``mm2`` for ``mm^2``).

A dimension is the tuple of exponents of the base quantities ``(m, kg, s, rad, rev)``, and of the
ampere as a sixth exponent for electrical units only (``V/A`` → ``(2, 1, -3, 0, 0, -2)``), so the
dimension of every mechanical unit stays five numbers.  Angles and
revolutions are bases of their own, so that ``rpm`` (rev/min) is never silently turned into a
frequency in Hz or rad/s — the rpm ↔ Hz conversion stays written out in the code (``n = rpm / 60``).

:class:`Kind` names a physical quantity (its dimension, the units shown in messages and, where the
physics gives one, the range of plausible values); :func:`option` makes an argparse ``type=`` that
parses a value with its unit into the unit the option is named for (a bare number is taken in that
unit, as before units were accepted) and warns when the value is far outside the plausible range,
naming the likely unit mistake.
"""

from __future__ import annotations

import argparse
import math
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass

from chatterlab.errors import ConfigError

__all__ = [
    "Dimension",
    "Kind",
    "parse_unit",
    "parse_quantity",
    "check_range",
    "option",
    "range_option",
    "LENGTH_UNITS",
    "CUTTING_FORCE_CONSTANT",
    "CUTTING_COEFFICIENT",
    "TOOL_SIZE",
    "CHIP_WIDTH",
    "FEED",
    "DISPLACEMENT",
    "TIME",
    "FREQUENCY",
    "SWEEP_RATE",
    "SPINDLE_SPEED",
    "FORCE",
    "ANGLE",
]

Dimension = tuple[int, ...]  # exponents of m, kg, s, rad, rev (and A, when not zero)
_BASES = ("m", "kg", "s", "rad", "rev", "A")
_DIMENSIONLESS = ("-", "1")  # how files write "no unit"


def _trim(exponents) -> Dimension:
    """Exponents of the six bases, the ampere's left off when zero."""
    exponents = tuple(exponents)
    exponents += (0,) * (len(_BASES) - len(exponents))
    return exponents if exponents[5] else exponents[:5]


def _dim(m: int = 0, kg: int = 0, s: int = 0, rad: int = 0, rev: int = 0, A: int = 0) -> Dimension:
    return _trim((m, kg, s, rad, rev, A))


_LENGTH = _dim(m=1)
_TIME = _dim(s=1)
_FORCE = _dim(m=1, kg=1, s=-2)
_PRESSURE = _dim(m=-1, kg=1, s=-2)
_FREQUENCY = _dim(s=-1)
_VOLT = _dim(m=2, kg=1, s=-3, A=-1)
_OHM = _dim(m=2, kg=1, s=-3, A=-2)

#: Length units and their factor to metres (also the length units of FRF files).
LENGTH_UNITS: dict[str, float] = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "nm": 1e-9}

#: The one table: unit symbol → (factor to SI, dimension).  Prefixed units are listed, not derived,
#: so that ``min`` is a minute and ``mm`` a millimetre without a prefix rule to get wrong.
_UNITS: dict[str, tuple[float, Dimension]] = {
    **{name: (factor, _LENGTH) for name, factor in LENGTH_UNITS.items()},
    "kg": (1.0, _dim(kg=1)),
    "s": (1.0, _TIME),
    "ms": (1e-3, _TIME),
    "us": (1e-6, _TIME),
    "µs": (1e-6, _TIME),
    "μs": (1e-6, _TIME),
    "ns": (1e-9, _TIME),
    "min": (60.0, _TIME),
    "h": (3600.0, _TIME),
    "N": (1.0, _FORCE),
    "kN": (1e3, _FORCE),
    "mN": (1e-3, _FORCE),
    "Pa": (1.0, _PRESSURE),
    "kPa": (1e3, _PRESSURE),
    "MPa": (1e6, _PRESSURE),
    "GPa": (1e9, _PRESSURE),
    "Hz": (1.0, _FREQUENCY),
    "kHz": (1e3, _FREQUENCY),
    "MHz": (1e6, _FREQUENCY),
    "rad": (1.0, _dim(rad=1)),
    "deg": (math.pi / 180.0, _dim(rad=1)),
    "°": (math.pi / 180.0, _dim(rad=1)),
    "rev": (1.0, _dim(rev=1)),
    "rpm": (1.0 / 60.0, _dim(s=-1, rev=1)),
    "rps": (1.0, _dim(s=-1, rev=1)),
    "%": (1e-2, _dim()),
    "A": (1.0, _dim(A=1)),
    "V": (1.0, _VOLT),
    "Ohm": (1.0, _OHM),
    "Ω": (1.0, _OHM),
    "H": (1.0, _dim(m=2, kg=1, s=-2, A=-2)),
    "mH": (1e-3, _dim(m=2, kg=1, s=-2, A=-2)),
}

_TOKEN = re.compile(r"\s*(?:(?P<name>[A-Za-zµμ°Ω%]+)(?P<exp>-?\d+)?|(?P<op>[*/^()])|(?P<num>-?\d+))")
_NUMBER = re.compile(r"^\s*(?P<value>[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(?P<unit>.*?)\s*$")


def _normalise(unit: str) -> str:
    return unit.replace("·", "*").replace("⋅", "*").replace("²", "^2").replace("³", "^3").replace("**", "^").strip()


def _power(term: tuple[float, Dimension], exponent: int) -> tuple[float, Dimension]:
    factor, dim = term
    return factor**exponent, _trim(d * exponent for d in dim)


def _combine(a, b, sign: int) -> tuple[float, Dimension]:
    x, y = (tuple(d) + (0,) * (len(_BASES) - len(d)) for d in (a[1], b[1]))  # both six long
    return a[0] * b[0] ** sign, _trim(p + sign * q for p, q in zip(x, y))


class _UnitParser:
    """Recursive descent over ``expr := term (('*'|'/') term)*``, ``term := atom ('^' int)?``,
    ``atom := name | '(' expr ')'`` — left-associative, so ``m/s/N`` is ``m/(s·N)``."""

    def __init__(self, text: str):
        self.tokens: list[tuple[str, str]] = []
        pos = 0
        text = _normalise(text)
        while pos < len(text):
            match = _TOKEN.match(text, pos)
            if not match or match.end() == pos:
                raise KeyError(text)
            if match.group("name"):
                self.tokens.append(("name", match.group("name")))
                if match.group("exp"):  # "mm2" for mm^2
                    self.tokens += [("op", "^"), ("num", match.group("exp"))]
            elif match.group("op"):
                self.tokens.append(("op", match.group("op")))
            else:
                self.tokens.append(("num", match.group("num")))
            pos = match.end()
        self.pos = 0

    def _peek(self) -> tuple[str, str] | None:
        return self.tokens[self.pos] if self.pos < len(self.tokens) else None

    def _take(self) -> tuple[str, str]:
        token = self._peek()
        if token is None:
            raise KeyError("end")
        self.pos += 1
        return token

    def parse(self) -> tuple[float, Dimension]:
        value = self._expr()
        if self._peek() is not None:
            raise KeyError("trailing")
        return value

    def _expr(self):
        value = self._term()
        while (token := self._peek()) in (("op", "*"), ("op", "/")):
            self._take()
            value = _combine(value, self._term(), 1 if token[1] == "*" else -1)
        return value

    def _term(self):
        kind, text = self._take()
        if (kind, text) == ("op", "("):
            value = self._expr()
            if self._take() != ("op", ")"):
                raise KeyError(")")
        elif kind == "name":
            value = _UNITS[text]
        elif (kind, text) == ("num", "1"):  # "1/s"
            value = (1.0, _dim())
        else:
            raise KeyError(text)
        if self._peek() == ("op", "^"):
            self._take()
            kind, exponent = self._take()
            if kind != "num":
                raise KeyError(exponent)
            value = _power(value, int(exponent))
        return value


def parse_unit(unit: str) -> tuple[float, Dimension]:
    """Factor to SI and dimension of a unit expression, e.g. ``"N/mm^2"`` → ``(1e6, (-1, 1, -2, 0, 0))``.

    ``"-"`` and ``"1"`` are dimensionless.  Raises ``KeyError`` for an unknown unit or a malformed
    expression (callers say where).

    Parameters
    ----------
    unit : str
        A unit expression, e.g. ``"N/mm^2"``, ``"m/(s^2*N)"``, ``"-"``.
    """
    if unit.strip() in _DIMENSIONLESS:
        return 1.0, _dim()
    return _UnitParser(unit).parse()


@dataclass(frozen=True)
class Kind:
    """A physical quantity an option or a file field expects.

    Parameters
    ----------
    name : str
        What it is, for messages (``"cutting force constant"``).
    units : tuple of str
        Accepted units to show in messages, the first one also in warnings.  Any unit of the same
        dimension is accepted.
    plausible : (float, float), optional
        SI range of physically plausible values; outside it :func:`check_range` warns.
    reference : (str, float), optional
        A familiar value (SI) to compare with in the warning, e.g. ``("steel", 2e9)``.
    """

    name: str
    units: tuple[str, ...]
    plausible: tuple[float, float] | None = None
    reference: tuple[str, float] | None = None

    @property
    def dimension(self) -> Dimension:
        return parse_unit(self.units[0])[1]


CUTTING_FORCE_CONSTANT = Kind(
    "cutting force constant", ("N/m^2", "N/mm^2", "Pa", "MPa", "GPa"), plausible=(1e8, 2e10), reference=("steel", 2e9)
)
CUTTING_COEFFICIENT = Kind(
    "cutting-force coefficient",
    ("N/m^2", "N/mm^2", "Pa", "MPa", "GPa"),
    plausible=(1e6, 2e10),
    reference=("a steel's K_t", 2e9),
)
TOOL_SIZE = Kind("tool size", ("mm", "m", "um"), plausible=(1e-5, 1.0), reference=("a 20 mm cutter", 0.02))
CHIP_WIDTH = Kind("chip width", ("m", "mm", "um"), plausible=(1e-6, 0.5), reference=("a 1 mm chip", 1e-3))
FEED = Kind("feed per revolution", ("m", "mm", "um"), plausible=(1e-7, 0.01), reference=("a 0.1 mm feed", 1e-4))
DISPLACEMENT = Kind("displacement", ("m", "mm", "um", "nm"))
TIME = Kind("time", ("s", "ms", "us", "min"))
FREQUENCY = Kind("frequency", ("Hz", "kHz"))
SWEEP_RATE = Kind("sweep rate", ("Hz/s", "kHz/s"))
SPINDLE_SPEED = Kind(
    "spindle speed", ("rpm", "rps", "rev/s"), plausible=(1 / 60, 2e5 / 60), reference=("a 3000 rpm spindle", 50.0)
)
FORCE = Kind("force", ("N", "kN"))
ANGLE = Kind("angle", ("deg", "rad"))


def _named(kind: Kind) -> str:
    """``"a chip width"``, ``"an angle"``."""
    return f"{'an' if kind.name[0] in 'aeiou' else 'a'} {kind.name}"


def _describe(kind: Kind) -> str:
    return f"{_named(kind)} in {', '.join(kind.units)}"


def parse_quantity(text: str, kind: Kind, *, unit: str, where: str) -> float:
    """``text`` (a number with or without a unit) → its value in ``unit``.

    A bare number is taken in ``unit`` (``"2"`` with ``unit="mm"`` is 2 mm).  Raises
    :class:`ConfigError` naming ``where`` for a non-number, an unknown unit or one of another dimension.

    Parameters
    ----------
    text : str
        The number, with or without a unit, as typed.
    kind : Kind
        The quantity expected (its dimension).
    unit : str
        Unit of the returned value and of a bare number.
    where : str
        Flag, file or key named in the error.
    """
    match = _NUMBER.match(str(text))
    if not match:
        raise ConfigError(
            f"{where}: expected {_describe(kind)}, e.g. 2{kind.units[1 if len(kind.units) > 1 else 0]}, got {text!r}"
        )
    number = float(match.group("value"))
    written = match.group("unit")
    target_factor, target_dim = parse_unit(unit)
    if not written:
        return number
    try:
        factor, dim = parse_unit(written)
    except KeyError:
        raise ConfigError(f"{where}: unknown unit {written!r} in {text!r}; expected {_describe(kind)}") from None
    if dim != target_dim:
        raise ConfigError(f"{where}: {text!r} is not {_describe(kind)} (the unit {written!r} has another dimension)")
    return _scaled(number, factor / target_factor)


def _scaled(number: float, ratio: float) -> float:
    """``number · ratio``, dividing by 1/ratio when that is a whole number (10 µs → 1e-5 s exactly)."""
    inverse = 1.0 / ratio
    if ratio < 1.0 and abs(inverse - round(inverse)) <= 1e-9 * inverse:
        return number / round(inverse)
    return number * ratio


def _ratio(x: float) -> str:
    """1e6 → ``"1e6"``, 2.5e3 → ``"2.5e3"``: the size of a unit mistake."""
    mantissa, exponent = f"{x:.1e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exponent)}"


def check_range(value_si: float, kind: Kind, *, where: str, written: str | None = None) -> float:
    """Warn when ``value_si`` lies outside the plausible range of ``kind``; returns it unchanged.

    The warning says how far it is from the reference value and which accepted unit would bring the
    number written (``written``, e.g. ``"2000"``; default: the value in the kind's first unit) into
    the range: ``--c0 2000 N/m^2 is 1e6 times below steel; did you mean 2000N/mm^2?``

    Parameters
    ----------
    value_si : float
        The value in SI units.
    kind : Kind
        The quantity, with its plausible range.
    where : str
        Flag, file or key named in the warning.
    written : str, optional
        The number as the user wrote it.
    """
    if kind.plausible is None or not math.isfinite(value_si) or value_si <= 0:
        return value_si
    lo, hi = kind.plausible
    if lo <= value_si <= hi:
        return value_si
    shown_unit = kind.units[0]
    shown_factor = parse_unit(shown_unit)[0]
    shown = f"{where} {value_si / shown_factor:g} {shown_unit}"
    if kind.reference is not None:
        name, reference = kind.reference
        ratio = value_si / reference
        side = f"{_ratio(1 / ratio)} times below" if ratio < 1 else f"{_ratio(ratio)} times above"
        message = f"{shown} is {side} {name}"
    else:
        plausible = f"{lo / shown_factor:g}–{hi / shown_factor:g} {shown_unit}"
        message = f"{shown} is outside the plausible {plausible} of {_named(kind)}"
    number = written if written is not None else f"{value_si / shown_factor:g}"
    fits = [u for u in kind.units[1:] + kind.units[:1] if lo <= float(number) * parse_unit(u)[0] <= hi]
    hint = f"; did you mean {number}{fits[0]}?" if fits else f"; check the unit (accepted: {', '.join(kind.units)})"
    warnings.warn(message + hint, stacklevel=3)
    return value_si


class _Option:
    """argparse ``type=`` for one option: text → value in the option's unit (see :func:`option`)."""

    def __init__(self, kind: Kind, unit: str, flag: str):
        self.kind, self.unit, self.flag = kind, unit, flag
        self.__name__ = kind.name  # argparse names the type in its messages

    def value(self, text: str) -> float:
        value = parse_quantity(text, self.kind, unit=self.unit, where=self.flag)
        if not math.isfinite(value):
            raise ConfigError(f"{self.flag}: expected a finite number, got {text!r}")
        match = _NUMBER.match(text)
        assert match is not None  # parse_quantity read text with the same pattern
        bare = not match.group("unit")
        si = value * parse_unit(self.unit)[0]
        # the hint applies to what was typed: a bare number is in the option's unit
        check_range(si, self.kind, where=self.flag, written=match.group("value") if bare else None)
        return value

    def __call__(self, text: str) -> float:
        try:
            return self.value(text)
        except ConfigError as exc:  # argparse prefixes "argument --flag:"; keep our message after it
            raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{self.flag}: ")) from None


def option(kind: Kind, unit: str, *, flag: str) -> Callable[[str], float]:
    """argparse ``type=`` reading ``kind`` with a unit, returned in ``unit`` (the unit the flag is named for).

    ``type=option(CHIP_WIDTH, "mm", flag="--width-mm")``: ``2``, ``2mm`` and ``0.002m`` all give 2.0.

    Parameters
    ----------
    kind : Kind
        The quantity the flag takes.
    unit : str
        Unit of the returned value (the one in the flag's name).
    flag : str
        The flag, e.g. ``"--width-mm"``, named in messages.
    """
    _check_unit(kind, unit)
    return _Option(kind, unit, flag)


def _check_unit(kind: Kind, unit: str) -> None:
    """The option's unit must be one of the kind's (a programming error, found when the parser is built)."""
    if parse_unit(unit)[1] != kind.dimension:
        raise ValueError(f"unit {unit!r} is not a unit of {kind.name} ({', '.join(kind.units)})")


class _RangeOption:
    """argparse ``type=`` for ``MIN:MAX[:STEP]``: each part read by an :class:`_Option`."""

    def __init__(self, kind: Kind, unit: str, flag: str, with_step: bool):
        self.part = _Option(kind, unit, flag)
        self.flag, self.with_step = flag, with_step
        self.__name__ = kind.name  # argparse names the type in its messages

    def value(self, text: str) -> tuple[float, ...]:
        form = "MIN:MAX:STEP" if self.with_step else "MIN:MAX"
        parts = str(text).split(":")
        if len(parts) != (3 if self.with_step else 2):
            raise ConfigError(f"{self.flag}: expected {form}, got {text!r}")
        values = tuple(self.part.value(part) for part in parts)
        if values[0] < 0 or values[1] <= values[0]:
            raise ConfigError(f"{self.flag}: expected 0 <= MIN < MAX, got {text!r}")
        if self.with_step and values[2] <= 0:
            raise ConfigError(f"{self.flag}: expected STEP > 0, got {text!r}")
        return values

    def __call__(self, text: str) -> tuple[float, ...]:
        try:
            return self.value(text)
        except ConfigError as exc:  # as _Option.__call__
            raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{self.flag}: ")) from None


def range_option(kind: Kind, unit: str, *, flag: str, with_step: bool = False) -> Callable[[str], tuple[float, ...]]:
    """argparse ``type=`` for ``MIN:MAX`` (or ``MIN:MAX:STEP``), each part read as by :func:`option`.

    ``type=range_option(FREQUENCY, "Hz", flag="--freq-hz", with_step=True)``: ``0:2kHz:0.5`` →
    ``(0.0, 2000.0, 0.5)``; MIN ≥ 0, MAX > MIN, STEP > 0.

    Parameters
    ----------
    kind : Kind
        The quantity the flag takes.
    unit : str
        Unit of the returned values (the one in the flag's name).
    flag : str
        The flag, named in messages.
    with_step : bool
        Also read a third part, STEP.
    """
    _check_unit(kind, unit)
    return _RangeOption(kind, unit, flag, with_step)
