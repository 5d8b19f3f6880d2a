"""The block-diagonal form of a state matrix, and the compiled loop stepping a large model in it.

The form (``_block_form.block_diagonal_form``) is checked against scipy: ``S⁻¹ A S`` block
diagonal to rounding, the eigenvalues kept, ``S`` well conditioned where the plain eigenvector
matrix is not, and repeated roots in one block.  The compiled loop on the 182-state cross slide
steps in that form; the numpy loop stays dense in the original coordinates.  On this model the
dense reference is itself determined only to ~1e-11 of the peak: the same loop with the
exponential taken of the *balanced* matrix (an equally exact ``e^{Ah}``, different rounding)
moves its signals by that much, since the slow, nearly repeated drive roots amplify a change of
``Φ`` at 1e-13.  So the compiled loop, whose own error is of that order, must stay within 4 times that spread (plus 1e-12 of
the peak) — measured in the test, not assumed.
"""

import dataclasses
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import linalg

from chatterlab.simulation._block_form import block_diagonal_form
from chatterlab.simulation.discretize import Discretization, discretize

pytest.importorskip("numba")
cross_slide_module = pytest.importorskip("chatterlab.models.cross_slide")

from chatterlab.drive import SaturationLimits  # noqa: E402
from chatterlab.simulation import GuidewayFriction, RegenerativeCut, simulate  # noqa: E402
from chatterlab.simulation.saturation import DriveSaturation  # noqa: E402
from chatterlab.simulation.simulate import static_state  # noqa: E402


@pytest.fixture(scope="module")
def machine():
    cs = cross_slide_module.cross_slide()
    return cs, cs.system()


def off_block(M, blocks):
    inside = np.zeros(M.shape, dtype=bool)
    for start, size in blocks:
        inside[start : start + size, start : start + size] = True
    return np.abs(np.where(inside, 0.0, M)).max()


def matched(a, b):
    """The eigenvalues ``a`` paired with their nearest in ``b`` (each used once)."""
    b, out = list(b), []
    for value in a:
        j = int(np.argmin(np.abs(np.array(b) - value)))
        out.append(b.pop(j))
    return np.array(out)


def test_the_form_of_the_cross_slide_is_block_diagonal_well_conditioned_and_keeps_the_roots(machine):
    A = np.asarray(machine[1].A)
    form = block_diagonal_form(A)
    n = A.shape[0]
    assert np.array_equal(np.cumsum(form.blocks[:, 1])[:-1], form.blocks[1:, 0]) and form.blocks[:, 1].sum() == n
    assert off_block(form.T, form.blocks) == 0.0
    assert_allclose(form.S_inv @ form.S, np.eye(n), rtol=0, atol=1e-10)
    # S⁻¹ A S is the block-diagonal T to rounding (relative to the fastest root, |λ| ≈ 1.6e8 1/s)
    assert off_block(form.S_inv @ A @ form.S, form.blocks) < 1e-12 * np.abs(A).max()
    assert_allclose(form.S_inv @ A @ form.S, form.T, rtol=0, atol=1e-12 * np.abs(A).max())
    # the roots against scipy's, each to 1e-7 of its own size (the nearly repeated ones are the least exact)
    lam = form.eigenvalues
    reference = matched(lam, linalg.eigvals(A))
    assert_allclose(lam, reference, rtol=1e-7, atol=0)
    # the plain eigenvector matrix (unit columns) is ill conditioned; the balanced block form is not
    assert np.linalg.cond(linalg.eig(A)[1]) > 1e6
    assert form.condition < 1e6
    assert form.largest_block <= 4


def test_repeated_and_close_roots_share_a_block():
    """Two identical modes (a repeated complex pair), a nearly defective real pair and distinct roots.

    The repeated pair is semi-simple: it may share a block or be decoupled; the nearly defective
    pair cannot be decoupled with a small ``Y`` and must share one.
    """
    rng = np.random.default_rng(7)
    pair = np.array([[-3.0, 40.0], [-40.0, -3.0]])
    jordan_like = np.array([[-5.0, 1.0], [1e-10, -5.0]])  # roots −5 ± 1e-5: nearly defective
    D = linalg.block_diag(pair, pair, jordan_like, np.diag([-1.0, -20.0, -300.0]), [[-2.0, 9.0], [-9.0, -2.0]])
    V = np.eye(D.shape[0]) + 0.3 * rng.standard_normal(D.shape)
    A = V @ D @ np.linalg.inv(V)
    form = block_diagonal_form(A)
    assert form.largest_block <= 4
    assert_allclose(form.S_inv @ A @ form.S, form.T, rtol=0, atol=1e-12 * np.abs(A).max())
    assert_allclose(form.eigenvalues, matched(form.eigenvalues, linalg.eigvals(D)), rtol=1e-4, atol=0)
    block_of = np.repeat(np.arange(form.blocks.shape[0]), form.blocks[:, 1])  # block of each root
    close = np.flatnonzero(np.abs(form.eigenvalues + 5.0) < 1e-3)
    assert close.size == 2 and block_of[close[0]] == block_of[close[1]]  # −5 ± 1e-5: one block
    # the eigenvector matrix of the nearly defective pair is ill conditioned; the form is not
    assert np.linalg.cond(linalg.eig(A)[1]) > 1e4
    assert form.condition < 1e4


def balanced_step(A, B, hs):
    """The exact FOH step of ``A`` by the exponential of the balanced matrix (a second, equally exact reference)."""
    _, (scale, _) = linalg.matrix_balance(A, permute=False, separate=True)
    d = discretize(A * scale[None, :] / scale[:, None], B / scale[:, None], float(hs))
    return Discretization(
        d.dt_s, d.hold, scale[:, None] * d.Phi / scale[None, :], scale[:, None] * d.G_now, scale[:, None] * d.G_next
    )


def spread(run, monkeypatch):
    """Compiled, numpy, and numpy with the balanced exponential: each signal's two differences / its peak."""
    compiled, reference = run("compiled"), run("numpy")
    with monkeypatch.context() as patch:
        patch.setattr(sys.modules["chatterlab.simulation.simulate"], "foh_step", balanced_step)
        patch.setattr(sys.modules["chatterlab.simulation._stepping"], "foh_step", balanced_step)
        other = run("numpy")
    assert compiled.info["coordinates"] == "block-diagonal" and reference.info["coordinates"] == "dense"
    peaks = np.max(np.abs(reference.values), axis=1)
    ours = np.max(np.abs(compiled.values - reference.values), axis=1) / np.maximum(peaks, 1e-300)
    floor = np.max(np.abs(other.values - reference.values), axis=1) / np.maximum(peaks, 1e-300)
    return compiled, dict(zip(reference.names, zip(ours, floor)))


def stribeck_at_the_tool(normal_load_n: float) -> GuidewayFriction:
    """Guideway friction at ``tool.u``, μ = 0.1 sliding and 0.15 static, Stribeck and regularisation at 1 mm/s."""
    return GuidewayFriction(
        "tool.u",
        normal_load_n=normal_load_n,
        mu=0.1,
        mu_static=0.15,
        stribeck_velocity_m_s=1e-3,
        regularization_velocity_m_s=1e-3,
    )


def within_the_reference(differences):
    for name, (ours, floor) in differences.items():
        assert ours <= 4 * floor + 1e-12, f"{name}: {ours:.2g} of its peak, the reference's own spread {floor:.2g}"


def limited(drive, **limits):
    return dataclasses.replace(drive, cascade=dataclasses.replace(drive.cascade, limits=SaturationLimits(**limits)))


def test_friction_on_the_cross_slide_agrees_with_the_dense_reference(machine, monkeypatch):
    ss = machine[1]
    friction = stribeck_at_the_tool(2000.0)

    def run(engine):
        return simulate(
            ss,
            duration_s=0.015,
            dt_s=1e-5,
            inputs={"tool.u": lambda t: 400.0 * np.sin(2 * np.pi * 150.0 * t)},
            forces=[friction],
            outputs=["tool.u", "tool.v"],
            resolve_hz=2000.0,
            engine=engine,
        )

    compiled, differences = spread(run, monkeypatch)
    within_the_reference(differences)
    assert differences["tool.u"][0] < 1e-10
    velocity = compiled["friction[tool.u].velocity_m_s"]
    assert np.min(np.abs(velocity)) < 1e-4 < np.max(np.abs(velocity))  # the guideway sticks and slips


def test_friction_at_one_output_steps_in_the_probes_coordinates_and_rests_the_unseen(machine, monkeypatch):
    """The benchmark's run (``benchmarks/simulate.py --system cross-slide-friction``), shortened: probes
    tool.u and its velocity, in which every pair takes the probes' coordinates, and the singles the
    probes do not see (fast dampers, at ~1e-35) are not stepped; within the reference's spread."""
    from chatterlab.simulation import _compiled

    ss = machine[1]
    forms = []
    transform = _compiled._in_probe_coordinates
    monkeypatch.setattr(
        _compiled, "_in_probe_coordinates", lambda c, *a, **k: forms.append((c, transform(c, *a, **k))) or forms[-1][1]
    )

    def run(engine):
        return simulate(
            ss,
            duration_s=0.015,
            dt_s=1e-5,
            inputs={"tool.u": lambda t: 400.0 * np.sin(2 * np.pi * 150.0 * t)},
            forces=[stribeck_at_the_tool(2000.0)],
            outputs=["tool.u"],
            resolve_hz=2000.0,
            engine=engine,
        )

    compiled, differences = spread(run, monkeypatch)
    within_the_reference(differences)
    before, after = forms[0]
    assert after.in_probe_coordinates and after.blocks.shape[0] == 0  # every pair and single in them
    assert after.n_memoryless > before.n_memoryless  # the unseen singles rest


def test_a_current_limit_on_the_cross_slide_agrees_with_the_dense_reference(machine, monkeypatch):
    """A 1 mm position step against a 4 A limit (4.6 A unlimited): the limit acts, then lets go.

    The corrections act on single states (the current, the controllers' integrators): in the
    block coordinates a unit column is a sum of modes, and a correction that cancels most of the
    unlimited command leaves rounding of the order cond(S)·eps of the correction.  Here that is
    ~2e-10 of the peak, 4–20 times the dense reference's own spread (~1e-11): required below 1e-9.
    """
    cs, ss = machine
    current_limit = DriveSaturation(limited(cs.drives[0], current_a=4.0))

    def run(engine):
        return simulate(
            ss,
            duration_s=0.015,
            dt_s=1e-5,
            inputs={"U.position_ref": np.full(1501, 1e-3)},
            forces=[current_limit],
            outputs=["tool.u", "U.current"],
            resolve_hz=2000.0,
            engine=engine,
        )

    compiled, differences = spread(run, monkeypatch)
    for name, (ours, floor) in differences.items():
        assert ours < 1e-9, f"{name}: {ours:.2g} of its peak (the reference's own spread {floor:.2g})"
    assert 0.1 < np.mean(compiled["U.saturated"]) < 0.9


@pytest.mark.parametrize("loss_of_contact", [False, True])
def test_the_cut_on_the_cross_slide_agrees_with_the_dense_reference(machine, monkeypatch, loss_of_contact):
    """The grooving cut above its lobe; with loss of contact the forms switch at every contact change."""
    cs, ss = machine
    width, feed = (0.02, 1e-4) if not loss_of_contact else (0.06, 2e-6)

    cut = RegenerativeCut(cs.cuts["grooving"], width, 3500.0, feed, cs.point, loss_of_contact, "cubic")
    # the steady cut's equilibrium, displaced along the force direction: the tool leaves it vibrating
    b_f = ss.B[:, ss.input_index(cut.channels)] @ (cut.cut.factor * cut.cut.force)
    x0 = static_state(ss, b_f, cut.stiffness_n_m * feed + 2e4)

    def run(engine):
        return simulate(
            ss, duration_s=0.02, dt_s=1.25e-5, forces=[cut], x0=x0, outputs=["tool.u"], resolve_hz=2000.0, engine=engine
        )

    compiled, differences = spread(run, monkeypatch)
    within_the_reference(differences)
    assert differences["cut.chip_thickness_m"][0] < 1e-10
    out_of_cut = 1.0 - np.mean(compiled["cut.in_cut"])
    assert (0.02 < out_of_cut < 0.98) if loss_of_contact else out_of_cut == 0.0


def test_a_well_conditioned_model_in_the_block_form_agrees_to_1e_12():
    """Ten modes at one point (20 states: the block form) with sticking friction: 1e-12 of each peak."""
    from chatterlab.dynamics import Structure

    freq_hz = np.array([80.0, 130.0, 210.0, 340.0, 520.0, 700.0, 930.0, 1200.0, 1500.0, 1900.0])
    structure = Structure.from_modal(freq_hz, [0.02] * 10, k=2e9 * np.linspace(1.0, 3.0, 10), directions=("u",))
    friction = stribeck_at_the_tool(1000.0)
    kwargs = dict(
        duration_s=0.05, dt_s=2e-5, inputs={"tool.u": lambda t: 300.0 * np.sin(2 * np.pi * 60.0 * t)}, forces=[friction]
    )
    compiled, reference = (simulate(structure, engine=engine, **kwargs) for engine in ("compiled", "numpy"))
    assert compiled.info["coordinates"] == "block-diagonal"
    for name, actual, expected in zip(reference.names, compiled.values, reference.values):
        assert_allclose(actual, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)), err_msg=name)
    velocity = compiled["friction[tool.u].velocity_m_s"]
    assert np.min(np.abs(velocity[1:])) < 1e-4 < np.max(np.abs(velocity))


def test_the_linear_part_is_reused_only_for_the_same_matrices():
    from chatterlab.simulation._memo import memoized

    calls = []

    @memoized
    def trace(A, h):
        calls.append(1)
        return np.array([np.trace(A) * h])

    A = np.diag([1.0, 2.0])
    first = trace(A, 0.5)
    assert_allclose(trace(A.copy(), 0.5), [1.5], rtol=0, atol=0)
    assert len(calls) == 1  # the same content: reused
    A[0, 0] = 3.0  # a writable array is keyed by its content: a change is a new result
    assert_allclose(trace(A, 0.5), [2.5], rtol=0, atol=0)
    assert_allclose(trace(A, 0.25), [1.25], rtol=0, atol=0)
    assert len(calls) == 3
    with pytest.raises(ValueError, match="read-only"):
        first[0] = 0.0  # what the next caller receives cannot be changed


def test_a_memoryless_state_reaches_the_probes_across_the_chunks_of_a_run():
    """A state whose propagator is zero to rounding is not stepped (``_compiled.coordinates``).

    Ten modes with friction, plus a first-order lag of the force with a 1 ns time constant:
    ``e^{−h/τ}`` is 0, so after each step the lag is the step's force alone, and it reaches the
    output ``lag`` only through the inputs' columns.  Read through the hundred chunks of a run
    with progress (each chunk starts from the state the last one left), it agrees with the dense
    reference to 1e-12 of its peak.
    """
    from chatterlab.dynamics import StateSpace, Structure

    freq_hz = np.array([80.0, 130.0, 210.0, 340.0, 520.0, 700.0, 930.0, 1200.0, 1500.0, 1900.0])
    modal = Structure.from_modal(freq_hz, [0.02] * 10, k=2e9 * np.linspace(1.0, 3.0, 10), directions=("u",))
    base = modal.to_state_space(inputs=["tool.u"], outputs=["tool.u"])
    n, rate = base.A.shape[0], 1e9  # the lag's 1/τ, 1/s
    A = np.zeros((n + 1, n + 1))
    A[:n, :n], A[n, n] = base.A, -rate
    B = np.vstack([base.B, [[rate]]])
    C = np.zeros((2, n + 1))
    C[0, :n], C[1, n] = base.C[0], 1e-8  # the lag in m per N: of the order of the displacement
    lagged = StateSpace(A, B, C, np.zeros((2, 1)), inputs=("tool.u",), outputs=("tool.u", "lag"))
    friction = stribeck_at_the_tool(1000.0)
    kwargs = dict(
        duration_s=0.02,
        dt_s=2e-5,
        inputs={"tool.u": lambda t: 300.0 * np.sin(2 * np.pi * 60.0 * t)},
        forces=[friction],
        progress=lambda *_: None,
    )
    compiled, reference = (simulate(lagged, engine=engine, **kwargs) for engine in ("compiled", "numpy"))
    assert compiled.info["coordinates"] == "block-diagonal"
    for name in ("tool.u", "lag", "friction[tool.u].force_n"):
        expected = reference[name]
        assert_allclose(compiled[name], expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)), err_msg=name)
    assert np.max(np.abs(reference["lag"])) > 1e-7  # the lag carries the force (~300 N · 1e-8 m/N)


def test_a_larger_block_steps_with_the_inputs_of_its_own_step(monkeypatch):
    """Ten modes at one point, two of them identical: their repeated roots share a 4 × 4 block (not
    two pairs), stepped beside the pairs with more than two inputs a step (forces along u and v,
    each with its two samples).  The block loop once reused the larger blocks' loop counter as
    the row of the step's inputs: with a larger block every other step took wrong inputs."""
    from chatterlab.dynamics import Structure
    from chatterlab.simulation import _compiled

    freq_hz = np.array([80.0, 130.0, 210.0, 210.0, 520.0, 700.0, 930.0, 1200.0, 1500.0, 1900.0])
    across = np.array([[0.0, 1.0] if f == 210.0 else [1.0, 0.2] for f in freq_hz])  # the pair along v only
    structure = Structure.from_modal(
        freq_hz, [0.02] * 10, k=2e9 * np.linspace(1.0, 3.0, 10), mode_directions=across, directions=("u", "v")
    )
    inputs = {
        "tool.u": lambda t: 300.0 * np.sin(2 * np.pi * 60.0 * t),
        "tool.v": lambda t: 200.0 * np.sin(2 * np.pi * 205.0 * t),
    }
    packed = []
    pack = _compiled.pack
    monkeypatch.setattr(_compiled, "pack", lambda *a, **k: packed.append(pack(*a, **k)) or packed[-1])
    compiled, reference = (
        simulate(
            structure, duration_s=0.03, dt_s=2e-5, inputs=inputs, forces=[stribeck_at_the_tool(1000.0)], engine=engine
        )
        for engine in ("compiled", "numpy")
    )
    kernel, args = packed[0]
    assert kernel == "run_blocks" and np.any(args["blocks"][0, : args["n_blocks"][0], 1] == 4)
    for name, actual, expected in zip(reference.names, compiled.values, reference.values):
        assert_allclose(actual, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)), err_msg=name)


def test_a_cut_with_one_probe_steps_in_the_probes_coordinates(monkeypatch):
    """A cut that probes only its normal displacement (no outputs): the padding row of the probes is
    taken as that displacement's change over a step, so every pair takes the probes' coordinates
    (``rows_of_pairs`` None); the run agrees with the dense numpy loop to 1e-12 of each peak."""
    from chatterlab.dynamics import Structure
    from chatterlab.process import OrthogonalCut
    from chatterlab.simulation import _compiled

    freq_hz = np.array([80.0, 130.0, 210.0, 340.0, 520.0, 700.0, 930.0, 1200.0, 1500.0, 1900.0])
    structure = Structure.from_modal(freq_hz, [0.02] * 10, k=2e8 * np.linspace(1.0, 3.0, 10), directions=("u",))
    cut = RegenerativeCut(OrthogonalCut.single(2e9, direction="u"), 2e-4, 3000.0, 1e-5, loss_of_contact=True)
    x0 = np.full(structure.to_state_space().n_states, 1e-7)
    packed = []
    pack = _compiled.pack
    monkeypatch.setattr(_compiled, "pack", lambda *a, **k: packed.append(pack(*a, **k)) or packed[-1])
    compiled, reference = (
        simulate(structure, duration_s=0.05, dt_s=2e-5, forces=[cut], x0=x0, outputs=[], engine=engine)
        for engine in ("compiled", "numpy")
    )
    kernel, args = packed[0]
    assert kernel == "run_blocks" and args["rows_of_pairs"] is None and args["probes"].shape[1] == 2
    for name, actual, expected in zip(reference.names, compiled.values, reference.values):
        assert_allclose(actual, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)), err_msg=name)


def test_two_steps_in_one_call_agree_where_steps_with_further_inputs_interrupt_them():
    """The block loop makes the passes of two steps in one call where it can (the form stays, no
    larger blocks, at most two inputs a step) and one where it cannot.  A force along v on a random
    third of the steps gives four inputs on those steps: runs of one and two passes alternate
    irregularly, across the chunks of a run with progress.  1e-12 of each peak from the dense loop."""
    from chatterlab.dynamics import Structure

    freq_hz = np.array([80.0, 130.0, 210.0, 340.0, 520.0, 700.0, 930.0, 1200.0, 1500.0, 1900.0])
    across = np.array([[1.0, 0.3 + 0.05 * i] for i in range(10)])
    structure = Structure.from_modal(
        freq_hz, [0.02] * 10, k=2e9 * np.linspace(1.0, 3.0, 10), mode_directions=across, directions=("u", "v")
    )
    n = 1501
    pulses = np.where(np.random.default_rng(7).random(n) < 1 / 3, 150.0, 0.0)
    inputs = {"tool.u": lambda t: 300.0 * np.sin(2 * np.pi * 60.0 * t), "tool.v": pulses}
    compiled, reference = (
        simulate(
            structure,
            duration_s=(n - 1) * 2e-5,
            dt_s=2e-5,
            inputs=inputs,
            forces=[stribeck_at_the_tool(1000.0)],
            progress=lambda *_: None,
            engine=engine,
        )
        for engine in ("compiled", "numpy")
    )
    assert compiled.info["coordinates"] == "block-diagonal"
    for name, actual, expected in zip(reference.names, compiled.values, reference.values):
        assert_allclose(actual, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)), err_msg=name)
