"""Progress on a terminal, nothing extra when piped or --quiet, warnings in one line (issue 11, item 16)."""

import io
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import chatterlab.cli._progress as progress_module
from chatterlab.cli import main
from chatterlab.cli._progress import Progress
from chatterlab.dynamics import Structure, frf
from chatterlab.io import write_frf

SRC = Path(__file__).resolve().parents[2] / "src"


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def sdof_csv(tmp_path):
    s = Structure.from_modal([500.0], [0.03], k=[2e7], directions=("u",))
    path = tmp_path / "g.csv"
    write_frf(path, frf(s, np.arange(0.0, 1500.0, 0.5)))
    return path


def test_counted_stages_show_elapsed_time_and_time_left(monkeypatch):
    clock = iter([0.0, 0.0, 0.5, 2.0, 2.1, 2.2])
    monkeypatch.setattr(progress_module.time, "monotonic", lambda: next(clock))
    terminal = _Terminal()
    progress = Progress("paper", stream=terminal)  # t = 0
    progress("δ study", 0, 4)  # t = 0: the count starts
    progress("δ study", 1, 4)  # t = 0.5: within a second of the last line, not shown
    progress("δ study", 2, 4)  # t = 2: 1 s a step, two to go
    progress("δ study", 4, 4)  # t = 2.1: the last step is always shown
    progress("writing")  # t = 2.2: a stage without a count
    assert terminal.getvalue().splitlines() == [
        "chatterlab paper: δ study 0/4, 0 s",
        "chatterlab paper: δ study 2/4, 2 s, about 2 s left",
        "chatterlab paper: δ study 4/4, 2 s",
        "chatterlab paper: writing, 2 s",
    ]


def test_nothing_is_written_when_not_a_terminal_or_quiet():
    piped, quiet = io.StringIO(), _Terminal()
    for progress in (Progress("fit", stream=piped), Progress("fit", stream=quiet, quiet=True)):
        progress("fitting the modes")
        progress("time steps", 3, 10)
    assert piped.getvalue() == quiet.getvalue() == ""


def test_a_command_on_a_terminal_reports_its_stages(sdof_csv, capsys, monkeypatch):
    argv = ["lobes", "--frf", str(sdof_csv), "--c0", "1e9", "--speed-rpm", "3000:12000"]
    assert main(argv) == 0
    piped = capsys.readouterr()
    assert piped.err == ""  # piped: only the results, on stdout

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main(argv) == 0
    terminal = capsys.readouterr()
    assert terminal.out == piped.out
    assert [line.split(",")[0] for line in terminal.err.splitlines()] == [
        "chatterlab lobes: reading the FRF",
        "chatterlab lobes: lobes",
    ]

    for quiet in (["--quiet", *argv], [*argv, "-q"]):
        assert main(quiet) == 0
        assert capsys.readouterr() == (piped.out, "")


def test_paper_results_reports_every_step(paper_quick_progress):
    results, calls = paper_quick_progress
    # 3 directions, 4 diagrams, 2 exact checks, 3 δ (with the paper's), 2 × 2 nut positions, Table V
    assert results.delta.size == 3
    assert [done for _, done, _ in calls] == list(range(18))
    assert {total for _, _, total in calls} == {17}
    assert [stage for stage, _, _ in calls].count("δ study") == 3 and calls[-1][0] == "Table V"


def test_warnings_print_as_one_line_naming_the_command(tmp_path):
    # A cross-point FRF warns in fit_modes; run as a user runs it, outside pytest's warning capture.
    s = Structure.from_modal(
        [200.0, 500.0], [0.02, 0.02], k=[1e7, 1e7], mode_directions=[[1.0, 1.0], [1.0, -1.0]], directions=("x", "y")
    )
    path = tmp_path / "cross.csv"
    write_frf(path, frf(s, np.arange(0.0, 800.0, 0.5), outputs=["tool.y"], inputs=["tool.x"]))
    run = subprocess.run(
        [sys.executable, "-m", "chatterlab.cli", "fit", "--frf", str(path), "--model-out", str(tmp_path / "m.toml")],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(SRC), "MPLBACKEND": "Agg"},
    )
    assert run.returncode == 2
    lines = run.stderr.splitlines()
    warned = [line for line in lines if "warning" in line]
    # raised twice (by modal_stiffness from the command and from to_model_data), shown once
    assert len(warned) == 1 and warned[0].startswith("chatterlab fit: warning: modal_stiffness: mode 2 (500 Hz)")
    assert "modal constant <= 0" in warned[0]
    assert "UserWarning" not in run.stderr and ".py:" not in run.stderr
    assert lines[-1].startswith("chatterlab fit: error: ")


def test_the_warning_format_is_restored_after_main(sdof_csv, capsys):
    # (that pytest.warns still records inside main: tests/cli/test_fit_cli.py, the cross-point FRF)
    before = warnings.formatwarning
    assert main(["lobes", "--frf", str(sdof_csv), "--c0", "1e9", "--speed-rpm", "3000:12000"]) == 0
    assert warnings.formatwarning is before
    assert warnings.formatwarning("w", UserWarning, "f.py", 3).startswith("f.py:3: UserWarning: w")
    capsys.readouterr()
