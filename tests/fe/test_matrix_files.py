"""Matrix readers: round trips through files written in the test, third-party writers, and bad files."""

import numpy as np
import pytest
import scipy.io
import scipy.sparse as sp
from numpy.testing import assert_allclose

from chatterlab import fe
from chatterlab.errors import DataFormatError, ModelError


@pytest.fixture(scope="module")
def bar():
    """A 3-element steel beam: 24 DOFs on nodes 1..4, dense M and K."""
    return fe.beam_mesh([0, 0, 0], [0.6, 0, 0], 3, fe.Section.rectangle(0.03, 0.02, nu=0.3), fe.Material.steel())


def write_abaqus(path, matrix, dofs, *, triangle="lower", header="", scale=1.0):
    """Write ``matrix / scale`` in Abaqus's matrix-input layout (node, dof, node, dof, value)."""
    lines = ["** written by the test", header] if header else ["** written by the test"]
    n = matrix.shape[0]
    for i in range(n):
        for j in range(n):
            keep = {"lower": j <= i, "upper": j >= i, "square": True}[triangle]
            if keep and matrix[i, j] != 0.0:
                (ni, di), (nj, dj) = dofs[i], dofs[j]
                lines.append(f"{ni},{di}, {nj},{dj}, {matrix[i, j] / scale:.17e}")
    path.write_text("\n".join(lines) + "\n")


def assert_same(model, M, K, dofs):
    assert model.dofs == tuple(dofs)
    assert_allclose(model.M.toarray(), M, rtol=1e-14, atol=1e-14 * np.abs(M).max())
    assert_allclose(model.K.toarray(), K, rtol=1e-14, atol=1e-14 * np.abs(K).max())


# --------------------------------------------------------------------------------------- round trips
def test_matrix_market_from_scipy_writer_with_dof_argument_and_dof_map_file(bar, tmp_path):
    M, K = bar.dense()
    scipy.io.mmwrite(tmp_path / "K.mtx", sp.coo_array(K), symmetry="symmetric", precision=17)
    scipy.io.mmwrite(tmp_path / "M.mtx", sp.coo_array(M), symmetry="general", precision=17)
    assert fe.detect_format(tmp_path / "K.mtx") == "matrix-market"
    assert_same(fe.read_matrices(tmp_path / "M.mtx", tmp_path / "K.mtx", dofs=bar.dofs), M, K, bar.dofs)
    names = {1: "ux", 2: "uy", 3: "uz", 4: "rx", 5: "ry", 6: "rz"}
    dof_map = "# node, dof\n" + "".join(f"{n}, {names[d] if n % 2 else d}\n" for n, d in bar.dofs)
    (tmp_path / "body.dofs").write_text(dof_map)
    (tmp_path / "nodes.csv").write_text("".join(f"{n}, {x}, {y}, {z}\n" for n, (x, y, z) in bar.nodes.items()))
    model = fe.read_matrices(
        tmp_path / "M.mtx", tmp_path / "K.mtx", dofs=tmp_path / "body.dofs", nodes=tmp_path / "nodes.csv"
    )
    assert_same(model, M, K, bar.dofs)
    assert_allclose(model.nodes[4], [0.6, 0, 0], rtol=1e-15)
    # the file model reduces like the original
    f_file = fe.craig_bampton(model, [1], 4).fixed_interface_freq_hz
    assert_allclose(f_file, fe.craig_bampton(bar, [1], 4).fixed_interface_freq_hz, rtol=1e-12)


def test_matrix_market_array_layout_and_upper_triangle_entries(tmp_path):
    K = np.array([[4.0, -1.0, 0.0], [-1.0, 4.0, -2.0], [0.0, -2.0, 5.0]])
    (tmp_path / "K.mtx").write_text(
        "%%MatrixMarket matrix array real symmetric\n% lower triangle by columns\n3 3\n4\n-1\n0\n4\n-2\n5\n"
    )
    # a symmetric coordinate file that stores some entries above the diagonal: mirrored
    (tmp_path / "M.mtx").write_text(
        "%%MatrixMarket matrix coordinate real symmetric\n3 3 4\n1 1 2\n1 2 0.5\n2 2 2\n3 3 1\n"
    )
    model = fe.read_matrices(tmp_path / "M.mtx", tmp_path / "K.mtx", dofs=[(1, 1), (1, 2), (2, 1)])
    assert_allclose(model.K.toarray(), K, atol=0)
    assert_allclose(model.M.toarray(), [[2, 0.5, 0], [0.5, 2, 0], [0, 0, 1]], atol=0)


def test_harwell_boeing_rua_from_scipy_writer(bar, tmp_path):
    M, K = bar.dense()
    scipy.io.hb_write(tmp_path / "K.rua", sp.csc_matrix(K))
    scipy.io.hb_write(tmp_path / "M.rua", sp.csc_matrix(M))
    assert fe.detect_format(tmp_path / "K.rua") == "harwell-boeing"
    assert_same(fe.read_matrices(tmp_path / "M.rua", tmp_path / "K.rua", dofs=bar.dofs), M, K, bar.dofs)


HB_RSA = (
    "3x3 stiffness, lower triangle by columns".ljust(72)
    + "K3      \n"
    + "".join(f"{c:14d}" for c in (4, 1, 1, 2, 0))
    + "\n"
    + "RSA"
    + " " * 11
    + "".join(f"{c:14d}" for c in (3, 3, 5, 0))
    + "\n"
    + "(4I1)".ljust(16)
    + "(5I1)".ljust(16)
    + "(3D12.5)".ljust(20)
    + "\n"
    + "1356\n"
    + "12233\n"  # touching fixed-width fields
    + " 4.00000D+00-1.00000D+00 4.00000D+00\n"
    + "-2.00000D+00 5.00000D+00\n"
)


def test_harwell_boeing_rsa_with_touching_fields_and_d_exponents(tmp_path):
    (tmp_path / "K.rsa").write_text(HB_RSA)
    K = fe.read_harwell_boeing(tmp_path / "K.rsa").toarray()
    assert_allclose(K, [[4, -1, 0], [-1, 4, -2], [0, -2, 5]], atol=0)


@pytest.mark.parametrize("triangle", ["lower", "upper", "square"])
def test_abaqus_matrix_input_triangles_scale_factor_and_comments(bar, tmp_path, triangle):
    M, K = bar.dense()
    write_abaqus(
        tmp_path / "job_STIF2.mtx",
        K,
        bar.dofs,
        triangle=triangle,
        header="*MATRIX INPUT, NAME=K, SCALE FACTOR=2.0",
        scale=2.0,
    )
    write_abaqus(tmp_path / "job_MASS2.mtx", M, bar.dofs, triangle=triangle)
    assert fe.detect_format(tmp_path / "job_STIF2.mtx") == "abaqus"
    model = fe.read_matrices(tmp_path / "job_MASS2.mtx", tmp_path / "job_STIF2.mtx", nodes=dict(bar.nodes))
    assert_same(model, M, K, bar.dofs)  # DOF map from the entries, sorted by node then DOF


def test_abaqus_dof_map_is_the_union_of_both_files(tmp_path):
    """A lumped mass file names only translations; the rotations come from the stiffness file."""
    dofs = [(3, 1), (3, 6), (5, 1), (5, 6)]
    K = np.array([[2.0, 1, -2, 1], [1, 1, -1, 0.5], [-2, -1, 2, -1], [1, 0.5, -1, 1]])
    write_abaqus(tmp_path / "K.inp", K, dofs)
    (tmp_path / "M.inp").write_text("5, 1, 5, 1, 0.5\n3, 1, 3, 1, 0.5\n")
    model = fe.read_matrices(tmp_path / "M.inp", tmp_path / "K.inp")
    assert model.dofs == tuple(dofs)
    assert_allclose(model.M.toarray(), np.diag([0.5, 0, 0.5, 0]), atol=0)
    matrix, dof_map = fe.read_abaqus_matrix(tmp_path / "K.inp")
    assert dof_map == tuple(dofs)
    assert_allclose(matrix.toarray(), K, atol=0)


def test_abaqus_coordinate_layout_needs_the_dof_map(tmp_path):
    (tmp_path / "K.mtx").write_text("1, 1, 2.0\n2, 1, -1.0\n2, 2, 2.0\n")
    (tmp_path / "M.mtx").write_text("1, 1, 1.0\n2, 2, 1.0\n")
    model = fe.read_matrices(tmp_path / "M.mtx", tmp_path / "K.mtx", dofs=[(1, 1), (2, 1)])
    assert_allclose(model.K.toarray(), [[2, -1], [-1, 2]], atol=0)
    with pytest.raises(
        DataFormatError, match=r"M\.mtx: this Abaqus coordinate-layout file carries no DOF map; pass dofs="
    ):
        fe.read_matrices(tmp_path / "M.mtx", tmp_path / "K.mtx")


def test_npz_round_trip_and_hand_made_archive(bar, tmp_path):
    fe.write_npz(tmp_path / "bar.npz", bar)
    model = fe.read_npz(tmp_path / "bar.npz")
    assert model.dofs == bar.dofs
    assert_allclose(model.K, bar.K, atol=0)
    assert_allclose(model.M, bar.M, atol=0)
    assert_allclose(model.nodes[3], bar.nodes[3], atol=0)
    np.savez(tmp_path / "two.npz", M=np.eye(2), K=np.array([[1.0, -1], [-1, 1]]), dofs=np.array([[1, 1], [2, 1]]))
    two = fe.read_npz(tmp_path / "two.npz")
    assert two.dofs == ((1, 1), (2, 1)) and len(two.nodes) == 0


# --------------------------------------------------------------------------------------- bad files
MM = "%%MatrixMarket matrix coordinate real {sym}\n"


@pytest.mark.parametrize(
    "text, match",
    [
        (
            MM.format(sym="general") + "2 2 4\n1 1 2\n1 2 1.0\n2 1 1.5\n2 2 2\n",
            r"K\.mtx: not symmetric: \(row 2, row 1\) = 1\.5 on line 5 but \(row 1, row 2\) = 1 on line 4",
        ),
        (
            MM.format(sym="general") + "2 2 3\n1 1 2\n1 2 1.0\n2 2 2\n",
            r"\(row 1, row 2\) = 1 on line 4 has no entry \(row 2, row 1\)",
        ),
        (
            MM.format(sym="symmetric") + "2 2 3\n1 1 2\n2 2 2\n1 1 3\n",
            r"entry \(row 1, row 1\) is given twice, lines 3 and 5",
        ),
        (MM.format(sym="symmetric") + "2 2 3\n1 1 2\n2 1 1\n1 2 2\n", r"not symmetric: \(row 2, row 1\) = 1 on line 4"),
        (MM.format(sym="general") + "2 3 1\n1 1 2\n", r"K\.mtx:2: a mass or stiffness matrix is square, got 2 × 3"),
        (MM.format(sym="symmetric") + "2 2 3\n1 1 2\n2 2 2\n", "announces 3 entries, the file holds 2"),
        (MM.format(sym="symmetric") + "2 2 1\n3 1 2\n", r"K\.mtx:3: index \(3, 1\) outside the 2 × 2 matrix"),
        (MM.format(sym="symmetric") + "2 2 1\n1 1 x\n", r"K\.mtx:3: expected 'row column value' numbers"),
        ("%%MatrixMarket matrix coordinate complex hermitian\n2 2 1\n1 1 2 0\n", "field must be 'real' or 'integer'"),
        (
            "%%MatrixMarket matrix coordinate real skew-symmetric\n2 2 1\n2 1 2\n",
            "symmetry must be 'symmetric' or 'general'",
        ),
        ("1,1, 1,1, 2.0\n", r"K\.mtx:1: expected a '%%MatrixMarket matrix coordinate real symmetric' header; .*Abaqus"),
    ],
)
def test_bad_matrix_market_files_name_file_and_line(tmp_path, text, match):
    (tmp_path / "K.mtx").write_text(text)
    with pytest.raises(DataFormatError, match=match):
        fe.read_matrix_market(tmp_path / "K.mtx")


@pytest.mark.parametrize(
    "text, match",
    [
        ("1,1, 1,1, 2.0\n1,8, 1,1, 1.0\n", r"K\.inp:2: DOF 8 is not a displacement or rotation DOF"),
        (
            "1,1, 1,1, 2.0\n1,1, 2,1, 1.0\n2,1, 1,1, 1.1\n2,1, 2,1, 2.0\n",
            r"not symmetric: \(node 2 ux, node 1 ux\) = 1\.1 on line 3 but \(node 1 ux, node 2 ux\) = 1 on line 2",
        ),
        ("*MATRIX INPUT, NAME=K, INPUT=k.mtx\n", r"K\.inp:1: \*MATRIX INPUT, INPUT= refers to another file"),
        ("*MATRIX INPUT, NAME=K\n1,1, 1,1, 2.0\n*MATRIX INPUT, NAME=M\n1,1, 1,1, 1.0\n", r"K\.inp:3: a second matrix"),
        ("*HEADING\n", r"K\.inp:1: unexpected keyword; expected \*MATRIX INPUT or matrix data"),
        ("1, 1, 1, 2.0\n", r"K\.inp:1: expected 'row node, row DOF, column node, column DOF, value'"),
        ("1,1, 1,1, 2.0\n1, 1, 2.0\n", r"K\.inp:2: expected 5 fields like the first data line"),
        ("1,1, 1,1, 2.0\n1,1, 1,1, 2.0\n", r"entry \(node 1 ux, node 1 ux\) is given twice, lines 1 and 2"),
        ("** only comments\n", r"K\.inp: no matrix entries found"),
        ("1,1, 1,1, abc\n", r"K\.inp:1: expected integer labels and a number"),
        ("%%MatrixMarket matrix coordinate real symmetric\n1 1 1\n1 1 2\n", r"K\.inp:1: this is a Matrix Market file"),
    ],
)
def test_bad_abaqus_files_name_file_and_line(tmp_path, text, match):
    (tmp_path / "K.inp").write_text(text)
    with pytest.raises(DataFormatError, match=match):
        fe.read_abaqus_matrix(tmp_path / "K.inp")


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda t: t.replace("RSA", "PSA"), r"K\.rsa:3: the matrix type is pattern \(no values\)"),
        (lambda t: t.replace("RSA", "RSE"), "expected RSA or RUA"),
        (lambda t: t.rsplit("\n", 2)[0] + "\n", r"the file ends at line 7 inside the values"),
        (
            lambda t: t.replace("12233", "12133"),
            r"K\.rsa:6: an RSA file stores the lower triangle, but entry \(1, 2\) is above it",
        ),
        (lambda t: t.replace("1356", "1357"), r"K\.rsa:5: column pointers must start at 1"),
        (lambda t: t.replace("12233", "12239"), r"K\.rsa:6: row index 9 outside 1\.\.3"),
        (lambda t: t.replace("(3D12.5)", "(3Q12.5)"), r"K\.rsa:4: cannot read the value format"),
    ],
)
def test_bad_harwell_boeing_files_name_file_and_line(tmp_path, edit, match):
    (tmp_path / "K.rsa").write_text(edit(HB_RSA))
    with pytest.raises(DataFormatError, match=match):
        fe.read_harwell_boeing(tmp_path / "K.rsa")


def test_bad_dof_maps_and_pairs_are_refused(bar, tmp_path):
    M, K = bar.dense()
    scipy.io.mmwrite(tmp_path / "K.mtx", sp.coo_array(K), symmetry="symmetric")
    scipy.io.mmwrite(tmp_path / "M.mtx", sp.coo_array(M), symmetry="symmetric")
    with pytest.raises(DataFormatError, match=r"M\.mtx: this Matrix Market file carries no DOF map"):
        fe.read_matrices(tmp_path / "M.mtx", tmp_path / "K.mtx")
    with pytest.raises(DataFormatError, match="the matrix has 24 rows but the DOF map lists 23 DOFs"):
        fe.read_matrices(tmp_path / "M.mtx", tmp_path / "K.mtx", dofs=bar.dofs[:23])
    (tmp_path / "twice.dofs").write_text("1, 1\n1, 2\n# comment\n1, ux\n")
    with pytest.raises(DataFormatError, match=r"twice\.dofs:4: node 1 DOF 1 is listed twice \(also line 1\)"):
        fe.read_dof_map(tmp_path / "twice.dofs")
    (tmp_path / "bad.dofs").write_text("1, 7\n")
    with pytest.raises(DataFormatError, match=r"bad\.dofs:1: DOF must be 1\.\.6 or one of"):
        fe.read_dof_map(tmp_path / "bad.dofs")
    (tmp_path / "nodes.csv").write_text("1, 0.0, 0.0\n")
    with pytest.raises(DataFormatError, match=r"nodes\.csv:1: expected 'id, x, y, z'"):
        fe.read_node_table(tmp_path / "nodes.csv")
    with pytest.raises(DataFormatError, match=r"cannot read"):
        fe.read_matrices(tmp_path / "missing.mtx", tmp_path / "K.mtx", dofs=bar.dofs)
    with pytest.raises(ModelError, match="format: expected"):
        fe.read_matrices(tmp_path / "M.mtx", tmp_path / "K.mtx", dofs=bar.dofs, format="nastran")
    # the matrices are read but do not make a valid model: the message names both files
    scipy.io.mmwrite(tmp_path / "negative.mtx", sp.coo_array(-M), symmetry="symmetric")
    with pytest.raises(DataFormatError, match=r"negative\.mtx, .*K\.mtx: M: diagonal entry M\[0,0\] = .* is negative"):
        fe.read_matrices(tmp_path / "negative.mtx", tmp_path / "K.mtx", dofs=bar.dofs)


def test_bad_npz_archives_are_refused(tmp_path):
    np.savez(tmp_path / "a.npz", M=np.eye(2), dofs=np.array([[1, 1], [2, 1]]))
    with pytest.raises(DataFormatError, match=r"a\.npz: missing array\(s\) \['K'\]"):
        fe.read_npz(tmp_path / "a.npz")
    np.savez(tmp_path / "b.npz", M=np.eye(2), K=np.eye(2), dofs=np.array([1.0, 2.0]))
    with pytest.raises(DataFormatError, match=r"b\.npz: dofs must be an integer array of shape \(n, 2\)"):
        fe.read_npz(tmp_path / "b.npz")
    np.savez(tmp_path / "c.npz", M=np.eye(2), K=np.eye(2), dofs=np.array([[1, 1], [1, 1]]))
    with pytest.raises(DataFormatError, match=r"c\.npz: dofs: node 1 DOF 1 \(ux\) is listed twice"):
        fe.read_npz(tmp_path / "c.npz")
    np.savez(tmp_path / "d.npz", M=np.eye(2), K=np.eye(2), dofs=np.array([[1, 1], [2, 1]]), nodes=np.zeros((2, 3)))
    with pytest.raises(DataFormatError, match=r"d\.npz: nodes must have shape \(m, 4\)"):
        fe.read_npz(tmp_path / "d.npz")
    (tmp_path / "e.npz").write_text("not an archive")
    with pytest.raises(DataFormatError, match=r"e\.npz: cannot read the \.npz archive"):
        fe.read_npz(tmp_path / "e.npz")
