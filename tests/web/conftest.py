"""Fixtures of the web tests: the measured FRF of the docs, a 10 000-point FRF, the lobes the library gives."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
TOOL_FRF = ROOT / "examples" / "data" / "turning_tool_uu.csv"  # tool.u/tool.u of examples/turning_tool.toml
TWO_MODE_MODEL = ROOT / "examples" / "turning_tool.toml"
#: The page's defaults (src/chatterlab/web/static/index.html): C0 2000 N/mm², β 22.5°, 1000–8000 rpm.
FORM = {"--c0": "2000N/mm^2", "--beta": "22.5", "--speed-rpm": "1000:8000", "--speed-points": "2000"}


def library_lobes(path, *, c0=2e9, beta_deg=22.5, speed_rpm=(1000.0, 8000.0), n_speeds=2000):
    """The lobes of a 1×1 FRF file as ``chatterlab lobes --frf FILE --c0 --beta`` computes them."""
    from chatterlab.io import read_frf
    from chatterlab.process import OrthogonalCut, lobes

    frf = read_frf(path)
    cut = OrthogonalCut.single(c0, factor=float(np.sin(np.radians(beta_deg))))
    return frf, cut, lobes(frf, cut, speed_rpm=speed_rpm, n_speeds=n_speeds, point=None)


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
