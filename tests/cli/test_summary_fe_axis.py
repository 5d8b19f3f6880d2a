"""``chatterlab summary`` of ``examples/fe_axis.toml``: an FE feed axis whose structure is free along x.

The structure alone (what ``summary`` reports for every model with drives, as for the built-in cross
slide) has a rigid-body motion: the slide and the rotor along the feed axis, held only by the drive.
"""

import importlib.util
import json
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import modes
from chatterlab.io import load_model

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def fe_axis_files(folder: Path, n_elements: int) -> Path:
    """The matrix files of ``examples/fe_axis_files.py`` and ``fe_axis.toml`` for ``n_elements``: the tip
    node and the damper's node (at a third of the bar) renumbered."""
    spec = importlib.util.spec_from_file_location("fe_axis_files", EXAMPLES / "fe_axis_files.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(folder, n_elements)
    path = folder / "fe_axis.toml"
    text = (EXAMPLES / "fe_axis.toml").read_text()
    path.write_text(text.replace("n251.", f"n{n_elements + 1}.").replace("n84.", f"n{n_elements // 3 + 1}."))
    return path


def test_summary_of_the_fe_axis_gives_the_modes_of_the_free_structure(tmp_path, capsys, monkeypatch):
    # 60 elements (362 DOFs) with the band threshold lowered: the band-limited path of the 1,502-DOF
    # example, against the dense first-order path that a model of this size still affords
    monkeypatch.setattr("chatterlab.dynamics.band_limited.BAND_LIMITED_MIN_DOF", 100)
    path = fe_axis_files(tmp_path, 60)
    out = tmp_path / "summary.json"
    assert main(["summary", "--model", str(path), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    structure = load_model(path).structure
    assert structure.n_dof == 362
    dense = modes(structure, method="dense")
    # D = 5 M + 1e-5 K + the damper: the free motion has the roots 0 and −5 1/s, only 0 a zero root
    assert dense.n_rigid_body == 1
    data = json.loads(out.read_text())
    assert data["rigid_body_roots"] == 1 and data["drives"] == 1
    assert_allclose(data["lowest_freq_hz"], dense.freq_hz[:6], rtol=1e-9)
    lowest = ", ".join(f"{f:.4g}" for f in dense.freq_hz[:6])
    assert f"lowest natural frequencies [Hz]: {lowest}\nrigid-body (zero) roots: 1\ndrives: 1" in printed
    assert np.all(np.diff(data["lowest_freq_hz"]) > 0)
