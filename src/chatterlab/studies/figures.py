"""Figures of a study: sensitivity, tornado and the stability-probability map.

* **sensitivity** — an output (default b_lim,min) against each parameter: the parameter's own
  sweep for ``one_at_a_time``; every point and the mean per grid value for ``grid``; the
  samples for ``monte_carlo``.
* **tornado** — the output at the low and the high end of each parameter: the ends of its sweep
  (``one_at_a_time``), the mean over the other parameters at the end values (``grid``), the mean
  over the lowest and the highest tenth of the samples (``monte_carlo``); bars sorted by swing.
* **stability probability** — for a Monte Carlo study that recorded the envelope: at each
  speed n and width b, the fraction of samples whose lower envelope lies above b,
  ``P(n, b) = #{i : b_env,i(n) > b} / #samples`` — the probability that the cut is stable.

matplotlib is imported inside the drawing functions only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from chatterlab.errors import ConfigError
from chatterlab.studies.store import SweepResults

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "TornadoBar",
    "tornado",
    "stability_probability",
    "sensitivity_figure",
    "tornado_figure",
    "probability_figure",
    "report_figures",
]

_DISPLAY = {"m": ("mm", 1e3)}  # shown unit and factor of a stored SI unit


def _display(results: SweepResults, output: str) -> tuple[str, float]:
    unit = results.output_units[output]
    return _DISPLAY.get(unit, (unit, 1.0))


_MODAL = ("natural_freq_hz", "damping_ratio")


def _scalar_output(results: SweepResults, output: str, mode: int | None = None) -> np.ndarray:
    """The values of a scalar output, or of mode ``mode`` (0-based) of a modal output, per point."""
    if output not in results.outputs:
        raise ConfigError(f"output {output!r}: not recorded by this study; it has {sorted(results.outputs)}")
    values = results.outputs[output]
    if output in _MODAL:
        n_modes = values.shape[1]
        if mode is None or not 0 <= mode < n_modes:
            raise ConfigError(
                f"mode: {output!r} holds {n_modes} modes; expected mode = 0 … {n_modes - 1}, got {mode!r}"
            )
        values = values[:, mode]
    elif values.ndim != 1:
        raise ConfigError(
            f"output {output!r}: has shape {values.shape[1:]} per point; expected a scalar output such as 'b_lim_min'"
        )
    return np.where(results.finished, values, np.nan)


def _label(output: str, mode: int | None) -> str:
    return output if mode is None else f"{output} (mode {mode + 1})"


def _blocks(results: SweepResults) -> list[slice]:
    """Rows of each parameter's own sweep in a one_at_a_time study."""
    sizes = [len(p["grid"]) for p in results.study["parameters"]]
    ends = np.cumsum([0, *sizes])
    return [slice(int(a), int(b)) for a, b in zip(ends[:-1], ends[1:])]


@dataclass(frozen=True)
class TornadoBar:
    """Swing of an output over one parameter: ``output_low`` at ``value_low``, ``output_high`` at ``value_high``."""

    path: str
    value_low: float
    value_high: float
    output_low: float
    output_high: float

    @property
    def swing(self) -> float:
        return abs(self.output_high - self.output_low)


def tornado(results: SweepResults, output: str = "b_lim_min", *, mode: int | None = None) -> list[TornadoBar]:
    """The tornado bars of ``output`` (see the module docstring), largest swing first.

    ``mode`` (0-based) picks one mode of ``natural_freq_hz`` / ``damping_ratio``.
    """
    y = _scalar_output(results, output, mode)
    combination = results.study["combination"]
    bars = []
    blocks = _blocks(results) if combination == "one_at_a_time" else None
    for j, path in enumerate(results.paths):
        rows = blocks[j] if blocks else slice(None)
        x, yj = results.parameters[rows, j], y[rows]
        ok = np.isfinite(yj)  # failed points and infinite widths do not make a bar end
        if not ok.any():
            continue
        x, yj = x[ok], yj[ok]
        if combination == "one_at_a_time":
            lo, hi = int(np.argmin(x)), int(np.argmax(x))
            bar = (x[lo], x[hi], yj[lo], yj[hi])
        elif combination == "grid":
            lo, hi = np.min(x), np.max(x)
            bar = (lo, hi, np.mean(yj[x == lo]), np.mean(yj[x == hi]))
        else:
            q10, q90 = np.quantile(x, [0.1, 0.9])
            low, high = x <= q10, x >= q90
            bar = (np.mean(x[low]), np.mean(x[high]), np.mean(yj[low]), np.mean(yj[high]))
        bars.append(TornadoBar(path, *(float(b) for b in bar)))
    return sorted(bars, key=lambda b: -b.swing)


def _envelope_columns(results: SweepResults) -> list[str]:
    return [c for c in results.outputs if c == "envelope" or c.startswith("envelope.")]


def stability_probability(results: SweepResults, width_m, *, column: str = "envelope") -> np.ndarray:
    """P(stable) at each (width, speed), shape (n_width, n_speed), over the finished points.

    ``width_m`` : array_like, shape (n_width,) — widths of cut b, m.  Speeds are the study's
    ``speed_rpm``; ``column`` is the envelope of one cut (``"envelope.grooving"`` for a model
    with named cuts).  A sample whose envelope is NaN at a speed (failed, or outside the lobes)
    does not count at that speed.
    """
    if column not in results.outputs:
        raise ConfigError(
            f"stability probability: the study did not record {column!r} (add 'envelope' to [record].outputs); "
            f"it has {sorted(results.outputs)}"
        )
    env = results.outputs[column][results.finished]  # (n_ok, n_speed)
    b = np.asarray(width_m, dtype=float)
    known = np.isfinite(env) | np.isposinf(env)
    stable = (env[None, :, :] > b[:, None, None]) & known[None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sum(stable, axis=1) / np.sum(known, axis=0)[None, :]


def sensitivity_figure(results: SweepResults, output: str = "b_lim_min", *, mode: int | None = None):
    """One panel per parameter: ``output`` (or one ``mode`` of a modal output) against the
    parameter; returns the figure."""
    import matplotlib.pyplot as plt

    y = _scalar_output(results, output, mode)
    unit, scale = _display(results, output)
    n = len(results.paths)
    fig, axes = plt.subplots(1, n, figsize=(4.0 * n, 3.4), squeeze=False, sharey=True)
    combination = results.study["combination"]
    for j, (ax, path) in enumerate(zip(axes[0], results.paths)):
        x = results.parameters[:, j]
        if combination == "one_at_a_time":
            rows = _blocks(results)[j]
            ax.plot(x[rows], scale * y[rows], "o-")
        elif combination == "grid":
            ax.plot(x, scale * y, ".", alpha=0.3, color="0.5")
            ok = np.isfinite(y)
            levels = np.unique(x[ok])
            ax.plot(levels, [scale * np.mean(y[ok & (x == lv)]) for lv in levels], "o-", label="mean")
            ax.legend()
        else:
            ax.plot(x, scale * y, ".", alpha=0.4)
        ax.axvline(results.base[j], color="k", lw=0.8, ls="--")
        if np.min(x) > 0 and np.max(x) >= 10 * np.min(x):  # a decade or more: logspace-like values
            ax.set_xscale("log")
        unit_j = results.parameter_units[j]
        ax.set_xlabel(f"{path}" + (f" [{unit_j}]" if unit_j else ""))
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel(f"{_label(output, mode)} [{unit}]")
    fig.suptitle(f"{results.study['name']}: sensitivity of {_label(output, mode)} (dashed: base model)")
    fig.tight_layout()
    return fig


def tornado_figure(results: SweepResults, output: str = "b_lim_min", *, mode: int | None = None):
    """Horizontal bars from the output at each parameter's low end to its high end; returns the figure."""
    import matplotlib.pyplot as plt

    bars = tornado(results, output, mode=mode)
    unit, scale = _display(results, output)
    fig, ax = plt.subplots(figsize=(7.0, 0.6 * len(bars) + 1.6))
    centre = np.nanmedian(_scalar_output(results, output, mode)) * scale
    for k, bar in enumerate(reversed(bars)):
        lo, hi = scale * bar.output_low, scale * bar.output_high
        ax.barh(k, lo - centre, left=centre, color="tab:blue", label="low end" if k == 0 else None)
        ax.barh(k, hi - centre, left=centre, color="tab:orange", label="high end" if k == 0 else None)
    ax.set_yticks(range(len(bars)), [f"{b.path}\n{b.value_low:.3g} … {b.value_high:.3g}" for b in reversed(bars)])
    ax.axvline(centre, color="k", lw=0.8)
    ax.set_xlabel(f"{_label(output, mode)} [{unit}] (line: median of the study)")
    ax.legend(loc="lower right")
    ax.set_title(f"{results.study['name']}: tornado of {_label(output, mode)}")
    fig.tight_layout()
    return fig


def probability_figure(results: SweepResults, width_m=None, *, column: str = "envelope"):
    """Map of P(stable) over (speed, width) (:func:`stability_probability`); returns the figure.

    ``width_m`` default: 200 widths from 0 to 1.5 × the largest finite envelope value.
    """
    import matplotlib.pyplot as plt

    if results.speed_rpm is None or column not in results.outputs:
        raise ConfigError(f"stability probability: the study did not record {column!r} on a speed grid")
    if width_m is None:
        env = results.outputs[column][results.finished]
        top = np.max(env[np.isfinite(env)]) if np.isfinite(env).any() else 1e-3
        width_m = np.linspace(0.0, 1.5 * top, 200)
    width_m = np.asarray(width_m, dtype=float)
    p = stability_probability(results, width_m, column=column)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    mesh = ax.pcolormesh(results.speed_rpm, 1e3 * width_m, p, shading="nearest", vmin=0.0, vmax=1.0, cmap="RdYlGn")
    contours = ax.contour(results.speed_rpm, 1e3 * width_m, p, levels=[0.05, 0.5, 0.95], colors="k", linewidths=0.8)
    ax.clabel(contours, fmt="%.2f")
    fig.colorbar(mesh, ax=ax, label="probability of a stable cut")
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("width of cut b [mm]")
    cut = column.partition(".")[2]
    ax.set_title(
        f"{results.study['name']}{': ' + cut if cut else ''}: stability probability "
        f"({int(results.finished.sum())} samples)"
    )
    fig.tight_layout()
    return fig


def report_figures(results: SweepResults) -> dict:
    """The figures that fit the study, by file stem: sensitivity and tornado of every scalar
    output and of every recorded mode of the modal outputs; the probability map of each
    recorded envelope when the study is a Monte Carlo one."""
    figures: dict[str, Figure] = {}
    if not results.finished.any():
        return figures
    for name, values in results.outputs.items():
        stem = name.replace(".", "_")  # "b_lim_min.grooving" → "b_lim_min_grooving"
        if name in _MODAL:
            series: list[tuple[str, int | None]] = [(f"{stem}_mode{k + 1}", k) for k in range(values.shape[1])]
        elif values.ndim == 1:
            series = [(stem, None)]
        else:
            continue
        for label, mode in series:
            if np.isfinite(_scalar_output(results, name, mode)).any():
                figures[f"sensitivity_{label}"] = sensitivity_figure(results, name, mode=mode)
                figures[f"tornado_{label}"] = tornado_figure(results, name, mode=mode)
    if results.study["combination"] == "monte_carlo":
        for column in _envelope_columns(results):
            stem = "stability_probability" + column.removeprefix("envelope").replace(".", "_")
            figures[stem] = probability_figure(results, column=column)
    return figures
