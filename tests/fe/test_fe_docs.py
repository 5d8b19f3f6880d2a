"""The Python example of docs/fe.md runs, and its table of Craig–Bampton errors is what the code gives."""

import re
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
from scipy import linalg

from chatterlab import fe

DOC = Path(__file__).resolve().parents[2] / "docs" / "fe.md"


def test_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, str(DOC), "exec"), {})


def test_craig_bampton_accuracy_table():
    row = re.search(r"\| largest error of modes 7–10 \|(.*)\|", DOC.read_text()).group(1)
    documented = np.array([float(cell.strip(" %")) / 100 for cell in row.split("|")])
    bar = fe.beam_mesh([0, 0, 0], [1.0, 0, 0], 30, fe.Section.rectangle(0.03, 0.02, nu=0.3), fe.Material.steel())
    M, K = bar.dense()
    full = np.sqrt(np.abs(linalg.eigh(K, M, eigvals_only=True)))[6:10]
    measured = []
    for n_modes in (0, 4, 8, 16, 32):
        cb = fe.craig_bampton(bar, [1, 31], n_modes)
        reduced = np.sqrt(np.abs(linalg.eigh(cb.K, cb.M, eigvals_only=True)))[6:10]
        measured.append(np.max(reduced / full - 1))
    assert_allclose(measured, documented, rtol=0.02)
