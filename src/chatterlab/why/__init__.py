"""Why the cut chatters: the limiting mode, its shares of ``Re G_y`` and the energy split per element.

Above ``process``, ``mechanics``, ``drive`` and ``machine``, below ``report`` and ``cli``:
:func:`why` takes any model (Machine, Assembly, Structure, StateSpace) and returns a
:class:`WhyResult`; :func:`limiting_mode` and :func:`energy_split` are its two parts.  See ``docs/why.md``.
"""

from chatterlab.why.analysis import why
from chatterlab.why.energy import EnergySplit, Vibration, energy_split
from chatterlab.why.limiting_mode import LimitingMode, limiting_mode
from chatterlab.why.result import WhyResult

__all__ = ["EnergySplit", "LimitingMode", "Vibration", "WhyResult", "energy_split", "limiting_mode", "why"]
