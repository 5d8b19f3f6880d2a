"""Universal File Format data set 58 (ASCII) and 58b (binary) FRFs, through pyuff (extra ``uff``).

Reading honours, per data set 58:

* function type 4 (frequency response function); other function types are skipped with a warning;
* the abscissa: specific data type 18 (frequency) or 0 (unknown), in Hz;
* the ordinate numerator / denominator specific data types: displacement (8), velocity (11) or
  acceleration (12) over excitation force (13, or 0 = unknown) → receptance, mobility, inertance;
* response and reference node and direction → channel names ``"NODE.DIR"``, e.g. ``"1001.+Y"``
  (DIR ``+X -X +Y -Y +Z -Z +RX … -RZ`` or ``S`` for scalar).  Files written by chatterlab carry
  the original channel names in ID lines 4 and 5 (``chatterlab response: tool.u``), which win.

Several FRF data sets sharing one frequency grid and one form become one multi-output /
multi-input FRF: outputs are the distinct responses, inputs the distinct references, in order of
appearance; every response/reference pair must occur exactly once.  Values are taken as SI.

Writing produces one data set per output/input pair in the FRF's own form, with uneven abscissa
(frequencies stored explicitly).  58b stores doubles exactly; ASCII 58 stores the ordinate to 12
significant digits and, by the format's fixed layout, the frequencies to 6 (a warning says when
that rounds the grid).
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass

import numpy as np

from chatterlab._reading import FRF_FILE, checked_path, library_errors
from chatterlab.dynamics import FRF, Form
from chatterlab.errors import DataFormatError
from chatterlab.io._columns import unit_scale

__all__ = ["read_uff", "write_uff"]

_FRF_FUNCTION = 4
_FORM_OF_NUMERATOR: dict[int, Form] = {8: "receptance", 11: "mobility", 12: "inertance"}
_NUMERATOR_OF_FORM = {form: code for code, form in _FORM_OF_NUMERATOR.items()}
_NUMERATOR_LABEL = {"receptance": "m", "mobility": "m/s", "inertance": "m/s^2"}
_FORCE_TYPES = (13, 0)  # excitation force, or unknown
_FREQUENCY_TYPES = (18, 0)  # frequency, or unknown
_DIRECTION_NAMES = {0: "S", 1: "+X", 2: "+Y", 3: "+Z", 4: "+RX", 5: "+RY", 6: "+RZ"}
_DIRECTION_NAMES.update({-code: "-" + name[1:] for code, name in _DIRECTION_NAMES.items() if code})
_DIRECTION_CODES = {name: code for code, name in _DIRECTION_NAMES.items()}
_RESPONSE_TAG = "chatterlab response:"
_REFERENCE_TAG = "chatterlab reference:"
_ID_LINE = 80  # characters
_UFF_CHANNEL = re.compile(r"^(\d+)\.([+-]?R?[XYZ]|S)$", re.IGNORECASE)


def _pyuff():
    try:
        import pyuff
    except ImportError:  # pragma: no cover - pyuff is in the test extra
        raise DataFormatError("UFF files need pyuff: pip install 'chatterlab[uff]'") from None
    return pyuff


# ----------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class _Record:
    """One FRF data set of a file: where it is, its channels, grid (Hz), values and form."""

    where: str
    output: str
    input: str
    freq_hz: np.ndarray
    values: np.ndarray
    form: Form


def _channel(dset: dict, node_key: str, dir_key: str, id_key: str, tag: str) -> str:
    label = str(dset.get(id_key, "")).strip()
    if label.startswith(tag):
        return label[len(tag) :].strip()
    direction = int(dset[dir_key])
    return f"{int(dset[node_key])}.{_DIRECTION_NAMES.get(direction, str(direction))}"


def _record_form(dset: dict, where: str) -> Form:
    abscissa = int(dset.get("abscissa_spec_data_type", 0))
    if abscissa not in _FREQUENCY_TYPES:
        raise DataFormatError(f"{where}: abscissa data type {abscissa}, expected 18 (frequency, Hz)")
    units = str(dset.get("abscissa_axis_units_lab", "NONE")).strip().lower()
    if units not in ("", "none", "hz", "hertz"):
        raise DataFormatError(f"{where}: the abscissa unit label is not Hz")
    numerator = int(dset.get("ordinate_spec_data_type", 0))
    denominator = int(dset.get("orddenom_spec_data_type", 0))
    if numerator not in _FORM_OF_NUMERATOR:
        raise DataFormatError(
            f"{where}: ordinate numerator data type {numerator}, expected 8 (displacement → receptance), "
            "11 (velocity → mobility) or 12 (acceleration → inertance)"
        )
    if denominator not in _FORCE_TYPES:
        raise DataFormatError(f"{where}: ordinate denominator data type {denominator}, expected 13 (excitation force)")
    return _FORM_OF_NUMERATOR[numerator]


def _ordinate_scale(dset: dict, form: str, where: str) -> float:
    """Factor to SI from the ordinate unit labels (numerator and denominator), 1 when they are unset.

    A g/N inertance or a mm/N receptance is scaled to m/(s²·N) or m/N; a label whose form
    disagrees with the ordinate data type, or an unknown label, is refused.
    """
    labels = [str(dset.get(key, "NONE")).strip() for key in ("ordinate_axis_units_lab", "orddenom_axis_units_lab")]
    numerator, denominator = (None if lab.upper() in ("", "NONE") else lab for lab in labels)
    if numerator is None:
        return 1.0
    unit_form, scale = unit_scale(f"{numerator}/{denominator or 'N'}", f"{where}: ordinate unit labels")
    if unit_form != form:
        raise DataFormatError(
            f"{where}: ordinate unit {numerator}/{denominator or 'N'} is that of {unit_form}, but the ordinate data "
            f"type says {form}"
        )
    return scale


def _record_grid(dset: dict, where: str) -> np.ndarray:
    freq = np.asarray(dset["x"], dtype=float)
    if freq.size == 0:
        raise DataFormatError(f"{where}: no data points")
    if not np.all(np.isfinite(freq)):
        raise DataFormatError(f"{where}: the frequencies contain NaN or infinite values")
    if freq[0] < 0:
        raise DataFormatError(f"{where}: point 1: frequency {float(freq[0])!r} Hz is negative")
    bad = np.flatnonzero(np.diff(freq) <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise DataFormatError(
            f"{where}: point {k + 1}: frequency {float(freq[k])!r} Hz is not above the previous {float(freq[k - 1])!r} Hz"
        )
    return freq


def _warn_units(uff, types: list[int], source: str) -> None:
    for index in (i for i, t in enumerate(types) if t == 164):
        with library_errors(f"{source}: data set {index + 1} (UFF 164, units)", FRF_FILE, any_exception=True):
            units = uff.read_sets(index)
        if int(units.get("units_code", 1)) != 1:
            warnings.warn(
                f"{source}: data set {index + 1} (units) declares units code {units.get('units_code')} "
                f"({str(units.get('units_description', '')).strip()}); chatterlab reads the values as SI",
                stacklevel=4,
            )


def _record(dset: dict, where: str) -> _Record:
    form = _record_form(dset, where)
    freq = _record_grid(dset, where)
    values = np.asarray(dset["data"], dtype=complex)
    if values.shape != freq.shape or not np.all(np.isfinite(values)):
        raise DataFormatError(f"{where}: expected {freq.size} finite complex ordinate values")
    values = values * _ordinate_scale(dset, form, where)
    out = _channel(dset, "rsp_node", "rsp_dir", "id4", _RESPONSE_TAG)
    inp = _channel(dset, "ref_node", "ref_dir", "id5", _REFERENCE_TAG)
    return _Record(where, out, inp, freq, values, form)


def read_uff(path: str | os.PathLike) -> FRF:
    """Read the FRF data sets (58 / 58b) of a universal file into one FRF (see the module docstring)."""
    pyuff = _pyuff()
    source = os.fspath(checked_path(path, FRF_FILE))  # pyuff reads the whole file: a regular one, bounded
    with library_errors(source, FRF_FILE, any_exception=True):  # pyuff raises bare Exception
        uff = pyuff.UFF(source)
        types = [int(t) for t in uff.get_set_types()]
    if not types:
        if os.path.getsize(source) == 0:
            raise DataFormatError(f"{source}: the file is empty")
        raise DataFormatError(f"{source}: no universal data sets (blocks between lines of -1) in the file")
    _warn_units(uff, types, source)
    records: list[_Record] = []
    skipped = []
    for index in (i for i, t in enumerate(types) if t == 58):
        where = f"{source}: data set {index + 1} (UFF 58)"
        with library_errors(where, FRF_FILE, any_exception=True):
            dset = uff.read_sets(index)
        with library_errors(where, FRF_FILE):  # a field pyuff left out or could not convert
            if int(dset["func_type"]) != _FRF_FUNCTION:
                skipped.append(f"{index + 1} (function type {int(dset['func_type'])})")
                continue
            records.append(_record(dset, where))
    if skipped:
        warnings.warn(
            f"{source}: skipped data sets that are not FRFs (function type 4): {', '.join(skipped)}", stacklevel=3
        )
    if not records:
        raise DataFormatError(f"{source}: no FRF data set (UFF 58 with function type 4) in the file")
    return _assemble(records, source)


def _assemble(records: list[_Record], source: str) -> FRF:
    """One FRF of all records, which must share the grid and the form."""
    first = records[0]
    grid, form = first.freq_hz, first.form
    outputs = list(dict.fromkeys(r.output for r in records))
    inputs = list(dict.fromkeys(r.input for r in records))
    values = np.zeros((len(outputs), len(inputs), grid.size), dtype=complex)
    filled = np.zeros((len(outputs), len(inputs)), dtype=bool)
    for r in records:
        if r.form != form:
            raise DataFormatError(f"{r.where}: form {r.form}, but {first.where} is a {form}; one file, one form")
        if r.freq_hz.shape != grid.shape or not np.allclose(r.freq_hz, grid, rtol=1e-9, atol=0.0):
            raise DataFormatError(f"{r.where}: its frequency grid differs from that of {first.where}")
        o, i = outputs.index(r.output), inputs.index(r.input)
        if filled[o, i]:
            raise DataFormatError(f"{r.where}: a second FRF of response {r.output} to reference {r.input}")
        values[o, i] = r.values
        filled[o, i] = True
    if not filled.all():
        o, i = (int(k[0]) for k in np.nonzero(~filled))
        raise DataFormatError(
            f"{source}: the file has no FRF of response {outputs[o]} to reference {inputs[i]}; "
            "a multi-channel FRF needs every response/reference pair"
        )
    return FRF(grid, values, form, tuple(outputs), tuple(inputs))


# ----------------------------------------------------------------------------- writing
def _node_and_direction(channels: list[str]) -> dict[str, tuple[int, int]]:
    """UFF node and direction code of each channel name.

    ``"NODE.DIR"`` names map to themselves; otherwise each point (the part before the dot) gets
    a node number in order of appearance and x, y, z (rx, ry, rz) directions their codes, other
    direction labels the scalar code 0 — the ID lines keep the names themselves.
    """
    mapping: dict[str, tuple[int, int]] = {}
    nodes: dict[str, int] = {}
    used = {int(m.group(1)) for c in channels if (m := _UFF_CHANNEL.match(c))}
    next_node = 1
    for channel in channels:
        match = _UFF_CHANNEL.match(channel)
        if match:
            direction = match.group(2).upper()
            direction = direction if direction[0] in "+-" or direction == "S" else "+" + direction
            mapping[channel] = (int(match.group(1)), _DIRECTION_CODES[direction])
            continue
        point, _, direction = channel.rpartition(".")
        if point not in nodes:
            while next_node in used:
                next_node += 1
            nodes[point] = next_node
            used.add(next_node)
        label = direction.upper()
        code = _DIRECTION_CODES.get(label if label[:1] in "+-" else "+" + label, 0) if label else 0
        mapping[channel] = (nodes[point], code)
    return mapping


def _ascii_rounds(freq: np.ndarray) -> bool:
    return any(float(f"{f:13.5e}") != f for f in freq.tolist())


def write_uff(path: str | os.PathLike, frf: FRF, *, binary: bool = False, target: str | None = None) -> None:
    """Write ``frf`` as UFF 58 (``binary=False``) or 58b: one data set per output/input pair.

    ``target`` is the file name for messages (when ``path`` is a temporary file).
    """
    pyuff = _pyuff()
    target = target or os.fspath(path)
    form = frf.form
    if form == "ratio":
        raise DataFormatError(f"{target}: UFF 58 holds a receptance, mobility or inertance; got a dimensionless ratio")
    if not binary and _ascii_rounds(frf.freq_hz):
        warnings.warn(
            f"{target}: ASCII UFF 58 stores frequencies to 6 significant digits, which rounds this grid; "
            "use format='uff58b' to keep it exactly",
            stacklevel=5,  # write_uff ← atomic_write ← write_frf ← caller
        )
    if frf.freq_hz.size < 2:
        raise DataFormatError(f"{target}: UFF 58 needs at least 2 frequencies, got {frf.freq_hz.size}")
    nodes = _node_and_direction(list(dict.fromkeys(frf.outputs + frf.inputs)))
    room = _ID_LINE - len(_REFERENCE_TAG) - 1
    long_names = [c for c in nodes if len(c) > room]
    if long_names:
        raise DataFormatError(
            f"{target}: channel names longer than {room} characters do not fit a UFF ID line: {long_names}"
        )
    unit = frf.unit.replace("·", "*").replace("²", "^2")
    dsets: list[dict[str, object]] = []
    for o, out in enumerate(frf.outputs):
        for i, inp in enumerate(frf.inputs):
            (rsp_node, rsp_dir), (ref_node, ref_dir) = nodes[out], nodes[inp]
            dsets.append(
                {
                    "type": 58,
                    "binary": int(binary),
                    "func_type": _FRF_FUNCTION,
                    "func_id": len(dsets) + 1,
                    "id1": "chatterlab FRF",
                    "id2": f"{frf.form} {unit}",
                    "id4": f"{_RESPONSE_TAG} {out}",
                    "id5": f"{_REFERENCE_TAG} {inp}",
                    "rsp_node": rsp_node,
                    "rsp_dir": rsp_dir,
                    "ref_node": ref_node,
                    "ref_dir": ref_dir,
                    "abscissa_spacing": 0,
                    "abscissa_spec_data_type": 18,
                    "abscissa_axis_units_lab": "Hz",
                    "ordinate_spec_data_type": _NUMERATOR_OF_FORM[form],
                    "orddenom_spec_data_type": 13,
                    "ordinate_axis_units_lab": _NUMERATOR_LABEL[form],
                    "orddenom_axis_units_lab": "N",
                    "x": np.array(frf.freq_hz, dtype=float),
                    "data": np.array(frf.values[o, i], dtype=complex),
                }
            )
    # pyuff's "overwrite" mode truncates the file again before the first binary data block,
    # losing that data set's header; start from an empty file and append instead.
    with open(path, "w", encoding="utf-8"):
        pass
    try:
        pyuff.UFF(os.fspath(path)).write_sets(dsets, mode="add")
    except Exception as exc:  # pyuff raises bare Exception
        raise DataFormatError(f"{target}: pyuff could not write the data sets ({exc})") from None
