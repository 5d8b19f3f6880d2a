"""``update_model`` of a Machine: exact matrices and an exact Jacobian for linear element parameters.

References: the true parameters recovered (a 2-DOF modal tool with a b_lim,min target, the cross
table assembly of tests/milling_models.py), and central differences of the residuals of models built
independently (from the matrices, and from the model file's data).
"""

import tomllib
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure, modes
from chatterlab.errors import ModelError
from chatterlab.identification import BLimTarget, ModeTarget, UpdateParameter, update_model
from chatterlab.io import model_from_dict
from chatterlab.machine import Machine
from chatterlab.process import OrthogonalCut, b_lim_min
from milling_models import CROSS_TABLE, CROSS_TABLE_VALUES

BASE = Structure.from_modal([500.0, 800.0], [0.03, 0.03], k=[2e7, 1e7])
CUT = OrthogonalCut.single(2e9)
NAMES = ("mode1.k", "mode2.k", "mode1.c", "mode2.c")


def tool(p):
    """The 2-DOF tool with its stiffnesses and dampers set (masses held)."""
    D, K = np.diag([p["mode1.c"], p["mode2.c"]]), np.diag([p["mode1.k"], p["mode2.k"]])
    return Structure(BASE.M, D, K, BASE.dofs, dict(BASE.points))


TRUE = {"mode1.k": 2.2e7, "mode2.k": 0.9e7, "mode1.c": 1.2 * BASE.D[0, 0], "mode2.c": 0.8 * BASE.D[1, 1]}


@pytest.fixture(scope="module")
def fits():
    truth = modes(tool(TRUE))
    targets = [ModeTarget(f, z) for f, z in zip(truth.freq_hz, truth.zeta)]
    b_lim = BLimTarget(b_lim_min(tool(TRUE), CUT, None, point="tool"), CUT)
    start = {"mode1.k": 2e7, "mode2.k": 1e7, "mode1.c": BASE.D[0, 0], "mode2.c": BASE.D[1, 1]}
    params = [UpdateParameter(n, start[n], start[n] / 5, start[n] * 5, log=True) for n in NAMES]
    by_difference = update_model(tool, params, targets, b_lim=b_lim)
    exact = update_model(Machine(BASE, CUT), params, targets, b_lim=b_lim)
    return by_difference, exact, targets, b_lim


def test_the_exact_gradient_converges_to_the_same_answer_in_fewer_evaluations(fits):
    by_difference, exact, _, _ = fits
    assert exact.success and by_difference.success
    assert_allclose([exact.values[n] for n in NAMES], [TRUE[n] for n in NAMES], rtol=1e-9)
    assert_allclose([exact.values[n] for n in NAMES], [by_difference.values[n] for n in NAMES], rtol=1e-9)
    # 14 against 32 evaluations: one per Jacobian instead of one per parameter
    assert exact.n_evaluations < 0.6 * by_difference.n_evaluations


def test_the_exact_jacobian_matches_central_differences_of_the_residuals(fits):
    _, exact, targets, b_lim = fits

    def residuals(values):
        m = modes(tool(values))
        out = []
        for t, f, z in zip(targets, m.freq_hz, m.zeta):
            out += [(f - t.freq_hz) / t.freq_hz, (z - t.zeta) / t.zeta]
        b = b_lim_min(tool(values), CUT, None, point="tool")
        return np.array(out + [(b - b_lim.b_lim_m) / b_lim.b_lim_m])

    reference = np.empty_like(exact.sensitivity)
    h = 1e-5
    for j, name in enumerate(NAMES):  # ∂r/∂ln p
        plus, minus = dict(exact.values), dict(exact.values)
        plus[name] *= np.exp(h)
        minus[name] *= np.exp(-h)
        reference[:, j] = (residuals(plus) - residuals(minus)) / (2 * h)
    assert_allclose(exact.sensitivity, reference, rtol=1e-5, atol=1e-8)


def test_an_assembly_s_connector_stiffnesses_from_two_frequencies():
    def machine(kx, ky):
        text = CROSS_TABLE.format(**(CROSS_TABLE_VALUES | {"kx": kx, "ky": ky}))
        return model_from_dict(tomllib.loads(text))

    truth = modes(machine(2.6e7, 1.2e7).structure)
    targets = [ModeTarget(f) for f in truth.freq_hz[:2]]
    params = [UpdateParameter("kx.k", 2e7, 5e6, 1e8, log=True), UpdateParameter("ky.k", 1.5e7, 5e6, 1e8, log=True)]
    result = update_model(machine(2e7, 1.5e7), params, targets)
    assert_allclose([result.values["kx.k"], result.values["ky.k"]], [2.6e7, 1.2e7], rtol=1e-8)
    # ∂f/∂ln k against central differences of the frequencies of the rebuilt model file
    h = 1e-5
    for j, (kx, ky) in enumerate(((2.6e7 * np.exp(h), 1.2e7), (2.6e7, 1.2e7 * np.exp(h)))):
        low = (2.6e7 * np.exp(-h), 1.2e7) if j == 0 else (2.6e7, 1.2e7 * np.exp(-h))
        plus, minus = (modes(machine(*k).structure).freq_hz[:2] for k in ((kx, ky), low))
        reference = (plus - minus) / (2 * h) / truth.freq_hz[:2]
        assert_allclose(result.sensitivity[:, j], reference, rtol=1e-5, atol=1e-9)


def test_a_parameter_without_a_linear_term_is_refused():
    params = [UpdateParameter("tool.mass", 1.0, 0.5, 2.0)]
    with pytest.raises(ModelError, match="parameters: 'tool.mass' is not a linear element parameter of the machine"):
        update_model(Machine(BASE, CUT), params, [ModeTarget(500.0)])
    with pytest.raises(ModelError, match="build: the machine has feed drives; the exact gradient fits its structure"):
        update_model(
            replace(Machine(BASE, CUT), drives=(object(),)),
            [UpdateParameter("mode1.k", 2e7, 1e7, 3e7)],
            [ModeTarget(500.0)],
        )
