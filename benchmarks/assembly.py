"""Benchmark: assemble and linearize a ~1,000-DOF multibody model, then its 20 lowest modes (issue 3, item 8).

The model: a chain of 50 rigid bodies joined by 6×6 bushings, every tenth one also on a prismatic
guide, and 4 Craig–Bampton beams (60 Timoshenko elements each, 2 interface nodes + 165
fixed-interface modes) clamped to the chain and tied to the frame at their tips.

Timed in the same run:

* assembly: ``Assembly(...)`` + ``linearize()`` (matrices, Jacobian, null-space elimination);
* the 20 lowest undamped modes by shift-invert Lanczos, ``scipy.sparse.linalg.eigsh(K, M, sigma=0)``
  on the sparse reduced matrices;
* the same 20 modes from a dense solution of the same matrices, ``scipy.linalg.eigh(K, M)`` (all
  eigenvalues, and the ``subset_by_index`` variant);

and prints the times, the ratios and the largest relative difference of the 20 frequencies.

    .venv/bin/python benchmarks/assembly.py [--rigid 50] [--flexible 4] [--modes 165]

On a shared 2-core machine run it with ``OPENBLAS_NUM_THREADS=1``: with more BLAS threads than idle
cores the dense factorizations slow down several-fold (and so do the ratios' denominators).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from chatterlab.fe import Material, Section, beam_mesh, craig_bampton
from chatterlab.mechanics import Assembly, Bushing, FlexibleBody, Marker, Prismatic, Rigid, RigidBody, _geometry


def build(n_rigid: int, n_flexible: int, n_modes: int) -> Assembly:
    """The benchmark machine (see the module docstring)."""
    steel = Material.steel()
    section = Section.solid_circle(0.05, nu=steel.nu)
    K6 = np.diag([2e8, 2e8, 2e8, 2e5, 2e5, 2e5])
    bodies, connectors, joints = [], [], []
    for i in range(n_rigid):
        x = 0.1 * i
        bodies.append(RigidBody(f"b{i}", 5.0 + 0.1 * i, (x, 0.0, 0.0), np.diag([0.02, 0.03, 0.04])))
        previous = "frame" if i == 0 else f"b{i - 1}"
        connectors.append(Bushing(f"k{i}", previous, f"b{i}", (x - 0.05, 0.0, 0.0), K6, 1e-5 * K6))
        if i % 10 == 5:
            joints.append(Prismatic(f"guide{i}", "frame", f"b{i}", (x, 0.0, 0.0), axis=(0.0, 0.0, 1.0)))
    for j in range(n_flexible):
        host = (j + 1) * n_rigid // (n_flexible + 1)
        root = np.array([0.1 * host, 0.0, 0.0])
        fe = beam_mesh(root, root + (0.0, 1.2, 0.0), 60, section, steel)
        red = craig_bampton(fe, [1, 61], n_modes)
        bodies.append(FlexibleBody(f"beam{j}", red, zeta=0.02, nodes=dict(fe.nodes)))
        joints.append(Rigid(f"clamp{j}", f"b{host}", f"beam{j}", root))
        connectors.append(Bushing(f"tip{j}", "frame", f"beam{j}", root + (0.0, 1.2, 0.0), 0.1 * K6))
    points = {"tool": Marker(f"b{n_rigid - 1}", (0.1 * (n_rigid - 1), 0.0, 0.0))}
    return Assembly(bodies, connectors, joints, points)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rigid", type=int, default=50)
    parser.add_argument("--flexible", type=int, default=4)
    parser.add_argument("--modes", type=int, default=165, help="fixed-interface modes per beam")
    parser.add_argument("--count", type=int, default=20, help="lowest modes to compute")
    args = parser.parse_args()

    t_reduce, assembly = timed(lambda: build(args.rigid, args.flexible, args.modes))
    t_equations, equations = timed(assembly.equations)

    # From scratch: an assembly keeps the geometry (J, connector maps, N) that equations() computed.
    def again() -> Assembly:  # a new assembly of the same parts
        a = assembly
        return Assembly(a.bodies, a.connectors, a.joints, a.points, a.elements, a.keep)

    _geometry._CACHE.clear()
    t_assemble, structure = timed(again().linearize)
    t_values, _ = timed(again().linearize)  # its geometry found by its key
    summary_rows = equations.J.shape[0]
    n = structure.n_dof
    print(
        f"model: {args.rigid} rigid + {args.flexible} Craig–Bampton bodies, r = {len(assembly.coordinates)} "
        f"coordinates, {summary_rows} constraint rows, {n} DOFs"
    )
    print(f"FE meshing + Craig–Bampton reduction: {t_reduce:8.3f} s")
    print(f"equations (M, D, K, J of eq. 12):     {t_equations:8.3f} s")
    print(f"linearize (+ elimination, Structure): {t_assemble:8.3f} s")
    print(f"linearize again, its geometry kept:    {t_values:8.3f} s (a rebuild with other values)")

    # Above SPARSE_MIN_COORDINATES the Structure is sparse: dense copies for the dense solvers.
    K, M = (A.toarray() if sp.issparse(A) else np.asarray(A) for A in (structure.K, structure.M))
    Ks, Ms = sp.csc_array(K), sp.csc_array(M)
    print(f"reduced K: {Ks.nnz / n**2:.1%} non-zero")
    k = args.count

    def lanczos():
        vals = spla.eigsh(Ks, k=k, M=Ms, sigma=0.0, which="LM", return_eigenvectors=False)
        return np.sort(vals)

    t_sparse, lam_sparse = timed(lanczos)
    t_dense_all, lam_all = timed(lambda: sla.eigh(K, M, eigvals_only=True)[:k])
    t_dense_sub, lam_sub = timed(lambda: sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, k - 1]))
    f_sparse = np.sqrt(lam_sparse) / (2 * np.pi)
    f_dense = np.sqrt(lam_all) / (2 * np.pi)
    print(f"{k} lowest modes, shift-invert Lanczos (eigsh):   {t_sparse:8.3f} s")
    print(
        f"{k} lowest modes, dense eigh, all eigenvalues:    {t_dense_all:8.3f} s   ratio {t_dense_all / t_sparse:6.1f}x"
    )
    print(
        f"{k} lowest modes, dense eigh, subset_by_index:    {t_dense_sub:8.3f} s   ratio {t_dense_sub / t_sparse:6.1f}x"
    )
    diff = np.max(np.abs(f_sparse - f_dense) / f_dense)
    diff_sub = np.max(np.abs(np.sqrt(lam_sub) / (2 * np.pi) - f_dense) / f_dense)
    print(f"largest relative difference of the {k} frequencies: Lanczos {diff:.2e}, dense subset {diff_sub:.2e}")
    print("lowest frequencies [Hz]: " + ", ".join(f"{f:.1f}" for f in f_sparse[:8]) + ", …")


if __name__ == "__main__":
    main()
