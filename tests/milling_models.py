"""Milling model files (TOML texts) shared by the tests, each with the case it stands for.

Every text ends with its ``[cut]`` table, so a test adds a cut key by appending a line.
"""

#: Two coupled modes at the tool tip (500 Hz along (1, 0.3), 650 Hz along y), a 3-tooth
#: end mill of 20 mm, a_e = 10 mm (half immersion) down milling.
TWO_MODE_3_TOOTH = """
[structure]
kind = "modal"
directions = ["x", "y"]

[[structure.modes]]
freq_hz = 500.0
zeta = 0.02
k = 1.0e7
direction = [1.0, 0.3]

[[structure.modes]]
freq_hz = 650.0
zeta = 0.03
k = 1.5e7
direction = [0.0, 1.0]

[cut]
kind = "milling"
teeth = 3
diameter = 0.02
kt = 6.0e8
kr = 2.0e8
radial_depth = 0.01
"""

#: The 2-DOF tool of docs/milling.md: 520 Hz along x, 690 Hz along y, a 3-tooth end mill of
#: 20 mm at a_e = 10 mm, down milling.
DOCS_TOOL = """[structure]
kind = "modal"
directions = ["x", "y"]
[[structure.modes]]
freq_hz = 520.0
zeta = 0.025
k = 1.2e7
direction = [1.0, 0.0]
[[structure.modes]]
freq_hz = 690.0
zeta = 0.03
k = 1.8e7
direction = [0.0, 1.0]
[cut]
kind = "milling"
teeth = 3
diameter = 0.02
kt = 6.0e8
kr = 2.0e8
radial_depth = 0.01
mode = "down"
"""

#: The 1-DOF milling benchmark of Insperger & Stépán (2004), as in examples/milling_exact.py and
#: tests/floquet_cases.py: 922 Hz along y, 2 teeth, a_e/D = 0.05 down milling.
BENCHMARK_1DOF = """
[structure]
kind = "modal"
directions = ["x", "y"]
[[structure.modes]]
freq_hz = 922.0
zeta = 0.011
m = 0.03993
direction = [0.0, 1.0]
[cut]
kind = "milling"
teeth = 2
diameter = 0.02
kt = 6.0e8
kr = 2.0e8
immersion = 0.05
mode = "down"
"""


def four_tooth(pitch_variation_deg: float = 0.0) -> str:
    """Two modes at the tool tip (900 Hz along x, 1000 Hz along y; the 2-DOF benchmark's kind) and a
    4-tooth end mill of 20 mm at half immersion, down milling, pitch varied by ``pitch_variation_deg``
    (deg; 25: examples/milling_variable_pitch.py's fold at 18,000 rpm) and no helix."""
    return f"""
[structure]
kind = "modal"
point = "tool"
directions = ["x", "y"]
[[structure.modes]]
freq_hz = 900.0
zeta = 0.02
k = 1.2e7
direction = [1.0, 0.0]
[[structure.modes]]
freq_hz = 1000.0
zeta = 0.015
k = 1.0e7
direction = [0.0, 1.0]

[cut]
kind = "milling"
teeth = 4
diameter = 0.02
kt = 6.0e8
kr = 2.0e8
immersion = 0.5
mode = "down"
pitch_variation_deg = {pitch_variation_deg!r}
helix_deg = 0.0
"""


#: A cross table (``[structure] kind = "assembly"``, a template for ``str.format`` with
#: :data:`CROSS_TABLE_VALUES`): the base slides along x on the frame (spring kx), the head along y on
#: the base (ky); a diagonal spring frame–head (kd) couples x and y.  Tool on the head; a 3-tooth
#: end mill at a_e = 12 mm cutting in the directions u, v.
CROSS_TABLE = """
[structure]
kind = "assembly"
point = "tool"
[[structure.bodies]]
name = "base"
mass = {m_base}
com = [0.0, 0.0, 0.0]
inertia = [1.0, 1.0, 1.0]
[[structure.bodies]]
name = "head"
mass = {m_head}
com = [0.0, 0.0, 0.1]
inertia = [0.1, 0.1, 0.1]
[[structure.joints]]
type = "prismatic"
name = "x_guide"
body_a = "frame"
body_b = "base"
position = [0.0, 0.0, 0.0]
axis = [1.0, 0.0, 0.0]
[[structure.joints]]
type = "prismatic"
name = "y_guide"
body_a = "base"
body_b = "head"
position = [0.0, 0.0, 0.1]
axis = [0.0, 1.0, 0.0]
[[structure.connectors]]
type = "spring"
name = "kx"
body_a = "frame"
body_b = "base"
position = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
k = {kx}
d = 400.0
[[structure.connectors]]
type = "spring"
name = "ky"
body_a = "base"
body_b = "head"
position = [0.0, 0.0, 0.1]
direction = [0.0, 1.0, 0.0]
k = {ky}
d = 150.0
[[structure.connectors]]
type = "spring"
name = "kd"
body_a = "frame"
body_b = "head"
position = [0.0, 0.0, 0.1]
direction = [0.6, 0.8, 0.0]
k = 3.0e6
d = 60.0
[structure.points.tool]
body = "head"
position = [0.0, 0.0, 0.1]
[cut]
kind = "milling"
directions = ["u", "v"]
teeth = 3
diameter = 0.02
kt = 6.0e8
kr = 2.0e8
radial_depth = 0.012
mode = "down"
"""
#: The cross table's masses (kg) and guide stiffnesses (N/m).
CROSS_TABLE_VALUES = {"m_base": 12.0, "m_head": 3.0, "kx": 2.0e7, "ky": 1.5e7}
