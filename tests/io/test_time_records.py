"""Tap-test time records: UFF 58 function type 1 written with pyuff, and CSV; units to SI."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import uff_time_records
from chatterlab.errors import DataFormatError
from chatterlab.io import read_time_records

pyuff = pytest.importorskip("pyuff")

FS_HZ = 3200.0


def time_set(*args, **kwargs):
    return uff_time_records.time_set(*args, dt_s=1 / FS_HZ, **kwargs)


write = uff_time_records.write_uff


@pytest.mark.parametrize("binary", [0, 1])
def test_uff_type_1_channels_kinds_and_units_to_si(tmp_path, binary):
    rng = np.random.default_rng(0)
    force, acc, vel, disp = (rng.standard_normal(64) for _ in range(4))
    path = write(
        tmp_path / "tap.uff",
        [
            time_set(1, 3, 13, "N", force, binary=binary),
            time_set(2, 3, 12, "g", acc, binary=binary),
            time_set(3, 2, 11, "mm/s", vel, binary=binary),
            time_set(4, 1, 8, "µm", disp, binary=binary),
        ],
    )
    records = read_time_records(path)
    assert_allclose(records.fs_hz, FS_HZ, rtol=1e-9)
    assert [(c.name, c.kind, c.unit) for c in records.channels] == [
        ("1.+Z", "force", "N"),
        ("2.+Z", "acceleration", "g"),
        ("3.+Y", "velocity", "mm/s"),
        ("4.+X", "displacement", "µm"),
    ]
    assert_allclose(records.force.values, force, rtol=1e-10)
    assert_allclose(records.responses[0].values, acc * 9.80665, rtol=1e-10)
    assert_allclose(records.responses[1].values, vel * 1e-3, rtol=1e-10)
    assert_allclose(records.responses[2].values, disp * 1e-6, rtol=1e-10)


def test_uff_repeated_channel_is_one_record_per_hit(tmp_path):
    hits = [np.full(32, float(i)) for i in range(3)]
    dsets = []
    for h in hits:
        dsets += [time_set(1, 3, 13, "lbf", h), time_set(2, 3, 12, "m/s^2", 2 * h)]
    records = read_time_records(write(tmp_path / "hits.uff", dsets))
    assert records.force.values.shape == (3, 32)
    assert_allclose(records.force.values[:, 0], np.array([0.0, 1.0, 2.0]) * 4.4482216152605, rtol=1e-12)


def test_uff_without_force_or_with_spectra_is_named(tmp_path):
    path = write(tmp_path / "acc.uff", [time_set(2, 3, 12, "g", np.ones(16)), time_set(3, 3, 12, "g", np.ones(16))])
    with pytest.raises(DataFormatError, match=r"acc.uff: no force channel \(it holds 2.\+Z \(acceleration\), 3.\+Z"):
        read_time_records(path)
    psd = write(tmp_path / "psd.uff", [time_set(2, 3, 12, "g", np.ones(16), func_type=9)])
    with pytest.raises(DataFormatError, match="no time records .* it holds: power spectral density"):
        read_time_records(psd)


def test_uff_unit_of_the_wrong_kind(tmp_path):
    path = write(tmp_path / "bad.uff", [time_set(1, 3, 13, "mm/s", np.ones(16)), time_set(2, 3, 12, "g", np.ones(16))])
    with pytest.raises(DataFormatError, match=r"data set 1 \(UFF 58\): unit 'mm/s' is not a unit of force"):
        read_time_records(path)


def test_csv_time_records(tmp_path):
    t = np.arange(100) / 25_600.0
    force, acc = np.sin(t * 1e3), np.cos(t * 1e3)
    path = tmp_path / "tap.csv"
    rows = "\n".join(f"{a:.17g},{b:.17g},{c:.17g},{c:.17g}" for a, b, c in zip(t, force, acc, strict=True))
    path.write_text("t_s,force_n,acc_tip_g,disp_mm\n" + rows + "\n", encoding="utf-8")
    records = read_time_records(path)
    assert_allclose(records.fs_hz, 25_600.0, rtol=1e-9)
    assert [(c.name, c.kind, c.unit) for c in records.channels] == [
        ("force", "force", "N"),
        ("tip", "acceleration", "g"),
        ("disp", "displacement", "mm"),
    ]
    assert_allclose(records.responses[0].values, acc * 9.80665, rtol=1e-12)
    assert_allclose(records.responses[1].values, acc * 1e-3, rtol=1e-12)
    path.write_text("t_s,acc_tip_g\n0,1\n1,2\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"tap.csv: no force channel \(it holds tip \(acceleration\)\)"):
        read_time_records(path)
    path.write_text("t_s,force_n,acc_tip_furlong\n0,1,1\n1,2,2\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match="column 'acc_tip_furlong': unit suffix not one of m_s2, mm_s2, g"):
        read_time_records(path)
