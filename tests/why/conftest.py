"""Fixtures of the "why" tests: a two-mass assembly in series (analytic), the cross slide, once per module."""

import pytest

M1, M2 = 20.0, 5.0  # kg: the base and the head (the tool)
K1, K2 = 4.0e7, 1.0e7  # N/m: frame–base and base–head springs
BETA = 2.0e-5  # s: stiffness-proportional damping d = β k of both springs

#: frame —k1— base (m1) —k2— head (m2, the tool), both sliding along x on prismatic guides.
TWO_MASS_MODEL = f"""
[structure]
kind = "assembly"
point = "tool"

[[structure.bodies]]
name = "base"
mass = {M1}
com = [0.0, 0.0, 0.0]
inertia = [1.0, 1.0, 1.0]

[[structure.bodies]]
name = "head"
mass = {M2}
com = [0.1, 0.0, 0.0]
inertia = [0.1, 0.1, 0.1]

[[structure.joints]]
type = "prismatic"
name = "base_guide"
body_a = "frame"
body_b = "base"
position = [0.0, 0.0, 0.0]
axis = [1.0, 0.0, 0.0]

[[structure.joints]]
type = "prismatic"
name = "head_guide"
body_a = "base"
body_b = "head"
position = [0.1, 0.0, 0.0]
axis = [1.0, 0.0, 0.0]

[[structure.connectors]]
type = "spring"
name = "k1"
body_a = "frame"
body_b = "base"
position = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
k = {K1}
d_per_k = {BETA}

[[structure.connectors]]
type = "spring"
name = "k2"
body_a = "base"
body_b = "head"
position = [0.1, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
k = {K2}
d_per_k = {BETA}

[structure.points.tool]
body = "head"
position = [0.1, 0.0, 0.0]

[cut]
c0 = 2.0e9
normal = [1.0, 0.0, 0.0]
force = [1.0, 0.0, 0.0]
"""


@pytest.fixture(scope="session")
def two_mass_parameters():
    """``(m1, m2, k1, k2, β)`` of :data:`TWO_MASS_MODEL`: kg, N/m, s."""
    return M1, M2, K1, K2, BETA


@pytest.fixture(scope="session")
def two_mass_file(tmp_path_factory):
    """The two-mass series model as a file."""
    path = tmp_path_factory.mktemp("why") / "two_mass.toml"
    path.write_text(TWO_MASS_MODEL, encoding="utf-8")
    return path


@pytest.fixture(scope="session")
def two_mass(two_mass_file):
    """The two-mass series model as a Machine."""
    from chatterlab.io import load_model

    return load_model(two_mass_file)


@pytest.fixture(scope="session")
def cross_slide_machine():
    """The built-in cross slide (with its drives); treat as read-only."""
    from chatterlab.models import cross_slide

    return cross_slide()
