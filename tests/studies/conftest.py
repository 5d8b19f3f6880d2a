"""Study files over the SDOF example model, whose b_lim,min = 2kζ(1+ζ)/C0 is known in closed form."""

import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
K_N_PER_M = 2.0e7  # modal stiffness of examples/sdof_model.toml


@pytest.fixture
def closed_form_b_lim_min():
    """Minimum limit width of the SDOF cut along its mode, m: eq. 7 with min Re G = -1/(4kζ(1+ζ))."""

    def b_lim_min(zeta, c0):
        return 2.0 * K_N_PER_M * zeta * (1.0 + zeta) / c0

    return b_lim_min


@pytest.fixture
def write_study(tmp_path):
    """Write a study file next to a copy of the SDOF model; returns its path."""
    model = tmp_path / "sdof_model.toml"
    model.write_text((EXAMPLES / "sdof_model.toml").read_text())

    def write(text: str, name: str = "study.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


@pytest.fixture(autouse=True)
def close_figures():
    """Close the figures a test drew (the figure functions return them open)."""
    yield
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")
