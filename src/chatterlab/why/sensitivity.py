"""Exact sensitivities of the limit width to every element parameter (issue 14, item 2).

At a chatter point ω (:mod:`chatterlab.why._point`) the limit width is
``b = −1/(2·C0·Re G_y(jω))`` (eq. 7).  A parameter p changes G_y at fixed ω by

    ∂G_y/∂p = −q_lᵀ (∂Z/∂p) q       (structure: Z = K + jωD − ω²M, q = G f, q_l = Gᵀ n)
    ∂G_y/∂p = u (∂A/∂p) x + …        (state space with drives: the resolvent vectors),

i.e. ``dG = −G dZ G`` projected on the cut, from one solve per point — no lobes are re-run
(:mod:`chatterlab.why._parameters` says which parameters are analytic and which take a central
difference of the matrices).  The frequency moves too, ``dRe G_y = Re ∂G_y/∂p + Re G_y'·dω``:

* **at a lobe minimum** ``∂ Re G_y/∂ω = 0``, so the shift drops out to first order (the minimum
  of a smooth function moves, its value changes only through ∂/∂p);
* **on the envelope at a fixed speed** ω is tied to the speed by the phase condition of eq. 8,
  ``Φ = ω/(2πn) − N − ε/2π = 0`` with ``dε = 2 Im(dG_y/G_y)``, so
  ``dω = (Im(∂G_y/∂p / G_y)/π) / (1/(2πn) − Im(G_y'/G_y)/π)``, and ``G_y' = dG_y/dω = −j u x``.

Then ``∂b/∂p = −b · (dRe G_y/dp)/Re G_y`` and ``∂ln b/∂ln p = p/b · ∂b/∂p``; for C0, −1 exactly.

b_lim,min is a minimum over the modes' lobes: where two lobe minima lie within ``switch_tolerance``
of each other, a change of a parameter can hand the limit to the other mode, where b_lim,min is not
differentiable.  The result then says so (:attr:`Sensitivities.switching`) and gives each competing
mode's own limit and sensitivities (:attr:`Sensitivities.competing`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chatterlab.dynamics import Structure
from chatterlab.errors import ModelError
from chatterlab.machine import Machine
from chatterlab.mechanics import Assembly
from chatterlab.process import MillingCut, OrthogonalCut
from chatterlab.why._parameters import ModelContext, Parameter
from chatterlab.why._point import ChatterPoint, chatter_points

__all__ = ["ElementSensitivity", "ParameterSensitivity", "Sensitivities", "sensitivities"]


@dataclass(frozen=True)
class ParameterSensitivity:
    """How the limit width moves with one element parameter.

    Parameters
    ----------
    name : str
        Parameter name, e.g. ``"U_support.k"``, ``"tool_holder.mass"``, ``"drive.U.speed.K"``, ``"cut.c0"``.
    element : str
        The element it belongs to (the name's first part; ``"drive.U"``, ``"cut"``).
    kind : str
        ``"mass"``, ``"inertia"``, ``"stiffness"``, ``"damping"``, ``"screw lead"``, ``"motor"``,
        ``"drive gain"``, ``"cutting coefficient"`` or ``"model value"``.
    unit : str
        Unit of the value (``"-"`` for a scale factor of a matrix, 1 as built).
    value : float
        The parameter's value, in ``unit`` (SI, e.g. N/m, kg, s; dimensionless for a scale factor).
    d_b_dp : float
        ∂b_lim/∂p, m per unit of the parameter.
    d_ln_b_d_ln_p : float
        ∂ln b_lim/∂ln p, dimensionless (+1: 1 % more p gives 1 % more b_lim).
    method : str
        ``"analytic"``, ``"matrix difference"`` or ``"exact (C0)"`` (:mod:`chatterlab.why._parameters`).
    """

    name: str
    element: str
    kind: str
    unit: str
    value: float
    d_b_dp: float
    d_ln_b_d_ln_p: float
    method: str

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "element": self.element,
            "kind": self.kind,
            "unit": self.unit,
            "value": self.value,
            "d_b_dp_m_per_unit": self.d_b_dp,
            "d_ln_b_d_ln_p": self.d_ln_b_d_ln_p,
            "method": self.method,
        }


@dataclass(frozen=True)
class ElementSensitivity:
    """The parameters of one kind of one element together, e.g. the 48 oil-film dampers of a dovetail.

    Parameters
    ----------
    element : str
        Element name.
    kind : str
        Parameter kind (as :class:`ParameterSensitivity`).
    n_parameters : int
        How many parameters it sums.
    d_ln_b_d_ln_p : float
        Their sum of ∂ln b/∂ln p: the sensitivity to scaling them all by one factor, dimensionless
        (for the dampers of a dovetail: to δ, since ``b_v = δ l_v d_v/12``).
    """

    element: str
    kind: str
    n_parameters: int
    d_ln_b_d_ln_p: float

    def to_dict(self) -> dict:
        return {
            "element": self.element,
            "kind": self.kind,
            "parameters": self.n_parameters,
            "d_ln_b_d_ln_p": self.d_ln_b_d_ln_p,
        }


@dataclass(frozen=True)
class Sensitivities:
    """Sensitivities of the limit width at one chatter point, ranked by |∂ln b/∂ln p|.

    Parameters
    ----------
    b_lim_m : float
        The limit width there, m: b_lim,min, or the envelope at ``speed_rpm``.
    chatter_freq_hz : float
        Chatter frequency, Hz.
    speed_rpm : float or None
        Spindle speed of an envelope point, rpm (None: the lobe minimum).
    lobe : int or None
        Lobe number N of an envelope point (None: the lobe minimum).
    parameters : tuple of ParameterSensitivity
        Every element parameter, largest |∂ln b/∂ln p| first.
    competing : tuple of Sensitivities
        The other lobe minima (or lobes at the speed) within ``switch_tolerance`` of this limit, each
        with its own limit and sensitivities; empty where the limiting mode is clear.
    switch_tolerance : float
        Relative gap in b_lim below which another point competes, dimensionless.
    limit : str
        How the text names the limit: ``"b_lim"`` (a width of cut), or ``"a_lim"`` (a milling cut's
        ZOA axial depth, :mod:`chatterlab.why.milling`).
    """

    b_lim_m: float
    chatter_freq_hz: float
    speed_rpm: float | None
    lobe: int | None
    parameters: tuple[ParameterSensitivity, ...]
    competing: tuple[Sensitivities, ...] = ()
    switch_tolerance: float = 0.02
    limit: str = "b_lim"

    @property
    def switching(self) -> bool:
        """Whether the limiting mode may switch (another point within ``switch_tolerance``)."""
        return bool(self.competing)

    def get(self, name: str) -> ParameterSensitivity:
        """The sensitivity to the parameter ``name``.

        Parameters
        ----------
        name : str
            A parameter name of :attr:`parameters`.
        """
        for p in self.parameters:
            if p.name == name:
                return p
        close = [p.name for p in self.parameters if name.split(".")[0] in p.name][:5]
        raise ModelError(f"unknown parameter {name!r}" + (f"; similar: {close}" if close else ""))

    def by_element(self) -> tuple[ElementSensitivity, ...]:
        """The parameters summed per element and kind, largest |sum| first."""
        sums: dict[tuple[str, str], list[float]] = {}
        for p in self.parameters:
            sums.setdefault((p.element, p.kind), []).append(p.d_ln_b_d_ln_p)
        rows = [ElementSensitivity(e, k, len(v), float(np.sum(v))) for (e, k), v in sums.items()]
        return tuple(sorted(rows, key=lambda r: -abs(r.d_ln_b_d_ln_p)))

    def format(self, top: int = 10) -> str:
        """The limit, a mode-switch warning, the top ``top`` parameters and elements, as text.

        Parameters
        ----------
        top : int
            Rows of each ranking.
        """
        n = top
        limit = self.limit
        where = f"{limit},min" if self.speed_rpm is None else f"{limit} at {self.speed_rpm:g} rpm (lobe {self.lobe})"
        lines = [f"sensitivities of {where} = {1e3 * self.b_lim_m:.4g} mm at {self.chatter_freq_hz:.5g} Hz:"]
        for c in self.competing:
            top3 = ", ".join(f"{p.name} {p.d_ln_b_d_ln_p:+.3f}" for p in c.parameters[:3])
            lines.append(
                f"  limiting mode may switch: {c.chatter_freq_hz:.5g} Hz has {limit} {1e3 * c.b_lim_m:.4g} mm "
                f"({100 * (c.b_lim_m / self.b_lim_m - 1):+.2g} %, within {100 * self.switch_tolerance:g} %); "
                f"its own dln b/dln p: {top3}"
            )
        lines.append(f"{'parameter':<34s} {'value':>12s} {'unit':<10s} {'dln b/dln p':>12s}  {'db/dp':>11s}")
        for p in self.parameters[:n]:
            lines.append(f"{p.name:<34.34s} {p.value:12.5g} {p.unit:<10s} {p.d_ln_b_d_ln_p:+12.4f}  {p.d_b_dp:+11.4g}")
        lines.append(f"{'element':<24s} {'kind':<20s} {'n':>4s} {'sum dln b/dln p':>16s}")
        for e in self.by_element()[:n]:
            lines.append(f"{e.element:<24.24s} {e.kind:<20s} {e.n_parameters:4d} {e.d_ln_b_d_ln_p:+16.4f}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {
            "b_lim_m": self.b_lim_m,
            "chatter_freq_hz": self.chatter_freq_hz,
            "speed_rpm": self.speed_rpm,
            "lobe": self.lobe,
            "switching": self.switching,
            "switch_tolerance": self.switch_tolerance,
            "parameters": [p.to_dict() for p in self.parameters],
            "elements": [e.to_dict() for e in self.by_element()],
            "competing": [c.to_dict() for c in self.competing],
        }

    def plot(self, ax=None, *, n: int = 15):
        """Tornado of the top ``n`` ∂ln b/∂ln p (horizontal bars, largest on top); returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on (default: a new figure).
        n : int
            Number of parameters shown.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(7.0, 0.3 * min(n, len(self.parameters)) + 1.2))
        top = self.parameters[:n][::-1]
        values = [p.d_ln_b_d_ln_p for p in top]
        ax.barh(range(len(top)), values, color=["tab:green" if v > 0 else "tab:red" for v in values])
        ax.set_yticks(range(len(top)), [p.name for p in top], fontsize=8)
        ax.axvline(0.0, color="black", linewidth=0.8)
        ax.set_xlabel("∂ln b_lim / ∂ln p (+: more p, wider stable cut)")
        where = f"{self.limit},min" if self.speed_rpm is None else f"{self.limit} at {self.speed_rpm:g} rpm"
        ax.set_title(f"{where} = {1e3 * self.b_lim_m:.3g} mm at {self.chatter_freq_hz:.4g} Hz", fontsize=9)
        return ax


def _at_point(
    context: ModelContext,
    parameters: Sequence[Parameter],
    differences: dict,
    point: ChatterPoint,
    speed_rpm: float | None,
    tolerance: float,
) -> Sensitivities:
    c0 = context.cut.c0
    b = point.b_lim(c0)
    re = point.gy.real
    q_r, ql_r = context.displacements(point)
    q, ql = context.N @ q_r, context.N @ ql_r
    shift = point.shift_weight()
    slope = point.dgy_domega().real
    rows = []
    for p in parameters:
        if p.is_c0:
            d_b = -b / c0
        else:
            if p.term is not None:
                dg = context.dgy_linear(p.term, point.omega, q, ql)
            elif p.constraint is not None:
                dg = context.dgy_constraint(p.constraint, point.omega, q_r, ql_r)
            else:
                dg = context.dgy_rebuilt(differences[p.name], point)
            d_re = dg.real if shift is None else dg.real + slope * (shift * dg).imag
            d_b = -b * d_re / re
        rows.append(
            ParameterSensitivity(
                p.name, p.element, p.kind, p.unit, p.value, float(d_b), float(p.value * d_b / b), p.method
            )
        )
    rows.sort(key=lambda r: -abs(r.d_ln_b_d_ln_p))
    return Sensitivities(b, point.freq_hz, speed_rpm, point.lobe, tuple(rows), switch_tolerance=tolerance)


def as_machine(model, cut: OrthogonalCut | MillingCut | None) -> Machine:
    """``model`` as a :class:`~chatterlab.machine.Machine`: itself, or an Assembly / Structure with ``cut``."""
    if isinstance(model, Machine):
        return model
    if isinstance(model, Assembly):
        return Machine(model.linearize(), cut, assembly=model)
    if isinstance(model, Structure):
        return Machine(model, cut)
    raise ModelError(f"machine: expected a Machine, Assembly or Structure, got {type(model).__name__}")


def sensitivities(
    machine: Machine | Assembly | Structure,
    *,
    cut: OrthogonalCut | None = None,
    speed_rpm: float | None = None,
    with_drive: bool = True,
    paths: Sequence[str] = (),
    only_paths: bool = False,
    switch_tolerance: float = 0.02,
) -> Sensitivities:
    """∂b_lim/∂p and ∂ln b_lim/∂ln p for every element parameter of ``machine`` (module docstring).

    Parameters
    ----------
    machine : Machine, Assembly or Structure
        A model file's machine (:func:`chatterlab.io.load_model`), the built-in cross slide, or an
        assembly or structure with ``cut=`` (tool point ``"tool"``).
    cut : OrthogonalCut or MillingCut, optional
        The cut (default the machine's own), C0 in N/m²; a milling cut gives ∂a_lim/∂p of its ZOA
        limit (:mod:`chatterlab.why.milling`).
    speed_rpm : float, optional
        Sensitivities of the envelope at this spindle speed, rpm (default: of b_lim,min).
    with_drive : bool
        Couple the machine's feed drives (their constants become parameters).
    paths : sequence of str
        Values of the machine's model data to add as parameters (``Machine.with_value`` paths, e.g.
        ``"tool_holder.bolt_stiffness.value"``), by central differences of the rebuilt matrices.
    only_paths : bool
        With an orthogonal cut, the values at ``paths`` only, not the element parameters and C0 (for
        a caller that asks for a few values: the paper report); each value's numbers are the same.
    switch_tolerance : float
        Relative gap of b_lim below which another lobe minimum (or lobe) competes, dimensionless.

    Examples
    --------
    An SDOF tool of 500 Hz, ζ = 3 %, k = 2·10⁷ N/m: b_lim,min = 2kζ(1 + ζ)/C0 with ζ = c/(2√(km)), so at
    fixed m and k the damper c has ∂ln b/∂ln c = 1 + ζ/(1 + ζ) = 1.0291.

    >>> from chatterlab.dynamics import Structure
    >>> from chatterlab.machine import Machine
    >>> from chatterlab.process import OrthogonalCut
    >>> s = Structure.from_modal([500.0], [0.03], k=[2e7])
    >>> result = sensitivities(Machine(s, OrthogonalCut.single(2e9)))
    >>> print(f"{result.get('mode1.c').d_ln_b_d_ln_p:.4f}")
    1.0291
    """
    machine = as_machine(machine, cut)
    chosen = machine.cut if cut is None else cut
    if isinstance(chosen, MillingCut):  # its ZOA limit's (no drives, no model-data paths)
        from chatterlab.why.milling import milling_sensitivities

        return milling_sensitivities(machine, chosen, speed_rpm=speed_rpm, with_drive=with_drive, paths=paths)
    if not isinstance(chosen, OrthogonalCut):
        raise ModelError("cut: the machine has no [cut]; give cut=OrthogonalCut(...) or MillingCut(...)")
    cut = chosen
    if not 0.0 <= float(switch_tolerance) < 1.0:
        raise ModelError(f"switch_tolerance: expected a relative gap in [0, 1), got {switch_tolerance!r}")
    context = ModelContext(machine, cut, with_drive=with_drive)
    system = context.system()
    points = chatter_points(system, cut, point=context.point, speed_rpm=speed_rpm)
    parameters = context.data_parameters(paths) if only_paths else context.parameters(paths)
    base = context.oriented(system)
    differences = {
        p.name: context.matrix_difference(p, base)
        for p in parameters
        if p.rebuild is not None and p.term is None and p.constraint is None
    }
    results = [_at_point(context, parameters, differences, points[0], speed_rpm, switch_tolerance)]
    b0 = results[0].b_lim_m
    for point in points[1:]:
        if point.b_lim(cut.c0) <= b0 * (1.0 + switch_tolerance):
            results.append(_at_point(context, parameters, differences, point, speed_rpm, switch_tolerance))
    first = results[0]
    return Sensitivities(
        first.b_lim_m,
        first.chatter_freq_hz,
        first.speed_rpm,
        first.lobe,
        first.parameters,
        tuple(results[1:]),
        switch_tolerance,
    )
