"""Why the cut chatters: the limiting mode, the energy split per element, and the exact sensitivities.

Above ``process``, ``mechanics``, ``drive`` and ``machine``, below ``report`` and ``cli``:
:func:`why` takes any model (Machine, Assembly, Structure, StateSpace) and returns a
:class:`WhyResult`; :func:`limiting_mode` and :func:`energy_split` are its two parts.
:func:`sensitivities` gives ∂b_lim/∂p and ∂ln b_lim/∂ln p of b_lim,min (or of the envelope at a
speed) for every element parameter of a machine, exactly, from the derivative of its dynamic
stiffness (:func:`parameter_matrices`: the linear parameters' d(M, D, K)/dp); :func:`what_if`
predicts b_lim after changes, to first order and by re-evaluation.
A milling cut's ZOA limit is explained the same way (:mod:`chatterlab.why.milling`,
:class:`MillingLimitingMode`: the modes' shares of Re μ of A0·G, ∂a_lim/∂p).
See ``docs/why.md``.
"""

from chatterlab.why.analysis import why
from chatterlab.why.energy import EnergySplit, Vibration, energy_split
from chatterlab.why.gradient import ParameterMatrices, parameter_matrices
from chatterlab.why.limiting_mode import LimitingMode, limiting_mode
from chatterlab.why.milling import MillingLimitingMode
from chatterlab.why.result import WhyResult
from chatterlab.why.sensitivity import ElementSensitivity, ParameterSensitivity, Sensitivities, sensitivities
from chatterlab.why.what_if import Change, WhatIf, what_if

__all__ = [
    "Change",
    "ElementSensitivity",
    "EnergySplit",
    "LimitingMode",
    "MillingLimitingMode",
    "ParameterMatrices",
    "ParameterSensitivity",
    "Sensitivities",
    "Vibration",
    "WhatIf",
    "WhyResult",
    "energy_split",
    "limiting_mode",
    "parameter_matrices",
    "sensitivities",
    "what_if",
    "why",
]
