"""Outputs of every command: checked before the run, written together at its end, never over the user's files."""

import json
import os
import signal
import stat
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import chatterlab._files as files
from chatterlab._files import OUTPUT_MARKER, OutputSet, atomic_write
from chatterlab.cli import main
from chatterlab.dynamics import Structure, frf
from chatterlab.errors import ConfigError
from chatterlab.io import read_frf, write_frf

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SPEEDS = ["--speed-rpm", "2000:30000", "--speed-points", "200"]


@pytest.fixture
def measured(tmp_path):
    path = tmp_path / "m.csv"
    write_frf(path, frf(Structure.from_modal([500.0], [0.03], k=[2e7]), np.arange(1.0, 1500.0, 1.0)))
    return path


def _lobes(measured, *outputs):
    return main(["lobes", "--frf", str(measured), "--c0", "1e9", *SPEEDS, *outputs])


def _tree(folder):
    return {p: p.read_bytes() if p.is_file() else None for p in sorted(folder.rglob("*"))}


@pytest.mark.parametrize(
    "argv",
    [
        ["lobes", "--frf", "{m}", "--c0", "1e9", *SPEEDS, "--csv", "{m}"],
        ["lobes", "--frf", "{m}", "--c0", "1e9", *SPEEDS, "--json", "{alias}"],
        ["fit", "--frf", "{m}", "--model-out", "{m}"],
        ["frf", "--model", "{model}", "--freq-hz", "1:100:1", "--out", "{model}"],
        ["modes", "--model", "{model}", "--json", "{model}"],
    ],
)
def test_an_output_onto_an_input_is_refused_and_the_input_kept(argv, measured, sdof_model, tmp_path, capsys):
    model = sdof_model
    (tmp_path / "sub").mkdir()
    alias = tmp_path / "sub" / ".." / "m.csv"  # the same file by another spelling
    before = _tree(tmp_path)
    assert main([a.format(m=measured, model=model, alias=alias) for a in argv]) == 2
    err = capsys.readouterr().err
    assert "would overwrite the input" in err and err.count("\n") == 1
    assert _tree(tmp_path) == before


def test_two_outputs_with_one_path_are_refused(measured, tmp_path, capsys):
    out = tmp_path / "out.txt"
    assert _lobes(measured, "--json", str(out), "--csv", str(out)) == 2
    assert "the same path as --json" in capsys.readouterr().err
    assert not out.exists()


def test_a_failing_output_leaves_no_other_output(measured, tmp_path, capsys):
    # --plot fails while it is written (no such image format), after --json and --csv were staged.
    json_out, csv_out = tmp_path / "l.json", tmp_path / "l.csv"
    before = _tree(tmp_path)
    assert _lobes(measured, "--json", str(json_out), "--csv", str(csv_out), "--plot", str(tmp_path / "l.nope")) == 2
    assert "nope" in capsys.readouterr().err
    assert _tree(tmp_path) == before  # not even a temporary file


def test_outputs_are_checked_before_the_run(tmp_path, capsys):
    # drive --out would have been filled with plots before the --json path was found unusable.
    blocker = tmp_path / "file"
    blocker.write_text("")
    before = _tree(tmp_path)
    rc = main(
        [
            "drive",
            "--model",
            str(EXAMPLES / "feed_axis.toml"),
            "--out",
            str(tmp_path / "plots"),
            "--json",
            str(blocker / "x.json"),
        ]
    )
    assert rc == 2 and "is not a folder" in capsys.readouterr().err
    assert _tree(tmp_path) == before


def test_missing_output_folders_are_created_with_the_umask(measured, tmp_path):
    old = os.umask(0o027)
    try:
        out = tmp_path / "new" / "deeper" / "lobes.json"
        assert _lobes(measured, "--json", str(out)) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o640
    assert stat.S_IMODE(out.parent.stat().st_mode) == 0o750
    assert json.loads(out.read_text())["b_lim_min_m"] > 0


def test_a_replaced_file_keeps_its_mode(measured, tmp_path):
    out = tmp_path / "lobes.csv"
    out.write_text("old")
    out.chmod(0o604)
    assert _lobes(measured, "--csv", str(out)) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o604 and out.read_text() != "old"


def test_a_symlink_is_followed_and_kept(measured, tmp_path):
    real = tmp_path / "real.json"
    real.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    assert _lobes(measured, "--json", str(link)) == 0
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert json.loads(real.read_text())["b_lim_min_m"] > 0


def test_a_device_is_written_in_place_never_replaced(measured):
    assert _lobes(measured, "--json", "/dev/null", "--csv", "/dev/null") == 2  # one path twice
    assert _lobes(measured, "--json", "/dev/null") == 0
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_dash_is_standard_output_and_messages_go_to_stderr(measured, capsys):
    assert _lobes(measured, "--json", "-") == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)  # nothing but the JSON on stdout
    k, zeta, c0 = 2e7, 0.03, 1e9
    assert_allclose(data["b_lim_min_m"], 2 * k * zeta * (1 + zeta) / c0, rtol=2e-3)
    assert "b_lim,min" in captured.err


def test_dash_is_refused_for_a_format_chosen_by_suffix(measured, capsys):
    assert _lobes(measured, "--plot", "-") == 2
    assert "--plot -: standard output takes text" in capsys.readouterr().err


def test_atomic_write_refuses_a_folder_and_leaves_no_temporary_file(tmp_path):
    with pytest.raises(ConfigError, match="is a folder"):
        atomic_write(tmp_path, lambda p: p.write_text("x"))

    def fail(path):
        path.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "f.txt", fail)
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_during_the_folder_swap_waits_for_it(tmp_path, monkeypatch):
    target = tmp_path / "results"
    target.mkdir()
    (target / OUTPUT_MARKER).write_text("")
    (target / "old.txt").write_text("old")
    outputs = OutputSet(command="paper")
    outputs.declare("--out", target, kind="folder")
    (outputs.folder("--out") / "new.txt").write_text("new")
    rename = os.rename

    def interrupted_rename(src, dst):
        rename(src, dst)
        os.kill(os.getpid(), signal.SIGINT)  # the user presses Ctrl-C between the two renames

    monkeypatch.setattr(files.os, "rename", interrupted_rename)
    with pytest.raises(KeyboardInterrupt):
        outputs.commit()
    assert sorted(p.name for p in target.iterdir()) == [OUTPUT_MARKER, "new.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["results"]  # nothing half-deleted beside it


def test_read_back_of_a_committed_frf(sdof_model, tmp_path):
    # frf --out goes through the same set: the file a later command reads is the whole file.
    out = tmp_path / "h.uff"
    assert main(["frf", "--model", str(sdof_model), "--freq-hz", "1:1000:1", "--out", str(out)]) == 0
    back = read_frf(out)
    ref = frf(Structure.from_modal([500.0], [0.03], k=[2e7]), np.arange(1.0, 1001.0, 1.0))
    assert_allclose(back.values, ref.values, rtol=1e-6, atol=0)
