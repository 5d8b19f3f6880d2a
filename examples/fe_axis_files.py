"""Matrix Market files of a feed axis on an FE bar, the input of ``examples/fe_axis.toml``.

The bar of ``fe_beam_files.py`` (1.5 m along x, 50 × 80 mm, ``N`` Timoshenko elements, nodes
1 … N+1) is the moving slide: its node 1 is held in every direction but x by the model file, so only
the ball screw holds it along the feed axis.  A motor rotor (node 0, DOF rz: the angle θ, inertia
J = 1.2·10⁻³ kg·m²) drives it through the nut, a spring k_n = 4·10⁸ N/m on ``ux₁ − (p/2π)·θ``
with the lead p = 5 mm — so ``K`` is singular until the feed drive's position loop closes.
Writes into OUT_DIR:

* ``fe_axis_M.mtx``, ``fe_axis_K.mtx`` — mass and stiffness, Matrix Market coordinate real symmetric;
* ``fe_axis.dofs`` — the DOF map, one ``node, dof`` line per matrix row (the rotor first).

The default N = 250 gives 1,507 DOFs (1,502 after the supports: the band-limited path).

Run:  python examples/fe_axis_files.py [OUT_DIR] [N]
"""

import math
import sys
import tempfile
from pathlib import Path

import scipy.io
import scipy.sparse as sp

from chatterlab import fe

LEAD_M = 0.005  # ball-screw lead, m per revolution
ROTOR_INERTIA = 1.2e-3  # motor + screw, kg·m²
NUT_STIFFNESS = 4.0e8  # N/m


def main(out_dir: Path, n_elements: int) -> int:
    bar = fe.beam_mesh(
        [0.0, 0.0, 0.0],
        [1.5, 0.0, 0.0],
        n_elements,
        fe.Section.rectangle(0.05, 0.08, nu=0.3),
        fe.Material.steel(),
        sparse=True,
    )
    n = bar.n_dof + 1  # row 0: the rotor angle; row 1: ux of node 1
    a = LEAD_M / (2.0 * math.pi)
    nut = sp.csr_array(([a * a, -a, -a, 1.0], ([0, 0, 1, 1], [0, 1, 0, 1])), shape=(n, n))
    rotor = sp.csr_array(([ROTOR_INERTIA], ([0], [0])), shape=(n, n))
    M = sp.block_diag([sp.csr_array((1, 1)), bar.M], format="csr") + rotor
    K = sp.block_diag([sp.csr_array((1, 1)), bar.K], format="csr") + NUT_STIFFNESS * nut
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, matrix in (("M", M), ("K", K)):
        scipy.io.mmwrite(out_dir / f"fe_axis_{name}.mtx", matrix, symmetry="symmetric", precision=17)
    lines = ["0, rz"] + [f"{node}, {dof}" for node, dof in bar.dofs]
    (out_dir / "fe_axis.dofs").write_text("# node, dof\n" + "\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {n} DOFs ({n_elements} elements and the rotor) to {out_dir}")
    return 0


if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
    sys.exit(main(folder, int(sys.argv[2]) if len(sys.argv) > 2 else 250))
