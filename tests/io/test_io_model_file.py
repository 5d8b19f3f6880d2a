"""Model files (TOML): both foundation forms against hand-built structures, cuts, dispatch, errors."""

import copy
import sys
import textwrap
import types

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure, frf
from chatterlab.errors import ConfigError, ModelError
from chatterlab.io import MachineModel, dump_model, load_model, model_data, model_from_dict, model_to_toml
from chatterlab.process import OrthogonalCut

FREQ = np.linspace(1.0, 600.0, 600)

MODAL = """
[structure]
kind = "modal"
directions = ["x", "y"]

[[structure.modes]]
freq_hz = 250.0
zeta = 0.012
k = 3.0e8
direction = [0.5, 0.866]

[[structure.modes]]
freq_hz = 410.0
zeta = 0.03
m = 12.0
direction = [1.0, 0.0]

[cut]
c0 = 1e9
normal = [0.0, 1.0]
force = [0.0, 1.0]
"""

MATRICES = """
[structure]
kind = "matrices"
dofs = ["x1", "x2"]
M = [[20.0, 0.0], [0.0, 5.0]]
D = [[900.0, -300.0], [-300.0, 300.0]]
K = [[3.0e7, -1.0e7], [-1.0e7, 1.0e7]]

[cut]
c0 = 2e9
beta_deg = 22.5
normal = "x2"
tangent = "x1"
"""


def write(tmp_path, text, name="model.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def modal_receptance(freq_hz, modes):
    """Closed form Σ_r d_r d_rᵀ / (k_r (1 - (ω/ω_r)² + 2jζ_r ω/ω_r)), shape (2, 2, n)."""
    out = np.zeros((2, 2, len(freq_hz)), dtype=complex)
    for f_r, zeta, k, d in modes:
        d = np.asarray(d) / np.linalg.norm(d)
        r = np.asarray(freq_hz) / f_r
        out += np.outer(d, d)[..., None] / (k * (1 - r**2 + 2j * zeta * r))
    return out


def test_modal_form_gives_the_closed_form_receptance(tmp_path):
    model = load_model(write(tmp_path, MODAL))
    assert isinstance(model, MachineModel)
    assert model.point == "tool" and model.drives == () and model.assembly is None
    assert model.source.endswith("model.toml")
    k2 = 12.0 * (2 * np.pi * 410.0) ** 2
    expected = modal_receptance(FREQ, [(250.0, 0.012, 3.0e8, [0.5, 0.866]), (410.0, 0.03, k2, [1.0, 0.0])])
    g = frf(model.system(), FREQ, outputs=["tool.x", "tool.y"], inputs=["tool.x", "tool.y"])
    assert_allclose(g.values, expected, rtol=1e-10, atol=0)
    assert model.system(with_drive=False) is model.structure


def test_modal_form_equals_the_hand_built_structure_and_cut(tmp_path):
    model = load_model(write(tmp_path, MODAL))
    k2 = 12.0 * (2 * np.pi * 410.0) ** 2
    by_hand = Structure.from_modal(
        [250.0, 410.0], [0.012, 0.03], k=[3.0e8, k2], mode_directions=[[0.5, 0.866], [1.0, 0.0]], directions=("x", "y")
    )
    assert_allclose(frf(model.structure, FREQ).values, frf(by_hand, FREQ).values, rtol=1e-12, atol=0)
    cut = OrthogonalCut(1e9, [0.0, 1.0], [0.0, 1.0], ("x", "y"))
    assert_allclose(
        model.cut.oriented(frf(model.structure, FREQ), point="tool").values,
        cut.oriented(frf(by_hand, FREQ), point="tool").values,
        rtol=1e-12,
        atol=0,
    )


def test_matrices_form_gives_the_direct_solve_and_the_beta_cut(tmp_path):
    model = load_model(write(tmp_path, MATRICES))
    M = np.array([[20.0, 0.0], [0.0, 5.0]])
    D = np.array([[900.0, -300.0], [-300.0, 300.0]])
    K = np.array([[3.0e7, -1.0e7], [-1.0e7, 1.0e7]])
    w = 2 * np.pi * FREQ
    expected = np.linalg.inv(K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * D[None])
    g = frf(model.structure, FREQ, outputs=["tool.x1", "tool.x2"], inputs=["tool.x1", "tool.x2"])
    assert_allclose(g.values, np.moveaxis(expected, 0, -1), rtol=1e-10, atol=0)
    beta = np.radians(22.5)
    assert model.cut.directions == ("x1", "x2")
    assert_allclose(model.cut.normal, [0.0, 1.0], rtol=0, atol=0)
    assert_allclose(model.cut.force, [np.cos(beta), np.sin(beta)], rtol=1e-15)
    assert model.cut.c0 == 2e9


def test_matrices_points_by_dof_map_and_by_matrix(tmp_path):
    text = MATRICES.split("[cut]")[0] + textwrap.dedent(
        """
        point = "tip"
        [structure.points.tip]
        dofs = { u = "x2" }
        [structure.points.middle]
        directions = ["u"]
        matrix = [[0.5, 0.5]]
        [cut]
        c0 = 1e9
        normal = [1.0]
        force = [1.0]
        factor = 0.8
        """
    )
    model = load_model(write(tmp_path, text))
    assert model.point == "tip" and sorted(model.structure.points) == ["middle", "tip"]
    g = frf(model.structure, FREQ, outputs=["tip.u", "middle.u"], inputs=["tip.u"])
    q = frf(model.structure, FREQ, outputs=["x1", "x2"], inputs=["x2"]).values
    assert_allclose(g.values[0], q[1], rtol=1e-12, atol=0)
    assert_allclose(g.values[1], 0.5 * (q[0] + q[1]), rtol=1e-12, atol=0)
    assert model.cut.factor == 0.8 and model.cut.directions == ("u",)


def test_cut_in_a_subset_of_the_point_directions(tmp_path):
    text = MODAL.replace('directions = ["x", "y"]', 'directions = ["x", "y"]\npoint = "tcp"').split("[cut]")[0]
    text += '[cut]\nc0 = 1e9\ndirections = ["y"]\nnormal = [2.0]\nforce = [1.0]\n'
    model = load_model(write(tmp_path, text))
    assert model.point == "tcp" and model.cut.directions == ("y",)
    assert_allclose(model.cut.normal, [1.0], rtol=0)


def test_load_dump_load_round_trips_both_forms(tmp_path):
    for text in (MODAL, MATRICES):
        first = load_model(write(tmp_path, text))
        again = tmp_path / "again.toml"
        dump_model(again, first)
        second = load_model(again)
        assert second.data == first.data
        assert_allclose(frf(second.structure, FREQ).values, frf(first.structure, FREQ).values, rtol=0, atol=0)
        assert_allclose(second.cut.force, first.cut.force, rtol=0, atol=0)


def test_model_data_writes_any_structure_exactly(tmp_path):
    source = load_model(write(tmp_path, MODAL))
    data = model_data(source.structure, cut=source.cut)
    path = tmp_path / "matrices.toml"
    path.write_text(model_to_toml(data), encoding="utf-8")
    rebuilt = load_model(path)
    for name in ("M", "D", "K"):
        assert_allclose(getattr(rebuilt.structure, name), getattr(source.structure, name), rtol=0, atol=0)
    assert_allclose(rebuilt.structure.point("tool").matrix, source.structure.point("tool").matrix, rtol=0, atol=0)
    assert_allclose(rebuilt.cut.normal, source.cut.normal, rtol=0, atol=0)


def test_with_value_rebuilds_and_leaves_the_original(tmp_path):
    model = load_model(write(tmp_path, MODAL))
    stiffer = model.with_value("structure.modes[0].k", 6.0e8)
    assert model.data["structure"]["modes"][0]["k"] == 3.0e8
    g0 = frf(model.structure, [250.0], outputs=["tool.y"], inputs=["tool.y"]).values
    g1 = frf(stiffer.structure, [250.0], outputs=["tool.y"], inputs=["tool.y"]).values
    assert abs(g1[0, 0, 0]) < 0.6 * abs(g0[0, 0, 0])
    with pytest.raises(ConfigError, match=r"path 'structure.modes\[5\].k': structure.modes has 2 entries, no index 5"):
        model.with_value("structure.modes[5].k", 1.0)
    with pytest.raises(ConfigError, match=r"path 'structure..k': bad part ''"):
        model.with_value("structure..k", 1.0)


def test_the_parsed_data_is_a_private_copy():
    import tomllib

    data = tomllib.loads(MODAL)
    model = model_from_dict(data)
    data["structure"]["modes"][0]["k"] = -1.0
    assert model.data["structure"]["modes"][0]["k"] == 3.0e8
    assert model.source == "<dict>"


# ----------------------------------------------------------------------------- dispatch
class _FakeAssembly:
    def __init__(self, table, where, base_dir):
        self.table, self.where, self.base_dir = table, where, base_dir

    def linearize(self):
        return Structure.from_modal([300.0], [0.05], k=[1e8], directions=("u", "v", "w"), mode_directions=[[1, 0, 0]])


def test_assembly_kind_dispatches_to_mechanics(monkeypatch):
    fake = types.ModuleType("chatterlab.mechanics")
    fake.assembly_from_dict = lambda table, *, where, base_dir: _FakeAssembly(table, where, base_dir)
    monkeypatch.setitem(sys.modules, "chatterlab.mechanics", fake)
    data = {
        "structure": {"kind": "assembly", "bodies": [{"name": "slide", "mass": 10.0}]},
        "cut": {"c0": 2e9, "beta_deg": 22.5, "normal": "u", "tangent": "v"},
    }
    model = model_from_dict(data, source="cross.toml")
    assert isinstance(model.assembly, _FakeAssembly)
    assert model.assembly.table == {"bodies": [{"name": "slide", "mass": 10.0}]}  # kind/point are the loader's
    assert model.assembly.where == "cross.toml: [structure]"
    assert model.assembly.base_dir is None  # relative files: the current folder
    assert model.structure.points["tool"].directions == ("u", "v", "w")
    assert model.cut.directions == ("u", "v", "w")


def test_drives_dispatch_and_system_couples_them(monkeypatch):
    calls = {}
    fake = types.ModuleType("chatterlab.drive")

    def drives_from_dict(tables, *, where):
        calls["where"] = where
        return [("drive", t["axis"]) for t in tables]

    def couple(structure, drives):
        calls["couple"] = (structure, drives)
        return "coupled"

    fake.drives_from_dict, fake.couple = drives_from_dict, couple
    monkeypatch.setitem(sys.modules, "chatterlab.drive", fake)
    import tomllib

    data = tomllib.loads(MODAL + '\n[[drives]]\naxis = "x"\n[[drives]]\naxis = "y"\n')
    model = model_from_dict(data, source="m.toml")
    assert model.drives == (("drive", "x"), ("drive", "y"))
    assert calls["where"] == "m.toml: [[drives]]"
    assert model.system() == "coupled" and calls["couple"] == (model.structure, model.drives)
    assert model.system(with_drive=False) is model.structure


# ----------------------------------------------------------------------------- errors
def modal(**changes):
    import tomllib

    data = tomllib.loads(MODAL)
    for path, value in changes.items():
        node = data
        *head, last = path.split("/")
        for step in head:
            node = node[int(step)] if step.isdigit() else node[step]
        if value is None:
            del node[int(last) if last.isdigit() else last]
        else:
            node[int(last) if last.isdigit() else last] = value
    return data


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"structure/modes/1/freq_hz": -5},
            r"m\.toml: \[structure\.modes\]\[1\]\.freq_hz: expected a number > 0 Hz, got -5",
        ),
        ({"structure/modes/0/zeta": "0.01"}, r"\[structure\.modes\]\[0\]\.zeta: expected a number >= 0, got '0\.01'"),
        ({"structure/modes/0/k": True}, r"\[structure\.modes\]\[0\]\.k: expected a number > 0 N/m, got True"),
        ({"structure/modes/0/k": 0.0}, r"\[structure\.modes\]\[0\]\.k: expected a number > 0 N/m, got 0\.0"),
        ({"structure/modes/1/m": -2.0}, r"\[structure\.modes\]\[1\]\.m: expected a number > 0 kg"),
        ({"structure/modes/0/m": 3.0}, r"\[structure\.modes\]\[0\]: give exactly one of 'k' .* or 'm'"),
        ({"structure/modes/0/freq_hz": None}, r"\[structure\.modes\]\[0\]: missing required key 'freq_hz'"),
        (
            {"structure/modes/0/direction": [1.0]},
            r"\[structure\.modes\]\[0\]\.direction: expected a list of 2 numbers \(in \['x', 'y'\]\), got \[1\.0\]",
        ),
        ({"structure/modes/0/direction": [0.0, 0.0]}, r"\.direction: expected a vector that is not zero"),
        ({"structure/modes/0/direction": None}, r"\[structure\.modes\]\[0\]: missing required key 'direction'"),
        (
            {"structure/modes/0/freq": 250.0},
            r"\[structure\.modes\]\[0\]: unknown key 'freq'; allowed keys are \['freq_hz', 'zeta', 'k', 'm', 'direction'\]",
        ),
        ({"structure/modes": []}, r"\[\[structure\.modes\]\]: expected at least one table"),
        ({"structure/directions": ["x", "x"]}, r"\[structure\]\.directions: expected unique names"),
        (
            {"structure/kind": "fe"},
            r"\[structure\]\.kind: expected one of \['modal', 'matrices', 'assembly'\], got 'fe'",
        ),
        (
            {"structure/dofs": ["a"]},
            r"\[structure\]: unknown key 'dofs'; allowed keys are \['kind', 'point', 'directions', 'modes'\]",
        ),
        ({"structure": None}, r"m\.toml: missing required key 'structure'"),
        ({"cutting": {}}, r"m\.toml: unknown key 'cutting'; allowed keys are \['structure', 'cut', 'drives'\]"),
        ({"cut/c0": -1e9}, r"\[cut\]\.c0: expected a number > 0 N/m², got -1000000000\.0"),
        ({"cut/c0": None}, r"\[cut\]: missing required key 'c0'"),
        ({"cut/normal": [0.0, 1.0, 0.0]}, r"\[cut\]\.normal: expected a list of 2 numbers"),
        ({"cut/force": [0.0, 0.0]}, r"\[cut\]\.force: expected a vector that is not zero"),
        ({"cut/beta_deg": 22.5}, r"\[cut\]: give either 'beta_deg' .* or a 'force' vector"),
        ({"cut/tangent": "x"}, r"\[cut\]: 'tangent' goes with 'beta_deg'"),
        (
            {"cut/directions": ["z"]},
            r"\[cut\]\.directions: expected directions of point 'tool' \['x', 'y'\], got \['z'\]",
        ),
        ({"cut/factor": 0}, r"\[cut\]\.factor: expected a non-zero number"),
        ({"cut/normal ": [1.0, 0.0]}, r"\[cut\]: unknown key 'normal '"),
        ({"drives": {"axis": "x"}}, r"m\.toml: \[\[drives\]\]: expected an array of tables"),
    ],
)
def test_bad_modal_model_is_refused_naming_table_and_key(changes, message):
    with pytest.raises(ConfigError, match=message):
        model_from_dict(modal(**changes), source="m.toml")


def test_bad_beta_cut_names_its_key(tmp_path):
    bad = MATRICES.replace('normal = "x2"', 'normal = "x3"')
    with pytest.raises(ConfigError, match=r"\[cut\]\.normal: expected one of \['x1', 'x2'\], got 'x3'"):
        load_model(write(tmp_path, bad))
    same = MATRICES.replace('tangent = "x1"', 'tangent = "x2"')
    with pytest.raises(ConfigError, match=r"\[cut\]\.tangent: expected a direction other than the normal 'x2'"):
        load_model(write(tmp_path, same))


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "M = [[20.0, 0.0], [0.0, 5.0]]",
            "M = [[20.0, 0.0], [0.0]]",
            r"\[structure\]\.M\[1\]: expected a row of 2 numbers, got \[0\.0\]",
        ),
        (
            "M = [[20.0, 0.0], [0.0, 5.0]]",
            "M = [[20.0, 1.0], [0.0, 5.0]]",
            r"model\.toml: \[structure\]: M: not symmetric",
        ),
        (
            "M = [[20.0, 0.0], [0.0, 5.0]]",
            "M = [[20.0, 0.0], [0.0, -5.0]]",
            r"\[structure\]: M: must be positive definite",
        ),
        ("K = [[3.0e7, -1.0e7], [-1.0e7, 1.0e7]]", "", r"\[structure\]: missing required key 'K'"),
        (
            'dofs = ["x1", "x2"]',
            'dofs = "x1"',
            r"\[structure\]\.dofs: expected a non-empty list of unique names, got 'x1'",
        ),
        (
            'kind = "matrices"',
            'kind = "matrices"\npoints = { tip = { dofs = { u = "x9" } } }',
            r"\[structure\.points\.tip\]\.dofs\.u: expected one of the DOFs \['x1', 'x2'\], got 'x9'",
        ),
        (
            'kind = "matrices"',
            'kind = "matrices"\npoints = { tip = { dofs = { u = "x1" } } }',
            r"\[structure\]\.point: the tool point 'tool' is not one of the points \['tip'\]",
        ),
        (
            'kind = "matrices"',
            'kind = "matrices"\npoints = { tool = { directions = ["u"], matrix = [[1.0]] } }',
            r"\[structure\.points\.tool\]\.matrix\[0\]: expected a row of 2 numbers",
        ),
        (
            'kind = "matrices"',
            'kind = "matrices"\npoints = { tool = { dof = { u = "x1" } } }',
            r"\[structure\.points\.tool\]: unknown key 'dof'; allowed keys are \['dofs', 'directions', 'matrix'\]",
        ),
        ("c0 = 2e9", "c0 = 2e9\nc1 = 3", r"\[cut\]: unknown key 'c1'"),
        ("c0 = 2e9", "c0 = 2e9 2e9", r"model\.toml: invalid TOML: .*\(at line 10, column"),
    ],
)
def test_bad_matrices_model_is_refused(tmp_path, old, new, message):
    assert old in MATRICES
    with pytest.raises(ConfigError, match=message):
        load_model(write(tmp_path, MATRICES.replace(old, new)))


def test_a_file_that_is_not_utf8_is_refused(tmp_path):
    path = tmp_path / "latin.toml"
    path.write_bytes(b'[structure]\nkind = "caf\xe9"\n')
    with pytest.raises(ConfigError, match=r"latin\.toml: not UTF-8 text"):
        load_model(path)


def test_the_machine_model_checks_its_tool_point_and_cut():
    s = Structure.from_modal([100.0], [0.05], k=[1e7], directions=("y",))
    with pytest.raises(ModelError, match="unknown point 'spindle'"):
        MachineModel(s, point="spindle")
    with pytest.raises(ModelError, match=r"cut: directions \['x'\] are not directions of point 'tool'"):
        MachineModel(s, cut=OrthogonalCut(1e9, [1.0], [1.0], ("x",)))
    assert copy.copy(MachineModel(s)).system() is s


def test_a_real_feed_drive_is_coupled_through_the_model_file():
    """Contract with chatterlab.drive: [[drives]] → couple(); the servo holds the slide at 0.1 Hz."""
    lead = 0.005  # m/rev; slide x = r·θ with r = lead/2π, screw stiffness k between them
    r, k = lead / (2 * np.pi), 5e8
    data = {
        "structure": {
            "kind": "matrices",
            "dofs": ["theta", "x"],
            "M": [[2e-4, 0.0], [0.0, 50.0]],
            "D": [[1e-3, 0.0], [0.0, 2000.0]],
            "K": (k * np.array([[r * r, -r], [-r, 1.0]])).tolist(),
            "points": {"tool": {"dofs": {"x": "x"}}},
        },
        "drives": [{"name": "X", "rotor_dof": "theta", "axis": "tool.x", "lead_m": lead}],
    }
    model = model_from_dict(data)
    assert [d.name for d in model.drives] == ["X"]
    coupled = frf(model.system(), [0.1], outputs=["tool.x"], inputs=["tool.x"]).values[0, 0, 0]
    alone = frf(model.system(with_drive=False), [0.1], outputs=["tool.x"], inputs=["tool.x"]).values[0, 0, 0]
    # without the drive the slide floats on its damper (|G| ≈ 1/(cω) ~ 1e-3 m/N at 0.1 Hz); the servo holds it
    assert abs(alone) > 1e-4
    assert abs(coupled) < 1e-7


def test_the_worked_examples_of_the_documentation_load():
    import pathlib
    import re
    import tomllib

    doc = pathlib.Path(__file__).parents[2] / "docs" / "model-file.md"
    blocks = re.findall(r"```toml\n(.*?)```", doc.read_text(encoding="utf-8"), flags=re.S)
    assert len(blocks) == 2
    first, second = (model_from_dict(tomllib.loads(b), source="model-file.md") for b in blocks)
    # the matrices example is the modal one with numbers shortened to 6 digits: same receptance to 2e-3
    g1 = frf(first.structure, FREQ).values
    g2 = frf(second.structure, FREQ).values
    assert_allclose(g2, g1, rtol=2e-3, atol=2e-3 * np.abs(g1).max())
    assert_allclose(second.cut.force, [np.cos(np.radians(22.5)), np.sin(np.radians(22.5))], rtol=1e-15)


def test_an_assembly_file_resolves_relative_files_next_to_itself(tmp_path, monkeypatch):
    fake = types.ModuleType("chatterlab.mechanics")
    fake.assembly_from_dict = lambda table, *, where, base_dir: _FakeAssembly(table, where, base_dir)
    monkeypatch.setitem(sys.modules, "chatterlab.mechanics", fake)
    folder = tmp_path / "machines"
    folder.mkdir()
    path = write(folder, '[structure]\nkind = "assembly"\npoint = "tool"\nbodies = []\n', "slide.toml")
    model = load_model(path)
    assert model.assembly.base_dir == str(folder) and model.base_dir == str(folder)
    assert model.assembly.table == {"bodies": []}
    assert model.with_value("structure.bodies", [{"name": "b"}]).assembly.base_dir == str(folder)
