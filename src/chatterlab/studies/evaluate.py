"""What a study records per point, and the evaluation of one point.

Evaluating a point is the library's own chain, nothing study-specific:
``io.model_from_dict(data)`` → ``model.system()`` → ``process.lobes`` (limit width, eq. 7; speed
equation, eq. 8; lower envelope) and ``dynamics.modes`` (eqs. 23–24) → the recorded numbers.

Recorded outputs (all SI, the unit is stored next to each one):

==================  ===========  =====  ===============================================
name                shape        unit   meaning
==================  ===========  =====  ===============================================
``b_lim_min``       ()           m      smallest limit width b_lim,min of the lobes
``chatter_freq_hz`` ()           Hz     chatter frequency at b_lim,min
``envelope``        (n_speed,)   m      lower envelope of the lobes at ``speed_rpm``
``natural_freq_hz`` (n_modes,)   Hz     lowest undamped natural frequencies (NaN-padded)
``damping_ratio``   (n_modes,)   1      their damping ratios ζ (NaN-padded)
==================  ===========  =====  ===============================================
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from chatterlab import _validation as v
from chatterlab.errors import ConfigError, ModelError

__all__ = ["OUTPUT_UNITS", "Record", "evaluate_model"]

OUTPUT_UNITS: dict[str, str] = {
    "b_lim_min": "m",
    "chatter_freq_hz": "Hz",
    "envelope": "m",
    "natural_freq_hz": "Hz",
    "damping_ratio": "1",
}
_NEEDS_LOBES = ("b_lim_min", "chatter_freq_hz", "envelope")
_NEEDS_MODES = ("natural_freq_hz", "damping_ratio")


@dataclass(frozen=True, eq=False)
class Record:
    """What to record per point.

    Parameters
    ----------
    outputs : tuple of str
        Names from :data:`OUTPUT_UNITS`.
    speed_rpm : ndarray, shape (n_speed,), optional
        Spindle speeds of the lobe computation and of ``envelope``, rpm (strictly increasing);
        required when a lobe output is recorded.
    n_modes : int
        Number of modes kept in ``natural_freq_hz`` / ``damping_ratio`` (default 3).
    with_drive : bool
        Evaluate the structure coupled to its feed drives (default True; see ``MachineModel.system``).
    """

    outputs: tuple[str, ...] = ("b_lim_min", "chatter_freq_hz")
    speed_rpm: np.ndarray | None = None
    n_modes: int = 3
    with_drive: bool = True

    def __post_init__(self) -> None:
        outputs = tuple(self.outputs)
        unknown = [o for o in outputs if o not in OUTPUT_UNITS]
        if unknown or not outputs or len(set(outputs)) != len(outputs):
            raise ConfigError(f"record.outputs: expected distinct names from {list(OUTPUT_UNITS)}, got {list(outputs)}")
        speed = None
        if self.speed_rpm is not None:
            speed = v.as_readonly(v.increasing_grid(self.speed_rpm, "record.speed_rpm"))
            if speed[0] <= 0:
                raise ConfigError(f"record.speed_rpm: speeds must be > 0 rpm, got {speed[0]:.6g}")
        elif any(o in _NEEDS_LOBES for o in outputs):
            raise ConfigError("record.speed_rpm: required to record lobe outputs, e.g. speed_rpm = [300, 3000, 541]")
        if isinstance(self.n_modes, bool) or not isinstance(self.n_modes, (int, np.integer)) or self.n_modes < 1:
            raise ConfigError(f"record.n_modes: expected an integer >= 1, got {self.n_modes!r}")
        object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "speed_rpm", speed)
        object.__setattr__(self, "n_modes", int(self.n_modes))
        object.__setattr__(self, "with_drive", bool(self.with_drive))

    def shape(self, name: str) -> tuple[int, ...]:
        """Shape of output ``name`` at one point."""
        if name == "envelope":
            return (self.speed_rpm.size,)
        if name in _NEEDS_MODES:
            return (self.n_modes,)
        return ()

    def to_dict(self) -> dict:
        return {
            "outputs": list(self.outputs),
            "speed_rpm": None if self.speed_rpm is None else self.speed_rpm.tolist(),
            "n_modes": self.n_modes,
            "with_drive": self.with_drive,
        }


def _padded(values: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, np.nan)
    k = min(n, values.size)
    out[:k] = values[:k]
    return out


def evaluate_model(data: Mapping, record: Record, *, source: str = "<study point>") -> dict[str, np.ndarray]:
    """Build the model from its parsed TOML ``data`` and return the outputs of ``record``.

    Each value has the shape :meth:`Record.shape`.  Raises the library's errors unchanged (the
    runner records them per point).
    """
    from chatterlab.dynamics import modes
    from chatterlab.io import model_from_dict

    model = model_from_dict(data, source=source)
    system = model.system(with_drive=record.with_drive)
    out: dict[str, np.ndarray] = {}
    if any(o in _NEEDS_LOBES for o in record.outputs):
        from chatterlab.process import lobes

        if model.cut is None:
            raise ModelError(f"{source}: the model has no [cut]; lobe outputs need one")
        diagram = lobes(system, model.cut, speed_rpm=record.speed_rpm, point=model.point)
        values = {
            "b_lim_min": diagram.b_lim_min_m,
            "chatter_freq_hz": diagram.chatter_freq_hz_at_min,
            "envelope": diagram.envelope_at(record.speed_rpm),
        }
        for name in _NEEDS_LOBES:
            if name in record.outputs:
                out[name] = np.asarray(values[name], dtype=float)
    if any(o in _NEEDS_MODES for o in record.outputs):
        m = modes(system)
        if "natural_freq_hz" in record.outputs:
            out["natural_freq_hz"] = _padded(m.freq_hz, record.n_modes)
        if "damping_ratio" in record.outputs:
            out["damping_ratio"] = _padded(m.zeta, record.n_modes)
    return out
