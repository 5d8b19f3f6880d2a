"""The measured milling tool tip and the milling cut of typed values, shared by the command line and the web page.

A milling cut on a measured FRF needs the 2×2 tool-tip receptance G (x the feed, y the normal):
either one file holding it (UFF 58 records with directions X and Y) or one file per channel — xx,
yy and optionally xy / yx (one of them: the other by reciprocity, G_xy = G_yx; none: zero, each
said in one warning).  Both paths end in :func:`tool_tip_frf`.  The inputs are named by the
``chatterlab lobes`` flags (``--frf``, ``--frf-yy``, …, ``--kt``), which the web page's fields
are named after too, so a message names the flag or field to fix.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np

from chatterlab.errors import ConfigError

__all__ = ["CHANNEL_FLAGS", "driving_point_channel", "milling_cut_from_values", "tool_tip_frf"]

#: The per-channel FRF files of the tool tip besides the xx one (``--frf``), by channel.
CHANNEL_FLAGS = {"xy": "--frf-xy", "yx": "--frf-yx", "yy": "--frf-yy"}


def driving_point_channel(frf, text: str, flag: str, source: str) -> str:
    """The FRF channel ``text`` names: its exact name, its 1-based position, or its direction part.

    ``--normal 1.+X``, ``--normal 1`` (the first channel of the file) and ``--normal X`` (the one
    channel ``….+X`` or ``….x``) name the same channel of a UFF file with responses 1.+X, 1.+Y.

    Parameters
    ----------
    frf : FRF
        The measured FRF.
    text : str
        The channel as typed.
    flag : str
        The flag or field named in the message.
    source : str
        The file, named in the message.
    """
    channels = [name for name in frf.outputs if name in frf.inputs]
    if text in channels:
        return text
    if text.isdigit() and 1 <= int(text) <= len(channels):
        return channels[int(text) - 1]
    wanted = text.lower().lstrip("+")
    matches = [c for c in channels if c.rpartition(".")[2].lower().lstrip("+") == wanted]
    if len(matches) == 1:
        return matches[0]
    raise ConfigError(
        f"{flag}: {text!r} is not {'a unique' if matches else 'a'} driving-point channel of {source}; "
        f"expected one of {channels} or its position 1…{len(channels)}"
    )


def _one_response(frf, source: str, flag: str):
    if frf.values.shape[:2] != (1, 1):
        raise ConfigError(f"{flag}: {source} holds {frf.values.shape[0]}×{frf.values.shape[1]} responses; expected one")
    return frf.values[0, 0]


def tool_tip_frf(first, source: str, channels: Mapping[str, tuple] | None = None):
    """The 2×2 tool-tip receptance with channels ("x", "y"), m/N, shape (2, 2, n_freq).

    Parameters
    ----------
    first : FRF
        The FRF of ``--frf``: the whole 2×2 tool tip (driving-point channels with directions x and
        y), or its xx receptance when ``channels`` are given.
    source : str
        The file of ``first``, named in messages.
    channels : mapping of str to (FRF, str), optional
        The other channel files, ``{"yy": (frf, file), "xy": …, "yx": …}`` (``yy`` required).
    """
    from chatterlab.dynamics import FRF

    first = first.to("receptance")
    if not channels:
        if first.values.shape[:2] == (1, 1):
            raise ConfigError(
                f"--frf-yy: missing channel: {source} holds one response (taken as xx); give the yy FRF with "
                "--frf-yy FILE (and the cross terms with --frf-xy/--frf-yx), or one UFF file with all four"
            )
        x, y = (driving_point_channel(first, d, "--frf", source) for d in ("x", "y"))
        two = first.select(outputs=[x, y], inputs=[x, y])
        return FRF(two.freq_hz, two.values, "receptance", ("x", "y"), ("x", "y"))
    if "yy" not in channels:
        raise ConfigError("--frf-yy: missing channel: the yy FRF of the tool tip is required with --frf-xy/--frf-yx")
    values = {"xx": _one_response(first, source, "--frf")}
    for channel, (frf, path) in channels.items():
        frf = frf.to("receptance")
        if frf.freq_hz.shape != first.freq_hz.shape or not np.allclose(frf.freq_hz, first.freq_hz, rtol=1e-9, atol=0):
            raise ConfigError(f"{CHANNEL_FLAGS[channel]}: {path} has another frequency grid than --frf {source}")
        values[channel] = _one_response(frf, path, CHANNEL_FLAGS[channel])
    if "xy" not in values and "yx" not in values:
        warnings.warn("no cross FRF given (--frf-xy/--frf-yx): taking G_xy = G_yx = 0", stacklevel=2)
        values["xy"] = values["yx"] = np.zeros_like(values["xx"])
    elif "xy" not in values or "yx" not in values:
        have, missing = ("xy", "yx") if "xy" in values else ("yx", "xy")
        warnings.warn(f"--frf-{missing} not given: taking G_{missing} = G_{have} (reciprocity)", stacklevel=2)
        values[missing] = values[have]
    g = np.array([[values["xx"], values["xy"]], [values["yx"], values["yy"]]])
    return FRF(first.freq_hz, g, "receptance", ("x", "y"), ("x", "y"))


def milling_cut_from_values(
    *,
    kt: float | None,
    kr: float | None,
    teeth: int | None,
    diameter_m: float | None,
    radial_depth_m: float | None,
    mode: str | None = None,
    pitch_deg=None,
    helix_deg: float | None = None,
):
    """The :class:`~chatterlab.process.MillingCut` of typed values (None: not given).

    The mode defaults to slotting when a_e = D, else down milling.

    Parameters
    ----------
    kt, kr : float or None
        Tangential and radial cutting-force coefficients, N/m² (``--kt``, ``--kr``).
    teeth : int or None
        Number of teeth (``--teeth``).
    diameter_m, radial_depth_m : float or None
        Cutter diameter D and radial depth a_e, m (``--diameter``, ``--radial-depth``).
    mode : {"down", "up", "slot"} or None
        Milling mode (``--mode``).
    pitch_deg : sequence of float, optional
        Pitch angles, deg (``--pitch-deg``; default uniform).
    helix_deg : float or None
        Helix angle, deg (``--helix-deg``; default 0).
    """
    from chatterlab.process import MillingCut, MillingTool

    given = {"--kt": kt, "--kr": kr, "--teeth": teeth, "--diameter": diameter_m, "--radial-depth": radial_depth_m}
    missing = [flag for flag, value in given.items() if value is None]
    if missing:
        raise ConfigError(f"{missing[0]}: required for a milling cut with --frf (also needed: {', '.join(missing)})")
    assert kt is not None and kr is not None and teeth is not None  # checked just above
    assert diameter_m is not None and radial_depth_m is not None
    tool = MillingTool(teeth, diameter_m, pitch_deg, helix_deg or 0.0)
    if mode is None:
        mode = "slot" if abs(radial_depth_m - diameter_m) <= 1e-9 * diameter_m else "down"
    return MillingCut(tool, kt=kt, kr=kr, radial_depth=radial_depth_m, mode=mode)
