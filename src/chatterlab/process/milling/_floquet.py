"""The monodromy (Floquet) operator of a linear time-periodic delay equation with output feedback.

The equation, in the angle φ = Ω t (rad) of a spindle turning at Ω (rad/s), period Φ (rad):

    dx/dt = (A + B K_0(φ) C) x(t) + Σ_g B K_g(φ) C x(t − τ_g),        τ_g = θ_g / Ω,

x the n states, B the p inputs, C the r outputs y = C x; K_0, K_g (p × r) are periodic and vanish
outside the *active* segments of the period (a tooth in the cut).  Only the outputs are delayed, so
the map over one period acts on ``z = (x(0), y at the mesh nodes of the previous period that the
delays read)`` — of dimension n + r·(nodes) instead of n·(nodes); a free segment (no tooth in the
cut) is one exact step ``e^{A Δt}`` and needs no nodes at all, and with a variable pitch only the last
tooth's nodes are read from the previous revolution.

:class:`Mesh` holds the geometry (speed independent, in angle): the segments, the elements of the
active ones (edges at every non-smooth point of the coefficients), their nodes, and for every
collocation point and delay the interpolation weights of the delayed output on the nodes.  The two
kernels propagate the basis of z through one period, batched over cases (speeds, depths):

* :func:`sdm_monodromy` — first-order semi-discretisation (Insperger & Stépán 2004; Insperger,
  Stépán & Turi 2008): on each interval the coefficients are replaced by their exact averages, the
  delayed output by the line through its values at the interval ends, and the resulting ODE is
  solved exactly (one matrix exponential of an augmented matrix, Van Loan 1978).  Error O(h²).
* :func:`spectral_monodromy` — Chebyshev collocation on spectral elements (Khasawneh & Mann 2011;
  Butcher et al. 2004): the solution is a polynomial of degree q on each element, collocated at its
  Chebyshev–Lobatto points; errors fall exponentially with q where the coefficients are smooth.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chatterlab._lazy import lazy_module

linalg = lazy_module("scipy.linalg")  # imported at first use (chatterlab._lazy)

_EDGE_RTOL = 1e-9  # breakpoints closer than this fraction of the period are one edge
_INSIDE = 1e-9  # coefficients at an element's end nodes are taken this fraction inside it (one-sided)


def chebyshev_lobatto(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``s_j`` ascending on [−1, 1], j = 0…order, and the differentiation matrix (order+1, order+1)."""
    j = np.arange(order + 1)
    s = -np.cos(np.pi * j / order)
    c = np.where((j == 0) | (j == order), 2.0, 1.0) * (-1.0) ** j
    ds = s[:, None] - s[None, :]
    d = np.outer(c, 1.0 / c) / (ds + np.eye(order + 1))
    d -= np.diag(d.sum(axis=1))
    return s, d


def _barycentric_weights(nodes: np.ndarray, at: float) -> np.ndarray:
    """Lagrange interpolation weights of the polynomial through ``nodes`` evaluated at ``at``."""
    diff = at - nodes
    hit = np.flatnonzero(np.abs(diff) <= 1e-14 * max(1.0, float(np.ptp(nodes))))
    if hit.size:
        out = np.zeros(nodes.size)
        out[hit[0]] = 1.0
        return out
    w = 1.0 / np.prod(nodes[:, None] - nodes[None, :] + np.eye(nodes.size), axis=1)
    terms = w / diff
    return terms / terms.sum()


@dataclass(frozen=True, eq=False)
class Mesh:
    """Segments, elements and delayed-output interpolation of one period (angles in rad).

    Attributes
    ----------
    period : float
        Period Φ of the coefficients, rad.
    delays : ndarray, shape (G,)
        Delay angles θ_g, rad, each in (0, Φ].
    order : int
        Polynomial degree q on an element (1: the semi-discretisation's intervals).
    steps : tuple of (kind, value)
        The period in order: ``("free", Δφ)`` or ``("element", e)``.
    lo, hi : ndarray, shape (E,)
        Angles bounding each element.
    element_nodes : ndarray of int, shape (E, q + 1)
        Index of each element node in the node table (element ends are shared within a segment).
    n_nodes : int
        Nodes of the active segments (rows of the output table per period).
    node_angles : ndarray, shape (n_nodes,)
        Angle of each node.
    delayed : ndarray, shape (E, q + 1, G, 2·n_nodes)
        Interpolation rows: the delayed output ``y(φ − θ_g)`` at node k of element e is
        ``delayed[e, k, g] @ table``, the table holding the previous period's nodes
        (0 … n_nodes − 1), then this period's.
    history : ndarray of int
        The nodes whose previous-period outputs are read: the state of the period map (with a
        variable pitch only the last tooth's, the other teeth reading this period's own nodes).
    """

    period: float
    delays: np.ndarray
    order: int
    steps: tuple
    lo: np.ndarray
    hi: np.ndarray
    element_nodes: np.ndarray
    n_nodes: int
    node_angles: np.ndarray
    delayed: np.ndarray
    history: np.ndarray

    @classmethod
    def build(
        cls,
        period: float,
        delays,
        segments: list[tuple[float, float, bool]],
        breakpoints,
        *,
        max_step: float,
        order: int,
        halvings: int = 0,
    ) -> Mesh:
        """The mesh of ``segments`` (start, end, active) covering [0, period].

        Active segments are cut at ``breakpoints`` and into elements no longer than ``max_step``
        (rad; at most half the shortest delay, so a delayed point never falls in its own element),
        each then halved ``halvings`` times (an exact refinement by 2, for error estimates).
        """
        delays = np.asarray(delays, dtype=float)
        max_step = min(max_step, 0.5 * float(delays.min()))
        tol = _EDGE_RTOL * period
        bp = np.sort(np.asarray(breakpoints, dtype=float))
        steps: list[tuple[str, float | int]] = []
        lo: list[float] = []
        hi: list[float] = []
        element_nodes: list[np.ndarray] = []
        node_angles: list[float] = []
        s_ref, _ = chebyshev_lobatto(order) if order > 1 else (np.array([-1.0, 1.0]), None)
        for start, end, active in segments:
            if end - start <= tol:
                continue
            if not active:
                steps.append(("free", end - start))
                continue
            inner = bp[(bp > start + tol) & (bp < end - tol)]
            edges = np.concatenate([[start], inner, [end]])
            node_angles.append(start)
            for a, b in zip(edges[:-1], edges[1:], strict=True):
                pieces = max(1, math.ceil((b - a) / max_step - 1e-9)) * 2**halvings
                cuts = np.linspace(a, b, pieces + 1)
                for c0, c1 in zip(cuts[:-1], cuts[1:], strict=True):
                    base = len(node_angles) - 1
                    node_angles.extend(c0 + (s_ref[1:] + 1.0) * 0.5 * (c1 - c0))
                    element_nodes.append(base + np.arange(order + 1))
                    steps.append(("element", len(lo)))
                    lo.append(c0)
                    hi.append(c1)
        mesh_lo, mesh_hi = np.array(lo), np.array(hi)
        nodes = np.array(element_nodes, dtype=int).reshape(len(lo), order + 1)
        angles = np.array(node_angles)
        n_nodes = angles.size
        n_el, g = mesh_lo.size, delays.size
        delayed = np.zeros((n_el, order + 1, g, 2 * n_nodes))
        for e in range(n_el):
            for k in range(order + 1):
                for j, theta in enumerate(delays):
                    where = angles[nodes[e, k]] - theta
                    # the previous period (table rows 0…) or this one (rows n_nodes…); at the period's
                    # start both name the same instant, and only one of them may lie in an element
                    candidates = [(where + period, 0)] if where <= tol else []
                    candidates += [(max(where, 0.0), n_nodes)] if where >= -tol else []
                    for at, offset in candidates:
                        f = int(np.searchsorted(mesh_lo, at + tol, side="right")) - 1
                        if f < 0 or at > mesh_hi[f] + tol:
                            continue  # in a free segment
                        if offset and f >= e:
                            raise ValueError("mesh: a delayed point falls in its own element (elements too long)")
                        delayed[e, k, j, offset + nodes[f]] = _barycentric_weights(
                            angles[nodes[f]], min(max(at, mesh_lo[f]), mesh_hi[f])
                        )
                        break
        return cls(
            period=float(period),
            delays=delays,
            order=int(order),
            steps=tuple(steps),
            lo=mesh_lo,
            hi=mesh_hi,
            element_nodes=nodes,
            n_nodes=n_nodes,
            node_angles=angles,
            delayed=delayed,
            history=np.flatnonzero(np.any(delayed[..., :n_nodes] != 0.0, axis=(0, 1, 2))),
        )

    @property
    def n_elements(self) -> int:
        return self.lo.size

    def coefficient_angles(self) -> np.ndarray:
        """Where the spectral kernel evaluates K: nodes 1…q of each element, a hair inside it, shape (E, q)."""
        s, _ = chebyshev_lobatto(self.order)
        s = s[1:] * (1.0 - _INSIDE)
        return self.lo[:, None] + (s[None, :] + 1.0) * 0.5 * (self.hi - self.lo)[:, None]

    def dimension(self, n_states: int, n_outputs: int) -> int:
        """Dimension of the period map: n + r·(history nodes)."""
        return n_states + n_outputs * self.history.size


#: ``free(angle) -> e^{A·angle/Ω}`` per case, shape (cases, n, n): the flight of a free segment.
FreeFlight = Callable[[float], np.ndarray]


def free_flight(a_matrix: np.ndarray, omega: np.ndarray) -> FreeFlight:
    """The exact free-flight propagator of each case (no caching)."""
    return lambda angle: linalg.expm(a_matrix[None] * (angle / omega)[:, None, None])


def _start_period(mesh: Mesh, c: np.ndarray, dim: int, cases: int) -> tuple[np.ndarray, np.ndarray]:
    """Basis of x(0) (cases, n, dim) and the output table (cases, 2·n_nodes, r, dim)."""
    n, r = c.shape[1], c.shape[0]
    x = np.zeros((cases, n, dim))
    x[:, :, :n] = np.eye(n)
    table = np.zeros((cases, 2 * mesh.n_nodes, r, dim))
    for i, node in enumerate(mesh.history):
        table[:, node, :, n + i * r : n + (i + 1) * r] = np.eye(r)
    return x, table


def _finish_period(x: np.ndarray, table: np.ndarray, mesh: Mesh) -> np.ndarray:
    cases, _, dim = x.shape
    current = table[:, mesh.n_nodes + mesh.history].reshape(cases, -1, dim)
    return np.concatenate([x, current], axis=1)


def _delayed(table: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The delayed outputs ``rows @ table`` for interpolation rows (k, 2·n_nodes), shape (cases, k, r, dim)."""
    cases, size, r, dim = table.shape
    return (rows @ table.reshape(cases, size, r * dim)).reshape(cases, rows.shape[0], r, dim)


def sdm_monodromy(
    mesh: Mesh,
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    omega: np.ndarray,
    k0: np.ndarray,
    kg: np.ndarray,
    free: FreeFlight | None = None,
) -> np.ndarray:
    """First-order semi-discretisation of the period map, shape (cases, dim, dim).

    Parameters
    ----------
    mesh : Mesh
        Of order 1 (intervals).
    a, b, c : ndarray
        A (n, n) in 1/s, B (n, p), C (r, n).
    omega : ndarray, shape (cases,)
        dφ/dt, rad/s.
    k0, kg : ndarray, shape (cases, E, p, r) and (cases, E, G, p, r)
        Exact averages of K_0 and K_g over each interval.
    free : callable, optional
        Free-flight propagators (:func:`free_flight` by default; a cache across calls saves time).
    """
    n, p = b.shape
    r = c.shape[0]
    cases = omega.size
    dim = mesh.dimension(n, r)
    h = (mesh.hi - mesh.lo)[None, :] / omega[:, None]  # (cases, E) interval durations, s
    a_i = a + b @ k0 @ c
    aug = np.zeros((cases, mesh.n_elements, n + 2 * p, n + 2 * p))
    aug[..., :n, :n] = a_i * h[..., None, None]
    aug[..., :n, n : n + p] = b * h[..., None, None]
    aug[..., n : n + p, n + p :] = np.eye(p) * h[..., None, None]
    big = linalg.expm(aug)
    phi = big[..., :n, :n]
    g0 = big[..., :n, n : n + p]
    g1 = big[..., :n, n + p :] / h[..., None, None]
    w_start = (g0 - g1)[:, :, None] @ kg  # (cases, E, G, n, r)
    w_end = g1[:, :, None] @ kg
    flight = free or free_flight(a, omega)
    x, table = _start_period(mesh, c, dim, cases)
    for kind, value in mesh.steps:
        if kind == "free":
            x = flight(float(value)) @ x
            continue
        e = int(value)
        node = mesh.element_nodes[e]
        table[:, mesh.n_nodes + node[0]] = c @ x
        nxt = phi[:, e] @ x
        for g in range(mesh.delays.size):
            y = _delayed(table, mesh.delayed[e, :, g])
            nxt += w_start[:, e, g] @ y[:, 0] + w_end[:, e, g] @ y[:, 1]
        x = nxt
        table[:, mesh.n_nodes + node[1]] = c @ x
    return _finish_period(x, table, mesh)


def spectral_monodromy(
    mesh: Mesh,
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    omega: np.ndarray,
    k0: np.ndarray,
    kg: np.ndarray,
    free: FreeFlight | None = None,
) -> np.ndarray:
    """Spectral-element (Chebyshev collocation) period map, shape (cases, dim, dim).

    Parameters
    ----------
    mesh : Mesh
        Of order q ≥ 2.
    a, b, c : ndarray
        A (n, n) in 1/s, B (n, p), C (r, n).
    omega : ndarray, shape (cases,)
        dφ/dt, rad/s.
    k0, kg : ndarray, shape (cases, E, q, p, r) and (cases, E, q, G, p, r)
        K_0 and K_g at :meth:`Mesh.coefficient_angles`.
    free : callable, optional
        Free-flight propagators (:func:`free_flight` by default).
    """
    n = a.shape[0]
    r = c.shape[0]
    q = mesh.order
    cases = omega.size
    dim = mesh.dimension(n, r)
    _, dmat = chebyshev_lobatto(q)
    scale = 2.0 * omega[:, None] / (mesh.hi - mesh.lo)[None, :]  # (cases, E): d/dt = scale · d/ds
    a_nodes = a + b @ k0 @ c  # (cases, E, q, n, n)
    bk = b @ kg  # B K_g at each node, (cases, E, q, G, n, r)
    eye = np.eye(n)
    d_inner = np.kron(dmat[1:, 1:], eye)  # (q n, q n)
    d_start = np.kron(dmat[1:, :1], eye)  # (q n, n)
    idx = np.arange(q)
    flight = free or free_flight(a, omega)
    x, table = _start_period(mesh, c, dim, cases)
    for kind, value in mesh.steps:
        if kind == "free":
            x = flight(float(value)) @ x
            continue
        e = int(value)
        node = mesh.element_nodes[e]
        table[:, mesh.n_nodes + node[0]] = c @ x
        lhs = (scale[:, e, None, None] * d_inner).reshape(cases, q, n, q, n)
        lhs[:, idx, :, idx, :] -= np.moveaxis(a_nodes[:, e], 1, 0)
        rhs = (-scale[:, e, None, None] * (d_start @ x)).reshape(cases, q, n, dim)
        for g in range(mesh.delays.size):
            y = _delayed(table, mesh.delayed[e, 1:, g])  # (cases, q, r, dim)
            rhs += bk[:, e, :, g] @ y
        sol = np.linalg.solve(lhs.reshape(cases, q * n, q * n), rhs.reshape(cases, q * n, dim))
        sol = sol.reshape(cases, q, n, dim)
        for k in range(q):
            table[:, mesh.n_nodes + node[k + 1]] = c @ sol[:, k]
        x = sol[:, -1]
    return _finish_period(x, table, mesh)
