"""Reading a measured FRF for a command (``--frf``): the file, how it was read, the cut's directions."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from chatterlab.io import Convention

__all__ = ["read_measured_frf", "cut_for_measured_frf"]


def read_measured_frf(path: str, *, convention: Convention | None):
    """The FRF of ``--frf FILE`` (receptance), printing one line per note on how it was read.

    The notes (a detected separator or header, magnitude/phase columns, a conjugation for
    ``--convention minus``) go to stderr, so that the results on stdout stay the same.
    """
    from chatterlab.io import load_frf

    loaded = load_frf(path, convention=convention)
    for note in loaded.notes:
        print(f"{path}: {note}", file=sys.stderr)
    return loaded.frf


def cut_for_measured_frf(
    frf,
    *,
    c0: float,
    factor: float | None,
    beta_deg: float | None,
    normal: str | None,
    tangent: str | None,
    source: str,
):
    """The :class:`~chatterlab.process.OrthogonalCut` of ``lobes --frf`` on a 1×1, 2×2 or 3×3 point FRF.

    * 1×1: ``G_y = factor · G`` with ``factor = sin β`` for ``--beta`` (the force projected on the
      measured normal; the cross terms are unknown).
    * n×n: ``--normal`` names the channel along the chip-thickness normal n; with ``--beta``,
      ``--tangent`` the channel along the cutting speed t (default: the other one of a 2×2), and
      ``G_y = nᵀ G f`` with ``f = cos β·t + sin β·n`` — cross terms included.  Without ``--beta``,
      ``G_y = factor · G_nn``.
    """
    import numpy as np

    from chatterlab.errors import ConfigError
    from chatterlab.io import driving_point_channel
    from chatterlab.process import OrthogonalCut

    if beta_deg is not None and not 0.0 < beta_deg < 180.0:
        raise ConfigError(f"--beta: expected an angle strictly between 0 and 180 degrees, got {beta_deg:g}")
    n_out, n_in = frf.values.shape[:2]
    if (n_out, n_in) == (1, 1):
        if tangent is not None:
            raise ConfigError(
                f"--tangent: {source} holds one response; the cross terms need the 2×2 FRF of the "
                "normal and tangent directions (a UFF file)"
            )
        if normal is not None:
            driving_point_channel(frf, normal, "--normal", source)
        along_normal = 1.0 if factor is None else factor
        if beta_deg is not None:
            along_normal = float(np.sin(np.radians(beta_deg)))
        return OrthogonalCut.single(c0, factor=along_normal)
    channels = [name for name in frf.outputs if name in frf.inputs]
    if normal is None:
        raise ConfigError(
            f"{source}: holds {n_out}×{n_in} responses (driving-point channels {channels}); give --normal CHANNEL "
            "(the chip-thickness direction) and, for the cross terms, --beta DEG and --tangent CHANNEL (the "
            "cutting-speed direction)"
        )
    n = driving_point_channel(frf, normal, "--normal", source)
    if beta_deg is None:
        if tangent is not None:
            raise ConfigError("--tangent: goes with --beta (the force angle from the tangent)")
        return OrthogonalCut.single(c0, factor=1.0 if factor is None else factor, direction=n)
    if tangent is None:
        others = [c for c in channels if c != n]
        if len(others) != 1:
            raise ConfigError(
                f"--tangent: {source} has {len(channels)} channels {channels}; name the one along the cutting speed"
            )
        t = others[0]
    else:
        t = driving_point_channel(frf, tangent, "--tangent", source)
    if t == n:
        raise ConfigError(f"--tangent: {t!r} is the --normal channel; the tangent is the cutting-speed direction")
    return OrthogonalCut.from_beta(c0, beta_deg, normal=n, tangent=t, directions=(n, t))
