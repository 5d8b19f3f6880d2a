"""Linear second-order structure ``M q'' + D q' + K q = f`` (paper eq. 22) with named points.

A *point* maps the generalized coordinates ``q`` to displacements of a physical point in its
labelled directions: ``u_point = P @ q`` with ``P`` of shape ``(n_directions, n_dof)``.  A force
``F`` applied at the point in those directions enters as ``f = P.T @ F`` (virtual work), so the
point receptance is ``P G(jω) P.T`` with ``G`` from eq. 15.

Channels — the names of FRF inputs and outputs — are written ``"point.direction"`` (e.g.
``"tool.u"``) or are a bare DOF label.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab.dynamics._rigid import free_motion, rigid_motions_seen
from chatterlab.errors import ModelError

__all__ = ["Point", "Structure"]


@dataclass(frozen=True, eq=False)
class Point:
    """A physical point of a structure.

    Parameters
    ----------
    name : str
        Point name, e.g. ``"tool"``.
    directions : tuple of str
        Labels of the point's displacement directions, e.g. ``("u", "v", "w")``.
    matrix : ndarray, shape (n_directions, n_dof)
        Displacement of the point in each direction per unit of each generalized coordinate.
    """

    name: str
    directions: tuple[str, ...]
    matrix: np.ndarray

    def __post_init__(self) -> None:
        if not self.name or "." in self.name:
            raise ModelError(f"point name {self.name!r}: must be non-empty and contain no '.'")
        dirs = tuple(str(d) for d in self.directions)
        if len(set(dirs)) != len(dirs) or not dirs:
            raise ModelError(f"point {self.name!r}: directions must be unique and non-empty, got {dirs}")
        mat = v.finite_array(self.matrix, f"point {self.name!r} matrix", ndim=2)
        if mat.shape[0] != len(dirs):
            raise ModelError(
                f"point {self.name!r} matrix: expected {len(dirs)} rows (one per direction), got {mat.shape[0]}"
            )
        object.__setattr__(self, "directions", dirs)
        object.__setattr__(self, "matrix", v.as_readonly(mat))

    @classmethod
    def from_dofs(cls, name: str, dof_of_direction: Mapping[str, str], dofs: Sequence[str]) -> Point:
        """A point whose displacement in each direction is one DOF, e.g. ``{"x": "x1", "y": "y1"}``.

        Parameters
        ----------
        name : str
            Name of the point.
        dof_of_direction : mapping of str to str
            DOF label per direction label.
        dofs : sequence of str
            DOF labels of the structure, in matrix order.
        """
        index = {d: i for i, d in enumerate(dofs)}
        mat = np.zeros((len(dof_of_direction), len(dofs)))
        for row, (direction, dof) in enumerate(dof_of_direction.items()):
            if dof not in index:
                raise ModelError(f"point {name!r} direction {direction!r}: unknown DOF {dof!r}; DOFs are {list(dofs)}")
            mat[row, index[dof]] = 1.0
        return cls(name, tuple(dof_of_direction), mat)

    def row(self, direction: str) -> np.ndarray:
        """The row of :attr:`matrix` for ``direction``, shape (n_dof,).

        Parameters
        ----------
        direction : str
            One of :attr:`directions`.
        """
        try:
            return self.matrix[self.directions.index(direction)]
        except ValueError:
            raise ModelError(
                f"point {self.name!r}: unknown direction {direction!r}; expected one of {list(self.directions)}"
            ) from None


def _per_mode(value, name: str, n_modes: int) -> np.ndarray:
    """One value per mode: a scalar (the same for all) or an array of shape (n_modes,)."""
    arr = v.finite_array(value, name)
    if arr.ndim == 0:
        return np.full(n_modes, float(arr))
    if arr.shape != (n_modes,):
        raise ModelError(f"{name}: expected one value per mode ({n_modes}), got shape {arr.shape}")
    return arr.astype(float)


def _to_dense(mat: Any) -> np.ndarray:
    """A sparse matrix as a dense array."""
    return np.asarray(mat.toarray())


def _dense_matrices(M, D, K) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated read-only dense M, D, K (see :class:`Structure`)."""
    M = v.symmetric(v.square_matrix(M, "M"), "M")
    n = M.shape[0]
    if n == 0:
        raise ModelError("M: the structure has no degrees of freedom")
    D = v.symmetric(v.square_matrix(D, "D", n), "D")
    K = v.symmetric(v.square_matrix(K, "K", n), "K")
    v.positive_definite(M, "M")
    v.positive_semidefinite(D, "D")
    v.positive_semidefinite(K, "K")
    return v.as_readonly(M), v.as_readonly(D), v.as_readonly(K)


def _sparse_matrices(M, D, K):
    """Validated read-only CSR M, D, K: any of them sparse makes all three sparse (see :class:`Structure`)."""
    M = v.sparse_symmetric(M, "M")
    n = M.shape[0]
    if n == 0:
        raise ModelError("M: the structure has no degrees of freedom")
    D = v.sparse_symmetric(D, "D", n)
    K = v.sparse_symmetric(K, "K", n)
    v.sparse_positive_definite(M, "M")
    v.sparse_positive_definite(D, "D", semi=True)
    v.sparse_positive_definite(K, "K", semi=True)
    for mat in (M, D, K):
        for part in (mat.data, mat.indices, mat.indptr):
            part.setflags(write=False)
    return M, D, K


@dataclass(frozen=True, eq=False)
class Structure:
    """Mass, damping and stiffness matrices with DOF labels and named points.

    Parameters
    ----------
    M, D, K : ndarray or scipy.sparse matrix, shape (n_dof, n_dof)
        Mass (kg, kg·m²), viscous damping (N·s/m) and stiffness (N/m) matrices.  Validated:
        finite, symmetric, ``M`` positive definite, ``D`` and ``K`` positive semi-definite.  If
        any of them is sparse, all three are kept as read-only ``scipy.sparse.csr_array`` (FE
        models of 10⁴–10⁶ DOFs; definiteness checked by one sparse factorization each) and
        :func:`~chatterlab.dynamics.modes` / :func:`~chatterlab.dynamics.frf` take the
        band-limited path of :mod:`chatterlab.dynamics.band_limited` above its size threshold.
    dofs : tuple of str
        One unique label per generalized coordinate.
    points : mapping of str to Point
        Named points; each point's matrix has ``n_dof`` columns.
    """

    M: np.ndarray
    D: np.ndarray
    K: np.ndarray
    dofs: tuple[str, ...] = ()
    points: Mapping[str, Point] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"Structure({len(self.dofs)} DOFs {_repr.names(self.dofs)}; "
            f"{len(self.points)} points {_repr.names(list(self.points))})"
        )

    def __post_init__(self) -> None:
        if any(v.is_sparse(mat) for mat in (self.M, self.D, self.K)):
            M, D, K = _sparse_matrices(self.M, self.D, self.K)
        else:
            M, D, K = _dense_matrices(self.M, self.D, self.K)
        n = M.shape[0]
        dofs = tuple(str(d) for d in self.dofs) if self.dofs else tuple(f"q{i + 1}" for i in range(n))
        if len(dofs) != n:
            raise ModelError(f"dofs: expected {n} labels (one per row of M), got {len(dofs)}")
        if len(set(dofs)) != n:
            dup = sorted({d for d in dofs if dofs.count(d) > 1})
            raise ModelError(f"dofs: labels must be unique, repeated: {dup}")
        points: dict[str, Point] = {}
        for name, point in dict(self.points).items():
            if not isinstance(point, Point):
                raise ModelError(f"points[{name!r}]: expected a Point, got {type(point).__name__}")
            if point.matrix.shape[1] != n:
                raise ModelError(
                    f"point {name!r} matrix: expected {n} columns (one per DOF), got {point.matrix.shape[1]}"
                )
            points[name] = point
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "D", D)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dofs", dofs)
        object.__setattr__(self, "points", MappingProxyType(points))

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_matrices(
        cls,
        M,
        D,
        K,
        *,
        dofs: Sequence[str] | None = None,
        points: Mapping[str, Point] | None = None,
    ) -> Structure:
        """A structure from its matrices (eq. 22).

        Parameters
        ----------
        M, D, K : array_like, shape (n_dof, n_dof)
            Mass (kg), damping (N·s/m) and stiffness (N/m) matrices in the DOFs' SI units.
        dofs : sequence of str, optional
            DOF labels; default ``q1, q2, …``.
        points : mapping of str to Point, optional
            Named points (e.g. ``"tool"``) mapping DOFs to directions.
        """
        return cls(M, D, K, tuple(dofs or ()), dict(points or {}))

    @classmethod
    def from_modal(
        cls,
        freq_hz,
        zeta,
        *,
        k=None,
        m=None,
        mode_directions=None,
        directions: Sequence[str] = ("y",),
        point: str = "tool",
    ) -> Structure:
        """A structure from modal parameters at one point (the textbook / CutPro form).

        Mode ``r`` is an SDOF oscillator in modal coordinate ``q_r`` whose displacement at the point
        is ``u = d_r q_r``, with ``d_r`` the unit mode direction.  Its point receptance is
        ``d_r d_rᵀ / (k_r (1 - (ω/ω_r)² + 2jζ_r ω/ω_r))``.

        Parameters
        ----------
        freq_hz : array_like, shape (n_modes,)
            Undamped natural frequencies f_r, Hz.
        zeta : array_like, shape (n_modes,)
            Damping ratios ζ_r (fraction of critical).
        k, m : array_like, shape (n_modes,)
            Modal stiffness along the mode direction, N/m — or modal mass, kg (give exactly one).
        mode_directions : array_like, shape (n_modes, n_directions), optional
            Mode direction vectors in ``directions``, dimensionless (normalised here); default: all
            along the first.
        directions : sequence of str
            Direction labels of the point.
        point : str
            Name of the point.
        """
        f = v.finite_array(freq_hz, "freq_hz", ndim=1) if np.ndim(freq_hz) else v.finite_array([freq_hz], "freq_hz")
        n_modes = f.size
        if n_modes == 0:
            raise ModelError("freq_hz: at least one mode is required")
        if np.any(f <= 0):
            raise ModelError(f"freq_hz: natural frequencies must be > 0 Hz, got {f.tolist()}")
        z = _per_mode(zeta, "zeta", n_modes)
        if np.any(z < 0):
            raise ModelError(f"zeta: damping ratios must be >= 0, got {z.tolist()}")
        if (k is None) == (m is None):
            raise ModelError("from_modal: give exactly one of k (modal stiffness, N/m) or m (modal mass, kg)")
        omega = 2.0 * np.pi * f
        if k is not None:
            kk = _per_mode(k, "k", n_modes)
            if np.any(kk <= 0):
                raise ModelError(f"k: modal stiffnesses must be > 0 N/m, got {kk.tolist()}")
            mm = kk / omega**2
        else:
            mm = _per_mode(m, "m", n_modes)
            if np.any(mm <= 0):
                raise ModelError(f"m: modal masses must be > 0 kg, got {mm.tolist()}")
            kk = mm * omega**2
        dirs = tuple(directions)
        if mode_directions is None:
            vec = np.zeros((n_modes, len(dirs)))
            vec[:, 0] = 1.0
        else:
            vec = v.finite_array(mode_directions, "mode_directions")
            vec = np.atleast_2d(vec)
            if vec.shape != (n_modes, len(dirs)):
                raise ModelError(
                    f"mode_directions: expected shape ({n_modes}, {len(dirs)}) for {n_modes} modes in "
                    f"directions {list(dirs)}, got {vec.shape}"
                )
        norms = np.linalg.norm(vec, axis=1)
        if np.any(norms == 0):
            raise ModelError(f"mode_directions: mode {int(np.argmin(norms)) + 1} has a zero direction vector")
        vec = vec / norms[:, None]
        return cls._of_valid_modes(kk, mm, z, Point(point, dirs, vec.T))

    @classmethod
    def _of_valid_modes(cls, k: np.ndarray, m: np.ndarray, zeta: np.ndarray, point: Point) -> Structure:
        """The end of :meth:`from_modal`: modal stiffnesses k > 0 (N/m), masses m (kg), damping ratios
        ζ >= 0 (shape (n_modes,)) that the caller checked, and the point of unit mode directions."""
        c = 2.0 * zeta * np.sqrt(k * m)
        dofs = tuple(f"mode{r + 1}" for r in range(k.size))
        if np.all(np.isfinite(m) & np.isfinite(k) & np.isfinite(c) & (m > 0.0)):
            # Diagonal, with m_r > 0, c_r >= 0 and k_r > 0 checked: symmetric and definite by
            # construction, so the matrix checks of __post_init__ are skipped.
            return cls._of_valid_matrices(np.diag(m), np.diag(c), np.diag(k), dofs, {point.name: point})
        return cls(np.diag(m), np.diag(c), np.diag(k), dofs, {point.name: point})  # overflow: the checks name it

    @classmethod
    def _of_valid_matrices(cls, M, D, K, dofs: tuple[str, ...], points: dict[str, Point]) -> Structure:
        """A structure of dense matrices its caller built valid (finite, symmetric, M > 0, D, K >= 0),
        with unique DOF labels and points of ``len(dofs)`` columns: made read-only, not checked again."""
        out = object.__new__(cls)
        for name, mat in (("M", M), ("D", D), ("K", K)):
            object.__setattr__(out, name, v.as_readonly(mat))
        object.__setattr__(out, "dofs", dofs)
        object.__setattr__(out, "points", MappingProxyType(dict(points)))
        return out

    # ------------------------------------------------------------------ queries
    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def is_sparse(self) -> bool:
        """True when ``M``, ``D`` and ``K`` are held as ``scipy.sparse.csr_array``."""
        return v.is_sparse(self.M)

    def dense(self) -> Structure:
        """The same structure with dense ``M``, ``D``, ``K`` (itself if they are dense already)."""
        if not self.is_sparse:
            return self
        M, D, K = (_to_dense(mat) for mat in (self.M, self.D, self.K))
        return Structure(M, D, K, self.dofs, dict(self.points))

    def point(self, name: str) -> Point:
        """The point called ``name``.

        Parameters
        ----------
        name : str
            Name of a point of the structure.
        """
        try:
            return self.points[name]
        except KeyError:
            raise ModelError(f"unknown point {name!r}; the structure has {sorted(self.points)}") from None

    def channels(self) -> tuple[str, ...]:
        """All point channels ``"point.direction"``, in point order."""
        return tuple(f"{p.name}.{d}" for p in self.points.values() for d in p.directions)

    def selection(self, channels: Sequence[str]) -> np.ndarray:
        """Rows mapping q to the named channels, shape (len(channels), n_dof).

        A channel is ``"point.direction"`` or a DOF label.

        Parameters
        ----------
        channels : sequence of str
            ``"point.direction"`` channels or DOF labels.
        """
        rows = []
        index = {d: i for i, d in enumerate(self.dofs)}
        for ch in channels:
            if ch in index:
                row = np.zeros(self.n_dof)
                row[index[ch]] = 1.0
            elif "." in ch:
                name, direction = ch.split(".", 1)
                row = self.point(name).row(direction)
            else:
                raise ModelError(
                    f"unknown channel {ch!r}: expected 'point.direction' (points {sorted(self.points)}) or a DOF label"
                )
            rows.append(row)
        return np.array(rows, dtype=float).reshape(len(channels), self.n_dof)

    def rigid_motions_seen(self, force: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """The rigid-body motions that a cut (or an FRF's channels) sees, shape (n_dof, n_seen) (none: n_seen = 0).

        A cut sees a free motion when its receptance ``nᵀ G f`` grows without bound towards 0 Hz
        through it (:func:`chatterlab.dynamics._rigid.rigid_motions_seen`; dense matrices).

        Parameters
        ----------
        force, normal : ndarray, shape (n_dof,) or (n_dof, n_channels)
            The cut's force direction and normal as generalized rows (dimensionless), e.g.
            ``selection(channels).T @ cut.force`` — or an FRF's input and output rows,
            ``selection(inputs).T`` and ``selection(outputs).T``: seen when any pair sees them.
        """
        return rigid_motions_seen(self, force, normal)

    def motion_dofs(self, shapes: np.ndarray) -> str:
        """The DOFs that the motions ``shapes`` move, largest first: ``"U_rotor.rz, U_slide.x … (20 DOFs)"``.

        Parameters
        ----------
        shapes : ndarray, shape (n_dof, n_motions)
            Displacement shapes in this structure's DOFs (dimensionless).
        """
        return free_motion(self.dofs, shapes)

    def default_channels(self) -> tuple[str, ...]:
        """The point channels, or all DOFs if the structure has no points."""
        return self.channels() or self.dofs

    # ------------------------------------------------------------------ conversions
    def to_state_space(
        self,
        *,
        inputs: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
    ):
        """First-order form with state ``x = [q, q']``: forces at ``inputs``, displacements at ``outputs``.

        ``A = [[0, I], [-M⁻¹K, -M⁻¹D]]``, ``B = [[0], [M⁻¹ Pᵢᵀ]]``, ``C = [Pₒ, 0]``, ``D = 0``.

        Parameters
        ----------
        inputs, outputs : sequence of str, optional
            Force and displacement channels; default: every point channel.
        """
        from chatterlab.dynamics.statespace import StateSpace

        ins = tuple(inputs) if inputs is not None else self.default_channels()
        outs = tuple(outputs) if outputs is not None else self.default_channels()
        if self.is_sparse:
            return self.dense().to_state_space(inputs=ins, outputs=outs)
        n = self.n_dof
        Pin = self.selection(ins)
        Pout = self.selection(outs)
        Minv_K = np.linalg.solve(self.M, self.K)
        Minv_D = np.linalg.solve(self.M, self.D)
        Minv_P = np.linalg.solve(self.M, Pin.T)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_D]])
        B = np.vstack([np.zeros((n, len(ins))), Minv_P])
        C = np.hstack([Pout, np.zeros((len(outs), n))])
        states = self.dofs + tuple(f"d({d})/dt" for d in self.dofs)
        return StateSpace(A, B, C, np.zeros((len(outs), len(ins))), inputs=ins, outputs=outs, states=states)
