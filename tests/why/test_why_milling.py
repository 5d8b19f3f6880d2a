"""``why`` of a milling cut: the ZOA limit's limiting mode, shares of Re μ, energies and exact sensitivities.

References: the eigenvalue of A0·G from an independent FRF evaluation, and central finite
differences of :func:`chatterlab.process.zoa_lobes`' a_lim,min (and envelope) of rebuilt models.
"""

import json
import tomllib
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import Structure, frf
from chatterlab.errors import ModelError
from chatterlab.io import model_from_dict
from chatterlab.process import MillingCut, MillingTool
from chatterlab.process.milling import zoa_lobes
from chatterlab.why import why
from milling_models import CROSS_TABLE as ASSEMBLY
from milling_models import CROSS_TABLE_VALUES as ASSEMBLY_VALUES

CUT = MillingCut(MillingTool(3, 0.02), kt=6e8, kr=2e8, radial_depth=0.01, mode="down")
MODAL = {"m1": 1.2e7 / (2 * np.pi * 520.0) ** 2, "m2": 1.8e7 / (2 * np.pi * 690.0) ** 2}


def modal(m1=MODAL["m1"], m2=MODAL["m2"], c1=None, k2=1.8e7):
    """The 2-DOF tool of docs/milling.md (520 Hz along x, 690 Hz along y) with parameters changed."""
    base = Structure.from_modal(
        [520.0, 690.0], [0.025, 0.03], k=[1.2e7, 1.8e7], mode_directions=[[1.0, 0.0], [0.0, 1.0]], directions=("x", "y")
    )
    D = base.D.copy()
    if c1 is not None:
        D[0, 0] = c1
    return Structure(np.diag([m1, m2]), D, np.diag([1.2e7, k2]), base.dofs, dict(base.points))


def zoa_min(structure, cut, point="tool"):
    """a_lim,min of the ZOA lobes, m."""
    return zoa_lobes(structure, cut, speed_rpm=(1000.0, 1e5), n_speeds=16, n_lobes=0, point=point).b_lim_min_m


def central(f, x, rel=1e-4):
    h = rel * x
    return (f(x + h) - f(x - h)) / (2 * h)


@pytest.fixture(scope="module")
def modal_result():
    return why(modal(), cut=CUT)


@pytest.fixture(scope="module")
def assembly_machine():
    return model_from_dict(tomllib.loads(ASSEMBLY.format(**ASSEMBLY_VALUES)), source="cross_table.toml")


def test_the_limit_is_the_zoa_minimum_and_mu_an_eigenvalue_of_a0_g(modal_result):
    lm = modal_result.limiting
    assert modal_result.method == "zoa"
    assert_allclose(lm.b_lim_m, zoa_min(modal(), CUT), rtol=1e-9)
    g = frf(modal(), [lm.chatter_freq_hz], outputs=["tool.x", "tool.y"], inputs=["tool.x", "tool.y"]).values[:, :, 0]
    a0g = CUT.mean_directional_matrix() @ g
    assert_allclose(a0g @ lm.right, lm.mu * lm.right, rtol=1e-10, atol=1e-12 * abs(lm.mu))
    assert_allclose(lm.left @ a0g, lm.mu * lm.left, rtol=1e-10, atol=1e-12 * abs(lm.mu))
    assert_allclose(lm.b_lim_m, 1 / (2 * lm.mu.real), rtol=1e-14)


def test_the_modes_shares_of_re_mu_sum_to_it(modal_result, assembly_machine):
    for result in (modal_result, why(assembly_machine, sensitivity=False)):
        lm = result.limiting
        assert_allclose(-lm.contributions.sum() - lm.feedthrough, lm.mu, rtol=1e-10)
        assert_allclose(lm.shares.sum(), 1.0, rtol=1e-10)
    # the 690 Hz y mode limits; the x mode above its resonance takes a negative share
    lm = modal_result.limiting
    assert lm.index == 1 and lm.shares[0] < 0
    # its shape at the tool: along y only, in phase with the tool's motion under the force v
    tool = lm.point_shapes["tool"][:, lm.index]
    assert_allclose(abs(tool[0]), 0.0, atol=1e-12)
    assert_allclose(np.angle(tool[1]), 0.0, atol=1e-9)


@pytest.mark.parametrize(
    ("name", "changed"),
    [
        ("mode1.m", lambda x: (modal(m1=x), CUT)),
        ("mode1.c", lambda x: (modal(c1=x), CUT)),
        ("mode2.k", lambda x: (modal(k2=x), CUT)),
        ("cut.kt", lambda x: (modal(), replace(CUT, kt=x))),
        ("cut.kr", lambda x: (modal(), replace(CUT, kr=x))),
        ("cut.radial_depth", lambda x: (modal(), replace(CUT, radial_depth=x))),
    ],
)
def test_modal_sensitivities_match_finite_differences_of_zoa_lobes(modal_result, name, changed):
    p = modal_result.sensitivity.get(name)
    reference = central(lambda x: zoa_min(*changed(x)), p.value)
    assert_allclose(p.d_b_dp, reference, rtol=1e-4)


@pytest.mark.parametrize("name", ["kx.k", "ky.d", "kd.k", "head.mass", "base.mass"])
def test_assembly_sensitivities_match_finite_differences_of_zoa_lobes(assembly_machine, name):
    sens = why(assembly_machine).sensitivity
    p = sens.get(name)
    data = tomllib.loads(ASSEMBLY.format(**ASSEMBLY_VALUES))
    where = {"kx.k": ("connectors", 0, "k"), "ky.d": ("connectors", 1, "d"), "kd.k": ("connectors", 2, "k")}
    where |= {"head.mass": ("bodies", 1, "mass"), "base.mass": ("bodies", 0, "mass")}
    table, index, key = where[name]

    def limit(x):
        data["structure"][table][index][key] = x
        m = model_from_dict(data)
        return zoa_min(m.structure, m.cut)

    assert_allclose(p.d_b_dp, central(limit, p.value), rtol=1e-4)
    assert_allclose(sum(q.d_ln_b_d_ln_p for q in sens.parameters if q.name in ("cut.kt", "cut.kr")), -1.0, rtol=1e-12)


def test_envelope_sensitivities_at_a_speed_include_the_frequency_shift():
    speed = 12000.0
    result = why(modal(), cut=CUT, speed_rpm=speed)
    lm = result.limiting
    # zoa_lobes interpolates the lobe's speed between its grid frequencies; why solves on the lobe
    envelope = zoa_lobes(modal(), CUT, speed_rpm=[speed], point="tool")
    assert_allclose(lm.b_lim_m, envelope.b_lim_envelope_m[0], rtol=5e-4)
    assert lm.lobe == int(envelope.lobe_envelope[0])

    def at(structure):
        return why(structure, cut=CUT, speed_rpm=speed, sensitivity=False).limiting.b_lim_m

    p = result.sensitivity.get("mode2.k")
    reference = central(lambda x: at(modal(k2=x)), p.value, rel=1e-5)
    assert_allclose(p.d_b_dp, reference, rtol=1e-4)


def test_energy_is_split_under_the_critical_force(modal_result):
    energy = modal_result.energy
    # the y mode holds the strain energy of a vibration dominated by it
    names = list(energy.grouped().names)
    share = energy.grouped().share("strain")
    assert share[names.index("mode2")] > 0.9
    assert_allclose(share.sum(), 1.0, rtol=1e-12)


def test_cli_json_has_the_turning_keys_and_method_zoa(tmp_path, two_mass_file, capsys):
    model = tmp_path / "cross_table.toml"
    model.write_text(ASSEMBLY.format(**ASSEMBLY_VALUES), encoding="utf-8")
    assert main(["why", "--model", str(model), "--json", str(tmp_path / "m.json")]) == 0
    out = capsys.readouterr().out
    assert "a_lim,min" in out and "share of Re μ" in out
    assert main(["why", "--model", str(two_mass_file), "--json", str(tmp_path / "t.json")]) == 0
    milling = json.loads((tmp_path / "m.json").read_text())
    turning = json.loads((tmp_path / "t.json").read_text())
    assert set(milling) == set(turning) | {"method"} and milling["method"] == "zoa"
    assert set(turning["limiting"]) <= set(milling["limiting"])
    assert_allclose(milling["limiting"]["b_lim_m"], 1 / (2 * milling["limiting"]["re_mu_per_m"]), rtol=1e-12)


def test_a_bare_state_space_is_refused_in_one_line():
    channels = ["tool.x", "tool.y"]
    with pytest.raises(ModelError, match="milling cut needs a structure or assembly, got StateSpace"):
        why(modal().to_state_space(inputs=channels, outputs=channels), cut=CUT)


def test_sensitivities_of_a_milling_machine_are_those_of_why(modal_result):
    from chatterlab.machine import Machine
    from chatterlab.why import sensitivities

    sens = sensitivities(Machine(modal(), CUT))
    assert_allclose(sens.get("mode2.c").d_b_dp, modal_result.sensitivity.get("mode2.c").d_b_dp, rtol=1e-12)
    with pytest.raises(ModelError, match="paths: model-data values are not parameters"):
        sensitivities(Machine(modal(), CUT), paths=["structure.modes.0.k"])


def test_what_if_of_a_milling_assembly_is_re_evaluated_exactly(tmp_path, capsys, assembly_machine):
    from chatterlab.why import what_if

    result = what_if(assembly_machine, {"kx.k": 3e7})
    data = tomllib.loads(ASSEMBLY.format(**ASSEMBLY_VALUES))
    data["structure"]["connectors"][0]["k"] = 3e7
    changed = model_from_dict(data)
    assert_allclose(result.b_lim_exact_m, zoa_min(changed.structure, changed.cut), rtol=1e-9)
    model = tmp_path / "cross_table.toml"
    model.write_text(ASSEMBLY.format(**ASSEMBLY_VALUES), encoding="utf-8")
    assert main(["why", "--model", str(model), "--what-if", "kx.k=3e7"]) == 0
    assert f"exact {1e3 * result.b_lim_exact_m:.4g} mm" in capsys.readouterr().out


# zoa_lobes' FRF of this model falls back to the direct solve, and says so
@pytest.mark.filterwarnings("ignore:frf. the modal superposition is inaccurate:UserWarning")
def test_a_screw_lead_is_rebuilt_and_matches_finite_differences():
    """The feed axis of examples/screw_axis.toml (flexible holder, ball screw, dovetail), drives removed."""
    from pathlib import Path

    example = Path(__file__).parents[2] / "examples" / "screw_axis.toml"
    milling = {"kind": "milling", "directions": ["w", "u"], "teeth": 2, "diameter": 0.02}
    milling |= {"kt": 6e8, "kr": 2e8, "radial_depth": 0.01, "mode": "down"}

    def machine(lead=None, drives=False):
        data = tomllib.loads(example.read_text(encoding="utf-8"))
        if not drives:
            del data["drives"]
        data["cut"] = milling
        if lead is not None:
            data["structure"]["elements"][0]["lead"] = lead
        return model_from_dict(data, base_dir=example.parent)

    def limit(lead):
        changed = machine(lead)
        return zoa_min(changed.structure, changed.cut)

    p = why(machine()).sensitivity.get("w_screw.thread.lead")
    reference = central(limit, p.value)
    assert p.method == "matrix difference"
    assert_allclose(p.d_b_dp, reference, rtol=1e-4)
    # with its feed drive analysed without it: the same numbers
    sens = why(machine(drives=True), with_drive=False).sensitivity
    assert_allclose(sens.get("w_screw.thread.lead").d_b_dp, p.d_b_dp, rtol=1e-12)
