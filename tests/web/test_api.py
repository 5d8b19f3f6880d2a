"""The web app's JSON API (starlette's TestClient): the numbers are the library's, the messages the CLI's."""

import json
import math
import warnings  # noqa: E402

import numpy as np
import pytest
from numpy.testing import assert_allclose
from web_helpers import FORM, MILLING_FORM, TOOL_FRF, TWO_MODE_MODEL, cli_error

with warnings.catch_warnings():  # starlette 1.x prefers httpx2 for its TestClient; httpx works the same
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from starlette.testclient import TestClient

from chatterlab.cli import main  # noqa: E402
from chatterlab.errors import ConfigError  # noqa: E402
from chatterlab.web import app as web_app  # noqa: E402
from chatterlab.web import create_app  # noqa: E402
from chatterlab.web.sessions import SessionStore  # noqa: E402


@pytest.fixture(scope="module")
def store():
    return SessionStore()


@pytest.fixture(scope="module")
def client(store):
    with TestClient(create_app(store)) as c:
        yield c


@pytest.fixture
def other_client():
    """A client of its own server, for a test that replaces the uploaded FRF."""
    with TestClient(create_app(SessionStore())) as c:
        yield c


@pytest.fixture(scope="module")
def frf_page(client):
    """The docs' FRF uploaded and its lobes computed with the page's default form."""
    upload = client.post(f"/api/frf?name={TOOL_FRF.name}", content=TOOL_FRF.read_bytes())
    assert upload.status_code == 200, upload.text
    lobes = client.post("/api/frf/lobes", json=FORM)
    assert lobes.status_code == 200, lobes.text
    return upload.json(), lobes.json()


def test_frf_lobes_are_the_librarys(frf_page, tool_lobes, capsys):
    upload, payload = frf_page
    frf, _, diagram = tool_lobes
    assert upload["shape"] == [1, 1, frf.freq_hz.size] and upload["channels"] == ["tool.u"]
    assert_allclose(upload["curves"][0]["im"], frf.values[0, 0].imag, rtol=1e-12, atol=0)
    env = payload["envelope"]
    assert_allclose(env["speed_rpm"], diagram.speed_rpm, rtol=1e-12)
    assert_allclose(env["b_lim_mm"], 1e3 * diagram.b_lim_envelope_m, rtol=1e-12)
    assert env["N"] == diagram.lobe_envelope.tolist()
    # and the line the command line prints
    assert main(["lobes", "--frf", str(TOOL_FRF), "--c0", "2e9", "--beta", "22.5", "--speed-rpm", "1000:8000"]) == 0
    printed = float(capsys.readouterr().out.split("b_lim,min = ")[1].split(" mm")[0])
    assert_allclose(payload["summary"]["b_lim_min_mm"], printed, rtol=5e-4)


def test_the_pockets_are_the_peaks_of_the_envelope_and_the_answer_names_the_deepest(frf_page, tool_lobes):
    _, payload = frf_page
    _, _, diagram = tool_lobes
    pockets = payload["pockets"]
    assert len(pockets) == 6
    depths = [p["b_lim_mm"] for p in pockets]
    assert depths == sorted(depths, reverse=True)
    # the deepest pocket is the highest point of the envelope in the range
    assert_allclose(depths[0], 1e3 * np.max(diagram.b_lim_envelope_m), rtol=1e-12)
    for p in pockets:
        speed = p["speed_rpm"]
        assert_allclose(p["b_lim_mm"], 1e3 * diagram.envelope_at(speed), rtol=1e-9)
        if not p["edge"]:  # a peak: lower 0.5 % to either side
            assert np.all(diagram.envelope_at([0.995 * speed, 1.005 * speed]) < p["b_lim_mm"] * 1e-3)
    assert payload["statement"].startswith(f"No stable speed above {depths[0]:.3f} mm in 1000–8000 rpm")


def test_an_operating_point_is_judged_by_is_stable_with_the_envelope_margin(client, frf_page, tool_lobes):
    from chatterlab.process import is_stable

    frf, cut, diagram = tool_lobes
    speed = frf_page[1]["pockets"][0]["speed_rpm"]
    limit = float(diagram.envelope_at(speed))
    for fraction in (0.5, 1.2):
        width_mm = 1e3 * fraction * limit
        result = client.post("/api/check", json={"--speed": f"{speed}", "--width": f"{width_mm}mm"}).json()
        assert result["stable"] is is_stable(frf, cut, speed_rpm=speed, width_m=width_mm * 1e-3, point=None)
        assert result["stable"] is (fraction < 1)
        assert_allclose(result["margin_mm"], 1e3 * limit * (1 - fraction), rtol=1e-9)
        assert result["text"].startswith("stable" if fraction < 1 else "chatter")


_cli_error = cli_error


@pytest.mark.parametrize(
    ("fields", "cli_args", "field"),
    [
        ({"--c0": "-5"}, ["--c0=-5"], "--c0"),
        ({"--c0": "2kg"}, ["--c0", "2kg"], "--c0"),
        ({"--c0": ""}, [], "--c0"),
        ({"--beta": "200"}, ["--c0", "2e9", "--beta", "200"], "--beta"),
        ({"--speed-rpm": "8000:1000"}, ["--c0", "2e9", "--speed-rpm", "8000:1000"], "--speed-rpm"),
        ({"--speed-rpm": "0:8000"}, ["--c0", "2e9", "--speed-rpm", "0:8000"], "--speed-rpm"),
    ],
)
def test_a_bad_field_gets_the_command_lines_message_next_to_it(client, frf_page, capsys, fields, cli_args, field):
    args = ["--frf", str(TOOL_FRF), *cli_args]
    if "--speed-rpm" not in cli_args:
        args += ["--speed-rpm", "1000:8000"]
    response = client.post("/api/frf/lobes", json={**FORM, **fields})
    assert response.status_code == 400
    assert response.json() == {"error": _cli_error(args, capsys), "field": field}


def test_a_corrupt_file_gets_the_command_lines_message_and_the_server_goes_on(
    other_client, tmp_path, monkeypatch, capsys
):
    client, store = other_client, other_client.app.state.sessions
    bad = tmp_path / "corrupt.csv"
    bad.write_text("freq_hz,re,im\n1,2\n3,4,5\n")
    monkeypatch.chdir(tmp_path)  # the CLI names the file as the user typed it: corrupt.csv
    expected = _cli_error(["--frf", bad.name, "--c0", "2e9", "--speed-rpm", "1000:8000"], capsys)
    response = client.post("/api/frf?name=corrupt.csv", content=bad.read_bytes())
    assert response.status_code == 400
    assert response.json() == {"error": expected, "field": "file"}
    assert expected.startswith("corrupt.csv:2: expected 3 columns")
    assert client.post("/api/frf/lobes", json=FORM).status_code == 400  # the old FRF is gone with the upload
    assert client.post(f"/api/frf?name={TOOL_FRF.name}", content=TOOL_FRF.read_bytes()).status_code == 200
    # nothing written outside the session folders
    assert all(p.is_relative_to(store.root) for p in store.root.rglob("*"))


def test_uploads_are_limited_in_size(client, monkeypatch):
    monkeypatch.setattr(web_app, "MAX_UPLOAD_BYTES", 1000)
    response = client.post("/api/frf?name=big.csv", content=b"0" * 1001)
    assert response.status_code == 413
    assert response.json()["error"] == "file: larger than the 0.000953674 MiB upload limit"
    assert client.get("/").status_code == 200


def test_two_users_do_not_see_each_others_data():
    store = SessionStore()
    app = create_app(store)
    with TestClient(app) as alice, TestClient(app) as bob:
        assert alice.post(f"/api/frf?name={TOOL_FRF.name}", content=TOOL_FRF.read_bytes()).status_code == 200
        response = bob.post("/api/frf/lobes", json=FORM)
        assert response.status_code == 400 and response.json()["field"] == "file"
        assert bob.get("/api/export?what=frf&format=file").status_code == 400
        assert alice.get("/api/export?what=frf&format=file").content == TOOL_FRF.read_bytes()
        folders = {p.parent for p in store.root.rglob(TOOL_FRF.name)}
        assert alice.cookies["chatterlab_session"] != bob.cookies["chatterlab_session"]
        assert {f.name for f in folders} == {alice.cookies["chatterlab_session"]}
    assert not store.root.exists()  # the server's shutdown removes every session folder


def test_exports_read_back(client, frf_page, tool_lobes, tmp_path):
    from chatterlab.process import LobeDiagram

    _, _, diagram = tool_lobes
    data = client.get("/api/export?what=frf_lobes&format=json").json()
    assert data["inputs"]["--c0"] == "2000N/mm^2"
    assert_allclose(LobeDiagram.from_dict(data).b_lim_envelope_m, diagram.b_lim_envelope_m, rtol=1e-12)
    csv = tmp_path / "envelope.csv"
    csv.write_bytes(client.get("/api/export?what=frf_lobes&format=csv").content)
    assert_allclose(np.loadtxt(csv, delimiter=",")[:, 1], diagram.b_lim_envelope_m, rtol=1e-8)
    bad = client.get("/api/export?what=nothing&format=json")
    assert bad.status_code == 400 and "nothing to export" in bad.json()["error"]


def test_the_modal_fit_recovers_the_modes_the_file_was_made_from(client, frf_page, tmp_path):
    from chatterlab.io import load_model

    fit = client.post("/api/frf/fit", json={"--band": "100:1500"})
    assert fit.status_code == 200, fit.text
    freq = [m["freq_hz"] for m in fit.json()["modes"]]
    assert_allclose(freq, [612.0, 845.0], rtol=1e-4)  # examples/turning_tool.toml
    stab = fit.json()["stabilization"]
    assert len(stab["order"]) == len(stab["freq_hz"]) == len(stab["status"]) > 0
    model = tmp_path / "fit.toml"
    model.write_bytes(client.get("/api/export?what=fit&format=toml").content)
    assert_allclose(load_model(model).cut.c0, 2e9, rtol=1e-12)


def test_model_lobes_follow_a_changed_parameter(client):
    from chatterlab.io import load_model
    from chatterlab.process import lobes

    info = client.post(f"/api/model?name={TWO_MODE_MODEL.name}", content=TWO_MODE_MODEL.read_bytes()).json()
    paths = [p["path"] for p in info["parameters"]]
    assert paths[:3] == ["structure.modes[0].freq_hz", "structure.modes[0].zeta", "structure.modes[0].k"]
    form = {"--speed-rpm": "2000:12000", "--speed-points": "400", "values": {"structure.modes[0].zeta": 0.03}}
    payload = client.post("/api/model/lobes", json=form).json()
    machine = load_model(TWO_MODE_MODEL).with_value("structure.modes[0].zeta", 0.03)
    expected = lobes(machine.system(), machine.cut, speed_rpm=(2000, 12000), n_speeds=400, point=machine.point)
    assert_allclose(payload["envelope"]["b_lim_mm"], 1e3 * expected.b_lim_envelope_m, rtol=1e-12)
    assert_allclose([row[1] for row in payload["table"]["rows"][:2]], [612.0, 845.0], rtol=0.02)
    text = client.get("/api/export?what=model&format=toml").text
    assert "zeta = 0.03" in text
    bad = client.post("/api/model/lobes", json={**form, "values": {"structure.modes[0].zeta": -1}})
    assert bad.status_code == 400 and bad.json()["error"].startswith(f"{TWO_MODE_MODEL.name}:")
    unknown = client.post("/api/model/lobes", json={**form, "values": {"os.system": 1}})
    assert unknown.status_code == 400 and unknown.json()["error"].startswith("os.system: not a parameter")


def test_the_study_viewer_shows_the_stores_tornado(client, tmp_path):
    from chatterlab.studies import Sweep, read_store, run_sweep
    from chatterlab.studies.figures import tornado

    study = tmp_path / "study.toml"
    study.write_text(
        f'[study]\nmodel = "{TWO_MODE_MODEL.as_posix()}"\ncombination = "one_at_a_time"\n'
        '[[parameters]]\npath = "structure.modes[0].zeta"\nvalues = [0.01, 0.04]\n'
        '[[parameters]]\npath = "cut.c0"\nvalues = [1.5e9, 2.5e9]\n'
        '[record]\noutputs = ["b_lim_min"]\nspeed_rpm = [2000, 9000, 3]\n'
    )
    run_sweep(Sweep.from_toml(study), tmp_path / "out", workers=0, progress=False)
    store = tmp_path / "out" / "study.h5"
    payload = client.post("/api/study?name=study.h5", content=store.read_bytes()).json()
    bars = tornado(read_store(store))
    assert [b["path"] for b in payload["tornado"]] == [b.path for b in bars]
    assert_allclose([b["low"] for b in payload["tornado"]], [1e3 * b.output_low for b in bars], rtol=1e-12)
    assert payload["unit"] == "mm" and "probability" not in payload
    not_a_store = client.post("/api/study?name=study.h5", content=b"not hdf5")
    assert not_a_store.status_code == 400
    assert not_a_store.json() == {
        "error": "study.h5: not a readable chatterlab study store (expected an HDF5 file of format "
        "'chatterlab-sweep/2'; Unable to synchronously open file (file signature not found))",
        "field": "file",
    }
    assert not math.isnan(json.loads(json.dumps(payload["summary"]["n_points"])))


def test_a_2x2_uff_tool_frf_gets_the_cut_the_command_line_builds(other_client, tmp_path, capsys):
    # the tool FRF of examples/turning_tool.toml in u and v, written as UFF 58; β with its cross terms
    from chatterlab.dynamics import frf
    from chatterlab.io import load_model, write_frf
    from chatterlab.process import OrthogonalCut, lobes

    model = load_model(TWO_MODE_MODEL)
    g = frf(model.system(), np.linspace(0.0, 2000.0, 2001), outputs=["tool.u", "tool.v"], inputs=["tool.u", "tool.v"])
    path = tmp_path / "tool_uv.uff"
    write_frf(path, g)
    client = other_client
    upload = client.post(f"/api/frf?name={path.name}", content=path.read_bytes()).json()
    assert upload["shape"][:2] == [2, 2] and upload["channels"] == ["tool.u", "tool.v"]
    form = {**FORM, "--normal": "tool.u", "--tangent": "tool.v"}
    payload = client.post("/api/frf/lobes", json=form).json()
    cut = OrthogonalCut.from_beta(2e9, 22.5, normal="tool.u", tangent="tool.v", directions=("tool.u", "tool.v"))
    expected = lobes(g, cut, speed_rpm=(1000, 8000), n_speeds=2000, point=None)
    assert_allclose(payload["envelope"]["b_lim_mm"], 1e3 * expected.b_lim_envelope_m, rtol=1e-9)
    cli = [
        "lobes",
        "--frf",
        str(path),
        "--c0",
        "2e9",
        "--beta",
        "22.5",
        "--normal",
        "tool.u",
        "--speed-rpm",
        "1000:8000",
    ]
    assert main(cli) == 0
    printed = float(capsys.readouterr().out.split("b_lim,min = ")[1].split(" mm")[0])
    assert_allclose(payload["summary"]["b_lim_min_mm"], printed, rtol=5e-4)
    same = client.post("/api/frf/lobes", json={**form, "--tangent": "tool.u"})
    assert same.status_code == 400 and same.json()["field"] == "--tangent"


def test_sessions_keep_their_files_in_their_folder_and_the_oldest_goes_first():
    store = SessionStore(max_sessions=2)
    first = store.get(None)
    assert store.get(first.token) is first and store.get("../../etc") is not first  # a malformed token: a new one
    path = first.upload_path("../../etc/passwd.csv")
    assert path == first.folder / "passwd.csv"
    with pytest.raises(ConfigError, match="file: '..' is not a usable file name"):
        first.upload_path("..")
    store.get(None)  # the third session: the least recently used one (first) goes, with its folder
    assert not first.folder.exists() and store.get(first.token) is not first
    store.close()
    assert not store.root.exists()


def test_a_nut_position_outside_its_stroke_is_refused(client):
    info = client.post("/api/model/builtin", json={"model": "cross_slide"}).json()
    nut = next(p for p in info["parameters"] if p["path"] == "ball_screw.U.nut_distance.value")
    assert (nut["min"], nut["max"], nut["unit"]) == (40.0, 240.0, "mm")  # the stroke of the model file
    bad = client.post("/api/model/lobes", json={"values": {nut["path"]: 1e6}, "--speed-rpm": "300:3000"})
    assert bad.json() == {
        "error": "ball_screw.U.nut_distance.value: expected 40…240 mm, got 1e+06",
        "field": nut["path"],
    }


def test_the_visible_lobes_are_samples_of_the_library_lobes_below_the_plot_top(tool_lobes):
    from chatterlab.web.results import visible_lobes

    _, _, diagram = tool_lobes
    top = diagram.plot_top_m()
    shown = visible_lobes(diagram)
    assert {lobe.N for lobe in shown} == {lobe.N for lobe in diagram.lobes if np.min(lobe.b_lim_m) <= top}
    full = {lobe.N: lobe for lobe in diagram.lobes}
    for lobe in shown:
        samples = np.flatnonzero(np.isin(full[lobe.N].speed_rpm, lobe.speed_rpm))
        assert samples.size == lobe.speed_rpm.size  # every vertex is a sample of the library's lobe
        assert_allclose(np.sort(full[lobe.N].b_lim_m[samples]), np.sort(lobe.b_lim_m), rtol=0, atol=0)
        assert np.min(lobe.b_lim_m) == np.min(full[lobe.N].b_lim_m)  # its minimum is drawn exactly
        assert np.sum(lobe.b_lim_m > top) <= 2 * np.sum(np.diff(lobe.b_lim_m > top) != 0) + 2


def test_milling_on_a_measured_2x2_tool_tip_gives_the_zoa_lobes(other_client, milling_tool_tip):
    from chatterlab.process.milling import MillingCut, MillingTool, zoa_lobes

    path, tip = milling_tool_tip
    assert other_client.post(f"/api/frf?name={path.name}", content=path.read_bytes()).status_code == 200
    response = other_client.post("/api/frf/lobes", json=MILLING_FORM)
    assert response.status_code == 200, response.text
    env = response.json()["envelope"]
    cut = MillingCut(MillingTool(3, 0.02), kt=6e8, kr=2e8, radial_depth=0.01, mode="down")
    expected = zoa_lobes(tip, cut, speed_rpm=(5000.0, 30000.0), n_speeds=400, point=None)
    assert_allclose(env["speed_rpm"], expected.speed_rpm, rtol=1e-12)
    assert_allclose(env["b_lim_mm"], 1e3 * expected.b_lim_envelope_m, rtol=1e-12)
    # an operating point just below / above the envelope at 12,000 rpm
    limit_mm = 1e3 * float(expected.envelope_at(12000.0))
    for factor, stable in ((0.95, True), (1.05, False)):
        fields = {"source": "frf", "--speed": "12000", "--width": f"{factor * limit_mm:.9g}"}
        verdict = other_client.post("/api/check", json=fields).json()
        assert verdict["stable"] is stable
        assert_allclose(verdict["b_lim_mm"], limit_mm, rtol=1e-12)


def test_milling_on_a_single_frf_or_without_a_coefficient_says_which_field(other_client, milling_tool_tip):
    path, _ = milling_tool_tip
    assert other_client.post(f"/api/frf?name={path.name}", content=path.read_bytes()).status_code == 200
    response = other_client.post("/api/frf/lobes", json={**MILLING_FORM, "--kt": ""})
    assert response.status_code == 400
    assert response.json()["field"] == "--kt"
    assert response.json()["error"] == "--kt: required for a milling cut with --frf (also needed: --kt)"
    bad = other_client.post("/api/frf/lobes", json={**MILLING_FORM, "--radial-depth": "30mm"})
    assert bad.json()["error"] == "--radial-depth: a_e = 0.03 m is larger than the tool diameter D = 0.02 m"
    assert other_client.post(f"/api/frf?name={TOOL_FRF.name}", content=TOOL_FRF.read_bytes()).status_code == 200
    single = other_client.post("/api/frf/lobes", json=MILLING_FORM)
    assert single.status_code == 400 and single.json()["field"] == "--frf-yy"  # one response: the xx FRF
    assert single.json()["error"].startswith(f"--frf-yy: missing channel: {TOOL_FRF.name} holds one response")


def _checked(client, fields) -> dict:
    """The verdict of ``/api/check`` on ``fields`` (without its notes)."""
    answer = client.post("/api/check", json=fields).json()
    answer.pop("notes")
    return answer


def test_new_lobes_judge_the_operating_point_again(other_client, tool_lobes):
    from chatterlab.process import OrthogonalCut, is_stable, lobes

    frf, cut, diagram = tool_lobes
    client = other_client
    assert client.post(f"/api/frf?name={TOOL_FRF.name}", content=TOOL_FRF.read_bytes()).status_code == 200
    speed = float(diagram.speed_rpm[np.argmax(diagram.b_lim_envelope_m)])
    width_mm = 0.5e3 * float(diagram.envelope_at(speed))  # half the deepest pocket: stable at C0 = 2000 N/mm²
    point = {"--speed": f"{speed:.6f}", "--width": f"{width_mm:.6f}"}
    first = client.post("/api/frf/lobes", json={**FORM, **point}).json()["operating_point"]
    assert first["stable"] is True
    assert first == _checked(client, point)  # the same verdict as a check
    # three times C0: the limit is a third, the same point chatters — said in the answer of the new lobes
    harder = client.post("/api/frf/lobes", json={**FORM, **point, "--c0": "6000N/mm^2"}).json()
    cut3 = OrthogonalCut.single(6e9, factor=cut.factor)
    new = lobes(frf, cut3, speed_rpm=(1000.0, 8000.0), n_speeds=2000, point=None)
    width = float(point["--width"]) * 1e-3
    assert harder["operating_point"]["stable"] is is_stable(frf, cut3, speed_rpm=speed, width_m=width, point=None)
    assert harder["operating_point"]["stable"] is False
    expected_margin = 1e3 * (float(new.envelope_at(float(point["--speed"]))) - width)
    assert_allclose(harder["operating_point"]["margin_mm"], expected_margin, rtol=1e-9)
    assert harder["operating_point"] == _checked(client, point)
    # the point outside the new speed range: no verdict, and why, next to the speed
    narrow = client.post("/api/frf/lobes", json={**FORM, **point, "--speed-rpm": "1000:2000"}).json()
    assert "operating_point" not in narrow
    assert narrow["notes"] == [f"--speed: {float(point['--speed']):g} rpm is outside the lobes' range 1000–2000 rpm"]
    # the exported inputs are the diagram's, without the point
    assert "--speed" not in client.get("/api/export?what=frf_lobes&format=json").json()["inputs"]


def test_a_model_slider_judges_the_operating_point_again(client):
    from chatterlab.io import load_model
    from chatterlab.process import is_stable

    assert client.post(f"/api/model?name={TWO_MODE_MODEL.name}", content=TWO_MODE_MODEL.read_bytes()).status_code == 200
    machine = load_model(TWO_MODE_MODEL)
    form = {"--speed-rpm": "2000:12000", "--speed-points": "300", "--speed": "5000", "--width": "1.5"}
    verdicts = {}
    for zeta in (0.01, 0.08):  # a lightly and a heavily damped first mode
        values = {"structure.modes[0].zeta": zeta}
        payload = client.post("/api/model/lobes", json={**form, "values": values}).json()
        changed = machine.with_value("structure.modes[0].zeta", zeta)
        expected = is_stable(changed.system(), changed.cut, speed_rpm=5000.0, width_m=1.5e-3, point=changed.point)
        verdicts[zeta] = payload["operating_point"]["stable"]
        assert verdicts[zeta] is expected
        assert payload["operating_point"] == _checked(client, {"source": "model", **form})
    assert verdicts == {0.01: False, 0.08: True}  # the slider flips the verdict
