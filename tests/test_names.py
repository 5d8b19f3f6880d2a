"""Names of the public API (issue 12, item 5): top-level entry points, renamed names, one-line reprs.

The reprs are checked against numbers known independently: an SDOF of natural frequency FN, damping
ZETA and stiffness K cut with C0 has ``b_lim_min = 2 K ζ (1 + ζ) / C0`` (eq. 7 at the minimum of
Re G, ω = ω_n √(1 + 2ζ)), so the printed numbers can be compared with the analytic ones.
"""

import os
import re
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

import chatterlab
from chatterlab import dynamics, identification, io, process, simulation, studies
from chatterlab.dynamics import FRF, Structure, frf, modes
from chatterlab.errors import ConfigError, ModelError
from chatterlab.process import OrthogonalCut, characteristic_roots, lobes, regenerative_loop

FN, ZETA, K, C0 = 500.0, 0.03, 2.0e7, 1.0e9
CUT = OrthogonalCut.single(C0)
B_LIM_MIN_MM = 1e3 * 2 * K * ZETA * (1 + ZETA) / C0  # 1.236 mm
F_AT_MIN_HZ = FN * np.sqrt(1 + 2 * ZETA)  # where Re G is most negative


def sdof() -> Structure:
    return Structure.from_modal([FN], [ZETA], k=[K])


def number_after(text: str, label: str) -> float:
    """The number following ``label`` in ``text``."""
    match = re.search(re.escape(label) + r"\s*(-?[0-9.]+(?:e[-+]?[0-9]+)?)", text)
    assert match, f"{label!r} not in {text!r}"
    return float(match.group(1))


def assert_one_line(text: str) -> None:
    assert "\n" not in text and len(text) < 200, text
    assert "array(" not in text and "[" not in text, text  # no array dump


# ----------------------------------------------------------------------------- top level
TOP_LEVEL = {
    "read_frf": io,
    "write_frf": io,
    "load_model": io,
    "lobes": process,
    "OrthogonalCut": process,
    "LobeDiagram": process,
    "modes": dynamics,
    "frf": dynamics,
    "Structure": dynamics,
    "FRF": dynamics,
    "simulate": simulation,
    "simulate_chatter": simulation,
    "fit_modes": identification,
    "estimate_frf": identification,
}


@pytest.mark.parametrize("name", sorted(TOP_LEVEL))
def test_top_level_names_are_the_package_objects(name):
    assert getattr(chatterlab, name) is getattr(TOP_LEVEL[name], name)
    assert name in chatterlab.__all__ and name in dir(chatterlab)


def test_all_lists_exactly_the_entry_points_and_the_version():
    assert sorted(chatterlab.__all__) == sorted([*TOP_LEVEL, "__version__"])
    assert "__version__" in dir(chatterlab)
    with pytest.raises(AttributeError, match="no attribute 'closed_loop'"):
        chatterlab.closed_loop  # noqa: B018


def test_import_chatterlab_imports_no_numpy_scipy_or_matplotlib():
    code = (
        "import sys, chatterlab; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'scipy', 'matplotlib'}))"
    )
    env = {**os.environ, "PYTHONPATH": os.path.dirname(os.path.dirname(chatterlab.__file__))}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "[]"


# ----------------------------------------------------------------------------- renames
RENAMED = [  # (module, old, new)
    (process, "closed_loop", "regenerative_loop"),
    ("chatterlab.drive", "closed_loop", "closed_drive_loop"),
    (identification, "Parameter", "UpdateParameter"),
    (studies, "Parameter", "SweepParameter"),
]


@pytest.mark.parametrize(("module", "old", "new"), RENAMED)
def test_renamed_names_exist_and_the_old_ones_are_gone(module, old, new):
    if isinstance(module, str):
        import importlib

        module = importlib.import_module(module)
    assert new in module.__all__ and hasattr(module, new)
    assert old not in module.__all__ and not hasattr(module, old)


def test_regenerative_loop_is_a_dimensionless_ratio():
    g = regenerative_loop(sdof(), CUT, speed_rpm=6000.0, width_m=1e-3, freq_hz=[400.0, 500.0])
    assert g.form == "ratio" and g.unit == "1"
    with pytest.raises(ModelError, match="dimensionless ratio has no receptance form"):
        g.to("receptance")


def test_a_ratio_is_not_written_as_an_frf_file(tmp_path):
    g = regenerative_loop(sdof(), CUT, speed_rpm=6000.0, width_m=1e-3, freq_hz=[400.0, 500.0])
    with pytest.raises(ConfigError, match="FRF files hold a receptance, mobility, inertance; got a dimensionless"):
        io.write_frf(tmp_path / "g.csv", g)
    assert not (tmp_path / "g.csv").exists()


def test_freq_hz_and_amplitude_n_replace_frequency_hz_and_amplitude():
    sweep = simulation.chirp(amplitude_n=50.0, rate_hz_per_s=400.0, duration_s=2.5)
    assert_allclose([sweep.end_freq_hz, sweep.freq_hz(1.5)], [1000.0, 600.0], rtol=1e-15)
    assert_allclose(sweep(np.array([0.025])), 50.0 * np.sin(np.pi * 400.0 * 0.025**2), rtol=1e-15)
    assert not hasattr(sweep, "frequency_hz") and not hasattr(sweep, "amplitude")
    t = np.arange(4000) / 4000.0
    fit = simulation.fit_growth(t, np.exp(3.0 * t) * np.sin(2 * np.pi * 120.0 * t))
    assert_allclose(fit.freq_hz, 120.0, rtol=1e-2)
    assert "freq_hz" in fit.to_dict() and "frequency_hz" not in fit.to_dict()
    with pytest.raises(TypeError, match="amplitude"):
        identification.identify_swept_sine(sdof(), channel="tool.y", amplitude=50.0)


def test_estimate_frf_takes_exactly_one_of_fs_hz_and_t_s():
    fs = 1000.0
    t = np.arange(2048) / fs
    u = np.sin(2 * np.pi * 50.0 * t) + np.sin(2 * np.pi * 130.0 * t)
    by_rate = identification.estimate_frf(u, 3.0 * u, fs_hz=fs, method="fft")
    by_times = identification.estimate_frf(u, 3.0 * u, t_s=t, method="fft")
    assert_allclose(by_rate.frf.freq_hz, np.fft.rfftfreq(t.size, 1 / fs)[1:], rtol=1e-12)
    assert_allclose(by_times.frf.freq_hz, by_rate.frf.freq_hz, rtol=1e-9)
    assert_allclose(by_rate.frf.values, 3.0, rtol=1e-9)
    for kwargs in ({}, {"fs_hz": fs, "t_s": t}):
        with pytest.raises(ModelError, match=r"give exactly one of fs_hz= \(sample rate, Hz\) and t_s="):
            identification.estimate_frf(u, u, **kwargs)
    with pytest.raises(TypeError):
        identification.estimate_frf(fs, u, u)  # the old positional t_or_fs


# ----------------------------------------------------------------------------- reprs
def test_frf_repr_is_a_one_line_summary():
    text = repr(frf(sdof(), np.arange(2000.0)))
    assert_one_line(text)
    assert text == "FRF(receptance m/N, 1×1 channels tool.y/tool.y, 2000 freqs 0–1999 Hz)"
    many = FRF(np.arange(3.0), np.ones((5, 1, 3)), "inertance", tuple(f"p{i}.u" for i in range(5)), ("tool.u",))
    assert repr(many) == "FRF(inertance m/(s²·N), 5×1 channels p0.u, p1.u, p2.u, … (5)/tool.u, 3 freqs 0–2 Hz)"


def test_lobe_diagram_and_lobe_reprs_carry_the_minimum():
    diagram = lobes(sdof(), CUT, speed_rpm=(1000.0, 8000.0), n_speeds=2000)
    text = repr(diagram)
    assert_one_line(text)
    assert text.startswith("LobeDiagram(b_lim_min ")
    assert f"{len(diagram.lobes)} lobes, {diagram.speed_rpm.size} speeds 1000–8000 rpm" in text
    assert_allclose(number_after(text, "b_lim_min"), B_LIM_MIN_MM, rtol=1e-3)
    assert_allclose(number_after(text, "rpm,"), F_AT_MIN_HZ, rtol=1e-3)
    assert_allclose(number_after(text, "mm at"), diagram.speed_rpm_at_min, atol=0.5)
    lobe = repr(diagram.lobes[0])
    assert_one_line(lobe)
    assert lobe.startswith(f"Lobe(N={diagram.lobes[0].N}, ")
    assert_allclose(number_after(lobe, "b_lim"), 1e3 * np.min(diagram.lobes[0].b_lim_m), rtol=1e-3)


def test_modes_structure_and_statespace_reprs():
    s = Structure.from_modal([FN, 800.0], [ZETA, 0.02], k=[K, 4e7])
    text = repr(modes(s))
    assert_one_line(text)
    assert text == "Modes(2 modes 500–800 Hz, ζ 2–3 %, 2 coordinates, stable)"
    assert repr(s) == "Structure(2 DOFs mode1, mode2; 1 points tool)"
    system = repr(s.to_state_space())
    assert_one_line(system)
    assert system.startswith("StateSpace(4 states, 1 inputs tool.y, ")


def test_time_response_chatter_run_and_roots_reprs():
    run = simulation.simulate_chatter(sdof(), CUT, speed_rpm=3000.0, width_m=3e-3, duration_s=0.2)
    text = repr(run)
    assert_one_line(text)
    assert text.startswith("ChatterRun(3000 rpm, b 3 mm: ")
    assert_allclose(number_after(text, "1/s at"), run.growth.freq_hz, rtol=1e-3)
    assert_allclose(number_after(text, "max amplitude"), 1e6 * run.max_amplitude_m, rtol=1e-3)
    response = repr(run.response)
    assert_one_line(response)
    assert response.startswith(f"TimeResponse({len(run.response.names)} signals tool.y, ")
    assert f"{run.response.t.size} samples 0–0.2 s" in response
    roots = characteristic_roots(sdof(), CUT, speed_rpm=3000.0, width_m=3e-3)
    text = repr(roots)
    assert_one_line(text)
    assert_allclose(number_after(text, "rightmost Re"), roots.rightmost_real, rtol=1e-3, atol=1e-3)
    assert ("stable" in text) is roots.stable


def test_modal_fit_and_estimate_reprs():
    g = frf(Structure.from_modal([200.0, 450.0], [0.02, 0.01], k=[1e7, 3e7]), np.linspace(50.0, 700.0, 800))
    fit = identification.fit_modes(g)
    text = repr(fit)
    assert_one_line(text)
    assert text.startswith("ModalFit(2 modes 200–450 Hz, ζ 1–2 %; 1×1 channels tool.y/tool.y, band 50–700 Hz")
    assert number_after(text, "max relative error") < 1e-3
    stab = repr(fit.stabilization)
    assert_one_line(stab) and stab.startswith("Stabilization(orders ")
    t = np.arange(1024) / 1000.0
    est = identification.estimate_frf(np.sin(2 * np.pi * 40 * t), np.sin(2 * np.pi * 40 * t), fs_hz=1000.0, nperseg=256)
    text = repr(est)
    assert_one_line(text)
    assert text.startswith(f"FRFEstimate(h1, {est.n_averages} averages: FRF(receptance m/N, 1×1 channels y/u, 128 ")


def test_update_result_repr_shows_the_updated_values():
    def build(p):
        return Structure(np.eye(1), np.zeros((1, 1)), np.array([[p["k"]]]), ("x",))

    f_t = np.sqrt(4e6) / (2 * np.pi)  # k = 4e6 N/m on 1 kg
    result = identification.update_model(
        build, [identification.UpdateParameter("k", 1e6, 1e5, 1e8, log=True)], [identification.ModeTarget(f_t)]
    )
    text = repr(result)
    assert_one_line(text)
    assert text.startswith("UpdateResult(success: k=")
    assert_allclose(number_after(text, "k="), 4e6, rtol=1e-3)
    assert_allclose(number_after(text, "1 modes"), f_t, rtol=1e-3)


def test_drive_loop_and_step_reprs():
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "drive"))
    from drive_axis import axis_structure, table_iv_drive

    from chatterlab.drive import analyze_loop, step_response

    loop = analyze_loop(axis_structure(), [table_iv_drive()], "U", "speed")
    text = repr(loop)
    assert_one_line(text)
    assert text.startswith("LoopAnalysis(U.speed: stable, bandwidth ")
    assert_allclose(number_after(text, "bandwidth"), loop.bandwidth_hz, rtol=1e-3)
    assert_allclose(number_after(text, "phase margin"), loop.phase_margin_deg, rtol=1e-2)
    step = step_response(axis_structure(), [table_iv_drive()], "U", "speed")
    text = repr(step)
    assert_one_line(text)
    assert_allclose(number_after(text, "overshoot"), step.overshoot_percent, rtol=1e-2)
