"""Natural frequencies, damping ratios and mode shapes for any viscous damping (paper eqs. 23–24).

The roots λ of ``det(λ²M + λD + K) = 0`` come in complex pairs ``λ = -α ± jβ`` (under-damped
modes) or are real (over-damped roots, e.g. of heavily damped guideways).  For a pair:

* undamped natural frequency ``ω_n = |λ|`` — reported as ``freq_hz = ω_n/2π``;
* damping ratio ``ζ = α/|λ|``;
* damped natural frequency ``β`` — the paper's ``Ω₀ = β/2π`` (eq. 24), ``damped_freq_hz``.

Roots that are zero up to rounding, at most two per null vector of the stiffness, are rigid-body
roots (see :func:`_zero_roots`; the band-limited path counts them the same way,
:mod:`chatterlab.dynamics._rigid`).

A Structure of more than :data:`~chatterlab.dynamics.band_limited.BAND_LIMITED_MIN_DOF` DOFs (or
``method="band"``) gets only the roots in a band, ``|λ|/2π ≤ freq_max_hz`` (default: the
:data:`~chatterlab.dynamics.band_limited.DEFAULT_BAND_MODES` lowest modes), by sparse shift-invert
Arnoldi; :attr:`Modes.freq_max_hz` says up to where the list is complete.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np

from chatterlab import _repr
from chatterlab._lazy import lazy_module
from chatterlab._threads import small_blas
from chatterlab.dynamics._eigen import eig, first_order, state_count
from chatterlab.dynamics._rigid import RIGID_TOL
from chatterlab.dynamics.band_limited import DEFAULT_BAND_MODES, band_roots, takes_band
from chatterlab.dynamics.bordered import BorderedStructure
from chatterlab.dynamics.statespace import StateSpace
from chatterlab.dynamics.structure import Structure
from chatterlab.errors import ModelError

linalg = lazy_module("scipy.linalg")  # imported at first use (chatterlab._lazy)

__all__ = ["Modes", "modes"]


@dataclass(frozen=True, eq=False)
class Modes:
    """Result of :func:`modes`, under-damped modes ascending by natural frequency.

    Attributes
    ----------
    freq_hz : ndarray, shape (n_modes,)
        Undamped natural frequencies ``|λ|/2π``, Hz.
    damped_freq_hz : ndarray, shape (n_modes,)
        Damped natural frequencies ``Im λ/2π`` (paper eq. 24), Hz.
    zeta : ndarray, shape (n_modes,)
        Damping ratios ``-Re λ/|λ|``.
    eigenvalues : ndarray, shape (n_modes,), complex
        The roots ``λ`` with positive imaginary part, rad/s.
    shapes : ndarray, shape (n_coordinates, n_modes), complex
        Mode shapes in the system's coordinates (DOFs of a Structure, outputs of a StateSpace),
        each scaled so that its largest component is 1 (dimensionless).
    coordinates : tuple of str
        Labels of the rows of ``shapes``.
    point_shapes : mapping of str to ndarray (n_directions, n_modes)
        Mode shapes at the structure's named points, scaled as ``shapes`` (dimensionless; empty
        for a StateSpace).
    overdamped_roots : ndarray, shape (n_real,)
        Real non-zero roots, rad/s, ascending by magnitude.
    n_rigid_body : int
        Number of zero roots (two per free rigid-body motion without a damper).
    max_real_part : float
        Largest real part among non-zero roots, 1/s.
    stable : bool
        True when every root has a negative real part (a free-floating system is not).
    freq_max_hz : float
        Every root with ``|λ|/2π`` up to this frequency is listed, Hz: ``inf`` for the dense path,
        the band's top for the band-limited one.
    """

    freq_hz: np.ndarray
    damped_freq_hz: np.ndarray
    zeta: np.ndarray
    eigenvalues: np.ndarray
    shapes: np.ndarray
    coordinates: tuple[str, ...]
    overdamped_roots: np.ndarray
    n_rigid_body: int
    max_real_part: float
    stable: bool
    point_shapes: Mapping[str, np.ndarray] = field(default_factory=dict)
    freq_max_hz: float = float("inf")

    def __repr__(self) -> str:
        state = "stable" if self.stable else f"unstable (max Re λ {self.max_real_part:.4g} 1/s)"
        rigid = f", {self.n_rigid_body} rigid-body" if self.n_rigid_body else ""
        band = f", all up to {self.freq_max_hz:.6g} Hz" if np.isfinite(self.freq_max_hz) else ""
        return (
            f"Modes({self.freq_hz.size} modes {_repr.span(self.freq_hz, 'Hz')}{band}, "
            f"ζ {_repr.span(self.zeta, '%', 100.0, '.3g')}{rigid}, {len(self.coordinates)} coordinates, {state})"
        )

    def __len__(self) -> int:
        return self.freq_hz.size

    def to_dict(self) -> dict:
        """Plain-Python summary (JSON-ready)."""
        return {
            "freq_hz": self.freq_hz.tolist(),
            "damped_freq_hz": self.damped_freq_hz.tolist(),
            "zeta": self.zeta.tolist(),
            "overdamped_roots_per_s": self.overdamped_roots.tolist(),
            "n_rigid_body": self.n_rigid_body,
            "max_real_part_per_s": self.max_real_part,
            "stable": self.stable,
            "complete_up_to_hz": self.freq_max_hz if np.isfinite(self.freq_max_hz) else None,
        }

    def plot(self, ax=None):
        """Damping ratio (%) against natural frequency (Hz); returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        ax.stem(self.freq_hz, 100.0 * self.zeta)
        ax.set_xlabel("natural frequency [Hz]")
        ax.set_ylabel("damping ratio [%]")
        ax.grid(True, alpha=0.3)
        return ax


def _normalise(shapes: np.ndarray) -> np.ndarray:
    if shapes.size == 0:
        return shapes
    idx = np.argmax(np.abs(shapes), axis=0)
    ref = shapes[idx, np.arange(shapes.shape[1])]
    ref = np.where(ref == 0, 1.0, ref)
    return shapes / ref


def _zero_roots(system: Structure | StateSpace, A: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Mask of the roots ``lam`` of the first-order matrix ``A`` that are rigid-body (zero) roots.

    A zero root needs a singular stiffness: each rigid-body motion (a null vector) gives at most two
    (a double root without a damper on it, one with).  Smallness alone is no test — a damper far
    above critical gives a genuine slow root ``λ ≈ -k/c`` of any size, while the rounding bound on
    |λ| grows with the highest frequency (with the mesh of an FE model).  So of the roots below the
    bound only the smallest ``2 × nullity`` count as zero roots.

    For a structure the bound is 1e-6 of its highest undamped frequency ``sqrt(max eig M⁻¹K)``,
    which heavy dampers do not inflate, and the rigid-body motions are its undamped frequencies
    below the same bound.  For a state space the bound is 1e-8 of the largest root (a double zero
    root is only found to about sqrt(eps)·|A|) and the motions are the null vectors of A (singular
    values at rounding level, 1e-14 of the largest).
    """
    out = np.zeros(lam.shape, dtype=bool)
    if not lam.size:
        return out
    if isinstance(system, Structure):
        omega_sq = np.abs(linalg.eigvalsh(system.K, system.M))
        bound_sq = RIGID_TOL**2 * float(np.max(omega_sq))
        bound, nullity = np.sqrt(bound_sq), int(np.count_nonzero(omega_sq <= bound_sq))
    else:
        bound = 1e-8 * float(np.max(np.abs(lam)))
        nullity = -1  # counted only when some root is small enough to need it
    candidates = np.flatnonzero(np.abs(lam) <= bound)
    if candidates.size and nullity < 0:
        sv = linalg.svdvals(A)
        nullity = int(np.count_nonzero(sv <= 1e-14 * sv[0]))
    keep = candidates[np.argsort(np.abs(lam[candidates]))][: 2 * max(nullity, 0)]
    out[keep] = True
    return out


def modes(
    system: Structure | StateSpace | BorderedStructure,
    *,
    method: Literal["auto", "dense", "band"] = "auto",
    freq_max_hz: float | None = None,
    n_modes: int = DEFAULT_BAND_MODES,
) -> Modes:
    """Modal analysis of a structure or a state space (eqs. 23–24).

    Works for non-proportional and very heavy damping: the roots are those of the well-scaled
    first-order matrix of :mod:`chatterlab.dynamics._eigen`, or for a large structure those in
    band by shift-invert Arnoldi on the same first-order form.

    Parameters
    ----------
    system : Structure, StateSpace or BorderedStructure
        The machine structure (M, D, K, dense or sparse), a state space (e.g. structure with drives)
        or a large FE structure with drives (:func:`chatterlab.drive.couple`), whose shapes are
        given in its outputs as a state space's.
    method : {"auto", "dense", "band"}
        ``"dense"``: every root; ``"band"`` (a supported Structure, a BorderedStructure): the roots
        with ``|λ|/2π ≤ freq_max_hz``; ``"auto"``: ``"band"`` above
        :data:`~chatterlab.dynamics.band_limited.BAND_LIMITED_MIN_DOF` DOFs and for a
        BorderedStructure, else ``"dense"``.
    freq_max_hz : float, optional
        ``"band"``: top of the band, Hz; default the band of the ``n_modes`` lowest modes.
    n_modes : int
        ``"band"`` without ``freq_max_hz``: number of lowest oscillating modes.

    Returns
    -------
    Modes
        Undamped and damped natural frequencies (Hz), damping ratios and shapes, in ascending
        frequency.

    Examples
    --------
    An SDOF oscillator of 500 Hz, ζ = 3 %: the damped frequency is f·√(1 − ζ²).

    >>> from chatterlab.dynamics import Structure
    >>> m = modes(Structure.from_modal([500.0], [0.03], k=[2e7]))
    >>> print(f"{m.freq_hz[0]:.2f} Hz, {m.damped_freq_hz[0]:.2f} Hz, zeta {m.zeta[0]:.3f}")
    500.00 Hz, 499.77 Hz, zeta 0.030
    """
    if method not in ("auto", "dense", "band"):
        raise ModelError(f"method: expected 'auto', 'dense' or 'band', got {method!r}")
    if method == "auto":
        method = "band" if takes_band(system) else "dense"
    if method == "band":
        if not isinstance(system, (Structure, BorderedStructure)):
            raise ModelError(f"method='band': applies to a Structure, got a {type(system).__name__}")
        return _band_modes(system, freq_max_hz, n_modes)
    if isinstance(system, BorderedStructure):
        system = system.to_state_space()
    if isinstance(system, Structure) and system.is_sparse:
        system = system.dense()
    with small_blas(state_count(system)):
        return _modes(system)


def _band_modes(system: Structure | BorderedStructure, freq_max_hz: float | None, n_modes: int) -> Modes:
    roots = band_roots(system, freq_max_hz=freq_max_hz, n_modes=n_modes)
    lam, phi, top_hz = roots.lam, roots.vectors, roots.omega_cut / (2.0 * np.pi)
    pair = lam.imag > 0
    lam_p = lam[pair]
    if isinstance(system, BorderedStructure):  # in the outputs, q' = λq: as modes() of its state space
        n = system.n_dof
        q, z = phi[:n, pair], phi[2 * n :, pair]
        shapes = _normalise(system.C_q @ q + (system.C_v @ q) * lam_p + system.C_z @ z)
        return _band_result(system.outputs, {}, lam, lam_p, shapes, top_hz, roots.n_rigid)
    shapes = _normalise(phi[:, pair])
    points = {name: p.matrix @ shapes for name, p in system.points.items()}
    return _band_result(system.dofs, points, lam, lam_p, shapes, top_hz, roots.n_rigid)


def _band_result(coordinates, points, lam, lam_p, shapes, top_hz, n_rigid: int) -> Modes:
    """``lam``: the non-zero roots in band (Im ≥ 0), ``n_rigid`` zero roots besides (as :func:`_modes`)."""
    pair = lam.imag > 0
    omega_n = np.abs(lam_p)
    max_re = float(np.max(lam.real)) if lam.size else (0.0 if n_rigid else -np.inf)
    return Modes(
        freq_hz=omega_n / (2 * np.pi),
        damped_freq_hz=lam_p.imag / (2 * np.pi),
        zeta=-lam_p.real / omega_n,
        eigenvalues=lam_p,
        shapes=shapes,
        coordinates=tuple(coordinates),
        overdamped_roots=np.sort(lam[~pair].real)[::-1],
        n_rigid_body=n_rigid,
        max_real_part=max_re,
        stable=bool(max_re < 0 and n_rigid == 0),
        point_shapes=MappingProxyType(points),
        freq_max_hz=top_hz,
    )


def _modes(system: Structure | StateSpace) -> Modes:
    fo = first_order(system, None, None)
    lam, V = eig(fo.A)
    rigid = _zero_roots(system, fo.A, lam)
    pair = (lam.imag > 0) & ~rigid
    real = (lam.imag == 0) & ~rigid
    order = np.argsort(np.abs(lam[pair]))
    lam_p = lam[pair][order]
    shapes = _normalise(fo.to_coordinates @ V[:, pair][:, order])
    omega_n = np.abs(lam_p)
    zeta = -lam_p.real / omega_n
    over = np.sort(lam[real].real)[::-1]
    nonzero = lam[~rigid]
    max_re = float(np.max(nonzero.real)) if nonzero.size else 0.0
    n_rigid = int(np.count_nonzero(rigid))
    if isinstance(system, Structure):
        coords = system.dofs
        pshapes = {name: p.matrix @ shapes for name, p in system.points.items()}
    else:
        coords = system.outputs
        pshapes = {}
    return Modes(
        freq_hz=omega_n / (2 * np.pi),
        damped_freq_hz=lam_p.imag / (2 * np.pi),
        zeta=zeta,
        eigenvalues=lam_p,
        shapes=shapes,
        coordinates=coords,
        overdamped_roots=over,
        n_rigid_body=n_rigid,
        max_real_part=max_re,
        stable=bool(max_re < 0 and n_rigid == 0),
        point_shapes=MappingProxyType(pshapes),
    )
