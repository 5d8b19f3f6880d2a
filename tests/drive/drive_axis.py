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
