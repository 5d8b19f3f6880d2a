"""The model page: a machine's named parameters, the machine rebuilt with new values, Table V.

A parameter is a path in the machine's model-file data (:mod:`chatterlab.paths`), changed on a
copy of the data and rebuilt by the machine's own builder — the same mechanism as a study
(docs/studies.md), so every check and message of the model file applies to the page's sliders.
The built-in cross slide exposes the paper's knobs (the dovetail damping δ, the nut positions,
the tool-holder and seating joints, the drive gains, C0 and β); a modal model file its modes
(frequency, damping, stiffness) and C0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from chatterlab.errors import ConfigError
from chatterlab.paths import get_path, set_path

__all__ = ["CROSS_SLIDE_PARAMETERS", "parameters", "rebuilt", "modes_table"]

#: The cross slide's knobs: (label, path in its model file, slider scale).
CROSS_SLIDE_PARAMETERS = (
    ("δ of the U dovetail", "dovetail.U.delta.value", "log"),
    ("δ of the W dovetail", "dovetail.W.delta.value", "log"),
    ("nut position U", "ball_screw.U.nut_distance.value", "stroke"),
    ("nut position W", "ball_screw.W.nut_distance.value", "stroke"),
    ("tool-holder bolt stiffness", "tool_holder.bolt_stiffness.value", "log"),
    ("seating joint stiffness", "seating.stiffness.value", "log"),
    ("speed-loop gain r_ω", "drive.r_omega.value", "log"),
    ("position-loop gain r_θ", "drive.r_theta.value", "log"),
    ("C0", "cut.c0.value", "log"),
    ("β", "cut.beta_deg.value", "angle"),
)
#: Slider span of a "log" parameter: value / SPAN … value · SPAN.
SPAN = 10.0


def _unit(data: Mapping, path: str) -> str:
    """The unit a ``{value, unit}`` entry gives its value (``"-"`` for a bare number)."""
    if not path.endswith(".value"):
        return "-"
    parent = path.removesuffix(".value")
    try:
        node = data
        for part in parent.replace("[", ".").replace("]", "").split("."):
            node = node[int(part)] if part.isdigit() else node[part]
        return str(node.get("unit", "-"))
    except (KeyError, IndexError, TypeError, AttributeError):
        return "-"


def _entry(data: Mapping, label: str, path: str, scale: str) -> dict | None:
    try:
        value = get_path(data, path)
    except ConfigError:
        return None  # the model has no such number: no slider
    unit = _unit(data, path)
    if scale == "stroke":
        stroke = data["ball_screw"][path.split(".")[1]].get("stroke", {}).get("value", [value, value])
        lo, hi, kind = float(stroke[0]), float(stroke[1]), "linear"
    elif scale == "angle":
        lo, hi, kind = 5.0, 85.0, "linear"
    elif scale == "ratio":
        lo, hi, kind = value / 5, min(5 * value, 0.5), "log"
    else:
        lo, hi, kind = value / SPAN, value * SPAN, "log"
    return {"label": label, "path": path, "unit": unit, "value": value, "min": lo, "max": hi, "scale": kind}


def parameters(machine) -> list[dict]:
    """The named parameters of ``machine`` the page shows as sliders.

    Each is ``label``, ``path`` (in the model data), ``unit`` (of the value there), ``value``,
    the slider's ``min``/``max`` and ``scale`` (``"log"`` or ``"linear"``).

    Parameters
    ----------
    machine : chatterlab.machine.Machine
        A machine built from model-file data.
    """
    data = machine.data
    candidates: list[tuple[str, str, str]] = []
    if data.get("model", {}).get("format") == "cross-slide":
        candidates += CROSS_SLIDE_PARAMETERS
    else:
        modes = data.get("structure", {}).get("modes", [])
        for i in range(min(len(modes), 4)):
            candidates += [
                (f"mode {i + 1} frequency", f"structure.modes[{i}].freq_hz", "log"),
                (f"mode {i + 1} damping ζ", f"structure.modes[{i}].zeta", "ratio"),
                (f"mode {i + 1} stiffness", f"structure.modes[{i}].k", "log"),
            ]
        candidates += [("C0", "cut.c0", "log"), ("C0", "cut.c0.value", "log"), ("β", "cut.beta_deg", "angle")]
    found = [_entry(data, *c) for c in candidates]
    return [p for p in found if p is not None]


def rebuilt(machine, values: Mapping[str, float]):
    """``machine`` rebuilt with the parameter ``values`` (``{path: value}``, in the data's units).

    Only the paths of :func:`parameters` are accepted, a nut position within its stroke and an
    angle within 5…85°; the builder checks the values as it checks a model file.

    Parameters
    ----------
    machine : chatterlab.machine.Machine
        The machine as loaded.
    values : mapping of str to float
        New values by path.
    """
    known = {p["path"]: p for p in parameters(machine)}
    changes = {}
    for path, value in values.items():
        if path not in known:
            raise ConfigError(f"{path}: not a parameter of this model; expected one of {sorted(known)}")
        number = float(value)
        if not math.isfinite(number):
            raise ConfigError(f"{path}: expected a finite number, got {value!r}")
        p = known[path]
        if p["scale"] == "linear" and not p["min"] <= number <= p["max"]:  # a stroke or an angle: physical limits
            raise ConfigError(f"{path}: expected {p['min']:g}…{p['max']:g} {p['unit']}, got {number:g}")
        if number != get_path(machine.data, path):
            changes[path] = number
    if not changes:
        return machine
    if machine.builder is None:
        raise ConfigError("model: this machine was not built from model-file data; it has no parameters to change")
    return machine.builder(set_path(machine.data, changes), source=machine.source, base_dir=machine.base_dir)


def modes_table(machine, system) -> dict:
    """Table V for the cross slide (measured, paper and model modes), else the first modes.

    Parameters
    ----------
    machine : chatterlab.machine.Machine
        The machine (its data holds the paper's results when it is the cross slide).
    system : Structure or StateSpace
        Its system, as the lobes use it.
    """
    from chatterlab.dynamics import modes

    mds = modes(system)
    if "paper_results" in machine.data:
        from chatterlab.identification.updating import pair_modes
        from chatterlab.models.calibration import targets
        from chatterlab.models.cross_slide import value

        tg = targets(machine.data)
        index = pair_modes(system, tg, point=machine.point, mds=mds)
        res = machine.data["paper_results"]

        def column(key: str) -> np.ndarray:
            return np.atleast_1d(value(res[key], f"paper_results.{key}"))

        return {
            "title": "Table V: natural frequencies and damping ratios (drives coupled)",
            "columns": ["direction", "measured Hz", "paper Hz", "model Hz", "measured ζ", "paper ζ", "model ζ"],
            "rows": [
                [t.direction, fm, fp, f, zm, zp, z]
                for t, fm, fp, f, zm, zp, z in zip(
                    tg,
                    column("measured_freq_hz"),
                    column("calculated_freq_hz"),
                    mds.freq_hz[index],
                    column("measured_damping"),
                    column("calculated_damping"),
                    mds.zeta[index],
                )
            ],
        }
    n = min(len(mds), 8)
    return {
        "title": "Modes",
        "columns": ["mode", "frequency Hz", "ζ"],
        "rows": [[i + 1, mds.freq_hz[i], mds.zeta[i]] for i in range(n)],
    }
