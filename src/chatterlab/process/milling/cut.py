"""The milling cut: cutting-force coefficients, engagement, and the directional coefficients.

The chip of tooth j is ``h_j = Δ_j sin φ_j + u_r(φ_j)ᵀ (q(t) − q(t − τ_j))`` with the radial unit vector
``u_r(φ) = (sin φ, cos φ)`` in (x, y) (conventions in :mod:`chatterlab.process.milling.tool`).  Its
static part (:meth:`MillingCut.static_chip`) has the table advance ``Δ_j = f_z N pitch_j / 2π`` while
tooth j follows tooth j−1 (:attr:`MillingCut.feed_advance`): the feed per revolution ``N f_z`` shared
out by pitch angle, ``f_z`` for every tooth of a uniform pitch.  The tooth
force on the tool per unit axial depth, ``K_t h`` against the cutting speed and ``K_r h`` inward, is
``F_j = a · H(φ_j) · h_j`` in direction only: the *directional matrix* of one tooth

    H(φ) = b(φ) u_r(φ)ᵀ,   b(φ) = (−K_t cos φ − K_r sin φ,  K_t sin φ − K_r cos φ),      (N/m²)

so the linear regenerative force is ``F(t) = a Σ_j g(φ_j) H(φ_j) (q(t) − q(t − τ_j))`` with g = 1 while
the tooth is in the cut, ``φ_start ≤ φ mod 2π ≤ φ_exit``.  Entrywise, ``½K_t·a_xx(φ)`` … of Altintas &
Budak (1995), eq. 5, i.e. ``H = A + C cos 2φ + S sin 2φ`` with constant matrices (:func:`_harmonic_parts`);
its integrals over any angle interval are exact, which gives the zero-order (ZOA) average, the Fourier
coefficients of the multi-frequency method and the helix average in closed form.

References: Y. Altintas, E. Budak, *Analytical prediction of stability lobes in milling*, CIRP Annals
44 (1995) 357–362; E. Budak, Y. Altintas, *Analytical prediction of chatter stability in milling*,
J. Dyn. Sys. Meas. Control 120 (1998) 22–36; T. Insperger, G. Stépán, *Semi-discretization for
time-delay systems*, Springer (2011), ch. 5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chatterlab import _validation as v
from chatterlab.dynamics import FRF, StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process.milling.tool import MillingTool

__all__ = ["MillingCut"]

MODES = ("down", "up", "slot")
_SLOT_RTOL = 1e-9


def _harmonic_parts(kt: float, kr: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matrices A, C, S (each 2×2, N/m²) of ``H(φ) = A + C cos 2φ + S sin 2φ``."""
    a = 0.5 * np.array([[-kr, -kt], [kt, -kr]])
    c = 0.5 * np.array([[kr, -kt], [-kt, -kr]])
    s = 0.5 * np.array([[-kt, -kr], [-kr, kt]])
    return a, c, s


@dataclass(frozen=True, eq=False)
class MillingCut:
    """A regenerative milling cut with a :class:`MillingTool`.

    Parameters
    ----------
    tool : MillingTool
        The cutter.
    kt : float
        Tangential cutting-force coefficient K_t, N/m² (> 0); e.g. 6·10⁸ N/m² (600 N/mm²) for steel.
    kr : float
        Radial (normal) cutting-force coefficient K_r = K_n, N/m² (≥ 0); Altintas's ratio is kr/kt.
    radial_depth : float
        Radial depth of cut a_e, m, 0 < a_e ≤ D.
    mode : {"down", "up", "slot"}
        Down (climb) milling — the tooth exits at φ = π —, up (conventional) milling — it enters at
        φ = 0 —, or slotting (a_e = D, 0 … π).
    ka : float
        Axial cutting-force coefficient K_a, N/m² (≥ 0, default 0); the time domain's axial force.
        The (x, y) stability methods do not use it.
    feed_per_tooth : float
        Feed per tooth f_z, m (≥ 0, default 0): the mean table advance per tooth, N f_z per
        revolution; the static chip of the time domain (:meth:`static_chip`).
    directions : tuple of two str
        The model's direction labels of the feed axis x and of the normal axis y, in this order.
    """

    tool: MillingTool
    kt: float
    kr: float
    radial_depth: float
    mode: str = "down"
    ka: float = 0.0
    feed_per_tooth: float = 0.0
    directions: tuple[str, str] = ("x", "y")

    def __post_init__(self) -> None:
        if not isinstance(self.tool, MillingTool):
            raise ModelError(f"tool: expected a MillingTool, got {type(self.tool).__name__}")
        kt = v.positive_scalar(self.kt, "kt", "N/m²")
        kr = v.nonnegative_scalar(self.kr, "kr", "N/m²")
        ka = v.nonnegative_scalar(self.ka, "ka", "N/m²")
        fz = v.nonnegative_scalar(self.feed_per_tooth, "feed_per_tooth", "m")
        ae = v.positive_scalar(self.radial_depth, "radial_depth", "m")
        diameter = self.tool.diameter
        if self.mode not in MODES:
            raise ModelError(f"mode: expected one of {', '.join(MODES)}, got {self.mode!r}")
        if ae > diameter * (1 + _SLOT_RTOL):
            raise ModelError(f"radial_depth: a_e = {ae:.6g} m is larger than the tool diameter D = {diameter:.6g} m")
        if self.mode == "slot" and abs(ae - diameter) > _SLOT_RTOL * diameter:
            raise ModelError(f"radial_depth: slotting needs a_e = D = {diameter:.6g} m, got {ae:.6g} m")
        dirs = tuple(str(d) for d in self.directions)
        if len(dirs) != 2 or dirs[0] == dirs[1]:
            raise ModelError(f"directions: expected two different labels (feed x, normal y), got {list(dirs)}")
        for name, value in (("kt", kt), ("kr", kr), ("ka", ka), ("radial_depth", min(ae, diameter))):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "feed_per_tooth", fz)
        object.__setattr__(self, "directions", dirs)

    def __repr__(self) -> str:
        return (
            f"MillingCut({self.mode}, a_e/D {self.immersion:.3g}, K_t {self.kt * 1e-6:.4g} N/mm², "
            f"K_r {self.kr * 1e-6:.4g} N/mm², {self.tool!r})"
        )

    @property
    def immersion(self) -> float:
        """Radial immersion a_e / D (dimensionless)."""
        return self.radial_depth / self.tool.diameter

    @property
    def engagement(self) -> tuple[float, float]:
        """Start and exit angles (φ_start, φ_exit) of a tooth in the cut, rad, within [0, π]."""
        ratio = min(self.immersion, 1.0)
        if self.mode == "slot" or ratio >= 1.0:
            return 0.0, math.pi
        if self.mode == "up":
            return 0.0, math.acos(1.0 - 2.0 * ratio)
        return math.acos(2.0 * ratio - 1.0), math.pi

    @property
    def feed_advance(self) -> np.ndarray:
        """Table advance Δ_j = f_z N pitch_j / 2π while tooth j follows tooth j−1, m, shape (teeth,).

        Tooth j removes what the table moved since the tooth before it passed, so a variable pitch
        shares the feed per revolution N f_z out unequally; a uniform pitch gives f_z to every tooth.
        """
        return self.feed_per_tooth * self.tool.teeth * self.tool.pitch / (2.0 * math.pi)

    def static_chip(self, angle) -> np.ndarray:
        """Static (feed) chip thickness h_j = Δ_j sin φ of each tooth in the cut (no window), m.

        The one definition of the nominal chip, used by the time domain
        (:func:`chatterlab.simulation.simulate_milling`) as the surface the feed leaves.

        Parameters
        ----------
        angle : float or array_like
            Tooth angle φ, rad: one angle for every tooth, or the angles of each, shape (teeth, ...).

        Returns
        -------
        ndarray, shape (teeth,) or (teeth, ...)
            ``feed_advance[j] · sin φ``, m.
        """
        phi = np.asarray(angle, dtype=float)
        advance = self.feed_advance
        if phi.ndim:
            advance = advance.reshape((-1,) + (1,) * (phi.ndim - 1))
        return advance * np.sin(phi)

    def directional_matrix(self, angle) -> np.ndarray:
        """H(φ) of one tooth *in* the cut (no window), N/m², shape (..., 2, 2).

        Parameters
        ----------
        angle : float or array_like
            Tooth angle φ, rad.
        """
        phi = np.asarray(angle, dtype=float)
        a, c, s = _harmonic_parts(self.kt, self.kr)
        two = 2.0 * phi[..., None, None]
        return a + c * np.cos(two) + s * np.sin(two)

    def _antiderivative(self, phi: np.ndarray) -> np.ndarray:
        """P(φ) with P' = H (no window), shape (..., 2, 2)."""
        a, c, s = _harmonic_parts(self.kt, self.kr)
        p = phi[..., None, None]
        return a * p + c * (0.5 * np.sin(2.0 * p)) - s * (0.5 * np.cos(2.0 * p))

    def _windowed_antiderivative(self, phi: np.ndarray) -> np.ndarray:
        """W(φ) = ∫_0^φ g(φ') H(φ') dφ' for any real φ (the window repeats every 2π), shape (..., 2, 2)."""
        start, exit_ = self.engagement
        revolutions = np.floor(phi / (2.0 * np.pi))
        rest = np.clip(phi - 2.0 * np.pi * revolutions, start, exit_)
        p_start = self._antiderivative(np.asarray(start))
        per_revolution = self._antiderivative(np.asarray(exit_)) - p_start
        return revolutions[..., None, None] * per_revolution + self._antiderivative(rest) - p_start

    def integrated_matrix(self, angle_from, angle_to) -> np.ndarray:
        """∫ g(φ) H(φ) dφ of one tooth from ``angle_from`` to ``angle_to`` (exact), N·rad/m², shape (..., 2, 2).

        Parameters
        ----------
        angle_from, angle_to : float or array_like
            Tooth angles bounding the interval, rad (broadcast together).
        """
        lo, hi = np.broadcast_arrays(np.asarray(angle_from, dtype=float), np.asarray(angle_to, dtype=float))
        return self._windowed_antiderivative(hi) - self._windowed_antiderivative(lo)

    def tooth_matrices(self, spindle_angle, *, axial_depth: float | None = None) -> np.ndarray:
        """Directional matrix of every tooth at spindle angle φ (tooth 0's angle), N/m², shape (..., teeth, 2, 2).

        Zero for a tooth out of the cut.  With a helix and ``axial_depth`` a, the matrix is the
        average over the depth, ``(1/ψ) ∫_{φ_j−ψ}^{φ_j} g H dφ'`` with ψ = 2 a tan(helix)/D (exact),
        so the force of tooth j is ``a · H_j · (q(t) − q(t − τ_j))``.

        Parameters
        ----------
        spindle_angle : float or array_like
            Angle of tooth 0, φ = Ω t, rad.
        axial_depth : float, optional
            Axial depth of cut a, m; needed only for a helical tool.
        """
        phi = np.asarray(spindle_angle, dtype=float)[..., None] + self.tool.tooth_angles
        lag = self._lag(axial_depth)
        if lag == 0.0:
            start, exit_ = self.engagement
            rest = np.mod(phi, 2.0 * np.pi)
            inside = (rest >= start) & (rest <= exit_)
            return np.where(inside[..., None, None], self.directional_matrix(phi), 0.0)
        return self.integrated_matrix(phi - lag, phi) / lag

    def mean_directional_matrix(self) -> np.ndarray:
        """Average over a revolution of Σ_j g H(φ_j): the ZOA matrix, N/m², shape (2, 2).

        The mean force per unit depth and unit regenerative displacement,
        ``(N/2π) ∫_{φ_start}^{φ_exit} H dφ`` = ``½ K_t (N/2π) [α]`` of Altintas & Budak (1995), eq. 9.
        Independent of the pitch and the helix.
        """
        start, exit_ = self.engagement
        return self.tool.teeth / (2.0 * np.pi) * self.integrated_matrix(start, exit_)

    def fourier_coefficients(self, harmonics: int, *, axial_depth: float | None = None) -> np.ndarray:
        """Fourier coefficients of Σ_j g H(φ_j) at the tooth-passing frequency NΩ, N/m², shape (2r+1, 2, 2).

        Entry k + r is ``c_k = (N/2π) ∫_{φ_start}^{φ_exit} H(φ) e^{−i k N φ} dφ`` (times the helix
        factor ``(1 − e^{−i k N ψ}) / (i k N ψ)``), k = −r … r, so that
        ``Σ_j g H(φ_j(t)) = Σ_k c_k e^{i k N Ω t}``; entry r is the ZOA matrix.  Uniform pitch only
        (variable pitch: :meth:`tooth_fourier_coefficients`).

        Parameters
        ----------
        harmonics : int
            Highest harmonic r (≥ 0).
        axial_depth : float, optional
            Axial depth of cut a, m; needed only for a helical tool.
        """
        if not self.tool.uniform_pitch:
            raise ModelError(
                "fourier_coefficients: the tool has a variable pitch; use tooth_fourier_coefficients "
                "(per tooth, at the spindle frequency)"
            )
        k = np.arange(-_harmonics(harmonics), _harmonics(harmonics) + 1)
        teeth = self.tool.teeth
        return teeth / (2.0 * np.pi) * self._fourier_integrals(k * teeth, self._lag(axial_depth))

    def tooth_fourier_coefficients(self, harmonics: int, *, axial_depth: float | None = None) -> np.ndarray:
        """Fourier coefficients of each tooth's g H(φ_j) at the spindle frequency Ω, N/m², shape (teeth, 2r+1, 2, 2).

        Entry [j, k + r] is ``(1/2π) e^{i k θ_j} ∫ g H(φ) e^{−i k φ} dφ`` (times the helix factor), so that
        ``g H(φ_j(t)) = Σ_k c_{j,k} e^{i k Ω t}``; for variable pitch, where each tooth has its own delay.

        Parameters
        ----------
        harmonics : int
            Highest harmonic r of the spindle frequency (≥ 0).
        axial_depth : float, optional
            Axial depth of cut a, m; needed only for a helical tool.
        """
        k = np.arange(-_harmonics(harmonics), _harmonics(harmonics) + 1)
        one_tooth = self._fourier_integrals(k, self._lag(axial_depth)) / (2.0 * np.pi)
        shift = np.exp(1j * np.outer(self.tool.tooth_angles, k))
        return shift[:, :, None, None] * one_tooth[None]

    def _fourier_integrals(self, m: np.ndarray, lag: float) -> np.ndarray:
        """∫_{φ_start}^{φ_exit} H(φ) e^{−i m φ} dφ for integer m (times the helix factor), shape (m.size, 2, 2)."""
        start, exit_ = self.engagement

        def exp_integral(order: np.ndarray) -> np.ndarray:
            # ∫ e^{−i·order·φ} dφ over the engagement, exact also for order = 0.
            order = order.astype(float)
            safe = np.where(order == 0, 1.0, order)
            value = (np.exp(-1j * safe * exit_) - np.exp(-1j * safe * start)) / (-1j * safe)
            return np.where(order == 0, exit_ - start, value)

        a, c, s = _harmonic_parts(self.kt, self.kr)
        e0, em, ep = exp_integral(m), exp_integral(m - 2), exp_integral(m + 2)
        # cos 2φ = (e^{2iφ} + e^{−2iφ})/2, sin 2φ = (e^{2iφ} − e^{−2iφ})/(2i)
        integral = a * e0[:, None, None] + c * (0.5 * (em + ep))[:, None, None] + s * ((em - ep) / 2j)[:, None, None]
        if lag > 0.0:
            safe = np.where(m == 0, 1.0, m.astype(float))
            factor = np.where(m == 0, 1.0, (1.0 - np.exp(-1j * safe * lag)) / (1j * safe * lag))
            integral = integral * factor[:, None, None]
        return integral

    def _lag(self, axial_depth: float | None) -> float:
        if self.tool.helix_deg == 0.0:
            return 0.0
        if axial_depth is None:
            raise ModelError(
                "axial_depth: a helical tool's directional matrices depend on the depth of cut; give it, m"
            )
        return self.tool.lag_angle(axial_depth)

    def channels(self, point: str | None) -> tuple[str, str]:
        """FRF channel names of the cut's (x, y) directions at ``point`` (bare directions if None).

        Parameters
        ----------
        point : str or None
            Name of the tool point.
        """
        x, y = self.directions
        return (f"{point}.{x}", f"{point}.{y}") if point else (x, y)

    def tool_frf(self, frf: FRF, *, point: str | None = None) -> FRF:
        """The 2×2 tool-tip receptance in (x, y) order, m/N, shape (2, 2, n_freq).

        Parameters
        ----------
        frf : FRF
            Receptance holding the cut's channels (``point.x``, ``point.y`` or bare) as outputs and inputs.
        point : str or None
            Tool point of the channels (None: bare directions).
        """
        g = frf.to("receptance")
        names = self.channels(point)
        return g.select(outputs=names, inputs=names)

    def tool_state_space(self, model: Structure | StateSpace, *, point: str | None) -> StateSpace:
        """The model with the tool force (x, y) as inputs and the tool displacement (x, y) as outputs.

        Parameters
        ----------
        model : Structure or StateSpace
            Holds the cut's channels (``point.x``, ``point.y`` or bare) as force inputs (N) and
            displacement outputs (m); a state space must have no direct feed-through.
        point : str or None
            Tool point of the channels (None: bare directions; a Structure needs its point).
        """
        channels = list(self.channels(point))
        if isinstance(model, Structure):
            if point is None:
                raise ModelError("point: a Structure's cut needs the name of its tool point (e.g. 'tool')")
            return model.to_state_space(inputs=channels, outputs=channels)
        if isinstance(model, StateSpace):
            ss = model.select(inputs=channels, outputs=channels)
            if np.any(ss.D != 0):
                raise ModelError("model: the tool-point state space has a direct feed-through D ≠ 0")
            return ss
        raise ModelError(f"model: expected a Structure or a StateSpace, got {type(model).__name__}")


def _harmonics(value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise ModelError(f"harmonics: expected a whole number >= 0, got {value!r}")
    return int(value)
