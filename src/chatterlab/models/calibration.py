"""Calibration of the built-in cross slide to the paper's calculated Table V and b_lim,min.

The paper gives no masses, geometry, screw lead or joint stiffness of the tool block; those are
*assumed* in ``data/cross_slide.toml``.  A subset of them (:data:`FITTED`) is fitted with
:func:`chatterlab.identification.update_model` so that the model with its feed drives coupled has

* the three natural frequencies and damping ratios of Table V (118.6, 160.0, 252.0 Hz;
  1.4, 2.6, 2.6 %), modes paired by their dominant direction at the tool (w, u, v), and
* the grooving b_lim,min of Ch. VI, 18.9 mm (eq. 7).

The fit runs offline (:func:`calibrate` from a start found by :func:`global_start`, a differential
evolution over the bounds; ``python -m chatterlab.models.calibration`` redoes the local stage);
its result, residuals, Jacobian and the b_lim,min sensitivities of every assumed value
(:func:`b_lim_sensitivities`) are stored in the model file under ``[calibration]`` (:func:`record`)
and the fitted entries say ``source = "calibrated"``.  The tests re-check the stored record.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from chatterlab.dynamics import modes
from chatterlab.errors import ConfigError, ModelError
from chatterlab.identification import BLimTarget, ModeTarget, UpdateParameter, UpdateResult, update_model
from chatterlab.identification.updating import builder_from_data, pair_modes
from chatterlab.models.cross_slide import OPERATIONS, cross_slide, entries, value
from chatterlab.paths import get_path, set_path
from chatterlab.process import b_lim_min

__all__ = [
    "FITTED",
    "FREQ_WEIGHT",
    "TARGET_DIRECTIONS",
    "targets",
    "b_lim_target",
    "calibrate",
    "apply",
    "Sensitivity",
    "b_lim_sensitivities",
    "global_start",
    "record",
]

#: Fitted assumed parameters: (path of the value in the model data, lower, upper bound, log scaling).
FITTED: tuple[tuple[str, float, float, bool], ...] = (
    ("fe_bodies.1.mass_scale.value", 0.5, 3.0, True),  # W slide
    ("fe_bodies.2.mass_scale.value", 0.5, 3.0, True),  # U console
    ("fe_bodies.3.mass_scale.value", 0.5, 3.0, True),  # U slide
    ("tool_holder.mass.value", 8.0, 30.0, True),  # tool block … small turret with its tools, kg
    ("tool_holder.bolt_stiffness.value", 1e8, 3e9, True),  # bolted tool-block joint, N/m
    ("tool_holder.bolt_d_per_k.value", 1e-6, 1e-4, True),  # its damping: ζ = π f d/k ≤ 13 % at 400 Hz
    ("ball_screw.U.lead.value", 4.0, 10.0, True),  # mm
    ("ball_screw.W.lead.value", 4.0, 10.0, True),
    ("tool_holder.com.value.0", 0.14, 0.205, False),  # block centre on the slide's front half: front face ≤ 0.28 m
    ("tool_holder.tool.value.0", 0.28, 0.34, False),  # cutting edge ahead of the block's front face, m
    ("tool_holder.tool.value.1", 0.40, 0.49, False),  # … within the block's height, m
    ("tool_holder.bolt_torsion.value", 2e5, 5e6, True),  # N·m/rad: k·a²/12 … stiffer, for a 0.15 m footprint
    ("tool_holder.com.value.1", 0.40, 0.445, False),  # block 0.06–0.15 m tall on the slide's top (0.37 m)
    ("tool_holder.bolt_position.value.0", 0.10, 0.20, False),  # centre of the clamping face along u, m
    ("tool_holder.radius_of_gyration.value", 0.04, 0.07, True),  # m
    ("seating.stiffness.value", 1e8, 1e10, True),  # per foot and direction, N/m
    ("drive.rotor_inertia.value", 5e-4, 3e-3, True),  # kg·m²: servo motors of this K_T class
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
        params.append(UpdateParameter(path, start, lo, hi, log=log))
    build = builder_from_data(data, lambda d: cross_slide(data=d).system(with_drive=True))
    return update_model(
        build,
        params,
        targets(data),
        b_lim=b_lim_target(data) if with_b_lim else None,
        max_evaluations=max_evaluations,
    )


def _global_objective(x: np.ndarray, data: Mapping) -> float:
    """Sum of squared residuals of :func:`global_start` at internal coordinates ``x``."""
    values = {path: float(np.exp(xi) if log else xi) for (path, _, _, log), xi in zip(FITTED, x)}
    try:
        model = cross_slide(data=set_path(data, values))
        system = model.system(with_drive=True)
        mds = modes(system)
        if not mds.stable:
            return 1e3
        tgts = targets(data)
        index = pair_modes(system, tgts, point=model.point, mds=mds)
        res = []
        for t, i in zip(tgts, index):
            res += [t.freq_weight * (mds.freq_hz[i] - t.freq_hz) / t.freq_hz, (mds.zeta[i] - t.zeta) / t.zeta]
        target = _paper(data, "b_lim_min_grooving")
        coupled = b_lim_min(system, model.cuts["grooving"], point=model.point)
        held = b_lim_min(model.locked, model.cuts["grooving"], point=model.point)
        res += [np.log(min(coupled, 1.0) / target), 0.5 * np.log(min(held, 1.0) / target)]
        return float(np.sum(np.square(res)))
    except (ModelError, ConfigError, np.linalg.LinAlgError):  # a parameter set the model refuses (e.g. no mode to pair)
        return 1e3


def global_start(data: Mapping, *, seed: int = 2, generations: int = 30, workers: int = 1) -> dict[str, float]:
    """A global search for a start of :func:`calibrate` (``scipy.optimize.differential_evolution``).

    The least-squares fit of :func:`calibrate` is local, and b_lim,min — a minimum over the modes —
    jumps from one limiting mode to another as parameters change, so a poor start ends in a poor
    local optimum.  This searches the whole box of :data:`FITTED` (log scaling where marked) on the
    sum of squares of ``5·Δf/f``, ``Δζ/ζ`` of the three Table V modes, ``ln(b/18.9 mm)`` with the drives
    coupled and ``0.5·ln(b/18.9 mm)`` with the rotors held; the current values of ``data`` are one
    member of the first population.  About 20 s per generation on one core (``workers`` > 1 runs
    the population in parallel; set ``OPENBLAS_NUM_THREADS=1`` then).
    """
    from functools import partial

    from scipy import optimize

    bounds = [(np.log(lo), np.log(hi)) if log else (lo, hi) for _, lo, hi, log in FITTED]
    x0 = []
    for (path, _, _, log), (lo, hi) in zip(FITTED, bounds):
        x = np.log(get_path(data, path)) if log else get_path(data, path)
        # strictly inside: scipy rescales x0 to [0, 1] and refuses a rounding error past a bound
        x0.append(float(np.clip(x, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))))
    # Deferred updating: the result depends on the seed only, not on the number of workers.
    fit = optimize.differential_evolution(
        partial(_global_objective, data=dict(data)),
        bounds,
        x0=np.array(x0),
        seed=seed,
        maxiter=generations,
        popsize=10,
        tol=1e-8,
        workers=workers,
        updating="deferred",
        polish=False,
        init="sobol",
    )
    return {path: float(np.exp(xi) if log else xi) for (path, _, _, log), xi in zip(FITTED, fit.x)}


def apply(data: Mapping, result: UpdateResult) -> dict:
    """``data`` with the fitted values of ``result`` set."""
    return set_path(data, result.values)


@dataclass(frozen=True)
class Sensitivity:
    """How b_lim,min of each operation changes with one assumed value.

    ``kind = "relative"``: ``∂ln b/∂ln p`` (a 1 % larger value → ``d`` % larger b_lim,min), from
    values ×1.1 and ÷1.1.  ``kind = "per_10_mm"``: the relative change of b_lim,min when one
    coordinate of a position moves +10 mm (``path`` ends in the component index), from ±5 mm.
    """

    path: str
    kind: str
    d: Mapping[str, float]


def _assumed(data: Mapping):
    """Paths of the assumed and calibrated values that can be varied: scalars (not token masses)
    and the components of 3-vector positions in metres (not the FE node tables)."""
    for path, entry in entries(data):
        if entry["source"].startswith("paper") or "token" in entry.get("note", ""):
            continue
        raw = np.asarray(entry["value"], dtype=float)
        if raw.ndim == 0 and raw != 0.0:
            yield f"{path}.value", "relative"
        elif raw.shape == (3,) and entry.get("unit") == "m":
            for i in range(3):
                yield f"{path}.value.{i}", "per_10_mm"


def b_lim_sensitivities(
    data: Mapping, *, with_drive: bool = True, paths: Sequence[str] | None = None
) -> list[Sensitivity]:
    """Central-difference sensitivities of the grooving and turning b_lim,min (eq. 7) to every
    assumed value of the model (or to ``paths``), largest first; two model builds per value."""

    def b(changes: Mapping[str, float]) -> dict[str, float]:
        model = cross_slide(data=set_path(data, changes))
        system = model.system(with_drive=with_drive)
        return {op: b_lim_min(system, model.cuts[op], point=model.point) for op in OPERATIONS}

    todo = list(_assumed(data))
    if paths is not None:
        kinds = dict(todo)
        todo = [(p, kinds.get(p, "relative")) for p in paths]
    out = []
    for path, kind in todo:
        x = float(get_path(data, path))
        if kind == "relative":
            hi, lo, span = b({path: x * 1.1}), b({path: x / 1.1}), 2.0 * np.log(1.1)
        else:
            hi, lo, span = b({path: x + 5e-3}), b({path: x - 5e-3}), 1.0  # positions are in m
        out.append(Sensitivity(path, kind, {op: float(np.log(hi[op] / lo[op]) / span) for op in OPERATIONS}))
    return sorted(out, key=lambda s: -max(abs(v) for v in s.d.values()))


def record(
    result: UpdateResult,
    data: Mapping,
    sensitivities: Sequence[Sensitivity],
    *,
    global_from: Mapping[str, float] | None = None,
) -> dict:
    """The ``[calibration]`` parameters, result, residuals, Jacobian and sensitivities of a fit, as
    model-file data (``data``: the model at the start of the least-squares stage; ``global_from``:
    the values the global stage started from)."""
    fitted = apply(data, result)
    model = cross_slide(data=fitted)
    system = model.system(with_drive=True)
    return {
        "result": {
            "freq_hz": [round(float(f), 4) for f in result.freq_hz],
            "damping": [round(100 * float(z), 4) for z in result.zeta],
            "b_lim_min_grooving_mm": round(1e3 * b_lim_min(system, model.cuts["grooving"], point=model.point), 4),
            "b_lim_min_grooving_rotors_held_mm": round(
                1e3 * b_lim_min(model.locked, model.cuts["grooving"], point=model.point), 4
            ),
        },
        "evaluations": result.n_evaluations,
        "message": result.message,
        "residual_names": list(result.residual_names),
        "residuals": [round(float(r), 6) for r in result.residuals],
        "parameters": [
            {
                "path": p.name,
                **({"global_start": float(global_from[p.name])} if global_from else {}),
                "initial": p.initial,
                "value": float(f"{result.values[p.name]:.6g}"),
                "lower": p.lower,
                "upper": p.upper,
                "log": p.log,
                "active_bound": result.active_bounds.get(p.name, ""),
                "d_residuals_d_ln_p": [round(float(x), 5) for x in result.sensitivity[:, j]],
            }
            for j, p in enumerate(result.parameters)
        ],
        "sensitivity": [
            {"path": s.path, "kind": s.kind, **{op: round(v, 3) for op, v in s.d.items()}} for s in sensitivities
        ],
    }


def main() -> None:  # pragma: no cover - offline tool, about two minutes
    """``python -m chatterlab.models.calibration``: redo the stored fit from its ``initial`` values and print
    its ``[calibration]`` record (the least-squares stage; :func:`global_start` is the search that found
    a start for it)."""
    from chatterlab.io import model_to_toml
    from chatterlab.models.cross_slide import load_data

    data = load_data()
    data = set_path(data, {p["path"]: p["initial"] for p in data["calibration"]["parameters"]})
    result = calibrate(data, with_b_lim=True, max_evaluations=600)
    print(result.table())
    print(model_to_toml({"calibration": record(result, data, b_lim_sensitivities(apply(data, result)))}))


if __name__ == "__main__":  # pragma: no cover
    main()
