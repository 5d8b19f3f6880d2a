"""Fixtures shared by the command-line tests."""

import pytest

SDOF_MODEL = """
[structure]
kind = "modal"
directions = ["y"]
[[structure.modes]]
freq_hz = 500.0
zeta = 0.03
k = 2.0e7
direction = [1.0]
[cut]
c0 = 1.0e9
normal = [1.0]
force = [1.0]
"""


@pytest.fixture
def sdof_model(tmp_path):
    """A 500 Hz, ζ = 3 %, 2e7 N/m single-mode model file with a [cut] (C0 = 1e9 N/m²)."""
    path = tmp_path / "sdof.toml"
    path.write_text(SDOF_MODEL)
    return path
