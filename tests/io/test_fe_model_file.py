"""Model files naming raw FE matrix files: a generated clamped bar of 1,200 free DOFs, kept sparse.

References: the Timoshenko cantilever's static tip compliance (analytic), direct dense solves of
the hand-built matrices, and the Rayleigh damping ratio ζ(ω) = α/(2ω) + βω/2 of proportional damping.
"""

import textwrap

import numpy as np
import pytest
import scipy.io
from numpy.testing import assert_allclose

from chatterlab import fe
from chatterlab.cli import main
from chatterlab.dynamics import frf, modes
from chatterlab.errors import ConfigError, DataFormatError
from chatterlab.io import load_model

N_ELEMENTS = 200  # 1,206 DOFs, 1,200 after clamping: above BAND_LIMITED_MIN_DOF
LENGTH_M = 1.5
SECTION = fe.Section.rectangle(0.05, 0.08, nu=0.3)
STEEL = fe.Material.steel()
TIP = N_ELEMENTS + 1
ALPHA, BETA = 5.0, 1e-5
DAMPER_C = 1e6  # N·s/m

BASE = f"""
[structure]
kind = "matrices"
M = "bar_M.mtx"
K = "bar_K.mtx"
dof_map = "bar.dofs"
fixed = [1]

[structure.points.tool]
dofs = {{ y = "n{TIP}.uy", z = "n{TIP}.uz" }}
"""


@pytest.fixture(scope="module")
def bar():
    return fe.beam_mesh([0, 0, 0], [LENGTH_M, 0, 0], N_ELEMENTS, SECTION, STEEL, sparse=True)


@pytest.fixture(scope="module")
def folder(tmp_path_factory, bar):
    out = tmp_path_factory.mktemp("fe_files")
    for name, matrix in (("M", bar.M), ("K", bar.K), ("D", BETA * bar.K)):
        scipy.io.mmwrite(out / f"bar_{name}.mtx", matrix, symmetry="symmetric", precision=17)
    (out / "bar.dofs").write_text("\n".join(f"{n}, {d}" for n, d in bar.dofs) + "\n")
    return out


def _write(folder, name, text):
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


def _reference(bar, *, damping):
    """Free rows of the bar's M, K (node 1 clamped) and ``damping(M, K)``, dense."""
    free = np.arange(6, bar.n_dof)
    M, K = (A.toarray()[np.ix_(free, free)] for A in (bar.M, bar.K))
    return M, damping(M, K), K, [f"n{n}.{fe.DOF_NAMES[d]}" for n, d in np.array(bar.dofs)[free]]


@pytest.fixture(scope="module")
def damped(folder):
    """Rayleigh damping, a grounded damper at n84.uy and one between n120.uy and n121.uz."""
    text = (
        BASE
        + f"""
[structure.rayleigh]
alpha = {ALPHA}
beta = {BETA}

[[structure.dampers]]
dofs = ["n84.uy"]
c = {DAMPER_C}

[[structure.dampers]]
dofs = ["n120.uy", "n121.uz"]
c = 2.0e5
"""
    )
    return load_model(_write(folder, "damped.toml", text))


def test_structure_is_sparse_clamped_and_labelled(damped, bar):
    s = damped.structure
    assert s.is_sparse and s.n_dof == bar.n_dof - 6
    assert s.dofs[0] == "n2.ux" and s.dofs[-1] == f"n{TIP}.rz"
    M, D, K, labels = _reference(bar, damping=lambda M, K: ALPHA * M + BETA * K)
    assert list(s.dofs) == labels
    i, j, k = (labels.index(name) for name in ("n84.uy", "n120.uy", "n121.uz"))
    D[i, i] += DAMPER_C
    D[j, j] += 2e5
    D[k, k] += 2e5
    D[j, k] -= 2e5
    D[k, j] -= 2e5
    assert_allclose(s.D.toarray(), D, rtol=1e-12, atol=1e-9 * np.abs(D).max())
    assert_allclose(s.M.toarray(), M, rtol=1e-14, atol=0)
    assert_allclose(s.K.toarray(), K, rtol=1e-14, atol=0)


def test_static_tip_compliance_is_the_timoshenko_cantilever(damped):
    g = frf(damped.structure, [0.0, 100.0], outputs=["tool.y"], inputs=["tool.y"])
    bending = LENGTH_M**3 / (3.0 * STEEL.E * SECTION.Iz)
    shear = LENGTH_M / (STEEL.G * SECTION.shear_area_y)
    assert_allclose(g.values[0, 0, 0].real, bending + shear, rtol=1e-9)
    assert g.accuracy is not None and g.accuracy.estimate < 1e-6


def test_damped_frf_matches_direct_dense_solves(damped, bar):
    s = damped.structure
    freq = np.array([30.0, 184.0, 700.0])
    g = frf(s, np.linspace(0.0, 800.0, 801), outputs=["tool.y", "tool.z"], inputs=["tool.y"])
    M, D, K = (A.toarray() for A in (s.M, s.D, s.K))
    P = s.selection(["tool.y", "tool.z"])
    for f in freq:
        w = 2 * np.pi * f
        expected = P @ np.linalg.solve(K - w**2 * M + 1j * w * D, P[:1].T)
        assert_allclose(g.values[:, :, int(f)], expected, rtol=1e-6, atol=1e-8 * np.abs(g.values).max())


def test_damping_file_equals_rayleigh_beta_and_zeta_form(folder, bar):
    from_file = load_model(
        _write(folder, "dfile.toml", BASE.replace('dof_map = "bar.dofs"', 'dof_map = "bar.dofs"\nD = "bar_D.mtx"'))
    )
    assert_allclose(from_file.structure.D.toarray(), BETA * from_file.structure.K.toarray(), rtol=1e-12, atol=1e-6)
    # ζ = 2 % at the first and third natural frequencies: there ζ_r = α/(2ω_r) + βω_r/2 = 0.02
    undamped = modes(load_model(_write(folder, "plain.toml", BASE)).structure, n_modes=4)
    f1, f3 = float(undamped.freq_hz[0]), float(undamped.freq_hz[2])
    text = BASE + f"\n[structure.rayleigh]\nzeta = 0.02\nfreq_hz = [{f1!r}, {f3!r}]\n"
    result = modes(load_model(_write(folder, "zeta.toml", text)).structure, n_modes=4)
    assert_allclose(result.zeta[[0, 2]], 0.02, rtol=1e-6)
    assert result.zeta[1] < 0.02  # between the two frequencies ζ(ω) is lower


def test_cli_modes_frf_lobes_on_the_file_model(folder, damped, capsys):
    text = BASE.replace(
        "[structure.points.tool]", "[structure.rayleigh]\nalpha = 5.0\nbeta = 1e-5\n\n[structure.points.tool]"
    )
    path = _write(folder, "cli.toml", text + '\n[cut]\nc0 = 2e9\nbeta_deg = 22.5\nnormal = "y"\ntangent = "z"\n')
    assert main(["modes", "--model", str(path), "--count", "3"]) == 0
    printed = capsys.readouterr().out.splitlines()
    expected = modes(load_model(path).structure, n_modes=3)
    row = printed[1].split()
    assert_allclose([float(row[1]), float(row[3])], [expected.freq_hz[0], 100 * expected.zeta[0]], atol=0.005)
    assert "band-limited (1200 DOFs)" in "\n".join(printed)
    out = folder / "g.csv"
    assert main(["frf", "--model", str(path), "--freq-hz", "0:400:1", "--out", str(out)]) == 0
    values = np.loadtxt(out, delimiter=",", comments="#", skiprows=3)
    reference = frf(load_model(path).structure, values[:, 0], outputs=["tool.y"], inputs=["tool.y"]).values[0, 0]
    assert_allclose(values[:, 1] + 1j * values[:, 2], reference, rtol=1e-6, atol=1e-12)
    assert main(["lobes", "--model", str(path), "--speed-rpm", "2000:4000"]) == 0
    assert "b_lim,min" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ("fixed = [1, 999]\n", r"fixed\[1\]: FE model has no node 999"),
        ('fixed = [1, "x"]\n', r"fixed\[1\]: expected a node id or a DOF label such as 'n1.ux', got 'x'"),
        ("[structure.rayleigh]\nalpha = 1.0\nzeta = 0.02\nfreq_hz = [1.0, 2.0]\n", "either 'alpha' and 'beta' or"),
        ("[structure.rayleigh]\nzeta = 0.02\nfreq_hz = [3.0, 2.0]\n", r"freq_hz: expected two frequencies 0 < f1 < f2"),
        (
            '[[structure.dampers]]\ndofs = ["n9.uq"]\nc = 1.0\n',
            r"dampers\]\[0\]\.dofs: unknown DOF 'n9.uq'; DOFs are \[n2.ux, ",
        ),
        ('[[structure.dampers]]\ndofs = ["n9.uy"]\nc = -1.0\n', r"c: expected a number > 0 N·s/m"),
    ],
)
def test_bad_file_form_keys_name_the_key(folder, extra, match):
    text = BASE.replace("fixed = [1]\n", "") if extra.startswith("fixed") else BASE
    lines = text.split("[structure.points.tool]")
    if extra.startswith("fixed"):
        text = lines[0] + extra + "\n[structure.points.tool]" + lines[1]
    else:
        text = text + "\n" + extra
    with pytest.raises(ConfigError, match=match):
        load_model(_write(folder, "bad.toml", text))


def test_unknown_tool_dof_and_missing_points_and_bad_file(folder):
    with pytest.raises(
        ConfigError, match=r"tool\]\.dofs\.y: expected one of the DOFs \[n2\.ux, .*\(1200\)\], got 'n1\.uy'"
    ):
        load_model(_write(folder, "bad.toml", BASE.replace(f"n{TIP}.uy", "n1.uy")))
    with pytest.raises(ConfigError, match=r"missing \[structure\.points\.tool\]: name the tool point's DOFs"):
        load_model(_write(folder, "bad.toml", BASE.split("[structure.points.tool]")[0]))
    with pytest.raises(DataFormatError, match=r"bar_M\.mtx: the matrix has 1206 rows but the DOF map lists 3 DOFs"):
        (folder / "short.dofs").write_text("1, 1\n1, 2\n1, 3\n")
        load_model(_write(folder, "bad.toml", BASE.replace("bar.dofs", "short.dofs")))


def test_model_data_refuses_a_sparse_structure(damped):
    from chatterlab.errors import ModelError
    from chatterlab.io import model_data

    with pytest.raises(
        ModelError, match=r"model_data: a sparse structure \(1200 DOFs\) is not written as nested lists"
    ):
        model_data(damped.structure)


def test_vectorised_matrix_market_reading_equals_the_line_by_line_reader(folder, bar):
    # A comma in the body sends the reader down its line-by-line path: the same matrix either way.
    text = (folder / "bar_M.mtx").read_text()
    head, body = text.split("\n", 2)[:2], text.split("\n", 2)[2]
    lines = body.splitlines()
    lines[1] = lines[1].replace(" ", ", ", 1)
    (folder / "comma_M.mtx").write_text("\n".join([*head, *lines]) + "\n")
    fast, slow = fe.read_matrix_market(folder / "bar_M.mtx"), fe.read_matrix_market(folder / "comma_M.mtx")
    assert_allclose(fast.toarray(), bar.M.toarray(), rtol=1e-15, atol=0)
    assert_allclose(slow.toarray(), fast.toarray(), rtol=0, atol=0)
    lines[2] = lines[2].rsplit(" ", 1)[0] + " nan"
    (folder / "nan_M.mtx").write_text("\n".join([*head, *lines]) + "\n")
    with pytest.raises(DataFormatError, match=r"nan_M\.mtx:\d+: entry \(\d+, \d+\) is not finite"):
        fe.read_matrix_market(folder / "nan_M.mtx")
