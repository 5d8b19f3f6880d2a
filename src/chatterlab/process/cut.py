"""The orthogonal cut of the paper's Chapter II (assumptions 1–5, eqs. 1–2).

Conventions (fixed here, used everywhere):

* ``normal`` n — unit vector of the chip-thickness direction (the paper's y axis).  The tool
  removes material in ``-n``, so the chip thickness y_N of eq. 3 is negative while cutting.
* ``force`` f — unit vector of the cutting force on the tool.  Its magnitude is
  ``F = -C0 · b · y_N`` (eq. 1), positive while cutting: the cut pushes the tool along f.
* oriented FRF (eq. 2): ``G_y(jω) = factor · nᵀ G(jω) f`` with ``G`` the point receptance matrix
  in the cut's ``directions`` — the displacement along n per unit cutting force.
* the paper's angle β (assumption 4) is measured between F and the axis perpendicular to the
  normal, the *tangent* t (the cutting-speed axis, along the main cutting force):
  ``f = cos β · t + sin β · n``.  For a single FRF measured along n, the equivalent directional
  factor is ``sin β``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chatterlab import _validation as v
from chatterlab.dynamics import FRF
from chatterlab.errors import ModelError

__all__ = ["OrthogonalCut"]


@dataclass(frozen=True, eq=False)
class OrthogonalCut:
    """Regenerative orthogonal cut ``F = -C0 · b · y_N`` (eq. 1).

    Parameters
    ----------
    c0 : float
        Cutting force constant C0, N/m² (> 0); the paper's cross slide: 2·10⁹ N/m².
    normal : array_like, shape (n_directions,)
        Chip-thickness direction n in ``directions``, dimensionless (normalised here).
    force : array_like, shape (n_directions,)
        Cutting-force direction f in ``directions``, dimensionless (normalised here).
    directions : tuple of str
        Direction labels of the tool point that ``normal`` and ``force`` refer to.
    factor : float
        Extra directional factor multiplying G_y, dimensionless (default 1), e.g. for a single
        measured FRF.
    """

    c0: float
    normal: np.ndarray
    force: np.ndarray
    directions: tuple[str, ...] = ("y",)
    factor: float = 1.0

    def __post_init__(self) -> None:
        c0 = v.positive_scalar(self.c0, "c0", "N/m²")
        dirs = tuple(str(d) for d in self.directions)
        n = v.finite_array(self.normal, "normal", ndim=1)
        f = v.finite_array(self.force, "force", ndim=1)
        for name, vec in (("normal", n), ("force", f)):
            if vec.size != len(dirs):
                raise ModelError(f"{name}: expected {len(dirs)} components (directions {list(dirs)}), got {vec.size}")
            if np.linalg.norm(vec) == 0:
                raise ModelError(f"{name}: must not be the zero vector")
        if len(set(dirs)) != len(dirs):
            raise ModelError(f"directions: must be unique, got {list(dirs)}")
        factor = float(self.factor)
        if not np.isfinite(factor) or factor == 0:
            raise ModelError(f"factor: expected a finite non-zero number, got {self.factor!r}")
        push = factor * float(n @ f) / (np.linalg.norm(n) * np.linalg.norm(f))
        if push < 0:
            raise ModelError(
                f"force: the cut would pull the tool into the material (factor·n·f = {push:.3g} < 0); the "
                "cutting force pushes the tool along +n — check the sign of force, normal or factor"
            )
        object.__setattr__(self, "c0", c0)
        object.__setattr__(self, "normal", v.as_readonly(n / np.linalg.norm(n)))
        object.__setattr__(self, "force", v.as_readonly(f / np.linalg.norm(f)))
        object.__setattr__(self, "directions", dirs)
        object.__setattr__(self, "factor", factor)

    @classmethod
    def from_beta(
        cls,
        c0: float,
        beta_deg: float,
        *,
        normal: str,
        tangent: str,
        directions: Sequence[str],
    ) -> OrthogonalCut:
        """The paper's form: force at angle β from the tangent axis, ``f = cos β·t + sin β·n``.

        ``normal`` and ``tangent`` name two of ``directions``, e.g. grooving on the cross slide:
        ``normal="u", tangent="v", directions=("u", "v", "w")``.

        Parameters
        ----------
        c0 : float
            Cutting force constant C0, N/m².
        beta_deg : float
            Angle β of the force from the tangent axis, deg.
        normal, tangent : str
            Directions (of ``directions``) along the chip thickness and along the cutting speed.
        directions : sequence of str
            All direction labels of the tool point, in FRF channel order.
        """
        dirs = tuple(directions)
        for name, label in (("normal", normal), ("tangent", tangent)):
            if label not in dirs:
                raise ModelError(f"{name}: {label!r} is not one of the directions {list(dirs)}")
        if normal == tangent:
            raise ModelError("normal and tangent must be different directions")
        if not 0.0 < float(beta_deg) < 180.0:
            raise ModelError(f"beta_deg: expected an angle strictly between 0 and 180 degrees, got {beta_deg!r}")
        beta = np.radians(float(beta_deg))
        n = np.zeros(len(dirs))
        n[dirs.index(normal)] = 1.0
        f = np.sin(beta) * n
        f[dirs.index(tangent)] += np.cos(beta)
        return cls(c0, n, f, dirs)

    @classmethod
    def single(cls, c0: float, *, factor: float = 1.0, direction: str = "y") -> OrthogonalCut:
        """A cut on one measured FRF taken along the normal: ``G_y = factor · G``.

        Parameters
        ----------
        c0 : float
            Cutting force constant C0, N/m².
        factor : float
            Directional factor multiplying the measured FRF (dimensionless).
        direction : str
            Direction label of the FRF channel.
        """
        return cls(c0, np.array([1.0]), np.array([1.0]), (direction,), factor)

    def with_c0(self, c0: float) -> OrthogonalCut:
        """The same cut with the force constant ``c0``: only C0 is checked (the directions were).

        ``cut.with_c0(c0)`` equals ``dataclasses.replace(cut, c0=c0)`` without checking the
        direction vectors again — a parameter study that sweeps C0 builds one cut per point.

        Parameters
        ----------
        c0 : float
            Cutting force constant C0, N/m² (> 0).
        """
        out = object.__new__(OrthogonalCut)
        out.__dict__.update(self.__dict__, c0=v.positive_scalar(c0, "c0", "N/m²"))  # frozen: no setattr
        return out

    def channels(self, point: str | None) -> tuple[str, ...]:
        """FRF channel names of the cut's directions at ``point`` (bare directions if None).

        Parameters
        ----------
        point : str or None
            Name of the tool point.
        """
        return tuple(f"{point}.{d}" if point else d for d in self.directions)

    def oriented(self, frf: FRF, *, point: str | None = None) -> FRF:
        """Oriented receptance G_y (eq. 2) from a point FRF, shape (1, 1, n_freq).

        ``frf`` must hold the channels ``point.d`` (or ``d``) for every cut direction as outputs
        and inputs; a 1×1 FRF is accepted as is for a single-direction cut.

        Parameters
        ----------
        frf : FRF
            Point receptance, m/N, holding the cut's channels as outputs and inputs.
        point : str or None
            Tool point of the channels (None: bare directions).
        """
        g = frf.to("receptance")
        if len(self.directions) == 1 and g.values.shape[:2] == (1, 1):
            sub = g.values
        else:
            names = self.channels(point)
            sub = g.select(outputs=names, inputs=names).values
        gy = self.factor * np.einsum("o,oif,i->f", self.normal, sub, self.force)
        return FRF(g.freq_hz, gy[None, None, :], "receptance", ("oriented",), ("cutting force",))
