"""The work behind each API route: read the upload or the form, call the public API, keep the result.

Each function takes the :class:`~chatterlab.web.sessions.Session`, the request body (an upload's
bytes) and its arguments (the form's fields by flag, or an upload's query) and returns what the
page shows (:mod:`chatterlab.web.results`); the inputs and results stay in ``session.state`` for
the operating-point check and the exports.  Bad input raises the library's errors, with the
messages the command line gives.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from chatterlab import units
from chatterlab.errors import ConfigError
from chatterlab.web import inputs, machines
from chatterlab.web.results import (
    fit_payload,
    frf_payload,
    jsonable,
    limit_terms,
    lobes_payload,
    operating_point,
)
from chatterlab.web.sessions import Session

__all__ = [
    "OPERATIONS",
    "message",
    "upload_frf",
    "upload_frf_channel",
    "remove_frf_channel",
    "frf_lobes",
    "frf_fit",
    "upload_model",
    "builtin_model",
    "model_lobes",
    "upload_study",
    "check",
    "export",
]

MAX_SPEED_POINTS = 20000
#: The operating point's fields: judged on every new diagram when the page sends them.
POINT_FIELDS = ("--speed", "--width")
_NO_C0 = "the cutting force constant (N/m²) is required with --frf and --tap"


def message(exc: BaseException) -> str:
    """The one-line message of ``exc`` in the page's terms (API argument names → fields).

    Parameters
    ----------
    exc : BaseException
        A ChatterlabError, ValueError or OSError.
    """
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return inputs.in_field_terms(text)


def _save(
    session: Session, body: bytes, arguments: Mapping, suffixes: tuple[str, ...], *, field: str = "file", part: str = ""
):
    """Write an upload into the session's folder (its subfolder ``part``); a message naming the file
    is shown at ``field`` (the drop zone, or the field of a tool tip's channel)."""
    name = str(arguments.get("name", ""))
    path = session.upload_path(name, part=part)
    if suffixes and path.suffix.lower() not in suffixes:
        raise ConfigError(f"{field}: {path.name!r} is not a {'/'.join(suffixes)} file")
    session.state["upload_name"] = path.name
    session.state.setdefault("file_fields", {})[path.name] = field  # the latest upload of a name has it
    if not body:
        raise ConfigError(f"{field}: {path.name} is empty")
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(body)
    return path


# ------------------------------------------------------------------------------------ FRF → lobes


def upload_frf(session: Session, body: bytes, arguments: Mapping) -> dict:
    """An uploaded FRF file (CSV, UFF 58/58b, CutPro ``.frf``) → the FRF panel."""
    from chatterlab.io import load_frf

    for key in ("frf", "frf_name", "frf_path", "frf_lobes", "frf_fit"):  # a new file replaces all of them
        session.state.pop(key, None)
    path = _save(session, body, arguments, ())  # the format follows the suffix, as read_frf says
    loaded = load_frf(path, convention=arguments.get("convention") or None)
    session.state.update(frf=loaded.frf, frf_name=path.name, frf_path=path)
    return frf_payload(loaded.frf, path.name, tuple(f"{path.name}: {note}" for note in loaded.notes))


def _channel(arguments: Mapping) -> str:
    from chatterlab.io.tool_tip import CHANNEL_FLAGS

    channel = str(arguments.get("channel") or "")
    if channel not in CHANNEL_FLAGS:
        raise ConfigError(f"channel: expected one of {list(CHANNEL_FLAGS)}, got {channel!r}")
    return channel


def upload_frf_channel(session: Session, body: bytes, arguments: Mapping) -> dict:
    """One channel of a milling tool tip given one file per channel (``?channel=yy|xy|yx``, as
    ``--frf-yy`` … of ``chatterlab lobes``; the FRF file is then the xx one) → its name and shape.

    Read as the command line reads it; :func:`chatterlab.io.tool_tip_frf` assembles the 2×2 tool
    tip from the files when the lobes are computed, with the command line's rules and messages.  A
    file that cannot be read leaves the channel's previous file (and the lobes) as they were.
    """
    from chatterlab.io import load_frf
    from chatterlab.io.tool_tip import CHANNEL_FLAGS

    channel = _channel(arguments)
    flag = CHANNEL_FLAGS[channel]
    path = _save(session, body, arguments, (), field=flag, part=f"frf-{channel}")
    loaded = load_frf(path, convention=arguments.get("convention") or None)
    session.state.setdefault("frf_channels", {})[channel] = (loaded.frf, path.name)
    session.state.pop("frf_lobes", None)  # its tool tip is no longer the files'
    return {
        "channel": channel,
        "flag": flag,
        "file": path.name,
        "shape": list(loaded.frf.values.shape),
        "notes": [f"{flag}: {path.name}: {note}" for note in loaded.notes],
    }


def remove_frf_channel(session: Session, body: bytes, arguments: Mapping) -> dict:
    """Forget the file of one channel (``{"channel": "yy"}``): the tool tip is the FRF file's again."""
    channel = _channel(arguments)
    session.state.get("frf_channels", {}).pop(channel, None)
    session.state.pop("frf_lobes", None)
    return {"channel": channel}


def _number(fields: Mapping, flag: str) -> float | None:
    text = str(fields.get(flag) or "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{flag}: expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise ConfigError(f"{flag}: expected a finite number, got {text!r}")
    return value


def _orthogonal_cut(frf, fields: Mapping):
    """The turning/grooving cut on a measured 1×1 or n×n point FRF (as ``chatterlab lobes --frf``).

    1×1: ``G_y = factor · G``, ``factor = sin β`` with ``--beta``.  n×n: ``--normal`` names the
    chip-thickness channel; with ``--beta`` the force is ``cos β·t + sin β·n`` with ``--tangent``
    the cutting-speed channel (default: the other one of a 2×2) — cross terms included.
    """
    from chatterlab.process import OrthogonalCut

    c0 = inputs.quantity(fields, "--c0", units.CUTTING_FORCE_CONSTANT, "N/m^2", required=_NO_C0)
    beta = inputs.quantity(fields, "--beta", units.ANGLE, "deg")
    factor = _number(fields, "--factor")
    if beta is not None and factor is not None:
        raise ConfigError("--beta: give --beta or --factor, not both")
    if beta is not None and not 0.0 < beta < 180.0:
        raise ConfigError(f"--beta: expected an angle strictly between 0 and 180 degrees, got {beta:g}")
    assert c0 is not None
    if frf.values.shape[:2] == (1, 1):
        along = float(np.sin(np.radians(beta))) if beta is not None else (1.0 if factor is None else factor)
        return OrthogonalCut.single(c0, factor=along)
    channels = [c for c in frf.outputs if c in frf.inputs]
    normal = str(fields.get("--normal") or (channels[0] if channels else ""))
    if normal not in channels:
        raise ConfigError(f"--normal: {normal!r} is not a driving-point channel; expected one of {channels}")
    if beta is None:
        return OrthogonalCut.single(c0, factor=1.0 if factor is None else factor, direction=normal)
    others = [c for c in channels if c != normal]
    tangent = str(fields.get("--tangent") or (others[0] if len(others) == 1 else ""))
    if tangent not in others:
        raise ConfigError(f"--tangent: expected the cutting-speed channel, one of {others}, got {tangent!r}")
    return OrthogonalCut.from_beta(c0, beta, normal=normal, tangent=tangent, directions=(normal, tangent))


def _turning(frf, fields: Mapping, name: str, channels: Mapping):
    return frf, _orthogonal_cut(frf, fields)


def _milling(frf, fields: Mapping, name: str, channels: Mapping):
    """A milling cut (``--kt``, ``--kr``, ``--teeth``, ``--diameter``, ``--radial-depth``, ``--mode``) on the
    measured tool tip, as ``chatterlab lobes --frf`` builds them: the uploaded 2×2 tool tip (UFF records
    with directions X and Y), or the uploaded xx FRF with the files of ``channels``
    (``{"yy": (FRF, file name), …}``, as ``--frf-yy`` …)."""
    from chatterlab.io import milling_cut_from_values, tool_tip_frf

    diameter = inputs.quantity(fields, "--diameter", units.TOOL_SIZE, "mm")
    radial_depth = inputs.quantity(fields, "--radial-depth", units.TOOL_SIZE, "mm")
    mode = str(fields.get("--mode") or "").strip() or None
    if mode not in (None, "down", "up", "slot"):
        raise ConfigError(f"--mode: expected one of ['down', 'up', 'slot'], got {mode!r}")
    cut = milling_cut_from_values(
        kt=inputs.quantity(fields, "--kt", units.CUTTING_COEFFICIENT, "N/m^2"),
        kr=inputs.quantity(fields, "--kr", units.CUTTING_COEFFICIENT, "N/m^2"),
        teeth=inputs.integer(fields, "--teeth", minimum=1, maximum=1000, default=None),
        diameter_m=None if diameter is None else diameter * 1e-3,
        radial_depth_m=None if radial_depth is None else radial_depth * 1e-3,
        mode=mode,
    )
    return tool_tip_frf(frf, name, channels), cut


#: The cuts the FRF page offers, by name: (FRF, fields, file name, channel files) → (the FRF the lobes use, cut).
OPERATIONS = {"turning": _turning, "milling": _milling}
MILLING_METHODS = ("zoa", "multi-frequency")


def _lobes(source, cut, fields: Mapping, *, point: str | None, default_points: int):
    from chatterlab.process import MillingCut, lobes

    lo, hi = inputs.speed_range(fields)
    n_speeds = inputs.integer(fields, "--speed-points", minimum=2, maximum=MAX_SPEED_POINTS, default=default_points)
    n_lobes = inputs.integer(fields, "--lobes", minimum=0, maximum=1000, default=None)
    if isinstance(cut, MillingCut):
        diagram = _milling_lobes(
            source, cut, fields, speed_rpm=(lo, hi), n_speeds=n_speeds, n_lobes=n_lobes, point=point
        )
    else:
        diagram = lobes(source, cut, speed_rpm=(lo, hi), n_speeds=n_speeds, n_lobes=n_lobes, point=point)
    if not diagram.lobes:
        upto = "" if n_lobes is None else f" N <= {n_lobes}"
        raise ConfigError(
            f"--speed-rpm/--lobes: no lobe{upto} lies in {lo:g}–{hi:g} rpm; raise --lobes or widen --speed-rpm"
        )
    return diagram, (lo, hi)


def _milling_lobes(
    source, cut, fields: Mapping, *, speed_rpm, n_speeds: int | None, n_lobes: int | None, point: str | None
):
    """ZOA lobes by default (``--method zoa``), or multi-frequency ones with ``--harmonics`` (default 2);
    ``point``: a model's tool point (None for a measured tool tip)."""
    from chatterlab.process.milling import multi_frequency_lobes, zoa_lobes

    method = str(fields.get("--method") or "zoa")
    if method not in MILLING_METHODS:
        raise ConfigError(f"--method: expected one of {list(MILLING_METHODS)} for a measured FRF, got {method!r}")
    if method == "zoa":
        return zoa_lobes(source, cut, speed_rpm=speed_rpm, n_speeds=n_speeds, n_lobes=n_lobes, point=point)
    harmonics = inputs.integer(fields, "--harmonics", minimum=0, maximum=20, default=2)
    assert harmonics is not None  # an empty field is the default
    return multi_frequency_lobes(
        source, cut, harmonics=harmonics, speed_rpm=speed_rpm, n_speeds=n_speeds, n_lobes=n_lobes, point=point
    )


def _frf(session: Session):
    frf = session.state.get("frf")
    if frf is None:
        raise ConfigError("file: drop an FRF file (CSV, UFF 58, CutPro .frf) first")
    return frf


def frf_lobes(session: Session, body: bytes, fields: Mapping) -> dict:
    """The form (``operation``; ``--c0``, ``--beta``/``--factor`` or the milling fields; ``--speed-rpm``, …) →
    the lobes of the uploaded FRF."""
    frf = _frf(session)
    operation = str(fields.get("operation") or "turning")
    if operation not in OPERATIONS:
        raise ConfigError(f"operation: expected one of {sorted(OPERATIONS)}, got {operation!r}")
    name = session.state.get("frf_name", "the FRF file")
    source, cut = OPERATIONS[operation](frf, fields, name, dict(session.state.get("frf_channels", {})))
    diagram, speed = _lobes(source, cut, fields, point=None, default_points=2000)
    current = {"source": source, "cut": cut, "diagram": diagram, "point": None, "inputs": _diagram_inputs(fields)}
    session.state["frf_lobes"] = current
    return _with_verdict(lobes_payload(diagram, speed), current, fields)


def _diagram_inputs(fields: Mapping) -> dict:
    """The form's fields a diagram is computed from (the exports' ``inputs``): all but the operating point."""
    return {k: v for k, v in fields.items() if k not in POINT_FIELDS}


def _with_verdict(payload: dict, current: dict, fields: Mapping) -> dict:
    """``payload`` with the verdict on the operating point of ``fields`` for the new diagram, when given.

    A new diagram (another cut, file or parameter) judges the point again in the same answer, so
    the page never shows a verdict of the lobes before.  A point these lobes cannot judge (outside
    their speeds, a bad value) gets no verdict and its message as a note.
    """
    if not any(str(fields.get(flag) or "").strip() for flag in POINT_FIELDS):
        return payload
    try:
        payload["operating_point"] = _judge(current, fields)
    except ValueError as exc:  # the library's errors (ConfigError, ModelError …) are ValueErrors
        payload["notes"] = [*payload.get("notes", []), message(exc)]
    return payload


def _band(fields: Mapping, flag: str = "--band") -> tuple[float, float] | None:
    text = str(fields.get(flag) or "").strip()
    if not text:
        return None
    parts = text.split(":")
    if len(parts) != 2:
        raise ConfigError(f"{flag}: expected MIN:MAX, got {text!r}")
    lo, hi = (inputs.quantity({flag: p}, flag, units.FREQUENCY, "Hz") for p in parts)
    if lo is None or hi is None or lo < 0 or hi <= lo:
        raise ConfigError(f"{flag}: expected 0 <= MIN < MAX, got {text!r}")
    return lo, hi


def frf_fit(session: Session, body: bytes, fields: Mapping) -> dict:
    """A modal fit of the uploaded FRF (``--band`` Hz, ``--modes``) with its stabilisation diagram."""
    from chatterlab.identification import fit_modes

    frf = _frf(session)
    n_modes = inputs.integer(fields, "--modes", minimum=1, maximum=30, default=None)
    fit = fit_modes(frf, freq_range_hz=_band(fields), n_modes=n_modes)
    session.state["frf_fit"] = fit
    return fit_payload(fit)


# ------------------------------------------------------------------------------------ model → lobes


def _model_info(session: Session, machine, name: str) -> dict:
    for key in ("model_lobes", "model_current"):
        session.state.pop(key, None)
    session.state.update(model=machine, model_name=name)
    paper = machine.data.get("model", {}).get("format") == "cross-slide"
    named = machines.parameters(machine)
    session.state["model_paths"] = tuple(p["path"] for p in named)
    return {
        "name": name,
        "point": machine.point,
        "drives": [d.name for d in machine.drives],
        "has_cut": machine.cut is not None,
        "parameters": named,
        "speed_rpm": "300:3000" if paper else "1000:12000",
    }


def upload_model(session: Session, body: bytes, arguments: Mapping) -> dict:
    """An uploaded model file (TOML) → its named parameters."""
    from chatterlab.io import load_model

    path = _save(session, body, arguments, (".toml",))
    return _model_info(session, load_model(path), path.name)


def builtin_model(session: Session, body: bytes, arguments: Mapping) -> dict:
    """A built-in machine by name (``{"model": "cross_slide"}``) → its named parameters."""
    from chatterlab.models import built_in

    name = str(arguments.get("model") or "cross_slide")
    return _model_info(session, built_in(name, what="--model"), name)


def model_lobes(session: Session, body: bytes, arguments: Mapping) -> dict:
    """Parameter values (``{"values": {path: value}}``) and the form → the model's lobes and Table V."""
    machine = session.state.get("model")
    if machine is None:
        raise ConfigError("--model: choose the cross slide or drop a model file first")
    values = arguments.get("values") or {}
    if not isinstance(values, dict):
        raise ConfigError("values: expected {parameter path: number}")
    current = machines.rebuilt(machine, values)
    if current.cut is None:
        raise ConfigError(f"{session.state['model_name']}: the model has no [cut] table; add one")
    system = current.system(with_drive=bool(arguments.get("with_drive", True)))
    diagram, speed = _lobes(system, current.cut, arguments, point=current.point, default_points=300)
    session.state["model_current"] = current
    lobes_now = {
        "source": system,
        "cut": current.cut,
        "diagram": diagram,
        "point": current.point,
        "inputs": _diagram_inputs(arguments),
    }
    session.state["model_lobes"] = lobes_now
    payload = {**lobes_payload(diagram, speed), "table": jsonable(machines.modes_table(current, system))}
    return _with_verdict(payload, lobes_now, arguments)


# ------------------------------------------------------------------------------------ studies


def upload_study(session: Session, body: bytes, arguments: Mapping) -> dict:
    """An uploaded sweep store (``study.h5``) → its summary, sensitivity, tornado and probability data."""
    from chatterlab.studies import read_store
    from chatterlab.studies.figures import stability_probability, tornado

    path = _save(session, body, arguments, (".h5",))
    results = read_store(path)
    session.state.update(study=results, study_name=path.name)
    scalar = [name for name, v in results.outputs.items() if v.ndim == 1]
    output = "b_lim_min" if "b_lim_min" in scalar else (scalar[0] if scalar else None)
    payload: dict = {"summary": results.to_dict(), "output": output, "unit": None, "tornado": [], "sensitivity": []}
    if output is not None:
        unit = results.output_units[output]
        scale = 1e3 if unit == "m" else 1.0
        payload["unit"] = "mm" if unit == "m" else unit
        y = np.where(results.finished, results.outputs[output], np.nan) * scale
        for j, (p, u) in enumerate(zip(results.paths, results.parameter_units)):
            payload["sensitivity"].append({"path": p, "unit": u, "x": results.parameters[:, j], "y": y})
        payload["tornado"] = [
            {"path": b.path, "low": b.output_low * scale, "high": b.output_high * scale, "swing": b.swing * scale}
            for b in tornado(results, output)
        ]
    envelope = results.outputs.get("envelope")
    if envelope is not None and results.speed_rpm is not None and results.finished.any():
        finite = envelope[results.finished]
        finite = finite[np.isfinite(finite)]
        top = 1.2 * float(finite.max()) if finite.size else 1e-3
        widths = np.linspace(0.0, top, 61)[1:]
        payload["probability"] = {
            "speed_rpm": results.speed_rpm,
            "width_mm": 1e3 * widths,
            "p_stable": stability_probability(results, widths),
        }
    return jsonable(payload)


# ------------------------------------------------------------------------------------ checks, exports


def check(session: Session, body: bytes, fields: Mapping) -> dict:
    """An operating point (``--speed`` rpm, ``--width`` mm) on the FRF's or the model's lobes."""
    which = str(fields.get("source") or "frf")
    current = session.state.get(f"{which}_lobes")
    if current is None:
        raise ConfigError(f"--speed: compute the {'FRF' if which == 'frf' else 'model'} lobes first")
    return _judge(current, fields)


def _judge(current: dict, fields: Mapping) -> dict:
    """The verdict on the operating point of ``fields`` (``--speed`` rpm, ``--width`` mm) for the lobes ``current``."""
    quantity = limit_terms(current["diagram"])["quantity"]
    speed = inputs.quantity(fields, "--speed", units.SPINDLE_SPEED, "rpm", required="expected a spindle speed, rpm")
    width = inputs.quantity(fields, "--width", units.CHIP_WIDTH, "mm", required=f"expected the {quantity}, mm")
    assert speed is not None and width is not None
    if not speed > 0:
        raise ConfigError(f"--speed: expected a number > 0 rpm, got {speed:g}")
    if not width >= 0:
        raise ConfigError(f"--width: expected a number >= 0 mm, got {width:g}")
    return operating_point(
        current["source"],
        current["cut"],
        current["diagram"],
        speed_rpm=speed,
        width_m=width * 1e-3,
        point=current["point"],
    )


def _json(data) -> bytes:
    return (json.dumps(jsonable(data), indent=2) + "\n").encode()


def export(session: Session, what: str, fmt: str) -> tuple[str, bytes, str]:
    """The download ``what`` in format ``fmt``: ``(file name, content, media type)``.

    ``frf_lobes``/``model_lobes`` as ``json`` (the diagram's ``to_dict`` with the inputs) or
    ``csv`` (the envelope); ``fit`` as ``json`` or ``toml`` (a modal model file); ``model`` as
    ``toml`` (the model file with the page's parameter values); ``frf`` as ``file`` (the upload);
    ``study`` as ``json`` (its summary).

    Parameters
    ----------
    session : Session
        The user's session.
    what : str
        The result.
    fmt : str
        The format.
    """
    state = session.state
    if what in ("frf_lobes", "model_lobes") and what in state:
        diagram = state[what]["diagram"]
        stem = what.replace("_", "-")
        if fmt == "json":
            data = {**diagram.to_dict(), "inputs": state[what]["inputs"]}
            return f"{stem}.json", _json(data), "application/json"
        if fmt == "csv":
            path = session.folder / f"{stem}.csv"
            diagram.to_csv(path)
            return path.name, path.read_bytes(), "text/csv"
    if what == "fit" and "frf_fit" in state:
        fit = state["frf_fit"]
        if fmt == "json":
            return "modal-fit.json", _json(fit.to_dict()), "application/json"
        if fmt == "toml":
            from chatterlab.io import model_to_toml

            lobes = state.get("frf_lobes")
            c0 = getattr(lobes["cut"], "c0", None) if lobes is not None else None  # a milling cut has no C0
            return "modal-fit.toml", model_to_toml(fit.to_model_data(c0=c0)).encode(), "application/toml"
    if what == "model" and fmt == "toml" and "model" in state:
        from chatterlab.io import model_to_toml

        machine = state.get("model_current", state["model"])
        return f"{Path(state['model_name']).stem}.toml", model_to_toml(machine).encode(), "application/toml"
    if what == "frf" and fmt == "file" and "frf_path" in state:
        return state["frf_name"], state["frf_path"].read_bytes(), "application/octet-stream"
    if what == "study" and fmt == "json" and "study" in state:
        return "study-summary.json", _json(state["study"].to_dict()), "application/json"
    raise ConfigError(f"export: nothing to export as {what!r} in format {fmt!r} yet; compute it first")
