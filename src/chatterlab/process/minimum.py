"""The minimum limit width of cut, b_lim,min (paper eq. 7), without a lobe diagram.

``b_lim(ω) = −1/(2·C0·Re G_y(jω))`` is positive only where ``Re G_y < 0`` and decreases as
``Re G_y`` falls, so its minimum over the frequencies is the limit at the most negative real part,

    b_lim,min = −1 / (2·C0·min_ω Re G_y(jω))     (where min Re G_y < 0),

a width below which the cut is stable at every spindle speed.  It needs no speed grid: the
minimum is searched on the same frequencies, and refined between them the same way, as in
:func:`chatterlab.process.lobes`, so ``b_lim_min(...)`` equals ``lobes(...).b_lim_min_m``.
"""

from __future__ import annotations

import numpy as np

from chatterlab.dynamics import FRF, StateSpace, Structure
from chatterlab.process._minima import local_minima, refine_minima
from chatterlab.process.cut import OrthogonalCut
from chatterlab.process.lobes import _oriented

__all__ = ["System", "b_lim_min"]

#: A system whose oriented FRF can be computed at any frequency.
System = Structure | StateSpace


def b_lim_min(source: System | FRF, cut: OrthogonalCut, freq_hz=None, *, point: str | None = "tool") -> float:
    """Minimum limit width ``b_lim,min = −1/(2·C0·min Re G_y)`` (paper eq. 7), m.

    Parameters
    ----------
    source : Structure, StateSpace or FRF
        A system (stable without cutting), or a measured FRF holding the cut's channels.
    cut : OrthogonalCut
        Cutting force constant C0 (N/m²) and directions; ``G_y`` is its oriented receptance (eq. 2).
    freq_hz : array_like, optional
        Frequencies, Hz, on which ``min Re G_y`` is searched for a system (default: the grid of
        :func:`chatterlab.process.frequency_grid` around the modes G_y sees); each local minimum
        is then refined exactly.  A measured FRF keeps its own frequencies (refined only where its
        neighbouring samples confirm it, :mod:`chatterlab.process._minima`).
    point : str or None
        Tool point whose channels ``point.direction`` the cut refers to.

    Returns
    -------
    float
        b_lim,min, m; ``inf`` where ``Re G_y >= 0`` at every frequency (unconditionally stable).
    """
    oriented = _oriented(source, cut, point, freq_hz)
    re = oriented.gy.real
    valid = (re < 0) & (oriented.freq_hz > 0)
    if not valid.any():
        return float("inf")
    f_refined, g_refined = refine_minima(
        oriented.freq_hz,
        oriented.gy,
        local_minima(re, valid),
        oriented.exact,
        derivatives=oriented.derivatives,
        derivatives_at=oriented.derivatives_at,
    )
    # The refined minima join the samples, as in lobes(); only positive frequencies count there too.
    min_re = float(min(re[valid].min(), g_refined.real[f_refined > 0].min(initial=np.inf)))
    return -1.0 / (2.0 * cut.c0 * min_re)
