"""Work and memory limits, checked before a computation starts.

A size typed by mistake (``simulate --duration 1e6``, ``lobes --lobes 1000000000``, a study grid
of 1e10 points) would otherwise exhaust the memory or run for hours.  The functions behind the
commands therefore estimate, *before* they compute, the memory they will hold and the number of
iterations of their Python-level loops, and call :func:`check`, which refuses with the estimate
(:class:`~chatterlab.errors.ConfigError`, one line) when either exceeds its limit:

* ``MEMORY_LIMIT_BYTES`` — 4 GiB of arrays held at once;
* ``STEP_LIMIT`` — 1e7 iterations of a loop that runs in Python, one per time step of the
  nonlinear simulation (≈ 20 µs each for one mode), per lobe of a diagram, per point of a study:
  at 10–100 µs each the limit bounds such a loop to a few minutes on an ordinary PC.

The estimates count the large arrays only (to within a factor of about 2); they are meant to
tell a mistyped size from a real one, not to budget memory exactly.

Override: the environment variable ``CHATTERLAB_NO_LIMITS=1`` switches every check off, for the
command line, the API and the worker processes of a study alike (they inherit the environment).
"""

from __future__ import annotations

import math
import os

from chatterlab.errors import ConfigError

__all__ = ["MEMORY_LIMIT_BYTES", "NO_LIMITS_VARIABLE", "STEP_LIMIT", "check", "format_bytes", "limits_enabled"]

MEMORY_LIMIT_BYTES = 4 * 2**30
STEP_LIMIT = 10_000_000
NO_LIMITS_VARIABLE = "CHATTERLAB_NO_LIMITS"
FLOAT_BYTES = 8

_UNITS = ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB")


def limits_enabled() -> bool:
    """False when ``CHATTERLAB_NO_LIMITS`` is set to anything but ``""`` or ``"0"``."""
    return os.environ.get(NO_LIMITS_VARIABLE, "").strip() in ("", "0")


def format_bytes(n_bytes: float) -> str:
    """``3.2 GiB``-style size (binary prefixes; beyond EiB the number grows)."""
    value, unit = float(n_bytes), _UNITS[0]
    for unit in _UNITS:
        if value < 1024 or unit == _UNITS[-1]:
            break
        value /= 1024
    return f"{value:.3g} {unit}"


def check(what: str, *, memory_bytes: float = 0.0, steps: float = 0.0, step_name: str = "steps") -> None:
    """Refuse a computation whose estimated memory or loop length exceeds the limits.

    Parameters
    ----------
    what : str
        What is being sized, as the user gave it, e.g. ``"--duration 1e+06 s at --dt 1e-05 s"``;
        it starts the message.
    memory_bytes : float
        Estimated memory of the arrays held at once, bytes.
    steps : float
        Iterations of the Python-level loop (0: a vectorised computation).
    step_name : str
        What one iteration is (``"steps"``, ``"lobes"``, ``"points"``), for the message.

    Raises
    ------
    ConfigError
        ``"<what>: 1e+11 steps ≈ 3.2 TiB exceeds the 4 GiB memory limit (set CHATTERLAB_NO_LIMITS=1 ...)"``.
    """
    if not limits_enabled():
        return
    over = []
    if not math.isfinite(memory_bytes) or memory_bytes > MEMORY_LIMIT_BYTES:
        over.append(f"the {format_bytes(MEMORY_LIMIT_BYTES)} memory limit")
    if not math.isfinite(steps) or steps > STEP_LIMIT:
        over.append(f"the limit of {STEP_LIMIT:.3g} {step_name}")
    if not over:
        return
    estimate = f"{steps:.3g} {step_name} ≈ " if steps else ""
    raise ConfigError(
        f"{what}: {estimate}{format_bytes(memory_bytes)} of memory exceeds {' and '.join(over)} "
        f"(set {NO_LIMITS_VARIABLE}=1 to run it anyway)"
    )
