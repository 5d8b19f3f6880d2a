"""Why the cut chatters: which mode, element and parameter limits it (issue 14).

:func:`sensitivities` gives ∂b_lim/∂p and ∂ln b_lim/∂ln p of b_lim,min (or of the envelope at a
speed) for every element parameter of a machine, exactly, from the derivative of its dynamic
stiffness; :func:`what_if` predicts b_lim after changes, to first order and by re-evaluation.

Layer: above ``mechanics``, ``drive``, ``process`` and ``machine``; below ``report`` and ``cli``.
"""

from chatterlab.why.sensitivity import ElementSensitivity, ParameterSensitivity, Sensitivities, sensitivities
from chatterlab.why.what_if import Change, WhatIf, what_if

__all__ = [
    "Change",
    "ElementSensitivity",
    "ParameterSensitivity",
    "Sensitivities",
    "WhatIf",
    "sensitivities",
    "what_if",
]
