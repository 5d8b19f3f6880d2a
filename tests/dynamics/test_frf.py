"""FRF (eq. 15): modal vs direct, forms, SDOF closed form, validation."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import FRF, Point, Structure, frf
from chatterlab.errors import ModelError


def random_structure(n=30, seed=0, heavy=True):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    M = A @ A.T / n + np.eye(n)
    B = rng.normal(size=(n, n))
    K = 1e6 * (B @ B.T / n + 0.1 * np.eye(n))
    C = rng.normal(size=(n, n))
    D = 30.0 * (C @ C.T / n)  # non-proportional
    if heavy:
        D[0, 0] += 4e5  # guideway-like dampers, hundreds of times critical
        D[7, 7] += 1e5
    P = np.zeros((3, n))
    P[0, 1], P[1, 2], P[2, 3] = 1.0, 1.0, 1.0
    P[0, 0] = 0.5
    return Structure(M, D, K, points={"tool": Point("tool", ("u", "v", "w"), P)})


def test_sdof_receptance_closed_form_and_sign_convention():
    k, zeta, fn = 2e7, 0.03, 250.0
    s = Structure.from_modal([fn], [zeta], k=[k])
    f = np.linspace(0, 600, 301)
    g = frf(s, f)
    r = f / fn
    assert_allclose(g.values[0, 0], 1 / (k * (1 - r**2 + 2j * zeta * r)), rtol=1e-12, atol=0)
    assert g.values[0, 0, np.argmin(np.abs(f - fn))].imag < 0  # e^{+jωt}: Im < 0 at resonance
    assert g.values.shape == (1, 1, 301)


@pytest.mark.parametrize("heavy", [False, True])
def test_modal_and_direct_paths_agree_to_1e8(heavy):
    s = random_structure(heavy=heavy)
    f = np.linspace(0, 1500, 2000)
    a = frf(s, f, inputs=["tool.u"])
    b = frf(s, f, inputs=["tool.u"], method="direct")
    assert a.values.shape == (3, 1, 2000)
    assert_allclose(a.values, b.values, rtol=1e-8, atol=1e-8 * np.max(np.abs(b.values)))


def test_forms_convert_exactly():
    s = Structure.from_modal([100.0], [0.05], k=[1e7])
    f = np.linspace(1, 300, 50)
    g = frf(s, f)
    w = 2 * np.pi * f
    assert_allclose(frf(s, f, form="mobility").values, 1j * w * g.values, rtol=1e-12)
    assert_allclose(frf(s, f, form="inertance").values, -(w**2) * g.values, rtol=1e-12)
    back = g.to("inertance").to("receptance")
    assert_allclose(back.values, g.values, rtol=1e-12)
    assert g.to("inertance").unit == "m/(s²·N)"


def test_inertance_to_receptance_drops_zero_hertz_with_a_warning():
    s = Structure.from_modal([100.0], [0.05], k=[1e7])
    acc = frf(s, np.linspace(0, 300, 31), form="inertance")
    with pytest.warns(UserWarning, match="0 Hz point"):
        rec = acc.to("receptance")
    assert rec.freq_hz[0] == 10.0 and rec.values.shape[-1] == 30


@pytest.mark.parametrize("extra_modes", [False, True])
def test_nearly_defective_system_is_split_not_approximated(extra_modes):
    """A critically damped mode (a double root, parallel eigenvectors) spoils the plain modal sum;
    the Schur-split path solves that cluster directly and sums the rest — exact, no fallback."""
    if extra_modes:
        # critically damped mode at 100 rad/s beside two lightly damped modes
        s = Structure(np.eye(3), np.diag([200.0, 2.0, 3.0]), np.diag([1e4, 4e6, 9e6]))
    else:
        s = Structure(np.eye(1), np.array([[2.0 * 100.0]]), np.array([[100.0**2]]))
    f = np.linspace(0, 600, 301)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # neither an inaccuracy nor a fallback warning
        g = frf(s, f)
    w = 2 * np.pi * f
    expected = 1 / (1e4 - w**2 + 200j * w)
    assert_allclose(g.values[0, 0], expected, rtol=1e-10)
    ref = frf(s, f, method="direct")
    assert_allclose(g.values, ref.values, rtol=0, atol=1e-8 * np.max(np.abs(ref.values)))


def test_frf_selection_and_indexing():
    s = random_structure(n=10, heavy=False)
    g = frf(s, [10.0, 20.0])
    assert g.values.shape == (3, 3, 2)
    sub = g.select(outputs=["tool.w"], inputs=["tool.u"])
    assert_allclose(sub.values[0, 0], g["tool.w", "tool.u"], rtol=0)
    with pytest.raises(ModelError, match="unknown FRF output"):
        g["tool.x", "tool.u"]


def test_bad_frequencies_and_options():
    s = Structure.from_modal([100.0], [0.05], k=[1e7])
    with pytest.raises(ModelError, match="strictly increasing"):
        frf(s, [1.0, 1.0])
    with pytest.raises(ModelError, match=">= 0 Hz"):
        frf(s, [-1.0, 1.0])
    with pytest.raises(ModelError, match="form: expected"):
        frf(s, [1.0], form="admittance")
    with pytest.raises(ModelError, match="method: expected"):
        frf(s, [1.0], method="fast")
    with pytest.raises(ModelError, match="values: expected shape"):
        FRF([1.0], np.ones((1, 1)))


def test_to_dict_and_plot_render():
    import matplotlib

    matplotlib.use("Agg")
    s = Structure.from_modal([100.0], [0.05], k=[1e7])
    g = frf(s, np.linspace(1, 300, 20), form="inertance")
    d = g.to_dict()
    assert d["form"] == "inertance" and len(d["freq_hz"]) == 20
    ax = g.plot()
    assert len(ax) == 2 and ax[0].get_ylabel().startswith("Re")
    ax = g.plot(kind="bode")
    assert ax[1].get_ylabel() == "phase [deg]"


def test_duplicate_channel_names_are_refused():
    with pytest.raises(ModelError, match="names must be unique"):
        FRF([1.0], np.ones((2, 1, 1)), outputs=("a", "a"))
