"""``chatterlab tap`` and ``chatterlab lobes --tap``: a synthetic tap-test UFF file → FRF file → lobes."""

from __future__ import annotations

import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.io import read_frf
from uff_time_records import time_set, write_uff

pyuff = pytest.importorskip("pyuff")

FS_HZ = 25_600.0
F_N, ZETA, K = 500.0, 0.03, 2e7
G_SI = 9.80665


def receptance(freq_hz, shift_rad_s=0.0):
    """SDOF receptance, m/N, with its pole moved by −``shift_rad_s`` (the exponential window's effect)."""
    s, w = 2j * np.pi * np.asarray(freq_hz), 2 * np.pi * F_N
    wd = w * np.sqrt(1 - ZETA**2)
    pole, residue = -ZETA * w + 1j * wd - shift_rad_s, w**2 / (2j * K * wd)
    return residue / (s - pole) + np.conj(residue) / (s - np.conj(pole))


@pytest.fixture
def tap_uff(tmp_path):
    """Force (N) and acceleration (g) of 3 good hits and a double hit, 0.3 ms half-sines, as UFF 58b."""
    n, n_pad = round(1.6 * FS_HZ), round(2.6 * FS_HZ)
    t = np.arange(n_pad) / FS_HZ
    force = np.zeros(n_pad)
    for t0, peak in [(0.05, 500.0), (0.4, 450.0), (0.75, 500.0), (0.77, 200.0), (1.2, 400.0)]:
        x = (t - t0) / 0.3e-3
        force += np.where((x >= 0) & (x <= 1), peak * np.sin(np.pi * np.clip(x, 0, 1)), 0.0)
    f = np.fft.rfftfreq(n_pad, 1 / FS_HZ)
    acc = np.fft.irfft(np.fft.rfft(force) * receptance(f) * (2j * np.pi * f) ** 2, n_pad)[:n]
    rng = np.random.default_rng(0)
    force = force[:n] + 0.5 * rng.standard_normal(n)
    acc = acc + 1e-3 * np.abs(acc).max() * rng.standard_normal(n)
    dsets = [
        time_set(node, 3, code, unit, data, dt_s=1 / FS_HZ, binary=1)
        for node, code, unit, data in [(1, 13, "N", force), (2, 12, "g", acc / G_SI)]
    ]
    return write_uff(tmp_path / "tap.uff", dsets)


def test_tap_writes_the_frf_and_says_the_hits(tap_uff, tmp_path, capsys):
    out, png = tmp_path / "frf.csv", tmp_path / "hits.png"
    assert (
        main(["tap", str(tap_uff), "--out", str(out), "--plot", str(png), "--trigger", "50N", "--exp-decay", "0.1"])
        == 0
    )
    text = capsys.readouterr().out
    assert len(re.findall(r"accepted", text)) == 3
    assert re.search(
        r"hit at 0\.7500 s, peak 49\d N: rejected: double hit: a second pulse reaches the trigger level 19\.\d ms after",
        text,
    )
    assert re.search(r"3 of 4 hits averaged \(H1\); usable band 4–\d{4} Hz", text)
    assert png.stat().st_size > 10_000
    frf = read_frf(out)
    tau = 0.25 / np.log(10)
    sel = (frf.freq_hz > 400) & (frf.freq_hz < 600)
    ref = receptance(frf.freq_hz[sel], 1 / tau)
    assert_allclose(frf.values[0, 0, sel], ref, rtol=0.02, atol=0.02 * np.abs(ref).max())
    # the CSV carries the estimate's coherence as a fourth column, ≥ --min-coherence (0.8) where kept
    table = np.loadtxt(out, delimiter=",", comments="#", skiprows=3)
    assert table.shape == (frf.freq_hz.size, 4)
    assert_allclose(table[:, 0], frf.freq_hz, rtol=1e-15)
    assert np.all((table[:, 3] >= 0.8) & (table[:, 3] <= 1.0 + 1e-12))


def test_lobes_straight_from_the_tap_file(tap_uff, capsys):
    # without the exponential window (the response rings down within the 0.25 s record) the FRF is the
    # structure's own, so b_lim,min = −1/(2·c0·min Re G) of the analytic receptance
    c0 = 2e9
    args = ["lobes", "--tap", str(tap_uff), "--c0", str(c0), "--speed-rpm", "2000:20000", "--exp-decay", "1"]
    assert main([*args, "--speed-points", "4000", "--trigger", "50"]) == 0
    captured = capsys.readouterr()
    b_min_mm = float(re.search(r"b_lim,min = ([\d.]+) mm", captured.out).group(1))
    f = np.linspace(400, 600, 200_001)
    assert_allclose(b_min_mm * 1e-3, -1 / (2 * c0 * np.min(receptance(f).real)), rtol=0.02)
    assert "rejected: double hit" in captured.err


def test_tap_errors_name_the_flag_or_file(tap_uff, tmp_path, capsys):
    assert main(["tap", str(tap_uff), "--out", str(tmp_path / "x.csv"), "--exp-decay", "2"]) == 2
    assert "--exp-decay: expected 0 < --exp-decay <= 1 (1: no exponential window), got 2" in capsys.readouterr().err
    assert main(["tap", str(tap_uff), "--out", str(tmp_path / "x.csv"), "--trigger", "5kN"]) == 2
    assert "no hit accepted" in capsys.readouterr().err
    args = ["lobes", "--tap", str(tap_uff), "--c0", "2e9", "--speed-rpm", "2000:20000", "--min-coherence", "1.5"]
    assert main(args) == 2
    assert "--min-coherence: expected a coherence 0 … 1" in capsys.readouterr().err


def test_fit_takes_the_tap_frf(tap_uff, tmp_path, capsys):
    out = tmp_path / "tool.uff"
    assert main(["tap", str(tap_uff), "--out", str(out), "--trigger", "50N", "--exp-decay", "1"]) == 0
    capsys.readouterr()
    assert main(["fit", "--frf", str(out), "--range-hz", "300:800", "--modes", "1"]) == 0
    row = next(line.split() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("1 "))
    f_n, zeta_pct, k = float(row[1]), float(row[3]), float(row[4])
    assert_allclose(f_n, F_N, rtol=1e-3)
    assert_allclose(zeta_pct / 100, ZETA, rtol=0.03)
    assert_allclose(k, K, rtol=0.02)
