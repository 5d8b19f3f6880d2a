"""Matrix Market files of a long steel bar, the input of ``examples/fe_beam.toml``.

A straight bar 1.5 m along x, 50 × 80 mm rectangular section, in ``N`` equal Timoshenko elements
(nodes 1 … N+1, six DOFs each; free — the model file clamps node 1).  Writes into OUT_DIR:

* ``fe_beam_M.mtx``, ``fe_beam_K.mtx`` — mass (kg, kg·m²) and stiffness (N/m, N·m/rad), Matrix
  Market coordinate real symmetric;
* ``fe_beam.dofs`` — the DOF map, one ``node, dof`` line per matrix row.

The default N = 250 gives 1,506 DOFs (1,500 after clamping: the band-limited path).  N = 33,334
gives 200,010 DOFs, the size of the one-off run in ``docs/fe.md``.

Run:  python examples/fe_beam_files.py [OUT_DIR] [N]
"""

import sys
import tempfile
from pathlib import Path

import scipy.io

from chatterlab import fe


def main(out_dir: Path, n_elements: int) -> int:
    bar = fe.beam_mesh(
        [0.0, 0.0, 0.0],
        [1.5, 0.0, 0.0],
        n_elements,
        fe.Section.rectangle(0.05, 0.08, nu=0.3),
        fe.Material.steel(),
        sparse=True,
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, matrix in (("M", bar.M), ("K", bar.K)):
        scipy.io.mmwrite(out_dir / f"fe_beam_{name}.mtx", matrix, symmetry="symmetric", precision=17)
    lines = [f"{node}, {dof}" for node, dof in bar.dofs]
    (out_dir / "fe_beam.dofs").write_text("# node, dof\n" + "\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {bar.n_dof} DOFs ({n_elements} elements) to {out_dir}")
    return 0


if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
    sys.exit(main(folder, int(sys.argv[2]) if len(sys.argv) > 2 else 250))
