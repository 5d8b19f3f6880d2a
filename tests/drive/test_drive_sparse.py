"""Feed drives on a sparse FE structure: the bordered coupled model against the dense coupled path."""

import numpy as np
import pytest
from drive_axis import fe_axis_drive, fe_axis_structure
from numpy.testing import assert_allclose

from chatterlab.drive import Cascade, closed_drive_loop, couple
from chatterlab.dynamics import BAND_LIMITED_MIN_DOF, BorderedStructure, StateSpace, frf, modes
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, lobes

BAND_HZ = 2000.0
CHANNELS = ["tool.x", "tool.y"]
# the chip thickness along the feed axis: the drive is in the loop the cut sees
CUT = OrthogonalCut(2e9, normal=[1.0, 0.0], force=[0.8, 0.6], directions=("x", "y"))


@pytest.fixture(scope="module")
def axis():
    return fe_axis_structure(30)  # 182 DOFs: the dense coupled path (369 states) is the reference


@pytest.fixture(scope="module")
def dense(axis):
    return couple(axis, [fe_axis_drive()], form="dense")


@pytest.fixture(scope="module")
def bordered(axis):
    return couple(axis, [fe_axis_drive()], form="sparse")


@pytest.fixture(scope="module")
def dense_modes(dense):
    return modes(dense)


def test_sparse_coupling_is_the_dense_state_space(dense, bordered):
    assert isinstance(bordered, BorderedStructure) and isinstance(dense, StateSpace)
    assert bordered.n_states == dense.n_states == 2 * 182 + 3  # current, speed and current integrals
    assert bordered.inputs == dense.inputs and bordered.outputs == dense.outputs
    rebuilt = bordered.to_state_space()
    for name in "ABCD":
        expected = np.asarray(getattr(dense, name))
        # both are products of the same factors, summed in another order (and by threaded BLAS):
        # equal to rounding of the matrix's largest entry
        assert_allclose(getattr(rebuilt, name), expected, rtol=1e-13, atol=1e-13 * np.max(np.abs(expected)))


def test_band_modes_of_the_coupled_model_match_the_dense_roots(bordered, dense_modes):
    band = modes(bordered, freq_max_hz=BAND_HZ)
    in_band = dense_modes.freq_hz <= BAND_HZ
    assert len(band) == np.count_nonzero(in_band) >= 10
    assert_allclose(band.eigenvalues, dense_modes.eigenvalues[in_band], rtol=1e-8)
    slow = dense_modes.overdamped_roots[np.abs(dense_modes.overdamped_roots) <= 2 * np.pi * BAND_HZ]
    assert slow.size >= 3  # the damper's slow root and the drive's (integrators, current loop)
    assert_allclose(band.overdamped_roots, slow, rtol=1e-8)
    assert band.coordinates == dense_modes.coordinates
    # shapes in the outputs; those of modes the outputs do not see (bending in z) are rounding noise,
    # and the dense eigenvector of the y mode at 33.87 Hz takes ~4e-5 of the drive mode 0.03 Hz away
    dense_shapes = dense_modes.shapes[:, in_band]
    seen = np.abs(dense_shapes[band.coordinates.index("tool.y")]) > 1e-3
    assert np.count_nonzero(seen) >= 3
    assert_allclose(np.abs(band.shapes[:, seen]), np.abs(dense_shapes[:, seen]), atol=1e-4)


def test_band_frf_of_the_coupled_model_matches_the_dense_coupled_frf(dense, bordered):
    freq = np.linspace(0.0, BAND_HZ, 41)
    expected = frf(dense, freq, outputs=CHANNELS, inputs=CHANNELS, method="direct")
    got = frf(bordered, freq, outputs=CHANNELS, inputs=CHANNELS)
    peak = np.max(np.abs(expected.values))
    assert got.accuracy is not None
    error = np.max(np.abs(got.values - expected.values)) / peak
    assert error <= max(10.0 * got.accuracy.estimate, 1e-7)
    assert_allclose(got.values, expected.values, rtol=1e-6, atol=1e-7 * peak)


def test_lobes_of_the_coupled_model_match_the_dense_coupled_lobes(dense, bordered):
    expected = lobes(dense, CUT, speed_rpm=(500.0, 5000.0), n_speeds=100)
    got = lobes(bordered, CUT, speed_rpm=(500.0, 5000.0), n_speeds=100)
    assert_allclose(got.b_lim_min_m, expected.b_lim_min_m, rtol=1e-6)
    assert_allclose(got.b_lim_min_m, 3.1243e-3, rtol=1e-4)


def test_a_large_sparse_structure_is_coupled_sparse_and_checked_by_direct_solves():
    large = fe_axis_structure(170)  # 1,022 DOFs: formerly refused
    assert large.n_dof > BAND_LIMITED_MIN_DOF
    coupled = couple(large, [fe_axis_drive()], inputs=["tool.x"], outputs=["tool.x", "X.position"])
    assert isinstance(coupled, BorderedStructure)
    freq = np.linspace(0.0, 1000.0, 201)
    got = frf(coupled, freq)
    direct = frf(coupled, freq[::40], method="direct")
    peak = np.max(np.abs(direct.values))
    assert_allclose(got.values[..., ::40], direct.values, rtol=1e-6, atol=1e-6 * peak)
    assert got.accuracy is not None and 1e-8 <= got.accuracy.estimate < 1e-5
    roots = modes(coupled, freq_max_hz=1000.0)
    assert roots.stable
    assert_allclose(roots.freq_max_hz, 1000.0, rtol=1e-12)


def test_an_axis_without_position_loop_is_refused_and_so_is_loop_analysis_on_a_large_one(axis):
    speed_only = fe_axis_drive(cascade=Cascade.paper_table_iv().opened_from("position"))
    with pytest.raises(ModelError, match=r"couple: the structure with its drives has a zero root"):
        modes(couple(axis, [speed_only], form="sparse"))
    with pytest.raises(ModelError, match=r"couple form: expected 'auto', 'dense' or 'sparse', got 'csr'"):
        couple(axis, [fe_axis_drive()], form="csr")
    with pytest.raises(
        ModelError, match=r"drive loop analysis: needs the dense coupled state space, but the structure has 1022"
    ):
        closed_drive_loop(fe_axis_structure(170), [fe_axis_drive()], "X", "speed")


def _fe_axis_files(folder, n_elements: int):
    """The matrix files of ``examples/fe_axis_files.py`` and ``fe_axis.toml`` with the tip node of ``n_elements``."""
    import importlib.util
    from pathlib import Path

    examples = Path(__file__).resolve().parents[2] / "examples"
    spec = importlib.util.spec_from_file_location("fe_axis_files", examples / "fe_axis_files.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(folder, n_elements)
    text = (examples / "fe_axis.toml").read_text().replace("n251.", f"n{n_elements + 1}.")
    path = folder / "fe_axis.toml"
    path.write_text(text)
    return path


def test_a_model_file_with_fe_matrices_and_drives_gives_lobes_on_the_cli(tmp_path, capsys):
    from chatterlab.cli import main
    from chatterlab.io import load_model

    path = _fe_axis_files(tmp_path, 170)  # 1,027 DOFs, 1,022 after the supports: formerly refused
    model = load_model(path)
    system = model.system()
    assert isinstance(system, BorderedStructure) and system.n_dof == 1022
    expected = lobes(system, model.cut, speed_rpm=(500.0, 5000.0), n_speeds=300)
    assert main(["lobes", "--model", str(path), "--speed-rpm", "500:5000", "--speed-points", "300"]) == 0
    printed = capsys.readouterr().out
    assert f"b_lim,min = {1e3 * expected.b_lim_min_m:.4g} mm" in printed


def test_why_refuses_a_large_fe_model_with_drives_in_one_line(tmp_path):
    from chatterlab.io import load_model
    from chatterlab.why import why

    model = load_model(_fe_axis_files(tmp_path, 170))
    with pytest.raises(ModelError, match=r"why: .*fe_axis.toml: a sparse FE structure of 1022 DOFs with feed drives"):
        why(model)
