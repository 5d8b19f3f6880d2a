"""The FRF page's milling cut through the JSON API: its limit named a_lim (axial depth), its exports those of
``chatterlab lobes``, and the measured tool tip one file per channel with the command line's rules and messages."""

import json
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from web_helpers import FORM, MILLING_FLAGS, MILLING_FORM, TOOL_FRF, cli_error, cli_warnings

from milling_models import DOCS_TOOL

with warnings.catch_warnings():  # starlette 1.x prefers httpx2 for its TestClient; httpx works the same
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from starlette.testclient import TestClient

from chatterlab.web import create_app  # noqa: E402
from chatterlab.web.sessions import SessionStore  # noqa: E402


@pytest.fixture
def client():
    with TestClient(create_app(SessionStore())) as c:
        yield c


def _upload(client, path, channel=None):
    """Upload ``path`` as the FRF file, or as the file of one channel of the tool tip."""
    if channel is None:
        return client.post(f"/api/frf?name={path.name}", content=path.read_bytes())
    return client.post(f"/api/frf/channel?channel={channel}&name={path.name}", content=path.read_bytes())


def test_a_milling_diagram_names_the_axial_depth_and_turning_keeps_b_lim(client, milling_tool_tip):
    import matplotlib

    matplotlib.use("Agg")
    from chatterlab.process.milling import MillingCut, MillingTool, zoa_lobes

    path, tip = milling_tool_tip
    assert _upload(client, path).status_code == 200
    payload = client.post("/api/frf/lobes", json=MILLING_FORM).json()
    cut = MillingCut(MillingTool(3, 0.02), kt=6e8, kr=2e8, radial_depth=0.01, mode="down")
    diagram = zoa_lobes(tip, cut, speed_rpm=(5000.0, 30000.0), n_speeds=400, point=None)
    limit = payload["limit"]
    assert (limit["symbol"], limit["quantity"], limit["unit"]) == ("a_lim", "axial depth a_p", "mm")
    assert limit["axis"] == diagram.plot().get_ylabel().replace("[mm]", "(mm)")  # the library's own label
    deepest, floor = payload["pockets"][0]["b_lim_mm"], 1e3 * diagram.b_lim_min_m
    assert_allclose(deepest, 1e3 * np.max(diagram.b_lim_envelope_m), rtol=1e-12)
    assert payload["statement"] == (
        f"No stable speed above {deepest:.3f} mm of axial depth a_p in 5000–30000 rpm (the deepest pocket, at "
        f"{payload['pockets'][0]['speed_rpm']:.0f} rpm); below {floor:.3f} mm (a_lim,min) every speed is stable."
    )
    verdict = client.post("/api/check", json={"--speed": "12000", "--width": "1"}).json()
    limit_mm = 1e3 * float(diagram.envelope_at(12000.0))
    assert verdict["text"] == (
        f"stable at 12000 rpm, axial depth a_p 1.000 mm: {limit_mm - 1:.3f} mm below the limit a_lim = "
        f"{limit_mm:.3f} mm ({100 / limit_mm:.0f} % of it)"
    )
    empty = client.post("/api/check", json={"--speed": "12000", "--width": ""}).json()
    assert empty == {"error": "--width: expected the axial depth a_p, mm", "field": "--width"}
    assert "b_lim" not in payload["statement"] + verdict["text"] + json.dumps(limit)
    # turning on the same page keeps the width of cut b_lim
    assert _upload(client, TOOL_FRF).status_code == 200
    turning = client.post("/api/frf/lobes", json=FORM).json()
    assert turning["limit"]["symbol"] == "b_lim" and turning["limit"]["axis"] == "limit width of cut b_lim (mm)"
    assert turning["statement"].endswith("mm (b_lim,min) every speed is stable.")


def test_the_milling_exports_are_those_of_the_command_line(client, milling_tool_tip, tmp_path, monkeypatch):
    path, _ = milling_tool_tip
    monkeypatch.chdir(path.parent)
    assert _upload(client, path).status_code == 200
    assert client.post("/api/frf/lobes", json=MILLING_FORM).status_code == 200
    from chatterlab.cli import main

    cli_json, cli_csv = tmp_path / "lobes.json", tmp_path / "lobes.csv"
    assert main(["lobes", "--frf", path.name, *MILLING_FLAGS, "--json", str(cli_json), "--csv", str(cli_csv)]) == 0
    # the CSV: the envelope in the command line's columns (speed_rpm,b_lim_m,…: a_lim in b_lim_m, as it writes it)
    page_csv = client.get("/api/export?what=frf_lobes&format=csv").content
    assert page_csv == cli_csv.read_bytes()
    # the JSON: LobeDiagram.to_dict's keys, unchanged, and the form's inputs
    page_json = client.get("/api/export?what=frf_lobes&format=json").json()
    cli_data = json.loads(cli_json.read_text())
    assert set(page_json) == {*cli_data, "inputs"} and page_json["inputs"]["operation"] == "milling"
    assert_allclose(page_json["b_lim_envelope_m"], cli_data["b_lim_envelope_m"], rtol=1e-12)


def test_per_channel_files_give_the_tool_tip_the_command_line_builds(client, milling_channel_files, monkeypatch):
    from chatterlab.dynamics import FRF
    from chatterlab.process.milling import MillingCut, MillingTool, zoa_lobes

    folder, tip = milling_channel_files
    monkeypatch.chdir(folder)
    cut = MillingCut(MillingTool(3, 0.02), kt=6e8, kr=2e8, radial_depth=0.01, mode="down")
    assert _upload(client, folder / "xx.csv").status_code == 200
    info = _upload(client, folder / "yy.csv", "yy").json()
    assert (info["flag"], info["file"], info["shape"][:2]) == ("--frf-yy", "yy.csv", [1, 1])
    assert _upload(client, folder / "xy.csv", "xy").status_code == 200
    payload = client.post("/api/frf/lobes", json=MILLING_FORM).json()
    expected = zoa_lobes(tip, cut, speed_rpm=(5000.0, 30000.0), n_speeds=400, point=None)
    assert_allclose(payload["envelope"]["b_lim_mm"], 1e3 * expected.b_lim_envelope_m, rtol=1e-12)
    # the cross-term rule said as the command line says it: yx taken equal to xy (reciprocity)
    cli = ["--frf", "xx.csv", "--frf-yy", "yy.csv", "--frf-xy", "xy.csv", *MILLING_FLAGS]
    assert payload["notes"] == cli_warnings(cli) == ["--frf-yx not given: taking G_yx = G_xy (reciprocity)"]
    # without a cross term: both zero, said once
    assert client.post("/api/frf/channel/remove", json={"channel": "xy"}).status_code == 200
    no_cross = client.post("/api/frf/lobes", json=MILLING_FORM).json()
    diagonal = tip.values * np.eye(2)[:, :, None]
    uncoupled = FRF(tip.freq_hz, diagonal, "receptance", ("x", "y"), ("x", "y"))
    expected = zoa_lobes(uncoupled, cut, speed_rpm=(5000.0, 30000.0), n_speeds=400, point=None)
    assert_allclose(no_cross["envelope"]["b_lim_mm"], 1e3 * expected.b_lim_envelope_m, rtol=1e-12)
    assert no_cross["notes"] == cli_warnings(cli[:4] + MILLING_FLAGS)
    assert no_cross["notes"] == ["no cross FRF given (--frf-xy/--frf-yx): taking G_xy = G_yx = 0"]


def test_a_missing_or_odd_channel_gets_the_command_lines_message(
    client, milling_channel_files, milling_tool_tip, capsys, monkeypatch
):
    folder, _ = milling_channel_files
    tip_uff, _ = milling_tool_tip
    monkeypatch.chdir(folder)
    (folder / "tip.uff").write_bytes(tip_uff.read_bytes())
    (folder / "bad.csv").write_text("freq_hz,re,im\n1,2\n3,4,5\n")
    assert _upload(client, folder / "xx.csv").status_code == 200

    def page_error():
        response = client.post("/api/frf/lobes", json=MILLING_FORM)
        assert response.status_code == 400
        return response.json()

    # the xx FRF alone: the yy one is missing
    expected = cli_error(["--frf", "xx.csv", *MILLING_FLAGS], capsys)
    assert page_error() == {"error": expected, "field": "--frf-yy"}
    assert expected.startswith("--frf-yy: missing channel: xx.csv holds one response (taken as xx)")
    # a cross term without the yy FRF
    assert _upload(client, folder / "xy.csv", "xy").status_code == 200
    expected = cli_error(["--frf", "xx.csv", "--frf-xy", "xy.csv", *MILLING_FLAGS], capsys)
    assert page_error() == {"error": expected, "field": "--frf-yy"}
    # a 2×2 file given as one channel
    assert _upload(client, folder / "tip.uff", "yy").status_code == 200
    expected = cli_error(["--frf", "xx.csv", "--frf-xy", "xy.csv", "--frf-yy", "tip.uff", *MILLING_FLAGS], capsys)
    assert page_error() == {"error": expected, "field": "--frf-yy"}
    assert expected == "--frf-yy: tip.uff holds 2×2 responses; expected one"
    # a corrupt channel file: the reader's message, at the channel's field; the channel keeps its file
    expected = cli_error(["--frf", "xx.csv", "--frf-yy", "bad.csv", *MILLING_FLAGS], capsys)
    bad = _upload(client, folder / "bad.csv", "yy")
    assert bad.status_code == 400 and bad.json() == {"error": expected, "field": "--frf-yy"}
    assert expected.startswith("bad.csv:2: ")
    assert page_error()["error"] == "--frf-yy: tip.uff holds 2×2 responses; expected one"
    # removed: the cross term alone again
    assert client.post("/api/frf/channel/remove", json={"channel": "yy"}).json()["channel"] == "yy"
    assert page_error()["error"] == cli_error(["--frf", "xx.csv", "--frf-xy", "xy.csv", *MILLING_FLAGS], capsys)
    unknown = client.post("/api/frf/channel?channel=zz&name=yy.csv", content=b"1")
    assert unknown.json() == {"error": "channel: expected one of ['xy', 'yx', 'yy'], got 'zz'", "field": ""}


def test_a_channel_file_named_like_the_frf_file_does_not_replace_it(client, milling_channel_files, tmp_path):
    folder, _ = milling_channel_files
    same_name = tmp_path / "xx.csv"
    same_name.write_bytes((folder / "yy.csv").read_bytes())  # another folder's file of the same name
    assert _upload(client, folder / "xx.csv").status_code == 200
    assert _upload(client, same_name, "yy").status_code == 200
    assert client.post("/api/frf/lobes", json=MILLING_FORM).status_code == 200
    assert client.get("/api/export?what=frf&format=file").content == (folder / "xx.csv").read_bytes()


def test_a_milling_model_gets_its_zoa_lobes_named_a_lim_on_the_model_page(client, tmp_path):
    from chatterlab.io import load_model
    from chatterlab.process.milling import zoa_lobes

    path = tmp_path / "mill.toml"  # the model of docs/milling.md
    path.write_text(DOCS_TOOL)
    assert client.post("/api/model?name=mill.toml", content=path.read_bytes()).status_code == 200
    form = {"--speed-rpm": "5000:30000", "--speed-points": "300", "--speed": "12000", "--width": "3", "values": {}}
    payload = client.post("/api/model/lobes", json=form).json()
    model = load_model(path)
    expected = zoa_lobes(model.system(), model.cut, speed_rpm=(5000.0, 30000.0), n_speeds=300, point=model.point)
    assert_allclose(payload["envelope"]["b_lim_mm"], 1e3 * expected.b_lim_envelope_m, rtol=1e-12)
    assert payload["limit"]["symbol"] == "a_lim" and "(a_lim,min)" in payload["statement"]
    limit_mm = 1e3 * float(expected.envelope_at(12000.0))
    assert payload["operating_point"]["stable"] is (3.0 < limit_mm)
    assert payload["operating_point"]["text"].startswith("stable at 12000 rpm, axial depth a_p 3.000 mm")
