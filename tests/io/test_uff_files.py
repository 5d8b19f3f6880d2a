"""UFF 58 (ASCII) and 58b (binary) FRF files through pyuff: round trips, forms, channels, bad input."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

pyuff = pytest.importorskip("pyuff")  # the optional extra "uff"; installed with chatterlab[test]

from chatterlab.dynamics import FRF, Structure, frf  # noqa: E402
from chatterlab.errors import DataFormatError  # noqa: E402
from chatterlab.io import read_frf, write_frf  # noqa: E402

FREQ = np.arange(0.0, 600.0, 0.5)  # every value exact in the 6 digits of ASCII UFF abscissae
TWO_MODES = Structure.from_modal(
    [120.0, 260.0], [0.03, 0.026], k=[2e7, 5e7], mode_directions=[[1.0, 0.3], [0.4, 1.0]], directions=("u", "w")
)


def model_frf(form="receptance"):
    return frf(TWO_MODES, FREQ, form=form)


def pyuff_record(**changes):
    """A data set 58 as another program would write it (no chatterlab ID lines)."""
    w = 2 * np.pi * FREQ[1:]
    g = 1.0 / (1e7 - 25.0 * w**2 + 1j * 300.0 * w)
    record = {
        "type": 58,
        "binary": 0,
        "func_type": 4,
        "rsp_node": 1001,
        "rsp_dir": 2,
        "ref_node": 1001,
        "ref_dir": 2,
        "x": FREQ[1:],
        "data": g,
        "ordinate_spec_data_type": 8,
        "orddenom_spec_data_type": 13,
        "abscissa_spec_data_type": 18,
    }
    record.update(changes)
    return record


def write_records(path, records):
    path.write_text("")
    pyuff.UFF(str(path)).write_sets(records, mode="add")


@pytest.mark.parametrize("form", ["receptance", "mobility", "inertance"])
def test_binary_58b_round_trip_is_exact_multichannel(tmp_path, form):
    original = model_frf(form)
    path = tmp_path / "meas.uff"
    write_frf(path, original, format="uff58b")
    back = read_frf(path, form=form)
    assert back.form == form
    assert back.outputs == ("tool.u", "tool.w") and back.inputs == ("tool.u", "tool.w")
    assert_allclose(back.freq_hz, FREQ, rtol=0, atol=0)
    assert_allclose(back.values, original.values, rtol=1e-15, atol=0)


@pytest.mark.parametrize("form", ["receptance", "mobility", "inertance"])
def test_ascii_58_round_trip_to_the_12_digits_written(tmp_path, form):
    original = model_frf(form)
    path = tmp_path / "meas.uff"
    write_frf(path, original)
    assert "58b" not in path.read_text(errors="replace")
    back = read_frf(path, form=form)
    assert_allclose(back.freq_hz, FREQ, rtol=0, atol=0)
    assert_allclose(back.values, original.values, rtol=1e-11, atol=0)


def test_one_data_set_per_output_input_pair_with_node_and_form(tmp_path):
    path = tmp_path / "m.uff"
    write_frf(path, model_frf("inertance"), format="uff58b")
    records = pyuff.UFF(str(path)).read_sets()
    assert len(records) == 4
    assert {r["ordinate_spec_data_type"] for r in records} == {12}
    assert {r["orddenom_spec_data_type"] for r in records} == {13}
    assert {r["func_type"] for r in records} == {4}
    assert [(r["rsp_node"], r["ref_node"]) for r in records] == [(1, 1)] * 4  # one node: the point "tool"
    assert [r["id4"] for r in records][:2] == ["chatterlab response: tool.u"] * 2


def test_foreign_file_channels_are_node_dot_direction_and_map_back(tmp_path):
    path = tmp_path / "foreign.uff"
    write_records(path, [pyuff_record(), pyuff_record(rsp_node=1002, rsp_dir=-3)])
    g = read_frf(path)
    assert g.outputs == ("1001.+Y", "1002.-Z") and g.inputs == ("1001.+Y",)
    copy = tmp_path / "copy.uff"
    write_frf(copy, g, format="uff58b")
    nodes = [(r["rsp_node"], r["rsp_dir"], r["ref_node"], r["ref_dir"]) for r in pyuff.UFF(str(copy)).read_sets()]
    assert nodes == [(1001, 2, 1001, 2), (1002, -3, 1001, 2)]


@pytest.mark.parametrize(("numerator", "power"), [(8, 0), (11, 1), (12, 2)])
def test_numerator_type_tells_the_form_and_converts_to_receptance(tmp_path, numerator, power):
    w = 2 * np.pi * FREQ[1:]
    g = 1.0 / (1e7 - 25.0 * w**2 + 1j * 300.0 * w)
    path = tmp_path / "f.uff"
    write_records(path, [pyuff_record(data=g * (1j * w) ** power, ordinate_spec_data_type=numerator, binary=1)])
    assert_allclose(read_frf(path).values[0, 0], g, rtol=1e-13, atol=0)


def test_ascii_grid_that_6_digits_cannot_hold_warns(tmp_path):
    f = np.linspace(1.0, 100.0, 7) + 1e-3 / 3
    with pytest.warns(UserWarning, match="6 significant digits"):
        write_frf(tmp_path / "r.uff", FRF(f, np.ones((1, 1, 7)) * -1e-8j))


def test_time_responses_are_skipped_with_a_warning(tmp_path):
    path = tmp_path / "mixed.uff"
    write_records(path, [pyuff_record(func_type=1, data=np.ones(FREQ.size - 1)), pyuff_record()])
    with pytest.warns(
        UserWarning, match=r"skipped data sets that are not FRFs \(function type 4\): 1 \(function type 1\)"
    ):
        g = read_frf(path)
    assert g.values.shape == (1, 1, FREQ.size - 1)


@pytest.mark.parametrize(
    ("records", "message"),
    [
        ([{"func_type": 1, "data": np.ones(FREQ.size - 1)}], r"no FRF data set \(UFF 58 with function type 4\)"),
        (
            [{"abscissa_spec_data_type": 17}],
            r"data set 1 \(UFF 58\): abscissa data type 17, expected 18 \(frequency, Hz\)",
        ),
        ([{"ordinate_spec_data_type": 2}], r"data set 1 \(UFF 58\): ordinate numerator data type 2, expected 8"),
        ([{"orddenom_spec_data_type": 8}], r"ordinate denominator data type 8, expected 13 \(excitation force\)"),
        (
            [{"x": FREQ[1:][::-1].copy()}],
            r"data set 1 \(UFF 58\): point 2: frequency 599\.0 Hz is not above the previous 599\.5 Hz",
        ),
        ([{"x": FREQ[1:] - 5.0}], r"data set 1 \(UFF 58\): point 1: frequency -4\.5 Hz is negative"),
        (
            [{}, {"rsp_node": 7, "x": FREQ[1:] * 2}],
            r"data set 2 \(UFF 58\): its frequency grid differs from that of .*data set 1",
        ),
        ([{}, {}], r"data set 2 \(UFF 58\): a second FRF of response 1001\.\+Y to reference 1001\.\+Y"),
        ([{}, {"rsp_node": 5, "ref_node": 6}], r"has no FRF of response 1001\.\+Y to reference 6\.\+Y"),
        (
            [{}, {"rsp_node": 5, "ordinate_spec_data_type": 12}],
            r"data set 2 \(UFF 58\): form inertance, but .* is a receptance",
        ),
    ],
)
def test_bad_uff_is_refused_naming_file_and_data_set(tmp_path, records, message):
    path = tmp_path / "bad.uff"
    write_records(path, [pyuff_record(**r) for r in records])
    with pytest.raises(DataFormatError, match=r"bad\.uff: .*" + message):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            read_frf(path)


def test_empty_or_foreign_files_are_refused(tmp_path):
    empty = tmp_path / "empty.uff"
    empty.write_text("")
    with pytest.raises(DataFormatError, match=r"empty\.uff: the file is empty"):
        read_frf(empty)
    text = tmp_path / "notes.uff"
    text.write_text("freq_hz,re,im\n1,2,3\n")
    with pytest.raises(DataFormatError, match=r"notes\.uff: no universal data sets \(blocks between lines of -1\)"):
        read_frf(text)


def test_a_corrupt_data_set_is_refused(tmp_path):
    path = tmp_path / "corrupt.uff"
    write_frf(path, model_frf())
    lines = path.read_text().splitlines()
    lines[20] = lines[20][:20] + "   not-a-number    " + lines[20][39:]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DataFormatError, match=r"corrupt\.uff: data set 1 \(UFF 58\): cannot read the FRF file: malformed content"
    ):
        read_frf(path)


def test_a_conjugated_driving_point_frf_is_refused_unless_the_convention_is_given(tmp_path):
    path = tmp_path / "conj.uff"
    g = model_frf()
    write_frf(path, FRF(g.freq_hz, g.values.conj(), "receptance", g.outputs, g.inputs), format="uff58b")
    # both driving points are named; the cross FRFs are not checked
    with pytest.raises(
        DataFormatError,
        match=r"conj\.uff: the receptance tool\.u/tool\.u at .* Hz, tool\.w/tool\.w at .* Hz has a positive",
    ):
        read_frf(path)
    assert_allclose(read_frf(path, convention="minus").values, g.values, rtol=1e-15, atol=0)


def test_non_si_units_data_set_warns(tmp_path):
    path = tmp_path / "mm.uff"
    units = {
        "type": 164,
        "units_code": 3,
        "units_description": "mm newton",
        "temp_mode": 1,
        "length": 1000.0,
        "force": 1.0,
        "temp": 1.0,
        "temp_offset": 273.15,
    }
    write_records(path, [units, pyuff_record()])
    with pytest.warns(UserWarning, match=r"mm\.uff: data set 1 \(units\) declares units code 3 \(mm newton\)"):
        read_frf(path)


def test_ordinate_unit_labels_scale_to_si(tmp_path):
    """A g/N inertance (and a mm/N receptance) written by another program is read in SI units."""
    import pyuff

    from chatterlab.io import read_frf

    freq = np.array([10.0, 20.0, 30.0])
    data = np.array([1.0 + 1.0j, 2.0 - 1.0j, 0.5j])
    for label, code, form, scale in (("g", 12, "inertance", 9.80665), ("mm", 8, "receptance", 1e-3)):
        path = tmp_path / f"{label}.uff"
        path.write_text("")
        pyuff.UFF(str(path)).write_sets(
            [
                {
                    "type": 58,
                    "binary": 0,
                    "func_type": 4,
                    "rsp_node": 1,
                    "rsp_dir": 1,
                    "ref_node": 1,
                    "ref_dir": 1,
                    "abscissa_spacing": 0,
                    "abscissa_spec_data_type": 18,
                    "abscissa_axis_units_lab": "Hz",
                    "ordinate_spec_data_type": code,
                    "orddenom_spec_data_type": 13,
                    "ordinate_axis_units_lab": label,
                    "orddenom_axis_units_lab": "N",
                    "x": freq,
                    "data": data,
                }
            ],
            mode="add",
        )
        got = read_frf(path, form=form)
        np.testing.assert_allclose(got.values[0, 0], scale * data, rtol=1e-5)


def test_ordinate_unit_that_contradicts_the_data_type_is_refused(tmp_path):
    import pyuff

    from chatterlab.errors import DataFormatError
    from chatterlab.io import read_frf

    path = tmp_path / "bad.uff"
    path.write_text("")
    pyuff.UFF(str(path)).write_sets(
        [
            {
                "type": 58,
                "binary": 0,
                "func_type": 4,
                "rsp_node": 1,
                "rsp_dir": 1,
                "ref_node": 1,
                "ref_dir": 1,
                "abscissa_spacing": 0,
                "abscissa_spec_data_type": 18,
                "abscissa_axis_units_lab": "Hz",
                "ordinate_spec_data_type": 8,
                "orddenom_spec_data_type": 13,
                "ordinate_axis_units_lab": "g",
                "orddenom_axis_units_lab": "N",
                "x": np.array([1.0, 2.0]),
                "data": np.array([1.0j, 2.0j]),
            }
        ],
        mode="add",
    )
    with pytest.raises(
        DataFormatError, match="bad.uff: data set 1 .*is that of inertance, but the ordinate data type says receptance"
    ):
        read_frf(path)
