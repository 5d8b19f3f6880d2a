"""``chatterlab why --what-if``: the cross slide's sensitivities on the two competing minima against
central differences of ``b_lim_min`` on each mode's band, and the what-if table against the API."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.process import b_lim_min
from chatterlab.why import sensitivities, what_if

STEP = 1e-4
PATHS = ("tool_holder.bolt_stiffness.value", "ball_screw.U.lead.value")  # differenced with b_lim_min
MATERIAL = ("material.E.value", "material.rho.value")


@pytest.fixture(scope="module")
def cross_slide_sensitivities(cross_slide_machine):
    return sensitivities(cross_slide_machine, paths=PATHS + MATERIAL)


def test_cross_slide_branches_match_central_differences(cross_slide_machine, cross_slide_sensitivities):
    # The calibrated cross slide sits at a mode switch: its 248 Hz and 158 Hz lobe minima are within 2e-6.
    r = cross_slide_sensitivities
    assert r.switching and 150.0 < r.competing[0].chatter_freq_hz < 165.0 and 245.0 < r.chatter_freq_hz < 250.0
    assert_allclose(r.b_lim_m, b_lim_min(cross_slide_machine.system(), cross_slide_machine.cut), rtol=1e-9)
    for branch in (r, r.competing[0]):
        band = np.linspace(0.9, 1.1, 401) * branch.chatter_freq_hz  # b_lim,min of this mode's lobe
        for path in PATHS:
            x = branch.get(path).value

            def b_of(value, path=path, band=band):
                changed = cross_slide_machine.with_value(path, value)
                return b_lim_min(changed.system(), changed.cut, band)

            fd = np.log(b_of(x * (1 + STEP)) / b_of(x * (1 - STEP))) / np.log((1 + STEP) / (1 - STEP))
            assert_allclose(branch.get(path).d_ln_b_d_ln_p, fd, rtol=1e-5, atol=1e-6, err_msg=path)
    # The screw lead as a data value is the thread's lead (the drive's lead_m only feeds its encoder).
    assert_allclose(
        r.get("U_thread.lead").d_ln_b_d_ln_p + r.get("drive.U.lead_m").d_ln_b_d_ln_p,
        r.get("ball_screw.U.lead.value").d_ln_b_d_ln_p,
        rtol=1e-5,
    )


def test_element_sums_are_the_material_sensitivities(cross_slide_machine, cross_slide_sensitivities):
    # The FE bodies' K ∝ E and M ∝ ρ; their modal damping D = Mφ·2ζω·(Mφ)ᵀ goes as √E and √ρ (ω² ∝ E/ρ,
    # mass-normalised φ ∝ 1/√ρ).  So the analytic element sums must equal the rebuilt model-data values.
    r = cross_slide_sensitivities
    fe = [body["name"] for body in cross_slide_machine.data["fe_bodies"]]
    total = {key: sum(r.get(f"{name}.{key}").d_ln_b_d_ln_p for name in fe) for key in "MDK"}
    assert_allclose(total["K"] + 0.5 * total["D"], r.get("material.E.value").d_ln_b_d_ln_p, rtol=1e-6)
    assert_allclose(total["M"] + 0.5 * total["D"], r.get("material.rho.value").d_ln_b_d_ln_p, rtol=1e-6)
    assert r.get("U_slide.K").method == "analytic" and r.get("material.E.value").method == "matrix difference"


def test_what_if_table_and_json(cross_slide_machine, cross_slide_sensitivities, capsys, tmp_path):
    out = tmp_path / "why.json"
    argv = ["why", "--model", "cross_slide", "--top", "3", "--what-if", "tool_holder.mass=23kg", "--json", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "limiting mode may switch: 158.34 Hz" in text
    expected = what_if(cross_slide_machine, {"tool_holder.mass": 23.0}, sensitivity=cross_slide_sensitivities)
    data = json.loads(out.read_text())["what_if"]
    assert_allclose(data["b_lim_exact_m"], expected.b_lim_exact_m, rtol=1e-9)
    assert_allclose(data["b_lim_first_order_m"], expected.b_lim_first_order_m, rtol=1e-9)
    assert f"exact {1e3 * expected.b_lim_exact_m:.4g} mm" in text
    # +0.9 % tool-holder mass hands the limit to the 158 Hz mode: the first order (on 248 Hz) overshoots.
    assert 150.0 < expected.chatter_freq_hz_after < 165.0
    assert expected.b_lim_first_order_m > expected.b_lim_exact_m


def test_what_if_first_order_is_exact_to_second_order_on_a_smooth_limit(cross_slide_machine):
    # Away from the switch (turning on the W axis) a 0.1 % change: first order within (0.1 %)² of exact.
    cut = cross_slide_machine.cuts["turning"]
    x = 4.1e8
    w = what_if(cross_slide_machine, {"W_nut_axial.k": x * 1.001}, cut=cut)
    change = w.b_lim_exact_m / w.b_lim_before_m - 1.0
    assert abs(change) > 1e-5
    assert_allclose(w.b_lim_first_order_m, w.b_lim_exact_m, rtol=20 * 1e-6)


SDOF_FILE = str(Path(__file__).parents[2] / "examples" / "sdof_model.toml")


@pytest.mark.parametrize(
    ("flag", "message"),
    [
        ("mode1.m", "--what-if: expected NAME=VALUE"),
        ("mode1.m=heavy", "--what-if mode1.m: expected a number"),
        ("mode1.m=5mm", "--what-if mode1.m: expected a value in kg, got the unit 'mm'"),
        ("no_such.k=5", "parameter path 'no_such.k': the model has no key 'no_such'"),
    ],
)
def test_bad_what_if_exits_2(flag, message, capsys):
    assert main(["why", "--model", SDOF_FILE, "--what-if", flag]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert re.search(message, err), err
