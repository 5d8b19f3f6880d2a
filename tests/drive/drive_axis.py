"""Small hand-built feed axes for the drive tests.

The axis: motor rotor (angle θ, inertia J) — nut spring k_n with lead p — slide (mass m_s, DOF x)
— tool spring k_t — tool (mass m_t, DOF t)::

    θ ──[k_n on x - (p/2π)θ]── x ──[k_t on t - x]── t

Points: ``tool`` (direction u = t) and ``slide`` (direction u = x).
"""

from __future__ import annotations

import numpy as np

from chatterlab.drive import PMSM, Cascade, FeedDrive
from chatterlab.dynamics import Point, Structure

LEAD = 0.005  # m/rev
J_ROTOR = 1.2e-3  # kg·m², motor + screw
M_SLIDE = 40.0  # kg
M_TOOL = 5.0  # kg
K_NUT = 4.0e8  # N/m
K_TOOL = 2.0e8  # N/m
C_NUT = 2.0e3  # N·s/m
C_TOOL = 1.0e3  # N·s/m


def axis_matrices(*, k_nut=K_NUT, k_tool=K_TOOL):
    a = LEAD / (2 * np.pi)
    nut = np.array([[a * a, -a, 0], [-a, 1, 0], [0, 0, 0]])
    tool = np.array([[0, 0, 0], [0, 1, -1], [0, -1, 1.0]])
    M = np.diag([J_ROTOR, M_SLIDE, M_TOOL])
    return M, C_NUT * nut + C_TOOL * tool, k_nut * nut + k_tool * tool


def axis_structure(**kw) -> Structure:
    M, D, K = axis_matrices(**kw)
    dofs = ("rotor.rz", "slide.x", "tool.x")
    points = {
        "tool": Point("tool", ("u",), np.array([[0.0, 0.0, 1.0]])),
        "slide": Point("slide", ("u",), np.array([[0.0, 1.0, 0.0]])),
    }
    return Structure.from_matrices(M, D, K, dofs=dofs, points=points)


def clamped_structure() -> Structure:
    """The axis with the rotor held (its row and column removed)."""
    M, D, K = axis_matrices()
    keep = [1, 2]
    points = {
        "tool": Point("tool", ("u",), np.array([[0.0, 1.0]])),
        "slide": Point("slide", ("u",), np.array([[1.0, 0.0]])),
    }
    return Structure.from_matrices(
        M[np.ix_(keep, keep)], D[np.ix_(keep, keep)], K[np.ix_(keep, keep)], dofs=("slide.x", "tool.x"), points=points
    )


def table_iv_drive(cascade: Cascade | None = None, **kw) -> FeedDrive:
    return FeedDrive("U", PMSM.paper_table_iv(), cascade or Cascade.paper_table_iv(), "rotor.rz", "tool.u", LEAD, **kw)


def _toml_matrix(A) -> str:
    return "[" + ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in A) + "]"


def model_toml(path, extra=""):
    """Write the axis as a model file (kind = "matrices") with one Table IV [[drives]] table."""
    M, D, K = axis_matrices()
    path.write_text(
        f"""
[structure]
kind = "matrices"
dofs = ["rotor.rz", "slide.x", "tool.x"]
M = {_toml_matrix(M)}
D = {_toml_matrix(D)}
K = {_toml_matrix(K)}
[structure.points.tool]
dofs = {{ u = "tool.x" }}
[structure.points.slide]
dofs = {{ u = "slide.x" }}

[[drives]]
name = "U"
rotor_dof = "rotor.rz"
axis = "tool.u"
lead_m = 0.005
{extra}
""",
        encoding="utf-8",
    )
    return path


def fe_axis_structure(n_elements: int, *, damper: float = 1e6) -> Structure:
    """The FE bar of ``examples/fe_axis_files.py`` as the slide of a screw axis, sparse.

    A steel bar (1.5 m along x, 50 × 80 mm) whose node 1 is free along x only, driven through the
    nut (K_NUT on ``ux₁ − (p/2π)θ``) by the rotor DOF ``"rotor.rz"`` (inertia J_ROTOR): ``K`` is
    singular until the position loop closes.  Damping: ``5 M + 1e-5 K`` of the bar, C_NUT on the nut
    and ``damper`` (N·s/m, ~350 × critical) on uy at a third of the bar.  Point ``tool`` (x, y) at the tip.
    """
    import scipy.sparse as sp

    from chatterlab import fe

    bar = fe.beam_mesh(
        [0, 0, 0], [1.5, 0, 0], n_elements, fe.Section.rectangle(0.05, 0.08, nu=0.3), fe.Material.steel(), sparse=True
    )
    keep = np.r_[0, np.arange(6, bar.n_dof)]  # node 1: ux only
    M, K = (A[keep][:, keep] for A in (bar.M, bar.K))
    n = M.shape[0] + 1  # the rotor angle first

    def with_rotor(A, rotor_entry: float):
        return sp.block_diag([sp.csr_array([[rotor_entry]]), A], format="csr")

    a = LEAD / (2 * np.pi)
    nut = sp.csr_array(([a * a, -a, -a, 1.0], ([0, 0, 1, 1], [0, 1, 0, 1])), shape=(n, n))
    row = 1 + 6 * (n_elements // 3) - 4  # uy of node n_elements // 3 + 1
    heavy = sp.csr_array(([damper], ([row], [row])), shape=(n, n))
    D = with_rotor(5.0 * M + 1e-5 * K, 0.0) + C_NUT * nut + heavy
    dofs = ("rotor.rz",) + tuple(f"q{i}" for i in range(1, n))
    tip = np.zeros((2, n))
    tip[0, n - 6], tip[1, n - 5] = 1.0, 1.0  # ux, uy of the last node
    return Structure(
        with_rotor(M, J_ROTOR), D, with_rotor(K, 0.0) + K_NUT * nut, dofs, {"tool": Point("tool", ("x", "y"), tip)}
    )


def fe_axis_drive(cascade: Cascade | None = None) -> FeedDrive:
    """A Table IV drive on the rotor of :func:`fe_axis_structure`, its axis the tool's x."""
    return FeedDrive("X", PMSM.paper_table_iv(), cascade or Cascade.paper_table_iv(), "rotor.rz", "tool.x", LEAD)
