"""``chatterlab why --what-if``: the cross slide's sensitivities on the two competing minima against
central differences of ``b_lim_min`` on each mode's band, and the what-if table against the API."""

import json
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.process import b_lim_min
from chatterlab.why import sensitivities, what_if

STEP = 1e-4
PATHS = ("tool_holder.bolt_stiffness.value", "ball_screw.U.lead.value")


@pytest.fixture(scope="module")
def cross_slide_sensitivities(cross_slide_machine):
    return sensitivities(cross_slide_machine, paths=PATHS)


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


@pytest.mark.parametrize(
    ("flag", "message"),
    [
        ("tool_holder.mass", "--what-if: expected NAME=VALUE"),
        ("tool_holder.mass=heavy", "--what-if tool_holder.mass: expected a number"),
        ("tool_holder.mass=5mm", "--what-if tool_holder.mass: expected a value in kg, got the unit 'mm'"),
        ("no_such.k=5", "parameter path 'no_such.k': the model has no key 'no_such'"),
    ],
)
def test_bad_what_if_exits_2(flag, message, capsys):
    assert main(["why", "--model", "cross_slide", "--what-if", flag]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert re.search(message, err), err
