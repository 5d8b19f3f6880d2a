"""The 3-D Timoshenko beam element (2 nodes × 6 DOF) and straight or segmented beam meshes.

Local axes: ``x`` from node 1 to node 2, ``y`` and ``z`` the section's principal axes (see
:mod:`chatterlab.fe.section`).  Per node the DOFs are ``ux, uy, uz, rx, ry, rz``.

* Axial and torsion: linear interpolation, ``k = EA/L [1 -1; -1 1]``, ``m = ρAL/6 [2 1; 1 2]``
  (torsion with ``GJ`` and ``ρ Ip``).
* Bending in each principal plane: the interdependent interpolation of Friedman & Kosmatka, "An
  improved two-node Timoshenko beam finite element", Computers & Structures 47 (1993) 473–481 —
  cubic deflection and quadratic rotation that solve the static Timoshenko equations exactly.  With
  the shear parameter ``Φ = 12 E I / (κ G A L²)`` the stiffness is (Przemieniecki, *Theory of Matrix
  Structural Analysis*, 1968, ch. 5), for ``(v1, θ1, v2, θ2)`` with ``θ = dv/dx`` when ``Φ = 0``::

      k = E I / ((1 + Φ) L³) · [[ 12,        6L,  -12,        6L],
                                [ 6L, (4 + Φ)L²,  -6L, (2 - Φ)L²],
                                [-12,       -6L,   12,       -6L],
                                [ 6L, (2 - Φ)L²,  -6L, (4 + Φ)L²]]

  and the consistent mass ``m = ∫ (ρA N_vᵀN_v + ρI N_θᵀN_θ) dx`` (translational plus rotary
  inertia) is integrated exactly by 4-point Gauss quadrature.  ``Φ = 0`` (shear area ``None``) gives
  the Euler–Bernoulli element with rotary inertia.  In the x–z plane the rotation ``ry = −dw/dx``,
  which flips the signs of the coupling terms.

Convergence of the frequencies (consistent mass, so from above): O(h⁴) for slender beams; where shear
deformation matters O(h²), because the element's shear strain is constant along it.

Element matrices are rotated to global axes with ``k_g = Tᵀ k T``, ``T = diag(Λ, Λ, Λ, Λ)``, the rows
of ``Λ`` being the local axes in global coordinates.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from chatterlab import _validation as v
from chatterlab.errors import ModelError
from chatterlab.fe.model import FEModel
from chatterlab.fe.section import Material, Section

__all__ = ["beam", "beam_mesh", "element_matrices", "local_axes"]

_GAUSS_XI, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_GAUSS_XI = 0.5 * (_GAUSS_XI + 1.0)  # on [0, 1]
_GAUSS_W = 0.5 * _GAUSS_W
_AXIAL = np.array([[1.0, -1.0], [-1.0, 1.0]])
_LINEAR_MASS = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
# Local DOF indices of the 12-DOF element: axial, torsion, bending x–y (v, rz), bending x–z (w, ry).
_AXIAL_DOFS = [0, 6]
_TORSION_DOFS = [3, 9]
_PLANE_XY_DOFS = [1, 5, 7, 11]
_PLANE_XZ_DOFS = [2, 4, 8, 10]
_PLANE_XZ_SIGN = np.array([1.0, -1.0, 1.0, -1.0])


def _shear_parameter(E: float, inertia: float, G: float, shear_area: float | None, length: float) -> float:
    """``Φ = 12 E I / (κ G A L²)``; 0 for a section rigid in shear."""
    if shear_area is None:
        return 0.0
    return 12.0 * E * inertia / (G * shear_area * length**2)


def _bending_matrices(length: float, EI: float, phi: float, rho_area: float, rho_inertia: float):
    """Stiffness and consistent mass (4×4) of one bending plane, DOFs ``(v1, θ1, v2, θ2)``."""
    L = length
    k = (
        EI
        / ((1.0 + phi) * L**3)
        * np.array(
            [
                [12.0, 6.0 * L, -12.0, 6.0 * L],
                [6.0 * L, (4.0 + phi) * L**2, -6.0 * L, (2.0 - phi) * L**2],
                [-12.0, -6.0 * L, 12.0, -6.0 * L],
                [6.0 * L, (2.0 - phi) * L**2, -6.0 * L, (4.0 + phi) * L**2],
            ]
        )
    )
    Nv, Nt = bending_shape_functions(_GAUSS_XI, L, phi)
    m = L * (
        rho_area * np.einsum("q,iq,jq->ij", _GAUSS_W, Nv, Nv) + rho_inertia * np.einsum("q,iq,jq->ij", _GAUSS_W, Nt, Nt)
    )
    return k, m


def bending_shape_functions(xi: np.ndarray, length: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """Friedman–Kosmatka deflection and rotation shape functions, each shape (4, len(xi)).

    ``xi = x / L`` in [0, 1]; columns belong to ``(v1, θ1, v2, θ2)``; ``v = N_v · d``, ``θ = N_θ · d``.
    """
    xi = np.asarray(xi, dtype=float)
    L, c = length, 1.0 / (1.0 + phi)
    Nv = c * np.array(
        [
            2 * xi**3 - 3 * xi**2 - phi * xi + 1 + phi,
            L * (xi**3 - (2 + phi / 2) * xi**2 + (1 + phi / 2) * xi),
            -(2 * xi**3 - 3 * xi**2 - phi * xi),
            L * (xi**3 - (1 - phi / 2) * xi**2 - (phi / 2) * xi),
        ]
    )
    Nt = c * np.array(
        [
            6.0 / L * (xi**2 - xi),
            3 * xi**2 - (4 + phi) * xi + 1 + phi,
            -6.0 / L * (xi**2 - xi),
            3 * xi**2 - (2 - phi) * xi,
        ]
    )
    return Nv, Nt


def local_axes(start, end, orientation=None) -> np.ndarray:
    """Rotation ``Λ`` (3×3) whose rows are the local x, y, z axes of an element in global coordinates.

    ``orientation`` (3,) points roughly along local y: local y is its component perpendicular to the
    element axis.  Default: global y, or global z for an element parallel to global y.

    Parameters
    ----------
    start, end : array_like, shape (3,)
        End points, m.
    orientation : array_like, shape (3,), optional
        Direction roughly along local y (dimensionless); default global y, or global z for an
        element parallel to global y.
    """
    p1 = v.finite_array(start, "start", ndim=1)
    p2 = v.finite_array(end, "end", ndim=1)
    axis = p2 - p1
    length = float(np.linalg.norm(axis))
    if length == 0.0:
        raise ModelError(f"beam element from {p1.tolist()} to {p2.tolist()}: the two nodes coincide")
    ex = axis / length
    if orientation is None:
        ref = np.array([0.0, 1.0, 0.0]) if abs(ex[1]) < 1.0 - 1e-9 else np.array([0.0, 0.0, 1.0])
    else:
        ref = v.finite_array(orientation, "orientation", ndim=1)
        if ref.shape != (3,):
            raise ModelError(f"orientation: expected a 3-vector, got shape {ref.shape}")
    ey = ref - np.dot(ref, ex) * ex
    norm = float(np.linalg.norm(ey))
    if norm <= 1e-9 * max(float(np.linalg.norm(ref)), np.finfo(float).tiny):
        raise ModelError(
            f"orientation {ref.tolist()}: parallel to the element axis {ex.tolist()}; give a vector across the beam"
        )
    ey /= norm
    return np.vstack([ex, ey, np.cross(ex, ey)])


def element_matrices(
    start, end, section: Section, material: Material, *, orientation=None
) -> tuple[np.ndarray, np.ndarray]:
    """Global stiffness and consistent mass (12×12) of one Timoshenko element from ``start`` to ``end`` (m).

    Parameters
    ----------
    start, end : array_like, shape (3,)
        End points, m.
    section : Section
        Cross-section.
    material : Material
        Elastic material (E, G, ρ).
    orientation : array_like, shape (3,), optional
        Direction roughly along local y (dimensionless); default global y, or global z for an
        element parallel to global y.
    """
    axes = local_axes(start, end, orientation)
    L = float(np.linalg.norm(np.asarray(end, float) - np.asarray(start, float)))
    E, G, rho = material.E, material.G, material.rho
    # Both are derived in __post_init__ when not given: G from nu, Ip = Iy + Iz.
    assert G is not None and section.Ip is not None
    k = np.zeros((12, 12))
    m = np.zeros((12, 12))
    k[np.ix_(_AXIAL_DOFS, _AXIAL_DOFS)] = E * section.area / L * _AXIAL
    m[np.ix_(_AXIAL_DOFS, _AXIAL_DOFS)] = rho * section.area * L * _LINEAR_MASS
    k[np.ix_(_TORSION_DOFS, _TORSION_DOFS)] = G * section.J / L * _AXIAL
    m[np.ix_(_TORSION_DOFS, _TORSION_DOFS)] = rho * section.Ip * L * _LINEAR_MASS
    # x–y plane: deflection uy, rotation rz (θ = dv/dx), bending stiffness E Iz, shear along y.
    phi_y = _shear_parameter(E, section.Iz, G, section.shear_area_y, L)
    kb, mb = _bending_matrices(L, E * section.Iz, phi_y, rho * section.area, rho * section.Iz)
    k[np.ix_(_PLANE_XY_DOFS, _PLANE_XY_DOFS)] = kb
    m[np.ix_(_PLANE_XY_DOFS, _PLANE_XY_DOFS)] = mb
    # x–z plane: deflection uz, rotation ry = -dw/dx, bending stiffness E Iy, shear along z.
    phi_z = _shear_parameter(E, section.Iy, G, section.shear_area_z, L)
    kb, mb = _bending_matrices(L, E * section.Iy, phi_z, rho * section.area, rho * section.Iy)
    sign = np.outer(_PLANE_XZ_SIGN, _PLANE_XZ_SIGN)
    k[np.ix_(_PLANE_XZ_DOFS, _PLANE_XZ_DOFS)] = sign * kb
    m[np.ix_(_PLANE_XZ_DOFS, _PLANE_XZ_DOFS)] = sign * mb
    T = np.kron(np.eye(4), axes)
    return T.T @ k @ T, T.T @ m @ T


def beam(
    nodes_xyz,
    *,
    section: Section,
    material: Material,
    orientation=None,
    node_ids: Sequence[int] | None = None,
    sparse: bool = False,
) -> FEModel:
    """A beam of Timoshenko elements through consecutive nodes (straight or a polyline).

    Parameters
    ----------
    nodes_xyz : array_like, shape (n_nodes, 3)
        Node coordinates, m; element ``e`` joins nodes ``e`` and ``e + 1``.  At least two nodes.
    section : Section
        Constant cross-section (shear areas ``None`` for Euler–Bernoulli).
    material : Material
        Isotropic material.
    orientation : array_like, shape (3,), optional
        Approximate direction of every element's local y axis, dimensionless (see :func:`local_axes`);
        matters for sections with ``Iy ≠ Iz``.
    node_ids : sequence of int, optional
        Node ids, default ``1 … n_nodes``.
    sparse : bool
        Return ``M``, ``K`` as ``scipy.sparse.csr_array`` (for long meshes) instead of dense arrays.

    Returns
    -------
    FEModel
        ``M``, ``K`` of shape (6 n_nodes, 6 n_nodes), DOFs ordered node by node
        ``(id, 1) … (id, 6)``, node coordinates included.  No supports are applied: the free beam
        has six rigid-body modes.
    """
    xyz = v.finite_array(nodes_xyz, "nodes_xyz", ndim=2)
    if xyz.shape[1] != 3 or xyz.shape[0] < 2:
        raise ModelError(f"nodes_xyz: expected shape (n_nodes >= 2, 3), got {xyz.shape}")
    if not isinstance(section, Section):
        raise ModelError(f"section: expected a chatterlab.fe.Section, got {type(section).__name__}")
    if not isinstance(material, Material):
        raise ModelError(f"material: expected a chatterlab.fe.Material, got {type(material).__name__}")
    n_nodes = xyz.shape[0]
    ids = list(range(1, n_nodes + 1)) if node_ids is None else [int(i) for i in node_ids]
    if len(ids) != n_nodes:
        raise ModelError(f"node_ids: expected {n_nodes} ids (one per node), got {len(ids)}")
    if len(set(ids)) != n_nodes:
        repeated = sorted({i for i in ids if ids.count(i) > 1})
        raise ModelError(f"node_ids: node id(s) {repeated} repeated; a closed loop needs two beams sharing a node")
    n_elements = n_nodes - 1
    k_blocks = np.empty((n_elements, 12, 12))
    m_blocks = np.empty((n_elements, 12, 12))
    for e in range(n_elements):
        k_blocks[e], m_blocks[e] = element_matrices(xyz[e], xyz[e + 1], section, material, orientation=orientation)
    # Element e couples global rows 6e … 6e + 11; duplicate COO entries are summed on conversion.
    local = np.arange(12)
    rows = (6 * np.arange(n_elements)[:, None, None] + local[None, :, None]) * np.ones((1, 1, 12), dtype=int)
    cols = np.swapaxes(rows, 1, 2)
    n = 6 * n_nodes
    K = sp.coo_array((k_blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(n, n)).tocsr()
    M = sp.coo_array((m_blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(n, n)).tocsr()
    if not sparse:
        K, M = K.toarray(), M.toarray()
    dofs = tuple((node, dof) for node in ids for dof in range(1, 7))
    return FEModel(M, K, dofs, {node: xyz[i] for i, node in enumerate(ids)})


def beam_mesh(
    start,
    end,
    n_elements: int,
    section: Section,
    material: Material,
    *,
    orientation=None,
    first_node: int = 1,
    sparse: bool = False,
) -> FEModel:
    """A straight beam from ``start`` to ``end`` (m) in ``n_elements`` equal elements.

    Nodes are numbered ``first_node … first_node + n_elements`` from ``start``; see :func:`beam`.

    Parameters
    ----------
    start, end : array_like, shape (3,)
        End points, m.
    n_elements : int
        Number of equal elements.
    section : Section
        Cross-section.
    material : Material
        Elastic material (E, G, ρ).
    orientation : array_like, shape (3,), optional
        Direction roughly along local y (dimensionless); default global y, or global z for an
        element parallel to global y.
    first_node : int
        Id of the node at ``start``; the others follow.
    sparse : bool
        Sparse matrices.
    """
    if int(n_elements) != n_elements or n_elements < 1:
        raise ModelError(f"n_elements: expected an integer >= 1, got {n_elements!r}")
    p1 = v.finite_array(start, "start", ndim=1)
    p2 = v.finite_array(end, "end", ndim=1)
    xi = np.linspace(0.0, 1.0, int(n_elements) + 1)[:, None]
    ids = range(int(first_node), int(first_node) + int(n_elements) + 1)
    return beam(
        p1 + xi * (p2 - p1), section=section, material=material, orientation=orientation, node_ids=ids, sparse=sparse
    )
