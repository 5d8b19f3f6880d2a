"""Assembly.element_matrices: each body's and connector's share of the linearized M, D, K."""

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from chatterlab.io import load_model

EXAMPLES = Path(__file__).parents[2] / "examples"


def test_the_shares_sum_to_the_linearized_matrices_and_name_their_machine_element():
    machine = load_model(EXAMPLES / "screw_axis.toml")
    parts = machine.assembly.element_matrices()
    for name in ("M", "D", "K"):
        total = getattr(machine.structure, name)
        assert_allclose(sum(getattr(p, name) for p in parts), total, rtol=0, atol=1e-12 * np.abs(total).max())
    by_name = {p.name: p for p in parts}
    assert by_name["holder"].kind == "flexible body" and by_name["holder"].element is None
    assert by_name["w_screw.nut_axial"].element == "w_screw"
    assert {p.element for p in parts if p.name.startswith("w_guide.")} == {"w_guide"}
    assert all(p.dofs == machine.structure.dofs for p in parts)
    # A connector has no mass; a rigid body no stiffness.
    assert not by_name["w_screw.nut_axial"].M.any() and not by_name["carriage"].K.any()
