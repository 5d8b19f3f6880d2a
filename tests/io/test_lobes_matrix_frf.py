"""``lobes --frf`` on a measured 2×2 / 3×3 tool FRF: the cut's directions from --normal/--tangent/--beta, as the API."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("pyuff")  # matrix FRFs live in UFF files (the optional extra "uff")

from chatterlab.cli import main  # noqa: E402
from chatterlab.dynamics import Structure, frf  # noqa: E402
from chatterlab.io import read_frf, write_frf  # noqa: E402
from chatterlab.process import OrthogonalCut, lobes  # noqa: E402

C0, BETA = 1.5e9, 70.0
SPEED = (2000.0, 12000.0, 300)
FREQ = np.arange(1.0, 1200.0, 0.5)
# two coupled modes in the x–y plane (cross receptances of about half the direct ones), a third one along z
TOOL = Structure.from_modal(
    [310.0, 450.0, 700.0],
    [0.03, 0.025, 0.04],
    k=[2e7, 3e7, 6e7],
    mode_directions=[[1.0, 0.6, 0.1], [-0.5, 1.0, 0.2], [0.2, 0.1, 1.0]],
    directions=("x", "y", "z"),
)


@pytest.fixture
def measured(tmp_path):
    """The tool's 2×2 (x, y) and 3×3 (x, y, z) point receptances as UFF files."""
    paths = {}
    for name, channels in (("xy", ["tool.x", "tool.y"]), ("xyz", ["tool.x", "tool.y", "tool.z"])):
        paths[name] = tmp_path / f"{name}.uff"
        write_frf(paths[name], frf(TOOL, FREQ, outputs=channels, inputs=channels), format="uff58b")
    return paths


def _cli(path, *options):
    out = path.parent / "cli.json"
    code = main(
        [
            "lobes",
            "--frf",
            str(path),
            "--c0",
            str(C0),
            "--speed-rpm",
            f"{SPEED[0]}:{SPEED[1]}",
            "--speed-points",
            str(SPEED[2]),
            "--json",
            str(out),
            *options,
        ]
    )
    assert code == 0
    return json.loads(out.read_text())


def _api(path, normal, tangent):
    cut = OrthogonalCut.from_beta(C0, BETA, normal=normal, tangent=tangent, directions=(normal, tangent))
    return lobes(read_frf(path), cut, speed_rpm=np.linspace(*SPEED), point=None)


def _assert_same(cli, api):
    assert_allclose(cli["b_lim_min_m"], api.b_lim_min_m, rtol=1e-12, atol=0)
    assert_allclose(cli["speed_rpm_at_min"], api.speed_rpm_at_min, rtol=1e-12, atol=0)
    assert_allclose(cli["chatter_freq_hz_at_min"], api.chatter_freq_hz_at_min, rtol=1e-12, atol=0)
    speeds = np.asarray(cli["speed_rpm"])
    assert_allclose(cli["b_lim_envelope_m"], api.envelope_at(speeds), rtol=1e-12, atol=0)


@pytest.mark.parametrize(
    "naming",
    [
        ("--normal", "tool.x", "--tangent", "tool.y"),
        ("--normal", "1", "--tangent", "2"),
        ("--normal", "x"),
        ("--normal", "X"),
    ],
)
def test_2x2_lobes_equal_the_api_with_cross_terms(measured, naming):
    api = _api(measured["xy"], "tool.x", "tool.y")
    _assert_same(_cli(measured["xy"], "--beta", str(BETA), *naming), api)


def test_the_cross_terms_matter(measured):
    full = _cli(measured["xy"], "--beta", str(BETA), "--normal", "x")
    # the direct FRF alone with factor sin β, as a 1×1 file would give
    direct = lobes(
        read_frf(measured["xy"]).select(outputs=["tool.x"], inputs=["tool.x"]),
        OrthogonalCut.single(C0, factor=np.sin(np.radians(BETA))),
        speed_rpm=np.linspace(*SPEED),
        point=None,
    )
    assert abs(full["b_lim_min_m"] / direct.b_lim_min_m - 1) > 0.05


def test_3x3_lobes_take_normal_and_tangent_by_position(measured):
    api = _api(measured["xyz"], "tool.y", "tool.z")
    _assert_same(_cli(measured["xyz"], "--beta", str(BETA), "--normal", "2", "--tangent", "3"), api)


def test_normal_without_beta_is_the_direct_frf_times_the_factor(measured):
    api = lobes(
        read_frf(measured["xy"]),
        OrthogonalCut.single(C0, factor=0.8, direction="tool.y"),
        speed_rpm=np.linspace(*SPEED),
        point=None,
    )
    _assert_same(_cli(measured["xy"], "--normal", "tool.y", "--factor", "0.8"), api)


@pytest.mark.parametrize(
    ("file", "options", "message"),
    [
        (
            "xy",
            ["--beta", "70"],
            (
                r"xy\.uff: holds 2×2 responses \(driving-point channels \['tool\.x', 'tool\.y'\]\); "
                r"give --normal CHANNEL"
            ),
        ),
        ("xyz", ["--beta", "70", "--normal", "x"], r"--tangent: .*xyz\.uff has 3 channels"),
        (
            "xy",
            ["--beta", "70", "--normal", "q"],
            (
                r"--normal: 'q' is not a driving-point channel of .*xy\.uff; "
                r"expected one of \['tool\.x', 'tool\.y'\] or its position 1…2"
            ),
        ),
        ("xy", ["--beta", "70", "--normal", "x", "--tangent", "1"], r"--tangent: 'tool\.x' is the --normal channel"),
        ("xy", ["--normal", "x", "--tangent", "y"], r"--tangent: goes with --beta"),
        ("sdof", ["--beta", "70", "--tangent", "y"], r"--tangent: .*sdof\.csv holds one response"),
    ],
)
def test_bad_direction_options_exit_2_with_one_line(measured, tmp_path, capsys, file, options, message):
    import re

    sdof = tmp_path / "sdof.csv"
    write_frf(sdof, frf(Structure.from_modal([500.0], [0.03], k=[2e7]), FREQ))
    path = sdof if file == "sdof" else measured[file]
    code = main(["lobes", "--frf", str(path), "--c0", "1e9", "--speed-rpm", "2000:5000", *options])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert re.search(message, err), err
