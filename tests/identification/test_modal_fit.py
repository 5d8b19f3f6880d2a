"""fit_modes against FRFs built from known poles and residues (analytic ground truth)."""

import json
import warnings

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import FRF, Point, Structure, frf, modes
from chatterlab.errors import ModelError
from chatterlab.identification import (
    ModalFit,
    ModeTarget,
    PoleStatus,
    StabilizationCriteria,
    UpdateParameter,
    fit_modes,
    update_model,
)
from chatterlab.io import model_from_dict

# five modes: well separated (100 Hz), two 2 % apart (250/255 Hz), one lightly damped (400 Hz,
# 0.5 %) and one heavily damped (600 Hz, 8 %)
FN = np.array([100.0, 250.0, 255.0, 400.0, 600.0])
ZETA = np.array([0.02, 0.01, 0.015, 0.005, 0.08])
MASS = np.array([2.0, 1.5, 1.0, 3.0, 0.5])  # modal masses, kg
PHI = np.array(
    [  # mode shapes at three outputs; the input is at output 0
        [1.0, 0.7, -0.5, 0.3, 1.2],
        [0.5, -0.6, 0.8, 0.9, 0.4],
        [0.3, 0.4, 0.5, -0.6, 1.0],
    ]
)
FREQ = np.arange(0.0, 800.25, 0.25)


def poles(fn, zeta):
    wn = 2 * np.pi * np.asarray(fn)
    return -zeta * wn + 1j * wn * np.sqrt(1 - zeta**2)


def modal_frf(freq_hz, fn, zeta, A, *, outputs=None, inputs=None):
    """Receptance Σ R/(jω − λ) + c.c. with R = A/(2jω_d); A (n_modes, n_out, n_in) real."""
    lam = poles(fn, zeta)
    R = A / (2j * lam.imag)[:, None, None]
    jw = 2j * np.pi * np.asarray(freq_hz)
    vals = np.einsum("roi,rf->oif", R, 1 / (jw[None] - lam[:, None]))
    vals += np.einsum("roi,rf->oif", R.conj(), 1 / (jw[None] - lam.conj()[:, None]))
    return FRF(freq_hz, vals, "receptance", outputs or (), inputs or ()), R


def five_modes(n_outputs=1):
    A = (PHI[:n_outputs, None, :] * PHI[0][None, None, :] / MASS).transpose(2, 0, 1)
    names = tuple(f"p{o}.y" for o in range(n_outputs))
    return modal_frf(FREQ, FN, ZETA, A, outputs=names, inputs=("p0.y",))


def noisy(g, level, seed):
    """Additive complex Gaussian noise, ``level`` × the RMS of each channel."""
    rng = np.random.default_rng(seed)
    n = (rng.standard_normal(g.values.shape) + 1j * rng.standard_normal(g.values.shape)) / np.sqrt(2)
    rms = np.sqrt(np.mean(np.abs(g.values) ** 2, axis=-1, keepdims=True))
    return FRF(g.freq_hz, g.values + level * rms * n, g.form, g.outputs, g.inputs)


# ----------------------------------------------------------------------------- noise-free
@pytest.mark.parametrize("refine", [True, False])
def test_five_modes_noise_free(refine):
    g, R = five_modes()
    fit = fit_modes(g, refine=refine)
    assert isinstance(fit, ModalFit) and len(fit) == 5 and fit.refined is refine
    assert_allclose(fit.freq_hz, FN, rtol=1e-6)
    assert_allclose(fit.zeta, ZETA, rtol=1e-4)
    assert_allclose(fit.damped_freq_hz, FN * np.sqrt(1 - ZETA**2), rtol=1e-6)
    assert_allclose(fit.poles, poles(FN, ZETA), rtol=1e-6)
    assert_allclose(fit.residues[:, 0, 0], R[:, 0, 0], rtol=1e-4, atol=1e-4 * np.abs(R).max())
    assert fit.residues.shape == (5, 1, 1)
    assert fit.relative_error.shape == (1, 1) and fit.relative_error[0, 0] < 1e-5
    # the band starts at 0 Hz: no lower residual; all modes inside: no upper residual
    assert set(fit.residual_terms) == {0, 1, 2}
    assert_allclose(fit.upper_residual, 0.0, atol=1e-6 * np.abs(g.values).max())


def test_the_true_poles_are_stable_in_the_diagram():
    g, _ = five_modes()
    fit = fit_modes(g, max_order=30)
    s = fit.stabilization
    top = s.order == 30
    assert s.order.max() == 30 and s.order.min() >= 1
    for f in FN:
        near = top & (np.abs(s.freq_hz / f - 1) < 1e-5)
        assert np.any(s.status[near] == PoleStatus.STABLE), f
    # every point is physical: inside the band and under-damped
    assert np.all((s.zeta > 0) & (s.zeta < 1) & (s.freq_hz <= FREQ[-1]))
    d = s.to_dict()
    assert set(d["status"]) <= {"new", "frequency", "damping", "stable"} and len(d["order"]) == s.order.size


def test_simo_three_outputs_share_the_poles():
    g, R = five_modes(3)
    fit = fit_modes(g)
    assert fit.residues.shape == (5, 3, 1) and fit.outputs == ("p0.y", "p1.y", "p2.y")
    assert_allclose(fit.freq_hz, FN, rtol=1e-6)
    assert_allclose(fit.zeta, ZETA, rtol=1e-4)
    assert_allclose(fit.residues, R, rtol=1e-4, atol=1e-4 * np.abs(R).max())
    # proportional damping: modal constants A = φ_o φ_i / m, real
    A = fit.modal_constants()
    assert_allclose(A.real[:, :, 0], (PHI * PHI[0] / MASS).T, rtol=1e-6, atol=1e-9)
    assert_allclose(A.imag, 0.0, atol=1e-6 * np.abs(A).max())
    # mode shapes as update targets, MAC 1 with the true shapes
    for r, t in enumerate(fit.targets(shapes=True)):
        mac = abs(np.vdot(t.shape, PHI[:, r])) ** 2 / (np.vdot(t.shape, t.shape).real * PHI[:, r] @ PHI[:, r])
        assert mac == pytest.approx(1.0, abs=1e-9)
        assert t.shape_channels == fit.outputs


def test_mobility_and_inertance_give_the_same_poles():
    g, _ = five_modes()
    ref = fit_modes(g)
    for form in ("mobility", "inertance"):
        fit = fit_modes(g.to(form))
        assert fit.measured.form == "receptance" and fit.measured.freq_hz[0] > 0  # 0 Hz dropped
        assert_allclose(fit.poles, ref.poles, rtol=1e-9)
        assert_allclose(fit.residues, ref.residues, rtol=1e-7, atol=1e-7 * np.abs(ref.residues).max())


# ----------------------------------------------------------------------------- noise
@pytest.mark.parametrize("seed, n_outputs", [(0, 1), (1, 1), (2, 3)])
def test_five_modes_with_one_percent_noise(seed, n_outputs):
    g, _ = five_modes(n_outputs)
    g = noisy(g, 0.01, seed)
    fit = fit_modes(g)
    assert len(fit) == 5 and fit.refined
    assert_allclose(fit.freq_hz, FN, rtol=2e-3)
    assert_allclose(fit.zeta, ZETA, rtol=0.1)
    given = fit_modes(g, n_modes=5)
    assert_allclose(given.poles, fit.poles, rtol=1e-9)


def test_refinement_removes_most_of_the_lscf_noise_bias():
    g = noisy(five_modes()[0], 0.01, 0)
    lscf = fit_modes(g, refine=False)
    refined = fit_modes(g)
    err = lambda fit: np.max(np.abs(fit.zeta / ZETA - 1))  # noqa: E731
    assert len(lscf) == 5 and err(refined) < 0.5 * err(lscf)


def test_n_modes_keeps_the_most_significant():
    g, R = five_modes()
    lam, jw = poles(FN, ZETA), 2j * np.pi * FREQ
    energy = [
        np.sum(np.abs(R[r, 0, 0] / (jw - lam[r]) + R[r, 0, 0].conj() / (jw - lam[r].conj())) ** 2) for r in range(5)
    ]
    top3 = np.sort(FN[np.argsort(energy)[::-1][:3]])
    assert_allclose(top3, [100.0, 250.0, 600.0])  # the 8 % mode outweighs the 255 Hz one here
    fit = fit_modes(g, n_modes=3, refine=False)
    assert_allclose(fit.freq_hz, top3, rtol=1e-6)


def test_close_modes_need_a_finer_frequency_tolerance():
    # 0.25 % apart: one column of the diagram with freq_tol = 1 %, two with 0.2 %
    s = Structure.from_modal(
        [150.0, 300.0, 300.75, 420.0],
        [0.015, 0.03, 0.026, 0.017],
        k=[2e7, 1e7, 1.2e7, 3e7],
        mode_directions=[[1, 0.2, 0], [1, 0, 0.5], [0.2, 1, 0.3], [0.3, 0.3, 1]],
        directions=("u", "v", "w"),
    )
    g = frf(s, np.arange(1.0, 600.0, 0.5), inputs=["tool.u"])
    assert len(fit_modes(g, freq_range_hz=(80.0, 500.0))) == 3
    fit = fit_modes(g, freq_range_hz=(80.0, 500.0), criteria=StabilizationCriteria(freq_tol=0.002))
    assert_allclose(fit.freq_hz, [150.0, 300.0, 300.75, 420.0], rtol=1e-6)
    assert_allclose(fit.zeta, [0.015, 0.03, 0.026, 0.017], rtol=1e-4)


# ----------------------------------------------------------------------------- out-of-band modes
def out_of_band(residual_k=1e7):
    s = Structure.from_modal(
        [30.0, 100.0, 250.0, 400.0, 800.0], [0.03, 0.02, 0.01, 0.015, 0.02], k=[2e7, 1e7, 2e7, 1.5e7, residual_k]
    )
    return frf(s, np.arange(0.0, 1000.25, 0.5))


@pytest.mark.parametrize(
    "residuals, rtol_f, rtol_zeta, rtol_k",
    [
        ("extended", 5e-5, 5e-3, 5e-3),
        ("standard", 5e-4, 3e-2, 3e-2),
    ],
)
def test_modes_outside_the_band_are_taken_by_the_residuals(residuals, rtol_f, rtol_zeta, rtol_k):
    # band 60–500 Hz: a 30 Hz mode below, an equally stiff 800 Hz mode above (1.6 × the band edge)
    g = out_of_band()
    fit = fit_modes(g, freq_range_hz=(60.0, 500.0), residuals=residuals)
    assert fit.band_hz == (60.0, 500.0)
    assert_allclose(fit.freq_hz, [100.0, 250.0, 400.0], rtol=rtol_f)
    assert_allclose(fit.zeta, [0.02, 0.01, 0.015], rtol=rtol_zeta)
    assert_allclose(fit.modal_stiffness(), [1e7, 2e7, 1.5e7], rtol=rtol_k)
    assert fit.lower_residual[0, 0] > 0  # the 30 Hz mode seen from above: −L/ω², mass-like
    assert fit.upper_residual[0, 0] > 0  # the 800 Hz mode seen from below: stiffness-like


def test_without_residuals_the_out_of_band_modes_bias_the_fit():
    g = out_of_band()
    none = fit_modes(g, freq_range_hz=(60.0, 500.0), residuals="none")
    ext = fit_modes(g, freq_range_hz=(60.0, 500.0))
    k = np.array([1e7, 2e7, 1.5e7])
    with pytest.warns(UserWarning, match="complex modal constant"):  # the bias shows as complex modes
        k_none = none.modal_stiffness()
    assert np.max(np.abs(k_none / k - 1)) > 10 * np.max(np.abs(ext.modal_stiffness() / k - 1))
    assert none.relative_error[0, 0] > 10 * ext.relative_error[0, 0]


def test_lscf_poles_alone_are_not_biased_by_out_of_band_modes():
    fit = fit_modes(out_of_band(), freq_range_hz=(60.0, 500.0), refine=False)
    assert_allclose(fit.freq_hz, [100.0, 250.0, 400.0], rtol=1e-6)
    assert_allclose(fit.zeta, [0.02, 0.01, 0.015], rtol=1e-4)


# ----------------------------------------------------------------------------- modal stiffness, model files
def test_sdof_modal_stiffness():
    k, fn, zeta = 2.5e7, 700.0, 0.03
    f = np.arange(0.0, 2000.0, 1.0)
    r = f / fn
    g = FRF(f, (1 / (k * (1 - r**2 + 2j * zeta * r)))[None, None], outputs=("tool.x",), inputs=("tool.x",))
    fit = fit_modes(g)
    assert_allclose(fit.modal_stiffness(), [k], rtol=1e-6)
    assert_allclose(fit.modal_stiffness("tool.x"), [k], rtol=1e-6)
    assert_allclose(fit.freq_hz, [fn], rtol=1e-9)
    assert_allclose(fit.zeta, [zeta], rtol=1e-7)
    assert_allclose(fit.modal_constants()[0, 0, 0], (2 * np.pi * fn) ** 2 / k, rtol=1e-6)


def test_model_data_rebuilds_the_measured_frf():
    s = Structure.from_modal([180.0, 420.0, 610.0], [0.015, 0.03, 0.006], k=[4e7, 1.2e7, 6e7], directions=("u",))
    f = np.arange(0.0, 800.0, 0.5)
    measured = frf(s, f)
    fit = fit_modes(measured)
    data = fit.to_model_data(c0=2e9, factor=0.5)
    assert data["structure"]["kind"] == "modal" and data["structure"]["point"] == "tool"
    assert data["structure"]["directions"] == ["u"]
    assert data["cut"] == {"c0": 2e9, "normal": [1.0], "force": [1.0], "factor": 0.5}
    model = model_from_dict(data)
    assert_allclose([m["k"] for m in data["structure"]["modes"]], [4e7, 1.2e7, 6e7], rtol=1e-6)
    rebuilt = frf(model.structure, f, outputs=["tool.u"], inputs=["tool.u"])
    peak = np.abs(measured.values).max()
    assert_allclose(rebuilt.values, measured.values, rtol=0, atol=1e-4 * peak)
    assert model.cut.c0 == 2e9 and model.cut.factor == 0.5
    # names from the arguments when the channel does not say them
    other = fit.to_model_data(point="spindle", direction="x")["structure"]
    assert (other["point"], other["directions"]) == ("spindle", ["x"])


def test_nonproportional_two_dof_matches_modes():
    M = np.diag([2.0, 1.0])
    K = np.array([[3e6, -1e6], [-1e6, 1e6]])
    D = np.array([[300.0, 0.0], [0.0, 20.0]])  # not a combination of M and K
    s = Structure.from_matrices(M, D, K, dofs=["x1", "x2"])
    ref = modes(s)
    g = frf(s, np.arange(0.0, 400.0, 0.25))  # 2 × 2 FRF
    fit = fit_modes(g)
    assert fit.residues.shape == (2, 2, 2)
    assert_allclose(fit.freq_hz, ref.freq_hz, rtol=1e-6)
    assert_allclose(fit.zeta, ref.zeta, rtol=1e-6)
    assert_allclose(fit.synthesize().values, g.values, rtol=0, atol=1e-6 * np.abs(g.values).max())
    # complex modes: the modal constants are not real; several driving points need a name
    assert np.max(np.abs(fit.modal_constants().imag)) > 0.01 * np.max(np.abs(fit.modal_constants()))
    with pytest.raises(ModelError, match="channel"):
        fit.modal_stiffness()
    with pytest.warns(UserWarning, match="complex modal constant"):
        fit.modal_stiffness("x2")


def test_targets_update_a_model_to_the_fitted_modes():
    def chain(k1, k2):
        M = np.diag([1.0, 1.0])
        K = np.array([[k1 + k2, -k2], [-k2, k2]])
        return Structure(M, 1e-4 * K, K, ("x1", "x2"), {"tool": Point("tool", ("y",), np.array([[0.0, 1.0]]))})

    measured = frf(chain(3e6, 1e6), np.arange(0.0, 600.0, 0.5), outputs=["tool.y"], inputs=["tool.y"])
    fit = fit_modes(measured)
    targets = fit.targets()
    assert all(isinstance(t, ModeTarget) for t in targets)
    assert_allclose([t.freq_hz for t in targets], fit.freq_hz, rtol=0)
    params = [UpdateParameter("k1", 1.5e6, 1e5, 1e7, log=True), UpdateParameter("k2", 0.8e6, 5e5, 1.25e6, log=True)]
    targets = [ModeTarget(t.freq_hz) for t in targets]  # Rayleigh damping is set, not fitted
    result = update_model(lambda p: chain(p["k1"], p["k2"]), params, targets)
    assert_allclose([result.values["k1"], result.values["k2"]], [3e6, 1e6], rtol=1e-6)


# ----------------------------------------------------------------------------- results
def test_synthesize_to_dict_and_plots():
    g, _ = five_modes(3)
    fit = fit_modes(g, freq_range_hz=(50.0, 700.0))
    syn = fit.synthesize()
    assert syn.form == "receptance" and syn.outputs == g.outputs and syn.inputs == g.inputs
    assert_allclose(syn.values, fit.measured.values, rtol=0, atol=1e-6 * np.abs(g.values).max())
    modes_only = fit.synthesize([100.0, 255.0], residuals=False)
    assert modes_only.values.shape == (3, 1, 2)
    with pytest.raises(ModelError, match="0 Hz"):
        fit.synthesize([0.0, 10.0])  # the lower residual terms are infinite there
    data = json.loads(json.dumps(fit.to_dict()))
    assert_allclose(data["freq_hz"], FN, rtol=1e-6)
    assert data["band_hz"] == [50.0, 700.0] and data["modal_stiffness"]["channel"] == "p0.y"
    assert_allclose(data["modal_stiffness"]["k_n_per_m"], (2 * np.pi * FN) ** 2 * MASS / PHI[0] ** 2, rtol=1e-6)
    assert set(data["residual_terms"]) == {"-3", "-2", "0", "1", "2"}
    axes = fit.plot(output="p1.y")
    assert len(axes) == 2
    axes = fit.plot(kind="re_im")
    ax = fit.plot_stabilization()
    assert ax.get_xlabel() == "frequency [Hz]"
    import matplotlib.pyplot as plt

    plt.close("all")


# ----------------------------------------------------------------------------- bad input
def test_bad_input_names_the_argument():
    g, _ = five_modes()
    with pytest.raises(ModelError, match="frf"):
        fit_modes(g.values)
    with pytest.raises(ModelError, match="freq_range_hz"):
        fit_modes(g, freq_range_hz=(900.0, 1000.0))  # empty band
    with pytest.raises(ModelError, match="freq_range_hz"):
        fit_modes(g, freq_range_hz=(500.0, 100.0))
    with pytest.raises(ModelError, match="freq_range_hz"):
        fit_modes(g, freq_range_hz=(100.0, float("nan")))
    with pytest.raises(ModelError, match="max_order"):
        fit_modes(g, freq_range_hz=(100.0, 110.0), max_order=40)  # 41 frequencies, order 40
    with pytest.raises(ModelError, match="freq_range_hz"):
        fit_modes(g, freq_range_hz=(100.0, 102.0))  # too few for any stabilisation diagram
    with pytest.raises(ModelError, match="max_order"):
        fit_modes(g, max_order=1)
    with pytest.raises(ModelError, match="n_modes"):
        fit_modes(g, n_modes=0)
    with pytest.raises(ModelError, match="residuals"):
        fit_modes(g, residuals=True)
    with pytest.raises(ModelError, match="zeta_tol"):
        StabilizationCriteria(zeta_tol=0.0)
    with pytest.raises(ModelError, match="n_stable"):
        StabilizationCriteria(n_stable=0)
    with pytest.raises(ModelError, match="n_modes"):
        fit_modes(g, n_modes=30, max_order=20)
    with pytest.raises(ModelError, match="output"):
        fit_modes(g, outputs=["nowhere.y"])
    # NaNs and non-increasing frequencies never reach fit_modes: the FRF rejects them
    with pytest.raises(ModelError, match="values"):
        FRF(FREQ, np.where(FREQ == 100.0, np.nan, 1.0)[None, None])
    with pytest.raises(ModelError, match="freq_hz"):
        FRF(FREQ[::-1], g.values)


def test_cross_point_fit_gives_no_modal_model():
    A = np.array([[[1.0]], [[-0.5]]]) * 1e-2
    g, _ = modal_frf(FREQ, [150.0, 300.0], np.array([0.02, 0.02]), A, outputs=("a.y",), inputs=("b.y",))
    fit = fit_modes(g)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        k = fit.modal_stiffness()  # a 1 × 1 FRF is taken as a driving point, with a warning for A ≤ 0
    assert k[0] > 0 > k[1]
    with pytest.warns(UserWarning, match="modal constant <= 0"):
        with pytest.raises(ModelError, match="positive modal stiffness"):
            fit.to_model_data()
