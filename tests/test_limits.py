"""Absurd sizes are refused before computing, with the estimate (chatterlab._limits); real ones still run."""

import re
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab import _limits
from chatterlab.cli import main
from chatterlab.dynamics import Structure
from chatterlab.errors import ConfigError
from chatterlab.identification import identify_swept_sine
from chatterlab.process import OrthogonalCut, lobes
from chatterlab.simulation import chirp, simulate
from chatterlab.simulation.chatter import simulate_chatter
from chatterlab.studies import Sweep

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
MODEL = str(EXAMPLES / "sdof_model.toml")  # 150 Hz, ζ = 0.03, k = 2e7 N/m, C0 = 2e9 N/m²

STUDY = """
[study]
model = "{model}"
combination = "grid"
[[parameters]]
path = "structure.modes[0].zeta"
linspace = [0.01, 0.1, {n}]
[[parameters]]
path = "cut.c0"
linspace = [1e9, 5e9, {n}]
[record]
outputs = ["b_lim_min"]
speed_rpm = [2000, 9000, 8]
"""


def sdof():
    return Structure.from_modal([150.0], [0.03], k=[2e7], directions=("y",))


def _study(tmp_path, n):
    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(model=MODEL, n=n))
    return str(path)


ABSURD = [
    (
        ["simulate", "--model", MODEL, "--speed-rpm", "3000", "--width-mm", "0.5", "--duration", "1e6"],
        r"--duration 1e\+06 s at the default step .*: 6\.1\de\+09 steps ≈ \d+ GiB of memory exceeds the 4 GiB memory limit",
    ),
    (
        ["simulate", "--model", MODEL, "--speed-rpm", "3000", "--width-mm", "0.5", "--dt", "1e-12"],
        r"--duration 2 s at --dt 1e-12 s: 2e\+12 steps ≈ \d+ TiB of memory exceeds the 4 GiB memory limit",
    ),
    (
        ["simulate", "--model", MODEL, "--speed-rpm", "1e9", "--width-mm", "0.5"],
        (
            r"--duration 2 s at the default step 3e-08 s \(2 steps per delay T_d = 6e-08 s at --speed-rpm 1e\+09\): "
            r"6\.67e\+07 steps ≈ .* the limit of 1e\+07 steps"
        ),
    ),
    (
        ["simulate", "--model", MODEL, "--speed-rpm", "1e-4", "--width-mm", "0.5", "--duration", "0.1"],
        (
            r"--duration 0.1 s at the default step .*, with one revolution of surface \(T_d = 6e\+05 s at --speed-rpm "
            r"0.0001\): 616 steps ≈ 27.5 GiB of memory exceeds the 4 GiB memory limit"
        ),
    ),
    (
        ["identify", "--model", MODEL, "--direction", "y", "--max-freq-hz", "1e9"],
        (
            r"--max-freq-hz 1e\+09 Hz at --rate 400 Hz/s: a record of 2\.5e\+06 s at the default step "
            r"1/\(20·max freq\) = 5e-11 s: \d.* EiB of memory exceeds the 4 GiB memory limit"
        ),
    ),
    (
        ["lobes", "--model", MODEL, "--speed-rpm", "1000:9000", "--lobes", "1000000000"],
        (
            r"--lobes 1000000000 over at least 2000 frequencies: 1e\+09 lobes ≈ \d+ TiB of memory exceeds .* "
            r"and the limit of 1e\+07 lobes"
        ),
    ),
    (
        ["lobes", "--model", MODEL, "--speed-rpm", "1000:9000", "--speed-points", "100000000"],
        r"--speed-points 100000000 over at least 2000 frequencies: 5\.96 GiB of memory exceeds the 4 GiB memory limit",
    ),
]


@pytest.mark.filterwarnings("ignore:--speed-rpm .* times (above|below) a 3000 rpm spindle:UserWarning")
@pytest.mark.parametrize("argv, message", ABSURD, ids=lambda a: " ".join(a[-2:]) if isinstance(a, list) else "")
def test_absurd_sizes_are_refused_at_once_with_the_estimate(argv, message, capsys):
    start = time.perf_counter()
    assert main(argv) == 2
    assert time.perf_counter() - start < 1.0
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert err.count("\n") == 1 and "CHATTERLAB_NO_LIMITS=1" in err


def test_a_sweep_grid_of_1e10_points_is_refused_before_anything_is_built(tmp_path, capsys):
    out = tmp_path / "out"
    start = time.perf_counter()
    assert main(["sweep", _study(tmp_path, 100_000), "--out", str(out), "--workers", "0", "--quiet"]) == 2
    assert time.perf_counter() - start < 1.0
    err = capsys.readouterr().err
    # 1e10 points × (2·8·2 + 64 + 500) bytes: 5.42 TiB
    assert "a grid study of 100000 × 100000 = 1e+10 points: 1e+10 points ≈ 5.42 TiB of memory exceeds" in err
    assert not out.exists()
    # one parameter's count alone is sized too
    with pytest.raises(ConfigError, match=r"linspace: a count n = 10000000000: 74.5 GiB of memory exceeds"):
        Sweep.from_toml(_study(tmp_path, 10_000_000_000))


def test_just_under_the_limits_still_runs(monkeypatch, tmp_path):
    """With small limits (fast tests): the same input runs at the limit and is refused just beyond it."""
    # simulate_chatter: 0.05 s at 1e-4 s is 501 samples, 14 rows of floats each (1 input, 1 output, 4 cut
    # signals), and the surface of one revolution, T_d/dt = 20 ms/0.1 ms = 200 floats: 7214 floats = 56.4 KiB
    monkeypatch.setattr(_limits, "STEP_LIMIT", 501)
    run = simulate_chatter(sdof(), OrthogonalCut.single(2e9), speed_rpm=3000, width_m=5e-4, duration_s=0.05, dt_s=1e-4)
    assert run.response.t.size == 501
    monkeypatch.setattr(_limits, "STEP_LIMIT", 500)
    with pytest.raises(ConfigError, match=r"501 steps ≈ 56.4 KiB of memory exceeds the limit of 500 steps"):
        simulate_chatter(sdof(), OrthogonalCut.single(2e9), speed_rpm=3000, width_m=5e-4, duration_s=0.05, dt_s=1e-4)
    monkeypatch.setattr(_limits, "STEP_LIMIT", 10_000_000)
    # lobes: 2000 speeds need 8 rows of 8 bytes each
    monkeypatch.setattr(_limits, "MEMORY_LIMIT_BYTES", 64 * 2000)
    diagram = lobes(sdof(), OrthogonalCut.single(2e9), speed_rpm=(1000.0, 9000.0), n_speeds=2000)
    assert diagram.b_lim_envelope_m.size >= 2000
    with pytest.raises(ConfigError, match=r"--speed-points 2001 over at least 2000 frequencies: 125 KiB"):
        lobes(sdof(), OrthogonalCut.single(2e9), speed_rpm=(1000.0, 9000.0), n_speeds=2001)
    # identify: the record's estimate, read from the refusal at a tiny limit; 1 % above it runs, 1 % below not
    monkeypatch.setattr(_limits, "MEMORY_LIMIT_BYTES", 1)
    refused = r"a record of 3 s at the default step 1/\(20·max freq\) = 5e-05 s: [0-9.]+ MiB"
    with pytest.raises(ConfigError, match=refused) as info:
        identify_swept_sine(sdof(), channel="tool.y", max_freq_hz=1000.0, ring_down_s=0.5)
    estimate = float(re.search(r"([0-9.]+) MiB", str(info.value)).group(1)) * 2**20
    monkeypatch.setattr(_limits, "MEMORY_LIMIT_BYTES", 1.01 * estimate)
    assert identify_swept_sine(sdof(), channel="tool.y", max_freq_hz=1000.0, ring_down_s=0.5).frf.freq_hz.size > 100
    monkeypatch.setattr(_limits, "MEMORY_LIMIT_BYTES", 0.99 * estimate)
    with pytest.raises(ConfigError, match=r"MiB of memory exceeds the [0-9.]+ MiB memory limit"):
        identify_swept_sine(sdof(), channel="tool.y", max_freq_hz=1000.0, ring_down_s=0.5)
    # a study: 30 × 30 points of 596 bytes each
    monkeypatch.setattr(_limits, "MEMORY_LIMIT_BYTES", 596 * 900)
    assert Sweep.from_toml(_study(tmp_path, 30)).n_points == 900
    with pytest.raises(ConfigError, match=r"30 × 31|31 × 31"):
        Sweep.from_toml(_study(tmp_path, 31))


def test_the_memory_estimate_of_a_run_is_within_a_factor_two_of_its_peak():
    """The estimate is meant to tell a mistyped size from a real one: check it against tracemalloc."""
    cases = [
        lambda: simulate_chatter(
            sdof(), OrthogonalCut.single(2e9), speed_rpm=3000, width_m=5e-4, duration_s=0.1, dt_s=2e-5
        ),
        lambda: simulate(sdof(), duration_s=2.0, dt_s=2e-5, inputs={"tool.y": chirp(50.0, 400.0, 2.0)}),
        lambda: identify_swept_sine(sdof(), channel="tool.y", max_freq_hz=1000.0, ring_down_s=0.5),
    ]
    estimates = []

    def spy(what, *, memory_bytes=0.0, steps=0.0, step_name="steps"):
        estimates.append(memory_bytes)

    for case in cases:
        estimates.clear()
        original = _limits.check
        _limits.check = spy
        try:
            tracemalloc.start()
            case()
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
            _limits.check = original
        print(f"estimate {estimates[0]:.3g} B, peak {peak:.3g} B")
        assert_allclose(np.log2(estimates[0] / peak), 0.0, atol=1.0)  # within a factor 2


def test_format_and_override(monkeypatch):
    assert _limits.format_bytes(3.2 * 2**40) == "3.2 TiB"
    assert _limits.format_bytes(512) == "512 B"
    assert _limits.format_bytes(5.2 * 2**60) == "5.2 EiB"
    with pytest.raises(
        ConfigError,
        match=r"^x: 2e\+07 steps ≈ 1 KiB of memory exceeds the limit of 1e\+07 steps "
        r"\(set CHATTERLAB_NO_LIMITS=1 to run it anyway\)$",
    ):
        _limits.check("x", memory_bytes=1024, steps=2e7)
    monkeypatch.setenv("CHATTERLAB_NO_LIMITS", "0")
    with pytest.raises(ConfigError, match="5 GiB of memory exceeds the 4 GiB memory limit"):
        _limits.check("x", memory_bytes=5 * 2**30)
    monkeypatch.setenv("CHATTERLAB_NO_LIMITS", "1")
    _limits.check("x", memory_bytes=5 * 2**30, steps=1e12)  # switched off: no error
