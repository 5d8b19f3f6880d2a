"""Corrupt and hostile input files end in one line naming the file, exit code 2, in bounded time.

Each file is built here; each goes through the command line as a user would give it.  Before
chatterlab._reading these raised tracebacks (pyuff's ``Exception``, ``BadZipFile``, a 298 GiB
allocation, ``RecursionError``, ``OverflowError``) or never returned (``/dev/zero``, a 100000-part
dotted key).
"""

from __future__ import annotations

import io
import re
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from chatterlab.cli import main

EXAMPLES = Path(__file__).parents[1] / "examples"
SECRET = "root:$6$SECRETHASH:19000:0:99999:7:::"
BOUND_S = 10.0  # each refusal takes milliseconds; this only catches a hang


def _flexible_body_model(tmp_path: Path, source: str) -> Path:
    """A model file whose only body is a flexible one read from ``source`` (a TOML key = value)."""
    path = tmp_path / "arm.toml"
    path.write_text(
        f"""[structure]
kind = "assembly"
point = "tool"
[[structure.bodies]]
name = "arm"
kind = "flexible"
{source}
interface = [1, 7]
modes = 3
zeta = 0.05
[[structure.joints]]
type = "rigid"
name = "root"
body_a = "frame"
body_b = "arm"
position = [0, 0, 0]
[structure.points.tool]
body = "arm"
position = [0.3, 0, 0]
""",
        encoding="utf-8",
    )
    return path


def _good_npz_bytes() -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, M=np.eye(2), K=np.eye(2), dofs=np.array([[1, 1], [2, 1]]))
    return buffer.getvalue()


def _npz_model(tmp_path: Path, content: bytes) -> tuple[list[str], str]:
    (tmp_path / "arm.npz").write_bytes(content)
    return ["modes", "--model", str(_flexible_body_model(tmp_path, 'npz = "arm.npz"'))], "arm.npz"


def uff_164_malformed(tmp_path):
    path = tmp_path / "bad164.uff"
    path.write_text("    -1\n   164\nbad units record\ngarbage\n    -1\n")
    return ["lobes", "--frf", str(path), "--c0", "2e9", "--speed-rpm", "1000:2000"], "bad164.uff"


def npz_corrupt(tmp_path):
    return _npz_model(tmp_path, b"PK\x03\x04" + bytes(range(256)))


def npz_truncated(tmp_path):
    content = _good_npz_bytes()
    return _npz_model(tmp_path, content[: len(content) // 2])


def npz_claiming_200000_squared(tmp_path):
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (200000, 200000)})
    dofs = io.BytesIO()
    np.save(dofs, np.array([[1, 1], [2, 1]]))
    archive = io.BytesIO()
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("M.npy", header.getvalue() + bytes(64))
        z.writestr("K.npy", header.getvalue() + bytes(64))
        z.writestr("dofs.npy", dofs.getvalue())
    return _npz_model(tmp_path, archive.getvalue())


def dev_zero_as_frf(tmp_path):
    link = tmp_path / "zero.csv"
    link.symlink_to("/dev/zero")
    return ["lobes", "--frf", str(link), "--c0", "2e9", "--speed-rpm", "1000:2000"], "zero.csv"


def dev_zero_as_matrix(tmp_path):
    model = _flexible_body_model(tmp_path, 'matrices = {mass = "/dev/zero", stiffness = "/dev/zero", dofs = [[1, 1]]}')
    return ["modes", "--model", str(model)], "/dev/zero"


def dev_zero_as_npz(tmp_path):
    return ["modes", "--model", str(_flexible_body_model(tmp_path, 'npz = "/dev/zero"'))], "/dev/zero"


def dev_zero_as_model(tmp_path):
    return ["modes", "--model", "/dev/zero"], "/dev/zero"


def toml_arrays_100000_deep(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("a = " + "[" * 100_000 + "]" * 100_000 + "\n")
    return ["modes", "--model", str(path)], "deep.toml"


def toml_tables_100000_deep(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("a = " + "{b = " * 100_000 + "}" * 100_000 + "\n")
    return ["modes", "--model", str(path)], "deep.toml"


def toml_dotted_key_100000_parts(tmp_path):
    path = tmp_path / "dotted.toml"
    path.write_text(".".join(["a"] * 100_000) + " = 1\n")
    return ["modes", "--model", str(path)], "dotted.toml"


def toml_study_100000_deep(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text("a = " + "[" * 100_000 + "]" * 100_000 + "\n")
    return ["sweep", str(path), "--out", str(tmp_path / "out")], "study.toml"


def toml_401_digit_integer(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text((EXAMPLES / "sdof_model.toml").read_text().replace("k = 2.0e7", "k = " + "9" * 401))
    return ["modes", "--model", str(path)], "big.toml"


def toml_5000_digit_integer(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text("a = " + "9" * 5000 + "\n")
    return ["modes", "--model", str(path)], "huge.toml"


HOSTILE = [
    uff_164_malformed,
    npz_corrupt,
    npz_truncated,
    npz_claiming_200000_squared,
    dev_zero_as_frf,
    dev_zero_as_matrix,
    dev_zero_as_npz,
    dev_zero_as_model,
    toml_arrays_100000_deep,
    toml_tables_100000_deep,
    toml_dotted_key_100000_parts,
    toml_study_100000_deep,
    toml_401_digit_integer,
    toml_5000_digit_integer,
]

EXPECTED = {
    "uff_164_malformed": r"data set 1 \(UFF 164, units\): cannot read the FRF file: malformed content",
    "npz_corrupt": r"cannot read the \.npz archive: corrupt or truncated",
    "npz_truncated": r"cannot read the \.npz archive: corrupt or truncated",
    "npz_claiming_200000_squared": r"array 'M': shape \(200000, 200000\) of float64 is 320 GB",
    "dev_zero_as_frf": r"not a regular file \(a device, pipe or socket\), expected an FRF file",
    "dev_zero_as_matrix": r"not a regular file .*, expected a matrix file",
    "dev_zero_as_npz": r"not a regular file .*, expected an \.npz archive",
    "dev_zero_as_model": r"not a regular file .*, expected a model file",
    "toml_arrays_100000_deep": "nested more than 32 deep",
    "toml_tables_100000_deep": "nested more than 32 deep",
    "toml_dotted_key_100000_parts": ":1: a dotted key of more than 32 parts",
    "toml_study_100000_deep": "nested more than 32 deep",
    "toml_401_digit_integer": r"structure\.modes\[0\]\.k: an integer of 401 digits is outside the 64-bit range",
    "toml_5000_digit_integer": "invalid TOML: an integer of thousands of digits",
}


@pytest.mark.parametrize("build", HOSTILE, ids=[b.__name__ for b in HOSTILE])
def test_hostile_input_exits_2_with_one_line_naming_the_file(build, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv, name = build(tmp_path)
    start = time.monotonic()
    code = main(argv)
    elapsed = time.monotonic() - start
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith(f"chatterlab {argv[0]}: error:"), err
    assert name in err
    assert re.search(EXPECTED[build.__name__], err), err
    assert "Traceback" not in err
    assert elapsed < BOUND_S


def _secret_file(tmp_path: Path) -> Path:
    path = tmp_path / "shadow"
    path.write_text(SECRET + "\nbin:*:19000:0:99999:7:::\n")
    return path


@pytest.mark.parametrize(
    "source",
    [
        'matrices = {mass = "shadow", stiffness = "shadow", dofs = [[1, 1]]}',  # Abaqus layout
        'matrices = {mass = "mm.mtx", stiffness = "mm.mtx", dofs = "shadow"}',  # DOF map
        'matrices = {mass = "mm.mtx", stiffness = "mm.mtx", dofs = [[1, 1]], nodes = "shadow"}',  # node table
        'matrices = {mass = "mm_secret.mtx", stiffness = "mm_secret.mtx", dofs = [[1, 1]]}',  # Matrix Market body
        'matrices = {mass = "hb_secret.rb", stiffness = "hb_secret.rb", dofs = [[1, 1]]}',  # Harwell-Boeing
    ],
)
def test_a_file_given_by_mistake_is_never_quoted(source, tmp_path, capsys):
    secret = _secret_file(tmp_path)
    (tmp_path / "mm.mtx").write_text("%%MatrixMarket matrix coordinate real symmetric\n1 1 1\n1 1 2.0\n")
    (tmp_path / "mm_secret.mtx").write_text(
        "%%MatrixMarket matrix coordinate real symmetric\n1 1 2\n" + secret.read_text()
    )
    (tmp_path / "hb_secret.rb").write_text(
        "title".ljust(72)
        + "KEY     \n"
        + "         3         1         1         1\n"
        + "RSA                        1             1             1             0\n"
        + "(10I8)          (10I8)          (4E20.12)           \n"
        + "       1       2\n       1\n"
        + SECRET
        + "\n"
    )
    model = _flexible_body_model(tmp_path, source)
    assert main(["modes", "--model", str(model)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "SECRETHASH" not in err and ":19000:" not in err, err
    assert re.search(r"(shadow|mm_secret\.mtx|hb_secret\.rb):\d+: ", err), err


def test_the_size_limit_is_checked_before_reading(tmp_path):
    from chatterlab import _reading

    path = tmp_path / "big.csv"
    path.write_text("freq_hz,re,im\n" + "1,1e-8,-1e-9\n" * 10)
    with pytest.raises(
        _reading.DataFormatError, match=r"big\.csv: 144 bytes is more than an FRF file may hold \(64 bytes\)"
    ):
        _reading.read_text(path, _reading.FileKind("FRF file", 64))


def test_a_folder_given_as_a_file_is_named(tmp_path, capsys):
    folder = tmp_path / "m.csv"
    folder.mkdir()
    assert main(["lobes", "--frf", str(folder), "--c0", "2e9", "--speed-rpm", "1000:2000"]) == 2
    assert "m.csv: is a folder, expected an FRF file" in capsys.readouterr().err


def test_a_pickled_npz_array_is_refused_without_unpickling(tmp_path, capsys):
    np.savez(tmp_path / "arm.npz", M=np.array([{"x": 1}], dtype=object), K=np.eye(2), dofs=np.array([[1, 1], [2, 1]]))
    model = _flexible_body_model(tmp_path, 'npz = "arm.npz"')
    assert main(["modes", "--model", str(model)]) == 2
    assert "array 'M': holds Python objects (pickled data), expected numbers" in capsys.readouterr().err


def test_well_formed_inputs_still_read(tmp_path):
    """The limits refuse nothing real: an FE archive and a 64-bit integer at its bound."""
    from numpy.testing import assert_allclose

    from chatterlab import _reading

    (tmp_path / "a.npz").write_bytes(_good_npz_bytes())
    arrays = _reading.read_npz_arrays(tmp_path / "a.npz")
    assert_allclose(arrays["M"], np.eye(2), rtol=0, atol=0)
    assert arrays["dofs"].tolist() == [[1, 1], [2, 1]]
    (tmp_path / "ok.toml").write_text(f"a.b.c = {2**63 - 1}\nd = [[[1]]]\n")
    assert _reading.read_toml(tmp_path / "ok.toml") == {"a": {"b": {"c": 2**63 - 1}}, "d": [[[1]]]}
    (tmp_path / "no.toml").write_text(f"x = {2**63}\n")
    with pytest.raises(_reading.ConfigError, match=r"no\.toml: x: an integer of 19 digits"):
        _reading.read_toml(tmp_path / "no.toml")


def test_an_npz_header_claiming_more_than_the_archive_holds_is_refused_before_allocating(tmp_path):
    from chatterlab import _reading

    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (1000, 1000)})
    with zipfile.ZipFile(tmp_path / "short.npz", "w") as z:
        z.writestr("M.npy", header.getvalue() + bytes(64))
    with pytest.raises(
        _reading.DataFormatError,
        match=r"short\.npz: array 'M': its header announces shape \(1000, 1000\) \(8 MB\) but the archive holds 64 bytes",
    ):
        _reading.read_npz_arrays(tmp_path / "short.npz")
