"""What if: the limit width after a change of one or more parameters, to first order and exactly.

First order: ``b ≈ b₀ + Σ ∂b/∂p_i · Δp_i`` from :func:`chatterlab.why.sensitivities`.  Exact: the
machine with all the changes made, evaluated again (b_lim,min, or the envelope at the speed): the
model-data values rebuild the machine (``Machine.with_value``), screw leads re-linearise the
assembly, drive constants re-couple the drives, and the linear parameters add their exact
``Δp · Nᵀ dZ N`` to the matrices (:mod:`chatterlab.why._parameters`).  Model-data values are
changed first (the machine is rebuilt), then the element parameters are set to their new values on
it; the first order adds each parameter's own share, so mixing a model-data value with an element
parameter it drives (a modal ``k`` and the DOF's ``c``) counts that dependence once per name.  Where
the two predictions disagree the change is beyond first order — often because the limiting mode
switched (compare the frequencies).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from chatterlab.dynamics import Structure
from chatterlab.errors import ModelError
from chatterlab.machine import Machine
from chatterlab.mechanics import Assembly
from chatterlab.paths import set_path
from chatterlab.process import MillingCut, OrthogonalCut
from chatterlab.why._parameters import ModelContext, Parameter, same_cut
from chatterlab.why._point import chatter_points
from chatterlab.why.sensitivity import Sensitivities, as_machine, sensitivities

__all__ = ["Change", "WhatIf", "what_if"]


@dataclass(frozen=True)
class Change:
    """One changed parameter and its first-order share of the change of b_lim.

    Parameters
    ----------
    name : str
        Parameter name (as :class:`~chatterlab.why.ParameterSensitivity`) or model-data path.
    unit : str
        Unit of the values.
    before : float
        Old value, in ``unit`` (SI, e.g. N/m, kg, s).
    after : float
        New value, in ``unit`` (SI, e.g. N/m, kg, s).
    first_order_m : float
        ``∂b/∂p · (after − before)``, m.
    """

    name: str
    unit: str
    before: float
    after: float
    first_order_m: float

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "unit": self.unit,
            "before": self.before,
            "after": self.after,
            "first_order_m": self.first_order_m,
        }


@dataclass(frozen=True)
class WhatIf:
    """Predicted limit width after the changes: first order and exact, side by side.

    Parameters
    ----------
    changes : tuple of Change
        The changed parameters.
    b_lim_before_m : float
        The limit width before, m.
    b_lim_first_order_m : float
        ``b₀ + Σ ∂b/∂p Δp``, m.
    b_lim_exact_m : float
        The limit width of the changed machine, m.
    chatter_freq_hz_before, chatter_freq_hz_after : float
        Chatter frequency before and after, Hz (a jump: the limiting mode switched).
    speed_rpm : float or None
        Spindle speed of the envelope compared, rpm (None: b_lim,min).
    limit : str
        How the text names the limit: ``"b_lim"``, or ``"a_lim"`` (a milling cut's ZOA axial depth).
    """

    changes: tuple[Change, ...]
    b_lim_before_m: float
    b_lim_first_order_m: float
    b_lim_exact_m: float
    chatter_freq_hz_before: float
    chatter_freq_hz_after: float
    speed_rpm: float | None = None
    limit: str = "b_lim"

    def table(self) -> str:
        """The changes and the two predictions, as text."""
        lines = [f"{'changed':<34s} {'before':>12s} {'after':>12s} {'unit':<10s} {'first order':>12s}"]
        for c in self.changes:
            lines.append(
                f"{c.name:<34.34s} {c.before:12.5g} {c.after:12.5g} {c.unit:<10s} {1e3 * c.first_order_m:+9.4f} mm"
            )
        b0, b1, b2 = (1e3 * b for b in (self.b_lim_before_m, self.b_lim_first_order_m, self.b_lim_exact_m))
        what = f"{self.limit},min" if self.speed_rpm is None else f"{self.limit} at {self.speed_rpm:g} rpm"
        lines.append(
            f"{what}: {b0:.4g} mm -> first order {b1:.4g} mm ({100 * (b1 / b0 - 1):+.2f} %), "
            f"exact {b2:.4g} mm ({100 * (b2 / b0 - 1):+.2f} %)"
        )
        lines.append(f"chatter frequency: {self.chatter_freq_hz_before:.5g} Hz -> {self.chatter_freq_hz_after:.5g} Hz")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {
            "changes": [c.to_dict() for c in self.changes],
            "b_lim_before_m": self.b_lim_before_m,
            "b_lim_first_order_m": self.b_lim_first_order_m,
            "b_lim_exact_m": self.b_lim_exact_m,
            "chatter_freq_hz_before": self.chatter_freq_hz_before,
            "chatter_freq_hz_after": self.chatter_freq_hz_after,
            "speed_rpm": self.speed_rpm,
        }


def _changed_system(context: ModelContext, chosen: list[tuple[Parameter, float]], *, with_drive: bool):
    """The system and cut with every change made (module docstring)."""
    data = [(p, x) for p, x in chosen if p.change[:1] == ("data",)]
    if data:
        machine = context.machine.with_value(data[0][0].name, data[0][1]) if len(data) == 1 else None
        if machine is None:
            builder = context.machine.builder
            assert builder is not None  # ModelContext refused data paths otherwise
            m0 = context.machine
            machine = builder(set_path(m0.data, {p.name: x for p, x in data}), source=m0.source, base_dir=m0.base_dir)
        context = ModelContext(machine, same_cut(context.machine, machine, context.cut), with_drive=with_drive)
    joints = {p.change[1].name: replace(p.change[1], lead=x) for p, x in chosen if p.change[:1] == ("joint",)}
    drives = list(context.drives)
    for p, x in chosen:
        if p.change[:1] == ("drive",):
            _, name, modify = p.change
            drives = [modify(d, x) if d.name == name else d for d in drives]
    if joints or drives != list(context.drives):
        assembly = context.with_joints(joints) if joints else None
        context = ModelContext(
            context.machine, context.cut, with_drive=with_drive, drives=tuple(drives), assembly=assembly
        )
    structure: Structure = context.structure
    by_name = {p.name: p for p in context.element_parameters()} if any(p.term is not None for p, _ in chosen) else {}
    for p, x in chosen:
        if p.term is not None:
            # The same parameter of the (possibly re-linearised) context: its term, at its own value.
            q = by_name[p.name]
            assert q.term is not None
            changed = context.with_linear(q.term, x - q.value)
            structure = Structure(
                structure.M + changed.M - context.structure.M,
                structure.D + changed.D - context.structure.D,
                structure.K + changed.K - context.structure.K,
                structure.dofs,
                dict(structure.points),
            )
    cut = context.cut
    for p, x in chosen:
        if p.is_c0:
            cut = replace(cut, c0=x)
    return context.system(structure), cut, context.point


def what_if(
    machine: Machine | Assembly | Structure,
    changes: Mapping[str, float],
    *,
    cut: OrthogonalCut | MillingCut | None = None,
    speed_rpm: float | None = None,
    with_drive: bool = True,
    sensitivity: Sensitivities | None = None,
) -> WhatIf:
    """b_lim after ``changes``, first order from the sensitivities and exact by re-evaluation.

    Parameters
    ----------
    machine : Machine, Assembly or Structure
        The machine (as :func:`chatterlab.why.sensitivities`).
    changes : mapping of str to float
        New values by parameter name (``"U_support.k"``, ``"drive.U.speed.K"``, ``"cut.c0"``, …)
        or model-data path (``"tool_holder.mass.value"``), in the parameter's unit (SI; a model-data
        value in its file's unit).
    cut : OrthogonalCut or MillingCut, optional
        The cut (default the machine's own); a milling cut compares its ZOA limit a_lim (the element
        and drive parameters and ``cut.kt``, ``cut.kr``, ``cut.radial_depth``; no model-data paths).
    speed_rpm : float, optional
        Compare the envelope at this speed, rpm (default: b_lim,min).
    with_drive : bool
        Couple the machine's feed drives.
    sensitivity : Sensitivities, optional
        Sensitivities computed before for the same machine, cut and speed (saves their cost).
    """
    if not changes:
        raise ModelError("changes: expected at least one NAME = VALUE")
    machine = as_machine(machine, cut)
    given = machine.cut if cut is None else cut
    if isinstance(given, MillingCut):
        return _milling_what_if(
            machine, given, changes, speed_rpm=speed_rpm, with_drive=with_drive, sensitivity=sensitivity
        )
    if not isinstance(given, OrthogonalCut):
        raise ModelError("cut: the machine has no [cut]; give cut=OrthogonalCut(...) or MillingCut(...)")
    cut = given
    context = ModelContext(machine, cut, with_drive=with_drive)
    known = {p.name: p for p in context.parameters()}
    paths = [name for name in changes if name not in known]
    if paths and machine.builder is None:
        raise ModelError(f"changes: unknown parameter {paths[0]!r}; the parameters are the names sensitivities() lists")
    chosen: list[tuple[Parameter, float]] = []
    for name, value in changes.items():
        x = float(value)
        if not np.isfinite(x):
            raise ModelError(f"changes[{name!r}]: expected a finite number, got {value!r}")
        try:
            chosen.append((known[name] if name in known else context.parameters([name])[-1], x))
        except (KeyError, IndexError, TypeError):
            raise ModelError(
                f"changes: {name!r} is neither a parameter of sensitivities() nor a value of the model data"
            ) from None
    listed = set() if sensitivity is None else {p.name for p in sensitivity.parameters}
    if sensitivity is None or not listed.issuperset(changes):
        sensitivity = sensitivities(machine, cut=cut, speed_rpm=speed_rpm, with_drive=with_drive, paths=paths)
    rows = []
    for p, x in chosen:
        d_b = sensitivity.get(p.name).d_b_dp
        rows.append(Change(p.name, p.unit, p.value, x, d_b * (x - p.value)))
    system, new_cut, point = _changed_system(context, chosen, with_drive=with_drive)
    after = chatter_points(system, new_cut, point=point, speed_rpm=speed_rpm)[0]
    b0 = sensitivity.b_lim_m
    return WhatIf(
        tuple(rows),
        b0,
        b0 + sum(r.first_order_m for r in rows),
        after.b_lim(new_cut.c0),
        sensitivity.chatter_freq_hz,
        after.freq_hz,
        speed_rpm,
    )


#: The milling cut's own parameters (:func:`chatterlab.why.milling`) → its fields.
_MILLING_CUT_FIELDS = {"cut.kt": "kt", "cut.kr": "kr", "cut.radial_depth": "radial_depth"}


def _milling_what_if(
    machine: Machine, cut: MillingCut, changes: Mapping[str, float], *, speed_rpm, with_drive, sensitivity
) -> WhatIf:
    """:func:`what_if` of a milling cut's ZOA limit: the element and drive parameters and K_t, K_r, a_e.

    First order from the limiting branch's ∂a_lim/∂p; exact: the changed machine's ZOA limit
    (:func:`chatterlab.why.milling.milling_limit`) — where another branch maximum takes over (a mode
    switch) the two part.
    """
    from chatterlab.why.milling import milling_limit, milling_why

    context = ModelContext(machine, cut, with_drive=with_drive)
    known = {p.name: p for p in context.element_parameters()}
    unknown = [name for name in changes if name not in known and name not in _MILLING_CUT_FIELDS]
    if unknown:
        raise ModelError(
            f"changes: {unknown[0]!r} is not a parameter of the milling cut's sensitivities (model-data paths are "
            "not either); name one of the table's"
        )
    if sensitivity is None or not {p.name for p in sensitivity.parameters}.issuperset(changes):
        sensitivity = milling_why(machine, cut, speed_rpm=speed_rpm, with_drive=with_drive).sensitivity
    assert sensitivity is not None
    chosen: list[tuple[Parameter, float]] = []
    new_cut, rows = cut, []
    for name, value in changes.items():
        x = float(value)
        if not np.isfinite(x):
            raise ModelError(f"changes[{name!r}]: expected a finite number, got {value!r}")
        if name in _MILLING_CUT_FIELDS:
            before = float(getattr(cut, _MILLING_CUT_FIELDS[name]))
            field: dict[str, Any] = {_MILLING_CUT_FIELDS[name]: x}
            new_cut = replace(new_cut, **field)
        else:
            before = known[name].value
            chosen.append((known[name], x))
        s = sensitivity.get(name)
        rows.append(Change(name, s.unit, before, x, s.d_b_dp * (x - before)))
    system, _, point = _changed_system(context, chosen, with_drive=with_drive)
    structure = system if isinstance(system, Structure) else context.structure
    a_after, f_after = milling_limit(structure, system, new_cut, point or "tool", speed_rpm)
    a0 = sensitivity.b_lim_m
    return WhatIf(
        tuple(rows),
        a0,
        a0 + sum(r.first_order_m for r in rows),
        a_after,
        sensitivity.chatter_freq_hz,
        f_after,
        speed_rpm,
        limit="a_lim",
    )
