"""The paper's analyses (Ch. VI) on the built-in cross slide: Table V, Figs. 6–9, δ and stroke studies.

:func:`paper_results` runs them all on a :class:`~chatterlab.models.CrossSlide` and returns a
:class:`PaperResults`; :mod:`chatterlab.report.figures` draws it and :mod:`chatterlab.report.html`
writes the report (``report`` draws and writes, it computes nothing of its own).

* Table V — natural frequencies and damping ratios of the model with its drives coupled, the
  modes paired with the paper's by their dominant direction at the tool.
* Figs. 6–8 — direct inertances ``-ω² G_dd`` at the tool in u, v, w (real and imaginary parts),
  and the paper's swept-sine estimate of them (eq. 26: ``F = A_F sin(π f₀ t²)``, A_F = 50 N,
  f₀ = 400 Hz/s, simulated in time on the linear coupled model, FFT division → inertance).
* Fig. 9 — lobe diagrams of grooving and longitudinal turning with and without the drives
  (without: the rotors held), b_lim,min from eq. 7.
* The conclusion that the transfer functions are not very sensitive to δ, for δ = 10⁹ … 10¹¹ N·s/m³.
* b_lim,min as each nut travels along its stroke (screw stiffness ∝ 1/l).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from chatterlab.dynamics import FRF, modes
from chatterlab.identification import identify_swept_sine
from chatterlab.identification.updating import pair_modes
from chatterlab.models import CrossSlide, cross_slide
from chatterlab.models.calibration import targets
from chatterlab.models.cross_slide import entries, unit_scale, value
from chatterlab.paths import set_path
from chatterlab.process import (
    LobeDiagram,
    OrthogonalCut,
    b_lim_min,
    characteristic_roots_along,
    lobes,
    oriented_receptance,
)

__all__ = [
    "PaperResults",
    "paper_results",
    "swept_sine_inertance",
    "assumptions",
    "OPERATIONS",
    "DIRECTIONS",
    "FREQ_BAND_HZ",
    "EXACT_CHECK_FACTORS",
    "SWEEP_AMPLITUDE_N",
    "SWEEP_RATE_HZ_PER_S",
    "SWEEP_MAX_FREQ_HZ",
]

OPERATIONS = ("grooving", "turning")
DIRECTIONS = ("u", "v", "w")
_SPEED_RPM = (300.0, 3000.0)
#: Widths of the exact check, as multiples of b_lim,min: just stable and just unstable.
EXACT_CHECK_FACTORS = (0.95, 1.05)
#: Band of the inertance figures (Figs. 6–8), Hz.
FREQ_BAND_HZ = (20.0, 600.0)
#: A_F of eq. 26, N.
SWEEP_AMPLITUDE_N = 50.0
#: f₀ of eq. 26, Hz/s.
SWEEP_RATE_HZ_PER_S = 400.0
#: End of the sweep, Hz: a chirp covers ``[0.05, 0.9]·f_max`` well, so 0.9·f_max = 603 Hz is just above
#: the figures' top (the sweep lasts f_max/f₀ = 1.675 s instead of the 2.5 s of the paper's 0–1000 Hz).
SWEEP_MAX_FREQ_HZ = 670.0
#: Step, s (37.3 µs, 40 per period of f_max): the first-order hold of the sampled force scales the
#: estimate by ≈ sinc²(f·dt), −0.17 % at 600 Hz (−0.66 % with the 20 steps of the default).
_SWEEP_DT_S = 1.0 / (40.0 * SWEEP_MAX_FREQ_HZ)
#: Record after the sweep, s: what ``identify_swept_sine`` chooses here (5 time constants of the
#: slowest root, clipped at 2 s), without computing the modes; 1 s or 4 s change the result < 3·10⁻⁵.
_SWEEP_RING_DOWN_S = 2.0


@dataclass(frozen=True, eq=False)
class PaperResults:
    """Everything the report shows.

    Attributes
    ----------
    table_v : dict
        ``measured_freq_hz``, ``measured_damping``, ``paper_freq_hz``, ``paper_damping``,
        ``freq_hz``, ``damping`` (fractions), ``directions`` — arrays of the three modes.
    freq_hz : ndarray, shape (n_freq,)
        Frequencies of the inertances, Hz.
    inertance : dict of str to ndarray (n_freq,), complex
        ``"u"``, ``"v"``, ``"w"`` with drives and ``"u (no drives)"`` … without, m/(s²·N).
    lobes : dict of (operation, with_drive) to LobeDiagram
    delta : ndarray, shape (n_delta,)
        Specific damping coefficients of the sweep, N·s/m³.
    delta_b_lim_m : dict of str to ndarray (n_delta,)
        b_lim,min of each operation (drives coupled) at each δ, m.
    delta_inertance : dict of str to ndarray (n_delta, n_freq), complex
        ``"u"``, ``"v"``, ``"w"``: inertance at the tool at each δ (drives coupled), m/(s²·N).
    delta_paper : float
        The paper's δ (the model file's), N·s/m³; always one of ``delta``.
    swept_sine : dict of str to FRF
        ``"u"``, ``"v"``, ``"w"``: swept-sine estimate of the inertance with drives coupled (eq. 26,
        :func:`swept_sine_inertance`), shape (1, 1, n_bins), at the FFT bins of the well-covered band.
    swept_sine_direct : dict of str to ndarray (n_bins,), complex
        The direct inertance at those same frequencies, m/(s²·N).
    stroke_mm : dict of str to ndarray
        Nut distances of the sweep for each axis, mm ("U": grooving, "W": turning).
    stroke_b_lim_m : dict of str to ndarray
        b_lim,min (drives coupled) at those nut distances, m.
    exact_check : dict of str to dict
        Per operation (drives coupled), beyond the paper: the rightmost root of the delay equation
        (:func:`~chatterlab.process.characteristic_roots_along`) at the speed of b_lim,min, for widths
        ``EXACT_CHECK_FACTORS`` × b_lim,min — ``speed_rpm``, ``width_m`` (two), ``real_per_s`` (two,
        1/s: < 0 stable) and ``freq_hz`` (two, the root's |Im|/2π).
    model : CrossSlide
    """

    table_v: Mapping[str, np.ndarray]
    freq_hz: np.ndarray
    inertance: Mapping[str, np.ndarray]
    lobes: Mapping[tuple[str, bool], LobeDiagram]
    delta: np.ndarray
    delta_b_lim_m: Mapping[str, np.ndarray]
    delta_inertance: Mapping[str, np.ndarray]
    delta_paper: float
    stroke_mm: Mapping[str, np.ndarray]
    stroke_b_lim_m: Mapping[str, np.ndarray]
    swept_sine: Mapping[str, FRF]
    swept_sine_direct: Mapping[str, np.ndarray]
    exact_check: Mapping[str, Mapping[str, object]]
    model: CrossSlide = field(repr=False)
    _exact_sensitivities: dict = field(default_factory=dict, repr=False, compare=False)

    def exact_sensitivities(self, paths: tuple[str, ...]) -> Mapping[str, Mapping[str, tuple[float, float]]]:
        """Exact sensitivities of b_lim,min (drives coupled) to the model-data values ``paths``.

        Per path and operation ``(∂ln b/∂ln p, ∂ln b/∂p)`` (the second per unit of the value, SI) at
        the limiting lobe minimum, by :func:`chatterlab.why.sensitivities`; computed once per tuple.

        Parameters
        ----------
        paths : tuple of str
            Paths of values in the model data (``Machine.with_value``), e.g. ``"tool_holder.mass.value"``.
        """
        if paths not in self._exact_sensitivities:
            from chatterlab.why import sensitivities

            out: dict[str, dict[str, tuple[float, float]]] = {path: {} for path in paths}
            for op in OPERATIONS:
                result = sensitivities(self.model, cut=self.model.cuts[op], paths=paths, only_paths=True)
                for path in paths:
                    p = result.get(path)
                    out[path][op] = (p.d_ln_b_d_ln_p, p.d_b_dp / result.b_lim_m)
            self._exact_sensitivities[paths] = out
        return self._exact_sensitivities[paths]

    def b_lim_min_m(self, operation: str, *, with_drive: bool = True) -> float:
        """The minimum limit width b_lim,min of an operation, m.

        Parameters
        ----------
        operation : {"grooving", "turning"}
            The cut.
        with_drive : bool
            With the feed drives coupled, or the mechanics with the rotors held.
        """
        return float(self.lobes[(operation, with_drive)].b_lim_min_m)

    @property
    def swept_sine_band_hz(self) -> tuple[float, float]:
        """Lowest and highest frequency of the swept-sine estimate (the band the chirp covers well), Hz."""
        f = self.swept_sine[DIRECTIONS[0]].freq_hz
        return float(f[0]), float(f[-1])

    def swept_sine_rel_diff(self, direction: str) -> np.ndarray:
        """``| |H_swept| − |H_direct| | / |H_direct|`` at the estimate's frequencies, shape (n_bins,).

        Parameters
        ----------
        direction : {"u", "v", "w"}
            Direction at the tool.
        """
        h = self.swept_sine[direction].values[0, 0]
        hd = self.swept_sine_direct[direction]
        return np.abs(np.abs(h) - np.abs(hd)) / np.abs(hd)

    def delta_change(self, direction: str) -> np.ndarray:
        """How far each δ moves the inertance from the paper's δ: ``max_f |A_δ − A_paper| / max_f |A_paper|``,
        shape (n_delta,).

        Parameters
        ----------
        direction : {"u", "v", "w"}
            Direction at the tool.
        """
        h = self.delta_inertance[direction]
        ref = h[int(np.argmin(np.abs(self.delta - self.delta_paper)))]
        return np.abs(h - ref).max(axis=1) / np.abs(ref).max()

    def summary(self) -> dict:
        """The numbers of ``summary.json``."""
        t = self.table_v
        paper_b = value(self.model.data["paper_results"]["b_lim_min_grooving"], "paper_results.b_lim_min_grooving")
        return {
            "natural_frequencies_hz": t["freq_hz"].tolist(),
            "damping_ratios": t["damping"].tolist(),
            "mode_directions": list(t["directions"]),
            "paper_natural_frequencies_hz": t["paper_freq_hz"].tolist(),
            "paper_damping_ratios": t["paper_damping"].tolist(),
            "b_lim_min_grooving_m": self.b_lim_min_m("grooving"),
            "b_lim_min_turning_m": self.b_lim_min_m("turning"),
            "b_lim_min_grooving_no_drives_m": self.b_lim_min_m("grooving", with_drive=False),
            "b_lim_min_turning_no_drives_m": self.b_lim_min_m("turning", with_drive=False),
            "paper_b_lim_min_grooving_m": paper_b,
            "chatter_freq_hz_grooving": float(self.lobes[("grooving", True)].chatter_freq_hz_at_min),
            "chatter_freq_hz_turning": float(self.lobes[("turning", True)].chatter_freq_hz_at_min),
            "dof_count": self.model.dof_count,
            "paper_dof_count": int(value(self.model.data["model"]["paper_dof_count"], "model.paper_dof_count")),
            "body_counts": dict(self.model.body_counts),
            "delta_n_s_per_m3": self.delta.tolist(),
            "delta_b_lim_min_grooving_m": self.delta_b_lim_m["grooving"].tolist(),
            "delta_b_lim_min_turning_m": self.delta_b_lim_m["turning"].tolist(),
            "delta_paper_n_s_per_m3": self.delta_paper,
            "delta_inertance_change": {d: self.delta_change(d).tolist() for d in DIRECTIONS},
            "stroke_U_mm": self.stroke_mm["U"].tolist(),
            "stroke_b_lim_min_grooving_m": self.stroke_b_lim_m["U"].tolist(),
            "stroke_W_mm": self.stroke_mm["W"].tolist(),
            "stroke_b_lim_min_turning_m": self.stroke_b_lim_m["W"].tolist(),
            "swept_sine_band_hz": list(self.swept_sine_band_hz),
            "swept_sine_max_rel_diff": {d: float(self.swept_sine_rel_diff(d).max()) for d in DIRECTIONS},
            "exact_check": {op: dict(check) for op, check in self.exact_check.items()},
        }


def assumptions(data: Mapping) -> list[dict]:
    """Every assumed or calibrated entry of the model data: path, value, unit, source, note.

    Parameters
    ----------
    data : mapping
        Parsed cross-slide model data (every number a ``{value, unit, source}`` table).
    """
    return [
        {"path": path, "value": e["value"], "unit": e.get("unit", ""), "source": e["source"], "note": e.get("note", "")}
        for path, e in entries(data)
        if not str(e["source"]).startswith("paper")
    ]


def _inertance(system, freq_hz: np.ndarray, direction: str, c0: float) -> np.ndarray:
    """``-ω² G_dd`` at the tool, from the oriented receptance of a unit cut along ``direction``."""
    unit = np.array([1.0 if d == direction else 0.0 for d in DIRECTIONS])
    cut = OrthogonalCut(c0, unit, unit, DIRECTIONS)
    g = oriented_receptance(system, cut, freq_hz=freq_hz).values[0, 0]
    return -((2 * np.pi * freq_hz) ** 2) * g


def swept_sine_inertance(system, direction: str) -> FRF:
    """The paper's swept-sine inertance at the tool in ``direction`` (eq. 26 and Ch. VI).

    The force ``A_F sin(π f₀ t²)`` (A_F = 50 N, f₀ = 400 Hz/s) at ``tool.<direction>`` sweeps
    0 … :data:`SWEEP_MAX_FREQ_HZ` (670 Hz); the linear ``system`` (the coupled StateSpace or a
    Structure) is simulated in time (exact propagator, first-order hold, step 37.3 µs, 2 s
    ring-down), and ``FFT(x)/FFT(F)`` becomes the inertance ``-ω² X/F`` (m/(s²·N)) over the band
    the chirp covers well, ``[0.05, 0.9]·f_max`` = 33.5–603 Hz
    (:func:`~chatterlab.identification.identify_swept_sine`).  Returns an FRF of shape
    (1, 1, n_bins) at the FFT bins (spacing 1/record length ≈ 0.27 Hz).

    Parameters
    ----------
    system : StateSpace or Structure
        The linear machine simulated.
    direction : {"u", "v", "w"}
        Direction at the tool.
    """
    return identify_swept_sine(
        system,
        channel=f"tool.{direction}",
        amplitude_n=SWEEP_AMPLITUDE_N,
        rate_hz_per_s=SWEEP_RATE_HZ_PER_S,
        max_freq_hz=SWEEP_MAX_FREQ_HZ,
        dt_s=_SWEEP_DT_S,
        ring_down_s=_SWEEP_RING_DOWN_S,
        method="fft",
        form="inertance",
    ).frf


def _table_v(model: CrossSlide) -> dict:
    system = model.system(with_drive=True)
    tg = targets(model.data)
    mds = modes(system)
    index = pair_modes(system, tg, point=model.point, mds=mds)
    res = model.data["paper_results"]
    get = lambda key: np.atleast_1d(value(res[key], f"paper_results.{key}"))  # noqa: E731
    return {
        "measured_freq_hz": get("measured_freq_hz"),
        "measured_damping": get("measured_damping"),
        "paper_freq_hz": get("calculated_freq_hz"),
        "paper_damping": get("calculated_damping"),
        "freq_hz": mds.freq_hz[index],
        "damping": mds.zeta[index],
        "directions": tuple(t.direction for t in tg),
    }


def _exact_check(system, cut: OrthogonalCut, diagram, point: str) -> dict:
    """Rightmost delay-equation roots just below and above b_lim,min at the speed of the minimum."""
    speed = float(diagram.speed_rpm_at_min)
    widths = [f * float(diagram.b_lim_min_m) for f in EXACT_CHECK_FACTORS]
    # One oriented system for both widths; the second starts from the first one's roots.
    roots = [r.roots[0] for r in characteristic_roots_along(system, cut, speed_rpm=speed, width_m=widths, point=point)]
    return {
        "speed_rpm": speed,
        "width_m": widths,
        "real_per_s": [float(r.real) for r in roots],
        "freq_hz": [float(abs(r.imag) / (2 * np.pi)) for r in roots],
    }


def _with(model: CrossSlide, changes: Mapping[str, object]) -> CrossSlide:
    """``model`` rebuilt with ``changes``; ``model`` itself where they leave its data as it is (the
    paper's δ of the δ study): the build is deterministic, a rebuild would give the same machine."""
    data = set_path(model.data, changes)
    return model if data == dict(model.data) else cross_slide(data=data)


def paper_results(
    model: CrossSlide | None = None,
    *,
    n_freq: int = 600,
    n_speeds: int = 300,
    delta: np.ndarray | None = None,
    n_stroke: int = 5,
    progress: Callable[[str, int, int], None] | None = None,
) -> PaperResults:
    """Run the paper's analyses on ``model`` (default: the built-in, calibrated cross slide).

    ``n_freq`` frequencies (Hz, 20–600) for the direct inertances (the swept-sine estimate is at
    its own FFT bins), ``n_speeds`` spindle speeds
    (300–3000 rpm) for the lobes, the δ values (N·s/m³, default 10⁹ … 10¹¹ in 5 steps) and
    ``n_stroke`` nut positions per axis set the size (and run time) of the study.
    ``progress(stage, done, total)``, if given, is called after each of the ``total`` steps.

    Parameters
    ----------
    model : CrossSlide, optional
        The machine; default: the built-in, calibrated cross slide.
    n_freq : int
        Number of frequencies of the direct inertances (20–600 Hz).
    n_speeds : int
        Number of spindle speeds of the lobes (300–3000 rpm).
    delta : array_like, optional
        Oil-film damping constants δ of the dovetail study, N·s/m³; default 10⁹ … 10¹¹ in 5 steps.
    n_stroke : int
        Number of nut positions per axis of the stroke study.
    progress : callable, optional
        ``progress(stage, done, total)``, called after each of the ``total`` steps.
    """
    model = cross_slide() if model is None else model
    paper_delta = float(value(model.data["dovetail"]["U"]["delta"], "dovetail.U.delta"))
    deltas = np.logspace(9.0, 11.0, 5) if delta is None else np.asarray(delta, dtype=float)
    deltas = np.unique(np.append(deltas, paper_delta))  # the paper's δ is the reference of the change
    total = len(DIRECTIONS) + 2 * len(OPERATIONS) + len(OPERATIONS) + deltas.size + 2 * int(n_stroke) + 1
    done = 0

    def step(stage: str) -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(stage, done, total)

    if progress is not None:
        progress("inertances and swept sine", 0, total)

    freq = np.linspace(*FREQ_BAND_HZ, int(n_freq))
    c0 = model.cuts["grooving"].c0
    coupled = model.system(with_drive=True)
    inertance, swept, swept_direct = {}, {}, {}
    for d in DIRECTIONS:
        inertance[d] = _inertance(coupled, freq, d, c0)
        inertance[f"{d} (no drives)"] = _inertance(model.locked, freq, d, c0)
        swept[d] = swept_sine_inertance(coupled, d)
        swept_direct[d] = _inertance(coupled, swept[d].freq_hz, d, c0)
        step("inertances and swept sine")
    diagrams = {}
    for op in OPERATIONS:
        for with_drive, system in ((True, coupled), (False, model.locked)):
            diagrams[(op, with_drive)] = lobes(
                system, model.cuts[op], speed_rpm=_SPEED_RPM, n_speeds=n_speeds, point=model.point
            )
            step("lobes")

    exact = {}
    for op in OPERATIONS:
        exact[op] = _exact_check(coupled, model.cuts[op], diagrams[(op, True)], model.point)
        step("delay-equation roots")

    delta_b = {op: np.empty(deltas.size) for op in OPERATIONS}
    delta_h = {d: np.empty((deltas.size, freq.size), dtype=complex) for d in DIRECTIONS}
    for i, dv in enumerate(deltas):
        varied = _with(model, {f"dovetail.{axis}.delta.value": float(dv) for axis in model.data["dovetail"]})
        system = varied.system(with_drive=True)
        for op in OPERATIONS:
            delta_b[op][i] = b_lim_min(system, varied.cuts[op], point=model.point)
        for d in DIRECTIONS:
            delta_h[d][i] = _inertance(system, freq, d, c0)
        step("δ study")

    stroke_mm, stroke_b = {}, {}
    for axis, op in (("U", "grooving"), ("W", "turning")):
        screw = model.data["ball_screw"][axis]
        # Positions in the unit of nut_distance (the value the sweep sets), whatever the stroke's unit.
        lo, hi = value(screw["stroke"], f"ball_screw.{axis}.stroke") / unit_scale(
            screw["nut_distance"].get("unit", "-"), f"ball_screw.{axis}.nut_distance"
        )
        positions = np.linspace(float(lo), float(hi), int(n_stroke))
        b = np.empty(positions.size)
        for i, pos in enumerate(positions):
            varied = _with(model, {f"ball_screw.{axis}.nut_distance.value": float(pos)})
            b[i] = b_lim_min(varied.system(with_drive=True), varied.cuts[op], point=model.point)
            step("stroke study")
        stroke_mm[axis], stroke_b[axis] = positions, b

    table = _table_v(model)
    step("Table V")
    return PaperResults(
        table_v=table,
        freq_hz=freq,
        inertance=inertance,
        lobes=diagrams,
        delta=deltas,
        delta_b_lim_m=delta_b,
        delta_inertance=delta_h,
        delta_paper=paper_delta,
        stroke_mm=stroke_mm,
        stroke_b_lim_m=stroke_b,
        swept_sine=swept,
        swept_sine_direct=swept_direct,
        exact_check=exact,
        model=model,
    )
