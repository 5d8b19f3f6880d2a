"""Limit width (eq. 7) and the speed equation (eq. 8): closed forms, quadrants, the paper's form."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.errors import ModelError
from chatterlab.process import b_lim, lobe_speed_rpm, phase_shift

FN, ZETA, K, C0 = 500.0, 0.03, 2.0e7, 1.0e9


def sdof(freq_hz, fn=FN, zeta=ZETA, k=K):
    r = np.asarray(freq_hz) / fn
    return 1.0 / (k * (1.0 - r**2 + 2j * zeta * r))


def chi_on_axis(freq_hz, gy, speed_rpm, b):
    """Denominator of eq. 6 at s = jω: zero exactly on the stability limit."""
    omega = 2 * np.pi * freq_hz
    return 1.0 + C0 * b * gy * (1.0 - np.exp(-1j * omega * 60.0 / speed_rpm))


def test_sdof_minimum_limit_width_closed_form():
    f = np.linspace(FN, 1.2 * FN, 400001)
    b = b_lim(sdof(f), C0)
    i = np.argmin(b)
    assert_allclose(b[i], 2 * K * ZETA * (1 + ZETA) / C0, rtol=1e-9)
    assert_allclose(f[i], FN * np.sqrt(1 + 2 * ZETA), rtol=1e-6)


def test_b_lim_infinite_where_real_part_is_not_negative():
    g = np.array([-2e-8 + 1e-9j, 3e-8 - 1e-8j, 0.0 - 1e-8j])
    assert_allclose(b_lim(g, C0), [1.0 / (2 * C0 * 2e-8), np.inf, np.inf], rtol=1e-14)


@pytest.mark.parametrize("lobe", [0, 1, 4, 17])
def test_speed_equation_satisfies_the_characteristic_equation(lobe):
    f = np.linspace(1.001 * FN, 2.0 * FN, 500)
    g = sdof(f)
    speed = lobe_speed_rpm(f, g, lobe)
    assert_allclose(chi_on_axis(f, g, speed, b_lim(g, C0)), 0.0, atol=1e-12)
    # N whole waves plus the fraction ε/2π between inner and outer modulation per revolution.
    waves = f / (speed / 60.0)
    assert np.all((waves > lobe) & (waves < lobe + 1))


def test_lobe_minimum_speeds_of_sdof_closed_form():
    r = np.sqrt(1 + 2 * ZETA)
    f_star = FN * r
    N = np.arange(6)
    # G ∝ 1/(-1 + j r) there, so φ = atan(r) - π and ε = 2·atan(r) + π.
    expected = 60 * f_star / (N + 0.5 + np.arctan(r) / np.pi)
    assert_allclose(lobe_speed_rpm(f_star, sdof(f_star), N), expected, rtol=1e-13)


def test_vertical_asymptotes_at_natural_frequency():
    f = FN * (1 + 1e-9)
    N = np.arange(8)
    assert_allclose(lobe_speed_rpm(f, sdof(f), N), 60 * FN / (N + 1), rtol=1e-7)
    assert b_lim(sdof(f), C0) > 1e4 * 2 * K * ZETA / C0


def test_agrees_with_paper_formula_where_re_and_im_are_negative():
    f = np.linspace(1.001 * FN, 3 * FN, 300)
    g = sdof(f)
    assert np.all(g.real < 0) and np.all(g.imag < 0)
    for lobe in (0, 3):
        paper_n = f / (lobe + 1 - np.arctan(g.real / g.imag) / np.pi)  # eq. 8 as printed, rev/s
        assert_allclose(lobe_speed_rpm(f, g, lobe), 60 * paper_n, rtol=1e-13)


def test_quadrant_with_positive_imaginary_part():
    """A mode oriented against the cut (nᵀd·fᵀd < 0) gives Re G_y < 0 with Im G_y > 0 below it."""
    f = np.linspace(0.90 * 800.0, 0.999 * 800.0, 200)
    g = sdof(f, fn=300.0, zeta=0.02, k=5e7) - sdof(f, fn=800.0, zeta=0.02, k=3e7)
    assert np.all(g.real < 0) and np.all(g.imag > 0)
    eps = phase_shift(g)
    assert np.all((eps > 0) & (eps < np.pi))
    b = b_lim(g, C0)
    for lobe in (0, 2, 5):
        speed = lobe_speed_rpm(f, g, lobe)
        assert_allclose(chi_on_axis(f, g, speed, b), 0.0, atol=1e-12)
        # The paper's bare atan lands on the next lobe: its N is our N + 1.
        paper_rpm = 60 * f / (lobe + 1 - np.arctan(g.real / g.imag) / np.pi)
        assert_allclose(paper_rpm, lobe_speed_rpm(f, g, lobe + 1), rtol=1e-13)
        assert np.all(f / (paper_rpm / 60.0) > lobe + 1)  # N + 1 whole waves, not N


def test_bad_c0_refused():
    with pytest.raises(ModelError, match="c0"):
        b_lim([-1e-8 + 0j], 0.0)
    with pytest.raises(ModelError, match="c0"):
        b_lim([-1e-8 + 0j], -2e9)


def test_lobe_speed_of_scalars_rows_and_a_lobe_table():
    """eq. 8, 60·f/(N + ε/2π), for a scalar, a row of frequencies with one G_y, and an (n_lobes, n_freq) table
    (divided in place): ε = 2·atan2(Im, Re) − π mod 2π; G_y = −1 − 1j gives ε = 3π/2 (N + 3/4), −1 + 1j π/2."""
    assert_allclose(lobe_speed_rpm(500.0, -1.0 - 1.0j, 1), 60.0 * 500.0 / 1.75, rtol=1e-15)
    f = np.array([500.0, 600.0])
    assert_allclose(lobe_speed_rpm(f, -1.0 - 1.0j, 2), 60.0 * f / 2.75, rtol=1e-15)
    table = lobe_speed_rpm(f, np.array([-1.0 - 1.0j, -1.0 + 1.0j]), np.arange(3)[:, None])
    assert_allclose(table, 60.0 * f / (np.arange(3)[:, None] + np.array([0.75, 0.25])), rtol=1e-15)
