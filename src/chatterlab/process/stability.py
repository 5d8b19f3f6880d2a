"""Closed-loop transfer of the regenerative cut (eq. 6) and the stability verdict at (speed, width).

``G_celk(jω) = y/y0 = -C0·b·G_y / (1 + C0·b·G_y·(1 - e^{-jωT}))``, T = 60/speed_rpm s (eq. 6).

The verdict uses the exact characteristic roots of the delay equation
(:func:`~chatterlab.process.characteristic_roots`) when a system is given, and the lobe
envelope (eqs. 7–8) for a measured FRF — whose poles are unknown.
"""

from __future__ import annotations

import numpy as np

from chatterlab import _validation as v
from chatterlab.dynamics import FRF, StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process.cut import OrthogonalCut
from chatterlab.process.delay import characteristic_roots
from chatterlab.process.lobes import lobes, oriented_receptance

__all__ = ["regenerative_loop", "is_stable"]


def regenerative_loop(
    source: FRF | Structure | StateSpace,
    cut: OrthogonalCut,
    *,
    speed_rpm: float,
    width_m: float,
    point: str | None = "tool",
    freq_hz=None,
) -> FRF:
    """Closed-loop transfer ``y/y0`` of eq. 6 at width ``width_m`` (m) and ``speed_rpm``, shape (1, 1, n_freq).

    The values are dimensionless (tool displacement along the normal per unit of the nominal chip
    thickness): the returned FRF has form ``"ratio"`` (unit ``"1"``).  Frequencies:
    the FRF's own, or for a system ``freq_hz`` or :func:`~chatterlab.process.frequency_grid`.

    Parameters
    ----------
    source : FRF, Structure or StateSpace
        A measured point FRF holding the cut's channels, or a system.
    cut : OrthogonalCut
        Cutting force constant and directions.
    speed_rpm : float
        Spindle speed, rpm (> 0).
    width_m : float
        Width of cut b, m (≥ 0).
    point : str or None
        Tool point whose channels ``point.direction`` the cut refers to (None: bare directions).
    freq_hz : array_like, optional
        Frequencies, Hz, for a system.
    """
    speed = v.positive_scalar(speed_rpm, "speed_rpm", "rpm")
    width = v.nonnegative_scalar(width_m, "width_m", "m")
    gy = oriented_receptance(source, cut, point=point, freq_hz=freq_hz)
    g = gy.values[0, 0]
    k = cut.c0 * width
    delay = np.exp(-1j * gy.omega * (60.0 / speed))
    values = -k * g / (1.0 + k * g * (1.0 - delay))
    return FRF(gy.freq_hz, values[None, None, :], "ratio", ("y",), ("y0",))


def is_stable(
    source: FRF | Structure | StateSpace,
    cut: OrthogonalCut,
    *,
    speed_rpm: float,
    width_m: float,
    point: str | None = "tool",
) -> bool:
    """Whether cutting at width ``width_m`` (m) and ``speed_rpm`` is free of chatter.

    A system: every characteristic root has a negative real part.  A measured FRF: ``width_m`` lies
    below the lobe envelope at that speed.

    Parameters
    ----------
    source : FRF, Structure or StateSpace
        A measured point FRF holding the cut's channels, or a system.
    cut : OrthogonalCut
        Cutting force constant and directions.
    speed_rpm : float
        Spindle speed, rpm (> 0).
    width_m : float
        Width of cut b, m (≥ 0).
    point : str or None
        Tool point whose channels ``point.direction`` the cut refers to (None: bare directions).
    """
    speed = v.positive_scalar(speed_rpm, "speed_rpm", "rpm")
    width = v.nonnegative_scalar(width_m, "width_m", "m")
    if isinstance(source, (Structure, StateSpace)):
        return characteristic_roots(source, cut, speed_rpm=speed, width_m=width, point=point).stable
    if isinstance(source, FRF):
        diagram = lobes(source, cut, speed_rpm=[speed], point=point)
        return bool(width < diagram.b_lim_envelope_m[0])
    raise ModelError(f"source: expected an FRF, Structure or StateSpace, got {type(source).__name__}")
