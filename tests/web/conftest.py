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
