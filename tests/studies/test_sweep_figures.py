"""Tornado bars, stability probability and the figures of a stored study; the sweep command."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.cli import main
from chatterlab.errors import ConfigError
from chatterlab.studies import Sweep, SweepResults, read_store, run_sweep
from chatterlab.studies.figures import (
    probability_figure,
    report_figures,
    sensitivity_figure,
    stability_probability,
    tornado,
    tornado_figure,
)
from chatterlab.studies.store import FAILED, FINISHED

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

ONE_AT_A_TIME = """
[study]
model = "sdof_model.toml"
combination = "one_at_a_time"
[[parameters]]
path = "structure.modes[0].zeta"
linspace = [0.01, 0.08, 4]
[[parameters]]
path = "cut.c0"
values = [1.5e9, 2.5e9]
[record]
outputs = ["b_lim_min", "damping_ratio"]
speed_rpm = [2000, 9000, 3]
n_modes = 1
"""


def test_tornado_of_a_one_at_a_time_study_is_the_closed_form(write_study, tmp_path, closed_form_b_lim_min):
    sweep = Sweep.from_toml(write_study(ONE_AT_A_TIME))
    run_sweep(sweep, tmp_path / "out", workers=0, progress=False)
    results = read_store(tmp_path / "out")
    zeta_bar, c0_bar = tornado(results)  # ζ swings b_lim,min more than C0 here
    assert zeta_bar.path == "structure.modes[0].zeta" and c0_bar.path == "cut.c0"
    expected = closed_form_b_lim_min(np.array([0.01, 0.08, 0.03, 0.03]), np.array([2e9, 2e9, 1.5e9, 2.5e9]))
    actual = [zeta_bar.output_low, zeta_bar.output_high, c0_bar.output_low, c0_bar.output_high]
    assert_allclose(actual, expected, rtol=1e-9)
    assert (zeta_bar.value_low, zeta_bar.value_high, c0_bar.value_low, c0_bar.value_high) == (0.01, 0.08, 1.5e9, 2.5e9)
    fig = sensitivity_figure(results)
    assert len(fig.axes) == 2
    x, y = fig.axes[0].lines[0].get_data()
    assert_allclose(y, 1e3 * closed_form_b_lim_min(np.linspace(0.01, 0.08, 4), 2e9), rtol=1e-9)  # mm
    assert len(tornado_figure(results).axes[0].patches) == 4
    # a modal output, mode by mode: the damping ratio follows ζ and ignores C0
    zeta_bar, c0_bar = tornado(results, "damping_ratio", mode=0)
    assert_allclose([zeta_bar.output_low, zeta_bar.output_high], [0.01, 0.08], rtol=1e-9)
    assert_allclose([c0_bar.output_low, c0_bar.output_high], [0.03, 0.03], rtol=1e-9)
    with pytest.raises(ConfigError, match=r"mode: 'damping_ratio' holds 1 modes; expected mode = 0 … 0, got None"):
        tornado(results, "damping_ratio")
    assert sorted(report_figures(results)) == [
        "sensitivity_b_lim_min",
        "sensitivity_damping_ratio_mode1",
        "tornado_b_lim_min",
        "tornado_damping_ratio_mode1",
    ]


def _results_with_envelopes(envelopes, status):
    n, n_speed = envelopes.shape
    return SweepResults(
        study={"name": "hand-made", "combination": "monte_carlo", "parameters": [{"base": 0.0, "grid": None}]},
        parameters=np.zeros((n, 1)),
        paths=("p",),
        parameter_units=("",),
        outputs={"envelope": envelopes},
        output_units={"envelope": "m"},
        status=np.asarray(status, dtype=np.int8),
        errors=np.array([""] * n, dtype=object),
        warnings=np.array([""] * n, dtype=object),
        seconds=np.zeros(n),
        speed_rpm=np.linspace(1000, 2000, n_speed),
        study_hash="",
        model_hash="",
    )


def test_stability_probability_counts_the_samples_above_each_width():
    env = np.array([[1.0, 2.0, np.inf], [2.0, 2.0, 3.0], [3.0, 1.0, np.nan], [4.0, 4.0, 4.0], [0.1, 0.1, 0.1]]) * 1e-3
    results = _results_with_envelopes(env, [FINISHED, FINISHED, FINISHED, FINISHED, FAILED])
    p = stability_probability(results, [0.5e-3, 1.5e-3, 2.5e-3, 5e-3])
    expected = [
        [4 / 4, 4 / 4, 3 / 3],  # the failed sample and the NaN (no lobe result) do not count
        [3 / 4, 3 / 4, 3 / 3],
        [2 / 4, 1 / 4, 3 / 3],
        [0 / 4, 0 / 4, 1 / 3],  # inf: stable at every width
    ]
    assert_allclose(p, expected, rtol=1e-15)
    fig = probability_figure(results)
    assert fig.axes[0].get_xlabel() == "spindle speed [rpm]"


def test_figures_need_their_outputs():
    results = _results_with_envelopes(np.ones((2, 3)), [FINISHED, FINISHED])
    with pytest.raises(ConfigError, match=r"output 'b_lim_min': not recorded by this study; it has \['envelope'\]"):
        tornado(results)
    with pytest.raises(ConfigError, match=r"output 'envelope': has shape \(3,\) per point"):
        sensitivity_figure(results, "envelope")
    results.outputs.pop("envelope")
    with pytest.raises(ConfigError, match=r"did not record 'envelope'"):
        stability_probability(results, [1e-3])


def test_sweep_command_runs_resumes_and_reports(tmp_path, capsys, closed_form_b_lim_min):
    out = tmp_path / "study_sdof"
    study = str(EXAMPLES / "study_sdof.toml")
    assert main(["sweep", study, "--out", str(out), "--workers", "0", "--quiet"]) == 0
    assert "24 points computed (0 failed, 0 with warnings), 0 already done" in capsys.readouterr().out
    assert main(["sweep", study, "--out", str(out), "--workers", "0", "--quiet"]) == 0
    assert "0 points computed (0 failed, 0 with warnings), 24 already done" in capsys.readouterr().out
    results = read_store(out)
    zeta, c0 = results.parameters.T
    assert_allclose(results.outputs["b_lim_min"], closed_form_b_lim_min(zeta, c0), rtol=1e-9)
    assert main(["sweep", "--report", str(out)]) == 0
    for stem in ("sensitivity_b_lim_min", "tornado_b_lim_min", "sensitivity_chatter_freq_hz"):
        assert (out / f"{stem}.png").stat().st_size > 1000
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["n_points"], summary["n_finished"], summary["n_failed"]) == (24, 24, 0)
    assert_allclose(summary["outputs"]["b_lim_min"]["min"], closed_form_b_lim_min(0.01, 4e9), rtol=1e-9)


def test_monte_carlo_example_draws_the_probability_map(tmp_path):
    sweep = Sweep.from_toml(EXAMPLES / "study_sdof_monte_carlo.toml")
    assert sweep.n_points == 400 and sweep.seed == 2026
    small = dataclasses.replace(sweep, samples=40)
    run_sweep(small, tmp_path / "mc", workers=0, progress=False)
    figures = report_figures(read_store(tmp_path / "mc"))
    assert "stability_probability" in figures
    assert_array_equal(read_store(tmp_path / "mc").parameters, sweep.points()[:40])  # a prefix of the larger study


@pytest.mark.parametrize(
    "argv, message",
    [
        (["sweep"], "STUDY.toml: give a study file"),
        (["sweep", "x.toml", "--report", "d"], "--report DIR: draws a stored study; give no STUDY.toml"),
        (["sweep", "--report", "nowhere"], "no study store here"),
    ],
)
def test_sweep_command_errors(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_cross_slide_example_addresses_the_paper_parameters(tmp_path):
    """The δ study of the built-in cross slide: paths, bases, one column per cut, one point evaluated."""
    pytest.importorskip("chatterlab.models")
    sweep = Sweep.from_toml(EXAMPLES / "study_cross_slide_delta.toml")
    assert sweep.builder == "cross_slide" and sweep.n_points == 14
    assert_allclose([p.base for p in sweep.parameters], [5e10, 5e10, 2e9, 22.5], rtol=0)  # paper Ch. V
    assert list(sweep.record.columns())[:4] == [
        "b_lim_min.grooving",
        "b_lim_min.turning",
        "chatter_freq_hz.grooving",
        "chatter_freq_hz.turning",
    ]
    one_point = dataclasses.replace(
        sweep,
        parameters=(dataclasses.replace(sweep.parameters[0], grid=np.array([1e11])),),
        record=dataclasses.replace(sweep.record, outputs=("b_lim_min",), cuts=("grooving",)),
    )
    summary = run_sweep(one_point, tmp_path / "cs", workers=0, progress=False)
    results = read_store(tmp_path / "cs")
    assert summary.n_computed == 1 and results.status[0] == FINISHED, results.errors[0]
    assert list(results.outputs) == ["b_lim_min.grooving"]
    assert 1e-4 < results.outputs["b_lim_min.grooving"][0] < 0.1  # a width of cut of mm to cm
