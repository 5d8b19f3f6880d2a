"""The swept-sine inertance of the paper report (eq. 26) against the direct FRF of the coupled model."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import frf
from chatterlab.models.paper import DIRECTIONS, SWEEP_MAX_FREQ_HZ
from chatterlab.report import render_report


@pytest.fixture
def results(paper_quick):
    return paper_quick


def test_swept_sine_band_is_the_well_covered_part_of_the_sweep(results):
    lo, hi = results.swept_sine_band_hz
    bin_hz = np.diff(results.swept_sine["u"].freq_hz).max()
    assert 0.05 * SWEEP_MAX_FREQ_HZ <= lo <= 0.05 * SWEEP_MAX_FREQ_HZ + bin_hz
    assert 0.9 * SWEEP_MAX_FREQ_HZ - bin_hz <= hi <= 0.9 * SWEEP_MAX_FREQ_HZ
    assert hi >= results.freq_hz[-1]  # reaches the top of Figs. 6-8
    assert bin_hz < 0.3  # resolves the 1.4 %-damped 118.6 Hz mode (half-power width 3.3 Hz)


def test_swept_sine_inertance_u_matches_the_direct_frf(results):
    # Ground truth independent of the report's oriented-receptance path: the coupled model's FRF
    # tool.u -> tool.u by direct solves, at every 10th FFT bin of the estimate.
    est = results.swept_sine["u"]
    f = est.freq_hz[::10]
    direct = frf(
        results.model.system(with_drive=True),
        f,
        outputs=["tool.u"],
        inputs=["tool.u"],
        form="inertance",
        method="direct",
    ).values[0, 0]
    h = est.values[0, 0, ::10]
    assert est.form == "inertance" and est.outputs == ("tool.u",) and est.inputs == ("tool.u",)
    assert_allclose(np.abs(h), np.abs(direct), rtol=0.02)
    # Phase too: the whole complex value within 2 % of the local magnitude.
    assert_allclose(h, direct, rtol=0.02, atol=0.0)


def test_summary_reports_the_largest_magnitude_difference(results):
    s = results.summary()
    assert set(s["swept_sine_max_rel_diff"]) == set(DIRECTIONS)
    for d in DIRECTIONS:
        est = results.swept_sine[d]
        direct = frf(
            results.model.system(with_drive=True),
            est.freq_hz,
            outputs=[f"tool.{d}"],
            inputs=[f"tool.{d}"],
            form="inertance",
        ).values[0, 0]
        expected = np.max(np.abs(np.abs(est.values[0, 0]) - np.abs(direct)) / np.abs(direct))
        assert_allclose(s["swept_sine_max_rel_diff"][d], expected, rtol=1e-3)
        assert s["swept_sine_max_rel_diff"][d] < 0.02
    assert_allclose(s["swept_sine_band_hz"], results.swept_sine_band_hz, rtol=1e-12)
    text = render_report(results, {})
    assert "swept-sine estimate (eq. 26)" in text and f"{s['swept_sine_band_hz'][0]:.1f}" in text


def test_csv_files_hold_the_swept_sine_columns(results, tmp_path):
    # The writer of `chatterlab paper` alone (the whole command is run in test_report.py).
    from chatterlab.cli.paper import _write_data

    out = tmp_path
    _write_data(out, results)
    for d in DIRECTIONS:
        path = out / f"inertance_{d}.csv"
        header = path.read_text().splitlines()[0].split(",")
        assert header[-2:] == ["re_swept_sine", "im_swept_sine"]
        data = np.genfromtxt(path, delimiter=",", skip_header=1)
        f, h, hs = data[:, 0], data[:, 1] + 1j * data[:, 2], data[:, 5] + 1j * data[:, 6]
        lo, hi = results.swept_sine_band_hz
        inside = (f >= lo) & (f <= hi)
        assert np.all(np.isfinite(hs[inside])) and np.all(np.isnan(hs[~inside]))
        # Interpolated between bins 0.27 Hz apart: within 1 % of the peak of the direct inertance.
        assert_allclose(hs[inside], h[inside], rtol=0, atol=0.01 * np.abs(h).max())
