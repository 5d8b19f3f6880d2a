"""Time records of a tap test: UFF 58 function type 1 (through pyuff) and CSV, in SI.

UFF 58 (ASCII or 58b): every data set of function type 1 (time response) is a channel; its kind
comes from the ordinate specific data type — 13 force, 12 acceleration, 11 velocity, 8
displacement — and its unit from the ordinate unit label (``N``, ``lbf``, ``kN``; ``g``,
``m/s^2``, ``mm/s^2``; ``m/s``, ``mm/s``, ``in/s``; ``m``, ``mm``, ``µm``, ``in``), converted to
SI (``g`` = 9.80665 m/s²).  The abscissa must be time (data type 17 or 0), evenly spaced.  Several
data sets of the same channel (node and direction) are one record per hit, stacked in order.

CSV: a header ``t_s,force_n,acc_tip_g,vel_2_mm_s,...``; the first column is the time, s
(uniform); the others are ``<kind>[_<name>]_<unit>`` with kind ``force``, ``acc``, ``vel`` or
``disp`` and the unit a suffix from :data:`CSV_UNITS`.  One record (continuous, with its hits).

A file without a force channel, or whose data sets are other functions (spectra, PSD, FRF), is
refused with a one-line message naming what it holds.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from typing import Literal

import numpy as np

from chatterlab import units
from chatterlab._reading import FRF_FILE, FileKind, checked_path, library_errors, read_text
from chatterlab.errors import DataFormatError

__all__ = ["CSV_UNITS", "TimeChannel", "TimeRecords", "read_time_records"]

ChannelKind = Literal["force", "acceleration", "velocity", "displacement"]
TIME_FILE = FileKind("time-record file", FRF_FILE.max_bytes)

_KIND_OF_UFF_TYPE: dict[int, ChannelKind] = {13: "force", 12: "acceleration", 11: "velocity", 8: "displacement"}
_DIMENSION = {"force": (1, 1, -2, 0, 0), "acceleration": (1, 0, -2, 0, 0), "velocity": (1, 0, -1, 0, 0)}
_DIMENSION["displacement"] = (1, 0, 0, 0, 0)
_SI_UNIT = {"force": "N", "acceleration": "m/s²", "velocity": "m/s", "displacement": "m"}
# Units of measurement systems that chatterlab.units does not spell (imperial, g), to SI.
_EXTRA_UNITS = {
    "g": ("acceleration", 9.80665),
    "lbf": ("force", 4.4482216152605),
    "in": ("displacement", 0.0254),
    "in/s": ("velocity", 0.0254),
    "in/s^2": ("acceleration", 0.0254),
    "in/s2": ("acceleration", 0.0254),
}
#: CSV column suffixes → unit, per kind.
CSV_UNITS: dict[str, dict[str, str]] = {
    "force": {"n": "N", "kn": "kN", "lbf": "lbf"},
    "acc": {"m_s2": "m/s^2", "mm_s2": "mm/s^2", "g": "g"},
    "vel": {"m_s": "m/s", "mm_s": "mm/s", "in_s": "in/s"},
    "disp": {"m": "m", "mm": "mm", "um": "µm", "in": "in"},
}
_CSV_KIND: dict[str, ChannelKind] = {"force": "force", "acc": "acceleration", "vel": "velocity", "disp": "displacement"}
_FUNCTION_NAMES = {
    0: "general or unknown",
    1: "time response",
    2: "auto spectrum",
    3: "cross spectrum",
    4: "frequency response function",
    5: "transmissibility",
    6: "coherence",
    7: "auto correlation",
    8: "cross correlation",
    9: "power spectral density",
    10: "energy spectral density",
    11: "probability density function",
    12: "spectrum",
    13: "cumulative frequency distribution",
}
_TIME_TYPES = (17, 0)  # time, or unknown


@dataclass(frozen=True, eq=False)
class TimeChannel:
    """One measured channel.

    Attributes
    ----------
    name : str
        Channel name (UFF ``NODE.DIR``, or the CSV column's name part).
    kind : {"force", "acceleration", "velocity", "displacement"}
    unit : str
        The unit the file gave (the values are converted from it to SI).
    values : ndarray, shape (n_t,) or (n_records, n_t)
        Samples in SI: N, m/s², m/s or m.
    """

    name: str
    kind: ChannelKind
    unit: str
    values: np.ndarray


@dataclass(frozen=True, eq=False)
class TimeRecords:
    """The channels of a time-record file, on one sample rate.

    Attributes
    ----------
    fs_hz : float
        Sample rate, Hz.
    channels : tuple of TimeChannel
    source : str
        The file read.
    """

    fs_hz: float
    channels: tuple[TimeChannel, ...]
    source: str

    def __repr__(self) -> str:
        listing = ", ".join(f"{c.name} ({c.kind}, {c.unit})" for c in self.channels)
        return f"TimeRecords({self.source}: {listing} at {self.fs_hz:g} Hz)"

    @property
    def force(self) -> TimeChannel:
        """The force channel (the file has exactly one)."""
        forces = [c for c in self.channels if c.kind == "force"]
        if len(forces) != 1:
            raise DataFormatError(f"{self.source}: expected one force channel, found {len(forces)}")
        return forces[0]

    @property
    def responses(self) -> tuple[TimeChannel, ...]:
        """The response channels (acceleration, velocity, displacement), in file order."""
        return tuple(c for c in self.channels if c.kind != "force")


def _scale(label: str, kind: ChannelKind, where: str) -> float:
    """Factor from ``label`` to the SI unit of ``kind``; an empty label is SI."""
    text = label.strip()
    if text.upper() in ("", "NONE"):
        return 1.0
    if text in _EXTRA_UNITS or text.lower() in _EXTRA_UNITS:
        unit_kind, factor = _EXTRA_UNITS.get(text, _EXTRA_UNITS.get(text.lower(), ("", 1.0)))
    else:
        try:
            factor, dimension = units.parse_unit(text)
        except (ValueError, KeyError):
            raise DataFormatError(f"{where}: unit {text!r} is not one chatterlab knows for {kind}") from None
        unit_kind = next((k for k, d in _DIMENSION.items() if tuple(dimension[:5]) == d), "")
    if unit_kind != kind:
        raise DataFormatError(f"{where}: unit {text!r} is not a unit of {kind} (expected e.g. {_SI_UNIT[kind]})")
    return float(factor)


def _uniform_rate(t: np.ndarray, where: str) -> float:
    steps = np.diff(t)
    if t.size < 2 or np.any(steps <= 0) or np.max(np.abs(steps - steps.mean())) > 1e-6 * steps.mean():
        raise DataFormatError(f"{where}: the times must be increasing and evenly spaced")
    return 1.0 / float(steps.mean())


def _read_uff(path: str) -> TimeRecords:
    from chatterlab.io.uff import _RESPONSE_TAG, _channel, _pyuff

    pyuff = _pyuff()
    with library_errors(path, TIME_FILE, any_exception=True):
        uff = pyuff.UFF(path)
        types = [int(t) for t in uff.get_set_types()]
    found: dict[str, list] = {}
    others: list[str] = []
    rate = 0.0
    for index in (i for i, t in enumerate(types) if t == 58):
        where = f"{path}: data set {index + 1} (UFF 58)"
        with library_errors(where, TIME_FILE, any_exception=True):
            dset = uff.read_sets(index)
        with library_errors(where, TIME_FILE):
            function = int(dset["func_type"])
            if function != 1:
                others.append(_FUNCTION_NAMES.get(function, f"function type {function}"))
                continue
            code = int(dset.get("ordinate_spec_data_type", 0))
            if code not in _KIND_OF_UFF_TYPE:
                raise DataFormatError(
                    f"{where}: ordinate data type {code}, expected 13 (force), 12 (acceleration), 11 (velocity) "
                    "or 8 (displacement)"
                )
            if int(dset.get("abscissa_spec_data_type", 0)) not in _TIME_TYPES:
                raise DataFormatError(
                    f"{where}: abscissa data type {dset.get('abscissa_spec_data_type')}, expected 17 (time)"
                )
            kind = _KIND_OF_UFF_TYPE[code]
            label = str(dset.get("ordinate_axis_units_lab", "NONE"))
            values = np.asarray(dset["data"], dtype=float) * _scale(label, kind, where)
            fs = _uniform_rate(np.asarray(dset["x"], dtype=float), where)
            if rate and abs(fs - rate) > 1e-6 * rate:
                raise DataFormatError(f"{where}: sample rate {fs:g} Hz differs from the first channel's {rate:g} Hz")
            rate = fs
            name = _channel(dset, "rsp_node", "rsp_dir", "id4", _RESPONSE_TAG)
            found.setdefault(name, [kind, label.strip(), []])[2].append(values)
    if not found:
        held = sorted(set(others)) or ["no UFF 58 data sets"] if types else ["no universal data sets"]
        raise DataFormatError(
            f"{path}: no time records (UFF 58 function type 1) in the file; it holds: {', '.join(held)}"
        )
    channels = []
    for name, (kind, label, records) in found.items():
        if len({r.size for r in records}) != 1:
            raise DataFormatError(f"{path}: channel {name}: its records differ in length")
        values = records[0] if len(records) == 1 else np.array(records)
        channels.append(TimeChannel(name, kind, label or _SI_UNIT[kind], values))
    return _checked(TimeRecords(rate, tuple(channels), path))


def _csv_column(name: str, where: str) -> tuple[str, ChannelKind, str]:
    """``acc_tip_g`` → (``"tip"``, ``"acceleration"``, ``"g"``)."""
    prefix, _, rest = name.strip().lower().partition("_")
    if prefix not in CSV_UNITS:
        raise DataFormatError(
            f"{where}: column {name!r}: expected <kind>[_<name>]_<unit> with kind force, acc, vel or disp"
        )
    for suffix in sorted(CSV_UNITS[prefix], key=len, reverse=True):
        if rest == suffix or rest.endswith("_" + suffix):
            channel = rest[: -len(suffix)].rstrip("_") or prefix
            return channel, _CSV_KIND[prefix], CSV_UNITS[prefix][suffix]
    raise DataFormatError(
        f"{where}: column {name!r}: unit suffix not one of {', '.join(CSV_UNITS[prefix])} (for {prefix})"
    )


def _read_csv(path: str) -> TimeRecords:
    text = read_text(path, TIME_FILE)
    header = text.splitlines()[0] if text else ""
    names = [h.strip() for h in header.split(",")]
    if not names or names[0].lower() != "t_s":
        raise DataFormatError(
            f"{path}: line 1: expected the header t_s,force_n,acc_..._<unit>,..., got {header[:60]!r}"
        )
    columns = [_csv_column(n, f"{path}: line 1") for n in names[1:]]
    with library_errors(path, TIME_FILE):
        data = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(names):
        raise DataFormatError(f"{path}: expected {len(names)} columns as the header says, got {data.shape[1]}")
    if not np.all(np.isfinite(data)):
        raise DataFormatError(f"{path}: the data contain NaN or infinite values")
    fs = _uniform_rate(data[:, 0], f"{path}: column t_s")
    channels = tuple(
        TimeChannel(channel, kind, unit, data[:, i + 1] * _scale(unit, kind, f"{path}: column {names[i + 1]}"))
        for i, (channel, kind, unit) in enumerate(columns)
    )
    return _checked(TimeRecords(fs, channels, path))


def _checked(records: TimeRecords) -> TimeRecords:
    kinds = [c.kind for c in records.channels]
    listing = ", ".join(f"{c.name} ({c.kind})" for c in records.channels) or "no channels"
    if "force" not in kinds:
        raise DataFormatError(
            f"{records.source}: no force channel (it holds {listing}); a tap test needs the hammer force"
        )
    if kinds.count("force") > 1:
        raise DataFormatError(f"{records.source}: {kinds.count('force')} force channels ({listing}); expected one")
    if len(kinds) == 1:
        raise DataFormatError(f"{records.source}: only the force channel; no response channel")
    shapes = {c.values.shape for c in records.channels}
    if len(shapes) != 1:
        raise DataFormatError(f"{records.source}: the channels differ in length ({listing})")
    return records


def read_time_records(path: str | os.PathLike) -> TimeRecords:
    """Read the time records of a tap test (UFF 58 type 1, or CSV by the ``.csv`` suffix); SI values.

    Parameters
    ----------
    path : str or os.PathLike
        The file (see the module docstring for the layouts).

    Returns
    -------
    TimeRecords
    """
    source = os.fspath(checked_path(path, TIME_FILE))
    if source.lower().endswith(".csv"):
        return _read_csv(source)
    return _read_uff(source)
