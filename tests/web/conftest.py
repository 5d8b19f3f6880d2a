"""Fixtures of the web tests: the lobes of the docs' FRF from the library, a 10 000-point FRF file."""

import numpy as np
import pytest
from web_helpers import TOOL_FRF, library_lobes


@pytest.fixture(scope="session")
def tool_lobes():
    """``(frf, cut, diagram)`` of the docs' turning-tool FRF with the page's default form."""
    return library_lobes(TOOL_FRF)


@pytest.fixture(scope="session")
def frf_10k(tmp_path_factory):
    """A two-mode receptance (500 and 800 Hz) on 10 000 frequencies, as a CSV file."""
    from chatterlab.dynamics import Structure, frf
    from chatterlab.io import write_frf

    g = frf(Structure.from_modal([500.0, 800.0], [0.03, 0.04], k=[2e7, 3e7]), np.linspace(0.0, 2000.0, 10_000))
    path = tmp_path_factory.mktemp("frf") / "two_mode_10k.csv"
    write_frf(path, g)
    return path


@pytest.fixture(scope="session")
def milling_tool_tip(tmp_path_factory):
    """A 2×2 tool tip (modes at 500 Hz along x+0.3y and 650 Hz along y) as a UFF file, and its receptance."""
    from chatterlab.dynamics import FRF, Structure, frf
    from chatterlab.io import read_frf, write_frf

    structure = Structure.from_modal(
        [500.0, 650.0], [0.02, 0.03], k=[1e7, 1.5e7], mode_directions=[[1.0, 0.3], [0.0, 1.0]], directions=("x", "y")
    )
    channels = ["tool.x", "tool.y"]
    path = tmp_path_factory.mktemp("mill") / "tip.uff"
    write_frf(path, frf(structure, np.arange(1.0, 1500.1, 0.25), outputs=channels, inputs=channels))
    read = read_frf(path)  # the file's 6 digits, as the page reads them
    order = [read.outputs.index(c) for c in ("1.+X", "1.+Y")] if "1.+X" in read.outputs else [0, 1]
    g = read.values[np.ix_(order, order)]
    return path, FRF(read.freq_hz, g, "receptance", ("x", "y"), ("x", "y"))


@pytest.fixture(scope="session")
def milling_channel_files(tmp_path_factory):
    """The tool tip of ``milling_tool_tip`` one file per channel (xx.csv, yy.csv, xy.csv; 1×1 each) and
    its 2×2 receptance as read back from them (the cross term by reciprocity)."""
    from chatterlab.dynamics import FRF, Structure, frf
    from chatterlab.io import read_frf, write_frf

    structure = Structure.from_modal(
        [500.0, 650.0], [0.02, 0.03], k=[1e7, 1.5e7], mode_directions=[[1.0, 0.3], [0.0, 1.0]], directions=("x", "y")
    )
    folder = tmp_path_factory.mktemp("channels")
    freq = np.arange(1.0, 1500.1, 0.25)
    for out, inp in (("x", "x"), ("y", "y"), ("x", "y")):
        write_frf(folder / f"{out}{inp}.csv", frf(structure, freq, outputs=[f"tool.{out}"], inputs=[f"tool.{inp}"]))
    xx, yy, xy = (read_frf(folder / f"{c}.csv").values[0, 0] for c in ("xx", "yy", "xy"))
    return folder, FRF(freq, np.array([[xx, xy], [xy, yy]]), "receptance", ("x", "y"), ("x", "y"))
