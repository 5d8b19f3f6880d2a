"""The geometry of an assembly, computed once and shared by every assembly of the same geometry.

Of eq. 12, the constraint Jacobian ``J``, the connectors' deformation maps ``W`` (``K_c = Wᵀ k W``),
the markers' point maps ``P`` and the null-space basis ``N`` of the joints depend only on *where*
things are: the bodies' poses and coordinates (a flexible body's interface nodes), the positions,
directions and axes of the connectors and joints, a screw's lead, the markers and the kept
coordinates.  The element *values* — masses, inertias, a flexible body's matrices and damping,
the connectors' stiffness and damping — enter only ``M``, ``D``, ``K`` (eq. 12: ``M`` block-diagonal
from the bodies, ``Wᵀ k W`` and ``Wᵀ d W`` from the connectors), and ``Nᵀ (·) N`` after them.

A model rebuilt with a value changed (a sensitivity's central difference, a δ study, a sweep
point, ``Machine.with_value``) builds new, equal-geometry objects; :func:`geometry` finds their
geometry by its *key* — every geometric field of every part, floats by their exact bits — and
hands back the one computed before, so only the value-dependent products are formed again.  The
key is exact (no tolerance, no hash of a hash): two assemblies share a geometry only where each of
those numbers is the same, and then every matrix of ``linearize()`` is the one a build from
scratch gives, bit for bit (the same arrays enter the same products).
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from chatterlab._validation import as_readonly
from chatterlab.mechanics._constraints import Elimination, eliminate, redundant_rows
from chatterlab.mechanics.bodies import FlexibleBody, RigidBody
from chatterlab.mechanics.connectors import Bushing

if TYPE_CHECKING:
    from chatterlab.mechanics.assembly import Assembly

#: Fields of the parts that are element *values* (they enter M, D, K only), left out of the key.
#: A rigid body's centre of mass enters its M only (its attachment is its pose's, which defaults
#: to the centre of mass and is then in the key); a bushing's K and D enter through the components
#: they use (:func:`_part_key`).
_VALUE_FIELDS = {
    RigidBody: frozenset({"mass", "inertia", "com"}),
    FlexibleBody: frozenset({"reduction", "zeta", "damping"}),
}
_CONNECTOR_VALUE_FIELDS = frozenset({"k", "d", "d_per_k", "K", "D"})

#: Geometries kept (least recently used dropped): a sensitivity run or a study reuses a few.
CACHE_SIZE = 16
#: At most this many bytes of arrays kept over all of them (an FE-sized model's dense J and maps are large).
CACHE_BYTES = 256 * 2**20
_CACHE: OrderedDict[tuple, Geometry] = OrderedDict()
_LOCK = threading.Lock()


class Geometry:
    """What eq. 12 takes from the geometry of an assembly (module docstring); read-only arrays.

    Attributes
    ----------
    connector_maps : tuple of ndarray
        Each connector's deformation map ``W`` (n_rows, r), in the order of ``Assembly.parts()``.
    W, WT : scipy.sparse.csr_array, scipy.sparse.csc_array, or None
        The maps stacked (Σ n_rows, r) and their transpose (None without connectors).
    J : ndarray, shape (s, r)
        Constraint Jacobian (eq. 13), dimensionless per m or rad.
    constraints : tuple of str
        Labels of the rows of ``J``.
    redundant : tuple of int
        Redundant rows of ``J``.
    points : mapping of str to ndarray (n_directions, r)
        Each marker's displacement per coordinate.
    nbytes : int
        Bytes of its dense arrays (the bases of :meth:`elimination` added as they are formed).
    """

    def __init__(self, assembly: Assembly, attach: Callable) -> None:
        bodies, connectors, joints = assembly.parts()
        r = len(assembly.coordinates)
        self.connector_maps = tuple(as_readonly(c.terms(attach)[0]) for c in connectors)
        self.W = sp.csr_array(np.vstack(self.connector_maps)) if connectors else None
        self.WT = self.W.T if self.W is not None else None
        # Row and column of every entry of the block-diagonal stack of the connectors' k (and d),
        # the blocks' entries in row-major order: the pattern of scipy.sparse.block_diag.
        sizes = [W.shape[0] for W in self.connector_maps]
        starts = np.cumsum([0] + sizes[:-1])
        self._block_rows = np.concatenate([s + np.repeat(np.arange(n), n) for s, n in zip(starts, sizes)] or [[]])
        self._block_cols = np.concatenate([s + np.tile(np.arange(n), n) for s, n in zip(starts, sizes)] or [[]])
        self._n_rows = int(sum(sizes))
        rows: list[np.ndarray] = []
        labels: list[str] = []
        for joint in joints:
            Jj, lab = joint.rows(attach)
            rows.append(Jj)
            labels += lab
        self.J = as_readonly(np.vstack(rows) if rows else np.zeros((0, r)))
        self.constraints = tuple(labels)
        self._redundancy = redundant_rows(self.J)
        self.redundant = self._redundancy[0]
        self.points = {name: as_readonly(assembly._marker_matrix(m)) for name, m in assembly.points.items()}
        self._eliminations: dict[bool, Elimination] = {}
        self._lock = threading.Lock()
        self.nbytes = int(self.J.nbytes + sum(W.nbytes for W in self.connector_maps))

    def connector_sum(self, blocks: list[np.ndarray]) -> sp.sparray:
        """``Wᵀ diag(blocks) W`` (r × r, sparse): the connectors' stiffness (or damping) in ``q``.

        Parameters
        ----------
        blocks : list of ndarray
            Each connector's k (or d), (n_rows, n_rows), in the order of :attr:`connector_maps`.
        """
        assert self.W is not None and self.WT is not None
        data = np.concatenate([np.asarray(b, dtype=float).ravel() for b in blocks])
        diagonal = sp.csr_array((data, (self._block_rows, self._block_cols)), shape=(self._n_rows, self._n_rows))
        return self.WT @ diagonal @ self.W

    def elimination(self, preference: list[int], *, sparse: bool) -> Elimination:
        """The null-space basis of ``J`` (:func:`chatterlab.mechanics._constraints.eliminate`), once per form.

        ``preference`` is part of the key (the bodies' order, the joints and the kept coordinates).
        """
        with self._lock:
            if sparse not in self._eliminations:
                found = eliminate(self.J, preference, sparse=sparse, redundancy=self._redundancy)
                if not sparse:  # shared by every assembly of this geometry
                    found = dataclasses.replace(found, N=as_readonly(found.N))
                    self.nbytes += found.N.nbytes
                self._eliminations[sparse] = found
            return self._eliminations[sparse]


def geometry(assembly: Assembly, attach: Callable) -> Geometry:
    """The geometry of ``assembly``: the one computed before for an equal key, else computed now."""
    key = geometry_key(assembly)
    with _LOCK:
        found = _CACHE.get(key)
        if found is not None:
            _CACHE.move_to_end(key)
            return found
    computed = Geometry(assembly, attach)
    with _LOCK:
        found = _CACHE.setdefault(key, computed)
        _CACHE.move_to_end(key)
        while len(_CACHE) > CACHE_SIZE or (len(_CACHE) > 1 and sum(g.nbytes for g in _CACHE.values()) > CACHE_BYTES):
            _CACHE.popitem(last=False)
        return found


def geometry_key(assembly: Assembly) -> tuple:
    """Every geometric number of ``assembly`` (module docstring), exact, as a hashable tuple."""
    bodies, connectors, joints = assembly.parts()
    return (
        assembly.coordinates,
        assembly.keep,
        tuple(_part_key(b, _VALUE_FIELDS.get(type(b), frozenset())) for b in bodies),
        tuple(_part_key(c, _CONNECTOR_VALUE_FIELDS) for c in connectors),
        tuple(_part_key(j, frozenset()) for j in joints),
        tuple((name, _frozen(m)) for name, m in assembly.points.items()),
    )


def _part_key(part, values: frozenset) -> tuple:
    cls = type(part)
    names = _KEY_FIELDS.get((cls, values))
    if names is None:  # the geometric fields of this kind of part, once
        names = _KEY_FIELDS.setdefault(
            (cls, values), tuple(f.name for f in dataclasses.fields(part) if f.name not in values)
        )
    fields = tuple(_frozen(getattr(part, name)) for name in names)
    if isinstance(part, Bushing):  # its W has the rows of the components its K and D use
        fields += (tuple(np.flatnonzero(np.any(np.asarray(part.K) + np.asarray(part.D), axis=0))),)
    return (cls.__name__, fields)


_KEY_FIELDS: dict[tuple[type, frozenset], tuple[str, ...]] = {}


def _frozen(value) -> object:
    """``value`` as exact hashable data: arrays and floats by their bits, containers element-wise."""
    if value is None or isinstance(value, (str, int)):
        return value
    if isinstance(value, np.ndarray):
        return (value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, Mapping):
        return tuple((k, _frozen(x)) for k, x in value.items())
    if isinstance(value, (tuple, list)):
        return tuple(_frozen(x) for x in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__name__, tuple(_frozen(getattr(value, f.name)) for f in dataclasses.fields(value)))
    return value
