"""``why(model)``: which mode and which elements limit the cut, for every kind of model.

A model is a :class:`~chatterlab.machine.Machine` (every model file and built-in model; its cut,
tool point, drives and assembly are used), a :class:`~chatterlab.mechanics.Assembly`, a
:class:`~chatterlab.dynamics.Structure` (modal or matrices) or a :class:`~chatterlab.dynamics.StateSpace`
(the last three with ``cut=``).  The limiting mode comes from :mod:`.limiting_mode`, the energy
split of the chatter vibration from :mod:`.energy`: per element for an assembly, per DOF for a
structure without elements, absent for a bare state space (it has no mass or stiffness matrices).

A Structure of more than ``BAND_LIMITED_MIN_DOF`` DOFs (a sparse FE model) is analysed through its
band-limited model (:mod:`chatterlab.dynamics.band_limited`, the band of its 20 lowest modes, as
``lobes()`` takes it): the limiting mode and its shapes are those of the reduced structure (shape
rows ``ritz1 …``; the point shapes are physical), and the energy split is per DOF of the FE model,
the vibration mapped back by the basis, ``q = Q q_r``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from chatterlab.dynamics import StateSpace, Structure
from chatterlab.dynamics.band_limited import BandLimitedModel, band_limited_model, prefers_band
from chatterlab.errors import ModelError
from chatterlab.machine import Machine
from chatterlab.mechanics import Assembly
from chatterlab.mechanics import assembly as assembly_module
from chatterlab.process import MillingCut, OrthogonalCut, require_held_along_the_cut
from chatterlab.why.energy import TOOL_AMPLITUDE_M, EnergySplit, Vibration, drive_forces, energy_split, velocity_rows
from chatterlab.why.limiting_mode import _Decomposition, analyse
from chatterlab.why.milling import milling_why
from chatterlab.why.result import WhyResult
from chatterlab.why.sensitivity import sensitivities

__all__ = ["why"]


def _energy(
    system,
    structure: Structure | None,
    dec: _Decomposition,
    rows,
    k: int,
    omega: float,
    vibration: Vibration,
    assembly,
    band: BandLimitedModel | None = None,
    full: Structure | None = None,
) -> tuple[EnergySplit | None, str]:
    if structure is None or rows is None:
        return None, "a state space without its structure has no mass or stiffness matrices: no energy split"
    if vibration == "mode":
        x_hat: np.ndarray = TOOL_AMPLITUDE_M * dec.vectors[:, k]
        force = None
    else:
        response = dec.state_response(omega)
        force = TOOL_AMPLITUDE_M * dec.factor / complex(dec.c @ response)  # N: the cutting force amplitude
        x_hat = force * response
    q_hat = x_hat[rows]
    input_j = None
    v_rows = velocity_rows(system, structure)
    if force is not None and v_rows is not None:
        # The cut's generalised force on the DOFs is Pᵀ f F̂: b holds M⁻¹ Pᵀ f in its q'' rows.
        cut_force = structure.M @ (force * dec.b[v_rows])
        input_j = float(np.pi * np.imag(np.conj(q_hat) @ cut_force))
    # A large assembly's per-element matrices would be dense r × r each: split it per DOF instead.
    large = isinstance(assembly, Assembly) and len(assembly.coordinates) > assembly_module.SPARSE_MIN_COORDINATES
    elements = assembly.element_matrices() if isinstance(assembly, Assembly) and not large else ()
    element_kinds = {e.name: type(e).__name__ for e in assembly.elements} if isinstance(assembly, Assembly) else {}
    drives = drive_forces(system, structure, x_hat) if isinstance(system, StateSpace) else []
    if band is not None and full is not None:  # back from the Ritz coordinates to the FE model's DOFs
        structure, q_hat = full, band.basis @ q_hat
    split = energy_split(
        structure,
        q_hat,
        omega,
        elements=elements,
        drive_forces=drives,
        vibration=vibration,
        input_j=input_j,
        group_kinds=element_kinds,
    )
    if large:
        split = replace(
            split,
            note=f"{split.note}; not per element: the assembly has {len(assembly.coordinates)} coordinates, more "
            f"than the {assembly_module.SPARSE_MIN_COORDINATES} up to which its element matrices are formed",
        )
    return split, split.note


def _milling(model, system, structure, assembly, source, cut: MillingCut, point, speed_rpm, with_drive, sensitivity):
    """:func:`why` of a milling cut: its ZOA limit (:func:`chatterlab.why.milling.milling_why`), drives coupled."""
    if structure is None:
        raise ModelError(f"model: why of a milling cut needs a structure or assembly, got {type(model).__name__}")
    if isinstance(model, Machine):
        machine = model if model.point == point else replace(model, point=point)
    else:
        machine = Machine(structure, cut, point, assembly=assembly)
    drives = [d.name for d in machine.drives] if with_drive else []
    result = milling_why(machine, cut, speed_rpm=speed_rpm, sensitivity=sensitivity, with_drive=with_drive)
    teeth, mode = cut.tool.teeth, cut.mode
    cut_text = (
        f"milling {teeth} teeth, {mode}, a_e/D {cut.immersion:.3g}, K_t = {cut.kt:.4g} N/m², K_r = {cut.kr:.4g} N/m²"
    )
    return WhyResult(
        source,
        point,
        cut.kt,
        "structure" + (f" + drives {', '.join(drives)}" if drives else ""),
        result.limiting,
        result.energy,
        result.energy.note,
        result.sensitivity,
        method="zoa",
        cut_text=cut_text,
    )


def why(
    model,
    *,
    speed_rpm: float | None = None,
    cut: OrthogonalCut | MillingCut | None = None,
    point: str | None = None,
    with_drive: bool = True,
    vibration: Vibration = "mode",
    sensitivity: bool = True,
) -> WhyResult:
    """Which mode and which elements limit the cut: at b_lim,min, or on the envelope at ``speed_rpm``.

    Parameters
    ----------
    model : Machine, Assembly, Structure or StateSpace
        The machine; a Machine (any model file, the built-in cross slide) brings its cut, tool point,
        drives and assembly.
    speed_rpm : float, optional
        Spindle speed, rpm (> 0): the limit on the lobe envelope there; default: b_lim,min.
    cut : OrthogonalCut or MillingCut, optional
        The cut (C0 in N/m², directions; or a milling cut, whose ZOA limit is explained:
        :mod:`chatterlab.why.milling`); default: the Machine's.  Required for the other models.
    point : str, optional
        Tool point of the cut's channels; default: the Machine's, else ``"tool"``.
    with_drive : bool
        For a Machine with feed drives: couple them (True) or analyse the structure alone.
    vibration : {"mode", "forced"}
        The vibration whose energies are split: the limiting mode's shape, or the forced response
        to the cut at the chatter frequency (:mod:`chatterlab.why.energy`).
    sensitivity : bool
        Add the exact sensitivities of the limit to every element parameter
        (:func:`chatterlab.why.sensitivities`; not for a bare state space).

    Returns
    -------
    WhyResult
        The limiting mode and its energy split; ``to_dict()``, ``format()``, ``plot(folder)``.

    Examples
    --------
    Two modes at the tool, the softer one (800 Hz, 10⁷ N/m) limits:

    >>> from chatterlab.dynamics import Structure
    >>> from chatterlab.process import OrthogonalCut
    >>> two = Structure.from_modal([500.0, 800.0], [0.03, 0.03], k=[2e7, 1e7])
    >>> r = why(two, cut=OrthogonalCut.single(2e9))
    >>> print(f"{r.limiting.freq_hz[r.limiting.index]:.0f} Hz mode, {r.limiting.shares[r.limiting.index]:.1%} of Re G_y")
    800 Hz mode, 96.5% of Re G_y
    """
    if vibration not in ("mode", "forced"):
        raise ModelError(f"vibration: expected 'mode' or 'forced', got {vibration!r}")
    assembly = None
    if isinstance(model, Machine):
        coupled = model.system(with_drive=with_drive)
        if not isinstance(coupled, (Structure, StateSpace)):
            raise ModelError(
                f"why: {model.source}: a sparse FE structure of {model.structure.n_dof} DOFs with feed drives is not "
                "analysed yet; reduce it first (fe.craig_bampton, an assembly)"
            )
        system = coupled
        structure = system if isinstance(system, Structure) else model.structure
        cut = cut if cut is not None else model.cut
        point = point if point is not None else model.point
        assembly, source = model.assembly, model.source
        drives = [d.name for d in model.drives] if isinstance(system, StateSpace) else []
        described = "structure" + (f" + drives {', '.join(drives)}" if drives else "")
    elif isinstance(model, Assembly):
        system = structure = model.linearize()
        assembly, source, described = model, "<Assembly>", "assembly"
    elif isinstance(model, Structure):
        system = structure = model
        source, described = "<Structure>", "structure"
    elif isinstance(model, StateSpace):
        system, structure, source, described = model, None, "<StateSpace>", "state space"
    else:
        raise ModelError(f"model: expected a Machine, Assembly, Structure or StateSpace, got {type(model).__name__}")
    if cut is None:
        raise ModelError("cut: the model has no cut; give cut=OrthogonalCut(...)")
    point = "tool" if point is None else point
    if isinstance(cut, MillingCut):
        return _milling(model, system, structure, assembly, source, cut, point, speed_rpm, with_drive, sensitivity)
    band = full = None
    if prefers_band(system):  # a large FE model: its band-limited model, the same as lobes() takes
        full = system
        band = band_limited_model(full, channels=cut.channels(point))
        require_held_along_the_cut(band.reduced, cut, point, named_in=(full, band.basis))  # named in the full DOFs
        system = structure = band.reduced
        described += (
            f" (band-limited: {band.eigenvalues.size} roots up to {band.cutoff_hz:.4g} Hz of {full.n_dof} DOFs)"
        )
    limiting, dec, rows = analyse(system, cut, point=point, speed_rpm=speed_rpm, structure=structure)
    energy, note = _energy(
        system,
        structure,
        dec,
        rows,
        limiting.index,
        2 * np.pi * limiting.chatter_freq_hz,
        vibration,
        assembly,
        band,
        full,
    )
    sens = None
    # The sensitivities work on the element matrices at the tool's dense solve; a large (band-limited
    # or sparse) model has neither: the energy note says so, and the sensitivities are left out.
    large = band is not None or (
        isinstance(assembly, Assembly) and len(assembly.coordinates) > assembly_module.SPARSE_MIN_COORDINATES
    )
    if large and sensitivity and energy is not None:
        energy = replace(energy, note=f"{energy.note}; no sensitivities for a model of this size (not supported yet)")
    if sensitivity and structure is not None and not large:
        if isinstance(model, Machine):
            machine = model if model.point == point else replace(model, point=point)
        else:
            machine = Machine(structure, cut, point, assembly=assembly)
        sens = sensitivities(machine, cut=cut, speed_rpm=speed_rpm, with_drive=with_drive)
    return WhyResult(source, point, cut.c0, described, limiting, energy, note, sens)
