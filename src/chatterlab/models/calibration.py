"""Calibration of the built-in cross slide to the paper's calculated Table V and b_lim,min.

The paper gives no masses, geometry, screw lead or joint stiffness of the tool block; those are
*assumed* in ``data/cross_slide.toml``.  A subset of them (:data:`FITTED`) is fitted with
:func:`chatterlab.identification.update_model` so that the model with its feed drives coupled has

* the three natural frequencies and damping ratios of Table V (118.6, 160.0, 252.0 Hz;
  1.4, 2.6, 2.6 %), modes paired by their dominant direction at the tool (w, u, v), and
* the grooving b_lim,min of Ch. VI, 18.9 mm (eq. 7).

The fit runs offline once (:func:`calibrate`, about a minute); its result is stored in the model
file under ``[calibration]`` and in the fitted entries (``source = "calibrated"``).  The tests
re-check that the stored model meets the targets.
"""

from __future__ import annotations

from collections.abc import Mapping

from chatterlab.identification import BLimTarget, ModeTarget, Parameter, UpdateResult, update_model
from chatterlab.identification.updating import builder_from_data
from chatterlab.paths import get_path, set_path
from chatterlab.models.cross_slide import cross_slide, value

__all__ = ["FITTED", "FREQ_WEIGHT", "TARGET_DIRECTIONS", "targets", "b_lim_target", "calibrate", "apply"]

#: Fitted assumed parameters: (path of the value in the model data, lower, upper bound, log scaling).
FITTED: tuple[tuple[str, float, float, bool], ...] = (
    ("fe_bodies.1.mass_scale.value", 0.3, 4.0, True),
    ("fe_bodies.2.mass_scale.value", 0.3, 4.0, True),
    ("tool_holder.bolt_stiffness.value", 3e7, 5e9, True),
    ("tool_holder.bolt_d_per_k.value", 1e-7, 1e-3, True),
    ("ball_screw.U.lead.value", 2.0, 20.0, True),
    ("ball_screw.W.lead.value", 2.0, 20.0, True),
    ("tool_holder.tool.value.0", 0.21, 0.34, False),
    ("tool_holder.tool.value.1", 0.36, 0.48, False),
    ("dovetail.U.contact_stiffness.value", 1e6, 1e9, True),
    ("dovetail.W.contact_stiffness.value", 1e6, 1e9, True),
    ("seating.stiffness.value", 5e7, 1e10, True),
    ("drive.rotor_inertia.value", 3e-4, 3e-3, True),
)

#: Weight of the relative frequency residuals: the tolerances are 2 % on frequency but about 10 %
#: (relative) on damping ratios and b_lim,min, so a frequency error counts five times as much.
FREQ_WEIGHT = 5.0

#: Direction at the tool in which each Table V mode dominates (assumed: the paper does not say).
TARGET_DIRECTIONS = ("w", "u", "v")


def _paper(data: Mapping, key: str):
    return value(data["paper_results"][key], f"paper_results.{key}")


def targets(data: Mapping) -> list[ModeTarget]:
    """The three calculated modes of Table V, as targets paired by direction."""
    f = _paper(data, "calculated_freq_hz")
    zeta = _paper(data, "calculated_damping")
    return [
        ModeTarget(float(fi), float(zi), freq_weight=FREQ_WEIGHT, direction=d, label=f"mode {i + 1}")
        for i, (fi, zi, d) in enumerate(zip(f, zeta, TARGET_DIRECTIONS))
    ]


def b_lim_target(data: Mapping) -> BLimTarget:
    """The grooving b_lim,min of Ch. VI (18.9 mm), over every mode (the feed-drive modes included)."""
    model = cross_slide(data=data)
    return BLimTarget(_paper(data, "b_lim_min_grooving"), model.cuts["grooving"], point=model.point)


def calibrate(data: Mapping, *, with_b_lim: bool = True, max_evaluations: int = 300) -> UpdateResult:
    """Fit :data:`FITTED` (starting from the values in ``data``) to Table V and b_lim,min."""
    params = []
    for path, lo, hi, log in FITTED:
        start = min(max(get_path(data, path), lo), hi)
        params.append(Parameter(path, start, lo, hi, log=log))
    build = builder_from_data(data, lambda d: cross_slide(data=d).system(with_drive=True))
    return update_model(
        build,
        params,
        targets(data),
        b_lim=b_lim_target(data) if with_b_lim else None,
        max_evaluations=max_evaluations,
    )


def apply(data: Mapping, result: UpdateResult) -> dict:
    """``data`` with the fitted values of ``result`` set."""
    return set_path(data, result.values)
