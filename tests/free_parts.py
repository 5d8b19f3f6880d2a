"""A structure with a held part and a free part beside it: a cantilever cut (or measured) at its tip and
a free-free bar coupled to nothing, which no channel of the cantilever sees.

Shared by the band-limited tests of a free motion that the channels do not see (tests/dynamics,
tests/process).  Steel, 50 × 80 mm, Timoshenko elements, sparse: the cantilever 1.5 m in 30 elements
clamped at node 1 (180 DOFs), the bar 1 m in 10 elements (66 DOFs, six rigid motions).
"""

import numpy as np
import scipy.sparse as sp

from chatterlab import fe
from chatterlab.dynamics import Point, Structure


def cantilever_beside_a_free_bar(*, free_damper: bool = False, link_n_s_per_m: float = 0.0) -> tuple[Structure, float]:
    """The structure (points ``tool`` at the cantilever's tip, ``bar`` at the bar's end, both along y)
    and the tip's static compliance ``(K_cantilever⁻¹)_yy``, m/N.

    Damping ``5 M + 1e-5 K`` on the cantilever; on the bar ``1e-5 K`` (its rigid motions undamped:
    double zero roots) or, with ``free_damper``, ``5 M + 1e-5 K`` (a damper on each: roots 0 and −5 1/s);
    ``link_n_s_per_m``: a damper (N·s/m) between the two points along y, the only link of the bar.
    """
    section, steel = fe.Section.rectangle(0.05, 0.08, nu=0.3), fe.Material.steel()
    held = fe.beam_mesh([0, 0, 0], [1.5, 0, 0], 30, section, steel, sparse=True)
    free = fe.beam_mesh([0, 1, 0], [1.0, 1, 0], 10, section, steel, sparse=True, first_node=100)
    clamped = np.arange(6, held.n_dof)  # node 1 clamped
    M_held, K_held = held.M.tocsr()[clamped][:, clamped], held.K.tocsr()[clamped][:, clamped]
    M, K = sp.block_diag([M_held, free.M], format="csr"), sp.block_diag([K_held, free.K], format="csr")
    D_free = (5.0 * free.M if free_damper else 0.0 * free.M) + 1e-5 * free.K
    tip, end = np.zeros((1, M.shape[0])), np.zeros((1, M.shape[0]))
    tip[0, M_held.shape[0] - 5] = 1.0  # uy of the cantilever's tip
    end[0, M.shape[0] - 5] = 1.0  # uy of the bar's last node
    link = link_n_s_per_m * sp.csr_array((tip - end).T @ (tip - end))
    D = sp.block_diag([5.0 * M_held + 1e-5 * K_held, D_free], format="csr") + link
    structure = Structure(M, D, K, points={"tool": Point("tool", ("y",), tip), "bar": Point("bar", ("y",), end)})
    unit = np.zeros(M_held.shape[0])
    unit[M_held.shape[0] - 5] = 1.0
    compliance = float(sp.linalg.spsolve(K_held.tocsc(), unit)[M_held.shape[0] - 5])
    return structure, compliance
