"""Nonlinear force elements of a time simulation: guideway friction and the regenerative cut.

Guideway friction (:class:`GuidewayFriction`) at one channel, velocity ``v`` along it::

    F(v) = −[F_C + (F_S − F_C)·exp(−(v/v_St)²)]·tanh(v/v_reg) − c_v·v,    F_C = μ N,  F_S = μ_S N,

the Stribeck curve (Armstrong-Hélouvry 1991) with the sign function regularised by ``tanh``.  With
``μ_S = μ`` it is smooth Coulomb friction; with ``μ_S > μ`` its falling branch drives stick–slip.
``F·v ≤ 0`` for every ``v``: the element can only dissipate energy.  Near ``v = 0`` it acts as a
viscous damper of slope ``F_S/v_reg + c_v`` — the stiffest thing an explicit step must resolve.

The regenerative cut (:class:`RegenerativeCut`, paper eqs. 1 and 4) on an
:class:`~chatterlab.process.OrthogonalCut`: with ``y(t) = nᵀ u_tool(t)`` the tool motion along the
cut normal, ``h`` the feed per revolution (the paper's ``y₀ = −h``) and ``T_d = 60/speed_rpm``::

    y_N(t) = −h + y(t) − s(t − T_d),        F = −C0·b·y_N  along f  (factor · f on the tool),

where ``s`` is the *surface* the tool left one revolution earlier, in the same coordinate as ``y``.
While the tool cuts, ``s(t) = y(t)`` and eq. 4 is recovered.  With loss of contact, the tool is
out of the cut when ``y_N ≥ 0``: no force acts, and the surface it passes stays the one of the
revolution before, advanced by the feed — the "surface memory" rule (Tlusty; Insperger &
Stépán 2011)::

    s(t) = min(y(t), s(t − T_d) + h).

Without loss of contact ``s = y`` always and the force may pull (the linear delay equation).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from chatterlab import _validation as v
from chatterlab.errors import ModelError
from chatterlab.process.cut import OrthogonalCut

__all__ = ["GuidewayFriction", "RegenerativeCut", "GRAVITY_M_S2"]

GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True, eq=False)
class GuidewayFriction:
    """Regularised Stribeck friction in a guideway, acting along one channel.

    Parameters
    ----------
    channel : str
        Where the force acts and whose velocity it opposes, e.g. ``"slide.u"``; the system must
        have it both as an input (force) and an output (displacement).
    normal_load_n : float
        Normal load N on the guideway, N (> 0).
    mu : float
        Coulomb (kinetic) friction coefficient μ (≥ 0, dimensionless).
    mu_static : float, optional
        Static (breakaway) coefficient μ_S ≥ μ, dimensionless; default μ (pure Coulomb, no
        Stribeck dip).
    stribeck_velocity_m_s : float
        Stribeck velocity v_St, m/s (> 0).
    regularization_velocity_m_s : float
        Velocity v_reg of the ``tanh`` regularisation of ``sign(v)``, m/s (> 0): below it the
        guideway "sticks" as a stiff viscous damper.
    viscous_n_s_m : float
        Viscous (lubricant) coefficient c_v, N·s/m (≥ 0).
    """

    channel: str
    normal_load_n: float
    mu: float
    mu_static: float | None = None
    stribeck_velocity_m_s: float = 1e-3
    regularization_velocity_m_s: float = 1e-4
    viscous_n_s_m: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.channel, str) or not self.channel:
            raise ModelError(f"channel: expected a channel name such as 'slide.u', got {self.channel!r}")
        object.__setattr__(self, "normal_load_n", v.positive_scalar(self.normal_load_n, "normal_load_n", "N"))
        mu = v.nonnegative_scalar(self.mu, "mu")
        mu_s = mu if self.mu_static is None else v.nonnegative_scalar(self.mu_static, "mu_static")
        if mu_s < mu:
            raise ModelError(f"mu_static: expected >= mu = {mu:g} (static friction is not below kinetic), got {mu_s:g}")
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "mu_static", mu_s)
        for name, unit in (("stribeck_velocity_m_s", "m/s"), ("regularization_velocity_m_s", "m/s")):
            object.__setattr__(self, name, v.positive_scalar(getattr(self, name), name, unit))
        object.__setattr__(self, "viscous_n_s_m", v.nonnegative_scalar(self.viscous_n_s_m, "viscous_n_s_m", "N·s/m"))

    @classmethod
    def from_preload(
        cls,
        channel: str,
        *,
        preload_n: float,
        mu: float,
        supported_mass_kg: float = 0.0,
        mu_static: float | None = None,
        stribeck_velocity_m_s: float = 1e-3,
        regularization_velocity_m_s: float = 1e-4,
        viscous_n_s_m: float = 0.0,
    ) -> GuidewayFriction:
        """Friction whose normal load is the gib preload plus the weight carried: ``N = P + m g``.

        Parameters
        ----------
        channel : str
            Channel ``"point.direction"`` of the sliding velocity and of the friction force.
        preload_n : float
            Gib preload, N (≥ 0).
        mu : float
            Coulomb friction coefficient μ (dimensionless, ≥ 0).
        supported_mass_kg : float
            Mass whose weight the guideway carries, kg.
        mu_static : float, optional
            Static coefficient μ_S ≥ μ (dimensionless); default μ.
        stribeck_velocity_m_s : float
            Stribeck velocity, m/s.
        regularization_velocity_m_s : float
            Velocity of the tanh regularization of the sign, m/s.
        viscous_n_s_m : float
            Viscous coefficient, N·s/m.
        """
        load = v.nonnegative_scalar(preload_n, "preload_n", "N") + GRAVITY_M_S2 * v.nonnegative_scalar(
            supported_mass_kg, "supported_mass_kg", "kg"
        )
        return cls(channel, load, mu, mu_static, stribeck_velocity_m_s, regularization_velocity_m_s, viscous_n_s_m)

    @property
    def coulomb_force_n(self) -> float:
        """F_C = μ N, N."""
        return self.mu * self.normal_load_n

    @property
    def static_force_n(self) -> float:
        """F_S = μ_S N, N."""
        assert self.mu_static is not None  # __post_init__ defaults it to mu
        return self.mu_static * self.normal_load_n

    @property
    def max_damping_n_s_m(self) -> float:
        """Largest slope |dF/dv| (at v = 0), N·s/m: ``F_S/v_reg + c_v``."""
        return self.static_force_n / self.regularization_velocity_m_s + self.viscous_n_s_m

    def force(self, velocity_m_s):
        """Friction force F(v), N, for a velocity (scalar or array), m/s.

        Parameters
        ----------
        velocity_m_s : float or array_like
            Sliding velocity, m/s.
        """
        vel = np.asarray(velocity_m_s, dtype=float)
        level = self.coulomb_force_n + (self.static_force_n - self.coulomb_force_n) * np.exp(
            -((vel / self.stribeck_velocity_m_s) ** 2)
        )
        return -level * np.tanh(vel / self.regularization_velocity_m_s) - self.viscous_n_s_m * vel

    def force_law(self) -> Callable[[float], float]:
        """F(v) for one velocity (a float), as :meth:`force` — the fast form for a step loop."""
        f_c, dip = self.coulomb_force_n, self.static_force_n - self.coulomb_force_n
        v_st, v_reg, c_v = self.stribeck_velocity_m_s, self.regularization_velocity_m_s, self.viscous_n_s_m

        def law(vel: float) -> float:
            return -(f_c + dip * math.exp(-((vel / v_st) ** 2))) * math.tanh(vel / v_reg) - c_v * vel

        return law


@dataclass(frozen=True, eq=False)
class RegenerativeCut:
    """The regenerative orthogonal cut (eq. 4) with optional loss of contact.

    Parameters
    ----------
    cut : OrthogonalCut
        C0, normal n, force direction f, directions, factor.
    width_m : float
        Chip width b, m (> 0).
    speed_rpm : float
        Spindle (workpiece) speed, rev/min (> 0); delay ``T_d = 60/speed_rpm`` s.
    feed_m : float
        Feed per revolution h = −y₀, m (≥ 0); the nominal chip thickness.
    point : str
        Tool point whose channels ``point.direction`` carry the cut.
    loss_of_contact : bool
        True: no force while ``y_N ≥ 0`` and the surface-memory rule; False: the linear delay
        equation (the force may pull).
    interpolation : {"linear", "cubic"}
        How ``s(t − T_d)`` is read between stored samples.
    """

    cut: OrthogonalCut
    width_m: float
    speed_rpm: float
    feed_m: float = 0.0
    point: str = "tool"
    loss_of_contact: bool = True
    interpolation: Literal["linear", "cubic"] = "linear"

    def __post_init__(self) -> None:
        if not isinstance(self.cut, OrthogonalCut):
            raise ModelError(f"cut: expected an OrthogonalCut, got {type(self.cut).__name__}")
        object.__setattr__(self, "width_m", v.positive_scalar(self.width_m, "width_m", "m"))
        object.__setattr__(self, "speed_rpm", v.positive_scalar(self.speed_rpm, "speed_rpm", "rev/min"))
        object.__setattr__(self, "feed_m", v.nonnegative_scalar(self.feed_m, "feed_m", "m"))
        if self.interpolation not in ("linear", "cubic"):
            raise ModelError(f"interpolation: expected 'linear' or 'cubic', got {self.interpolation!r}")
        object.__setattr__(self, "loss_of_contact", bool(self.loss_of_contact))

    @property
    def delay_s(self) -> float:
        """T_d = 60/speed_rpm, s."""
        return 60.0 / self.speed_rpm

    @property
    def stiffness_n_m(self) -> float:
        """Cutting stiffness C0·b, N/m (force per unit chip thickness)."""
        return self.cut.c0 * self.width_m

    @property
    def channels(self) -> tuple[str, ...]:
        """The tool channels ``point.direction`` of the cut's directions."""
        return self.cut.channels(self.point)


def delay_weights(delay_steps: float, interpolation: str) -> tuple[int, np.ndarray]:
    """Stencil reading ``s(t_k − T_d)`` from stored samples: ``Σ_j w_j s[k − lag − j]``.

    ``delay_steps = T_d/h``.  Linear: two samples around ``t_k − T_d``; cubic: four (Lagrange).
    Returns the lag of the newest sample used and the weights, newest first.
    """
    p = int(np.floor(delay_steps))
    theta = delay_steps - p  # t_k − T_d = t_{k−p} − θ h
    if interpolation == "linear":
        return p, np.array([1.0 - theta, theta])
    # Lagrange cubic through s[k−p+1], s[k−p], s[k−p−1], s[k−p−2] (abscissae +1, 0, −1, −2 steps)
    x = -theta
    nodes = np.array([1.0, 0.0, -1.0, -2.0])
    w = np.ones(4)
    for i in range(4):
        for j in range(4):
            if i != j:
                w[i] *= (x - nodes[j]) / (nodes[i] - nodes[j])
    return p - 1, w
