"""The page's form fields → SI values, with the command line's messages.

Each field of the page is named by the ``chatterlab lobes`` flag it stands for (``--c0``,
``--beta``, ``--speed-rpm``) and read by the same :mod:`chatterlab.units` parser, so a bad value
gets the message the command line gives, starting with that flag; the page shows it next to the
field of that name.  A message of the API that starts with an argument name (``c0: …``) is put in
the same terms by :func:`in_field_terms`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from chatterlab import units
from chatterlab.errors import ConfigError

__all__ = ["FIELDS", "quantity", "speed_range", "integer", "in_field_terms"]

#: API argument names in messages → the page's fields (named like the CLI's flags).
FIELDS = {
    "c0": "--c0",
    "factor": "--factor",
    "beta_deg": "--beta",
    "speed_rpm": "--speed-rpm",
    "width_m": "--width",
    "n_speeds": "--speed-points",
    "freq_range_hz": "--band",
    "n_modes": "--modes",
    "kt": "--kt",
    "kr": "--kr",
    "teeth": "--teeth",
    "diameter": "--diameter",
    "radial_depth": "--radial-depth",
    "harmonics": "--harmonics",
}


def _text(fields: Mapping, flag: str) -> str:
    value = fields.get(flag)
    return "" if value is None else str(value).strip()


def quantity(fields: Mapping, flag: str, kind: units.Kind, unit: str, *, required: str | None = None) -> float | None:
    """The field ``flag`` as a number in ``unit`` (a bare number is in ``unit``); None when empty.

    ``required``: the message (after the flag) when the field is empty.  An implausible value
    warns as on the command line (:func:`chatterlab.units.check_range`).

    Parameters
    ----------
    fields : mapping
        The form's fields by flag, as typed (str).
    flag : str
        The field, e.g. ``"--c0"``.
    kind : chatterlab.units.Kind
        The quantity it holds.
    unit : str
        Unit of the returned value.
    required : str, optional
        Message for an empty field (default: empty is allowed).
    """
    text = _text(fields, flag)
    if not text:
        if required is not None:
            raise ConfigError(f"{flag}: {required}")
        return None
    value = units.parse_quantity(text, kind, unit=unit, where=flag)
    if not math.isfinite(value):
        raise ConfigError(f"{flag}: expected a finite number, got {text!r}")
    units.check_range(value * units.parse_unit(unit)[0], kind, where=flag, written=text if _is_number(text) else None)
    return value


def _is_number(text: str) -> bool:
    """Whether ``text`` is a bare number (no unit): the unit hint of a warning applies to it."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def speed_range(fields: Mapping, flag: str = "--speed-rpm") -> tuple[float, float]:
    """``MIN:MAX`` spindle speeds of field ``flag``, rpm (with units: ``1000rpm:50rps``); 0 < MIN < MAX.

    Parameters
    ----------
    fields : mapping
        The form's fields by flag.
    flag : str
        The field.
    """
    text = _text(fields, flag)
    parts = text.split(":")
    if len(parts) != 2 or not all(p.strip() for p in parts):
        raise ConfigError(f"{flag}: expected MIN:MAX, got {text!r}")
    lo, hi = (quantity({flag: p}, flag, units.SPINDLE_SPEED, "rpm") for p in parts)
    assert lo is not None and hi is not None  # both parts are non-empty
    if lo < 0 or hi <= lo:
        raise ConfigError(f"{flag}: expected 0 <= MIN < MAX, got {text!r}")
    if lo <= 0:
        raise ConfigError(f"{flag}: spindle speeds must be > 0 rpm, got {lo:g}:{hi:g}")
    return lo, hi


def integer(fields: Mapping, flag: str, *, minimum: int, maximum: int, default: int | None) -> int | None:
    """The field ``flag`` as an integer in ``minimum … maximum`` (``default`` when empty).

    Parameters
    ----------
    fields : mapping
        The form's fields by flag.
    flag : str
        The field.
    minimum, maximum : int
        Accepted range (dimensionless).
    default : int or None
        Value of an empty field.
    """
    text = _text(fields, flag)
    if not text:
        return default
    try:
        value = int(text)
    except ValueError:
        raise ConfigError(f"{flag}: expected an integer, got {text!r}") from None
    if not minimum <= value <= maximum:
        raise ConfigError(f"{flag}: expected an integer in {minimum}…{maximum}, got {value}")
    return value


def in_field_terms(message: str) -> str:
    """An API message that starts with an argument name (``c0: …``) restated with the field's flag.

    Parameters
    ----------
    message : str
        The one-line message of a :class:`~chatterlab.errors.ChatterlabError` or ``ValueError``.
    """
    name, sep, rest = message.partition(":")
    if sep and name in FIELDS:
        return FIELDS[name] + sep + rest
    return message
