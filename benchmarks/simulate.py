"""Benchmark: time simulation, linear (issue 6, item 5) and with force elements (issue 17, item 5).

The model is driven at the tool by the swept sine of eq. 26, ``F = 50 N · sin(π · 400 Hz/s · t²)``,
0–1000 Hz over 2.5 s.  chatterlab's exact discretisation (FOH of the sampled force, ``dt = 20 µs``,
lifted blocks) against, in the same run, scipy's ``solve_ivp`` on the same first-order equations
with the force evaluated exactly.  Prints both times, their ratio, the real-time factor and the
largest difference of the tool displacements relative to their peak.  Targets: ≥ 100× solve_ivp,
≥ 20× faster than real time.

* ``--system random`` (default): a random but physical 100-DOF structure (SPD mass and
  stiffness, non-proportional damping; 200 states), against RK45 (rtol 1e-8);
* ``--system cross-slide``: the built-in cross slide with its U and W drives
  (``chatterlab.models.cross_slide``), against BDF with the exact Jacobian (rtol 1e-6) — an
  explicit solver cannot take it: its fastest roots (dovetail dampers) are near −4·10⁸ 1/s.

With force elements (the step loop; ``engine="compiled"`` against ``engine="numpy"``, the
reference, and solve_ivp, in the same run; targets ≥ 100× the numpy loop, ≥ 50× real time):

* ``--system sdof-cut``: regenerative turning of one mode (100 Hz, ζ = 0.02, k = 1e7 N/m,
  C0 = 2e9 N/m², 2700 rpm, b = 1.1·b_lim, linear cut, cubic read) growing from a velocity kick,
  3 s at ``dt = 1e-5`` (300 001 steps); solve_ivp: DOP853, rtol 1e-10, the delayed term from the
  dense output of the revolution before (method of steps) — also the reference of the drift;
* ``--system cross-slide-friction``: the cross slide with both drives (182 states, modes up to
  2 kHz resolved) with Stribeck guideway friction at ``tool.u`` driven by 400 N at 150 Hz, 0.5 s at
  ``dt = 1e-5``; solve_ivp: BDF with the exact Jacobian, rtol 1e-6, over the first 0.02 s only
  (its times compared per simulated second); then the same at the largest step ``simulate`` accepts for the
  model (its step limits: 10 steps per period of the fastest resolved mode), with its difference
  from the run at ``dt``.

numba's compile is timed apart, into an empty cache (``NUMBA_CACHE_DIR`` set to a temporary
folder): the steady-state figures exclude it.  The compiled loop steps a large model in the
block-diagonal coordinates of ``simulation._block_form`` (the numpy loop stays dense); the
first, "cold" run of a model also pays its linear part (roots, exponential, block form), which
later runs reuse — printed apart, with best and median of the steady runs.  For the cross slide
the difference compiled / numpy is printed beside the dense reference's own spread (the same
loop with the exponential of the balanced matrix): on this model ~1e-11 of the peak.

    .venv/bin/python benchmarks/simulate.py [--system random|cross-slide|sdof-cut|cross-slide-friction]
                                            [--dof 100] [--dt 2e-5]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np
from _bench import random_structure
from scipy.integrate import solve_ivp
from threadpoolctl import threadpool_limits

from chatterlab.dynamics import modes
from chatterlab.simulation import chirp, simulate


def main() -> None:

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--system", choices=("random", "cross-slide", "sdof-cut", "cross-slide-friction"), default="random"
    )
    parser.add_argument("--dof", type=int, default=100, help="DOFs of the random structure")
    parser.add_argument("--dt", type=float, default=None, help="chatterlab's step, s (default 2e-5; 1e-5 with forces)")
    args = parser.parse_args()
    if args.system in ("sdof-cut", "cross-slide-friction"):
        with threadpool_limits(limits=1):
            (sdof_cut if args.system == "sdof-cut" else cross_slide_friction)(args.dt or 1e-5)
        return
    args.dt = args.dt or 2e-5
    if args.system == "random":
        s = random_structure(args.dof, seed=2, viscous=20.0, rayleigh_beta=2e-5)
        solver = dict(method="RK45", rtol=1e-8, atol=1e-14)
    else:
        from chatterlab.models import cross_slide

        s = cross_slide().system()
        solver = dict(method="BDF", rtol=1e-6, atol=1e-15, jac=np.asarray(s.A))
    m = modes(s)
    force = chirp(50.0, 400.0, 2.5)
    duration = 2.5
    n_states = s.n_states if hasattr(s, "n_states") else 2 * s.n_dof
    print(
        f"{args.system}: {n_states} states, modes {m.freq_hz[0]:.1f}–{m.freq_hz[-1]:.0f} Hz, "
        f"least damping ζ = {m.zeta.min():.4f}; chirp 0–{force.end_frequency_hz:.0f} Hz over {duration} s"
    )

    # One BLAS thread for both: the comparison is of algorithms, not of threading.
    with threadpool_limits(limits=1):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            ours = simulate(s, duration_s=duration, dt_s=args.dt, inputs={"tool.u": force}, outputs=["tool.u"])
            best = min(best, time.perf_counter() - t0)

        ss = s.to_state_space() if hasattr(s, "to_state_space") else s
        A = np.asarray(ss.A)
        b = np.asarray(ss.B[:, ss.input_index(["tool.u"])[0]])
        c = np.asarray(ss.C[ss.output_index(["tool.u"])[0]])
        t0 = time.perf_counter()
        ref = solve_ivp(
            lambda t, x: A @ x + b * force(t), (0.0, duration), np.zeros(ss.n_states), t_eval=ours.t, **solver
        )
        t_ivp = time.perf_counter() - t0
    y_ref = c @ ref.y
    diff = np.max(np.abs(ours["tool.u"] - y_ref)) / np.max(np.abs(y_ref))
    print(
        f"chatterlab simulate ({ours.info['method']}, dt = {args.dt:g} s, {ours.t.size} samples): {best * 1e3:8.1f} ms"
    )
    print(f"scipy solve_ivp ({solver['method']}, {ref.nfev} evaluations):            {t_ivp * 1e3:8.1f} ms")
    print(f"ratio solve_ivp / chatterlab: {t_ivp / best:.0f}x (target >= 100x)")
    print(f"real-time factor: {duration / best:.0f}x faster than real time (target >= 20x)")
    print(f"largest difference of the tool displacement: {diff:.2e} of its peak")


def timed(n: int, run):
    """The best and median of ``n`` CPU times of ``run()`` (s), the best wall time (s), and its last result."""
    wall, cpu, result = [], [], None
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        result = run()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(cpu), float(np.median(cpu)), min(wall), result


def engines(name: str, run, duration_s: float, signal: str) -> tuple[float, object]:
    """Time the first compiled call, a cold and the steady compiled runs and the numpy loop; print ratios.

    CPU time first: on a loaded machine the long numpy run is preempted more often than the short
    compiled ones, which inflates its wall time.  "Cold" is the first run of the model: the
    compiled loop then also pays the linear part (roots, exponential, block-diagonal form), which
    later runs of the same model reuse (``simulation._memo``); "steady" is best / median of 8.
    The steady compiled runs and two numpy runs alternate (4, numpy, 4, numpy), so that both see
    the machine alike; the ratio is of the best of each.
    """
    from chatterlab.simulation import _memo

    t0 = time.perf_counter()
    run(engine="compiled", short=True)
    first = time.perf_counter() - t0
    _memo.clear()
    c_cold, _, _, _ = timed(1, lambda: run(engine="compiled"))
    compiled_cpu, numpy_cpu, compiled_wall, numpy_wall = [], [], [], []
    for _ in range(2):
        for _ in range(4):
            cpu, _, wall, compiled = timed(1, lambda: run(engine="compiled"))
            compiled_cpu.append(cpu)
            compiled_wall.append(wall)
        cpu, _, wall, reference = timed(1, lambda: run(engine="numpy"))
        numpy_cpu.append(cpu)
        numpy_wall.append(wall)
    c_compiled, c_median, t_compiled = min(compiled_cpu), float(np.median(compiled_cpu)), min(compiled_wall)
    c_numpy, t_numpy = min(numpy_cpu), min(numpy_wall)
    peak = np.max(np.abs(reference[signal]))
    n = compiled.t.size
    print(
        f"{name}: {duration_s:g} s at dt = {compiled.dt_s:g} s ({n} steps), coordinates: {compiled.info['coordinates']}"
    )
    print(f"numba compile (first call, empty cache): {first:8.2f} s wall (excluded below)")
    print(f"chatterlab simulate, engine='compiled', cold (first run of the model): {c_cold * 1e3:8.1f} ms CPU")
    print(
        f"chatterlab simulate, engine='compiled':  {c_compiled * 1e3:8.1f} ms CPU best, {c_median * 1e3:8.1f} ms median "
        f"({c_compiled / n * 1e9:.0f} / {c_median / n * 1e9:.0f} ns/step), {t_compiled * 1e3:.1f} ms wall"
    )
    print(
        f"chatterlab simulate, engine='numpy':     {c_numpy * 1e3:8.1f} ms CPU best of 2 ({c_numpy / n * 1e6:.1f} µs/step), "
        f"{t_numpy * 1e3:.1f} ms wall"
    )
    print(
        f"ratio numpy / compiled: {c_numpy / c_compiled:.0f}x best, {c_numpy / c_median:.0f}x median, "
        f"{c_numpy / c_cold:.0f}x cold, in CPU time (target >= 100x)"
    )
    print(
        f"real-time factor: {duration_s / c_compiled:.1f}x best, {duration_s / c_median:.1f}x median, "
        f"{duration_s / c_cold:.1f}x cold, in CPU time (target >= 50x)"
    )
    for label, values in zip(compiled.names, compiled.values):
        expected = reference[label]
        top = max(np.max(np.abs(expected)), 1e-300)
        print(f"  difference compiled / numpy, {label}: {np.max(np.abs(values - expected)) / top:.1e} of its peak")
    print(f"  (peak {signal} {peak:.3g})")
    return t_compiled, compiled


def own_step(ss, friction, run, fine, dt: float) -> None:
    """The same run at the largest step ``simulate`` itself accepts for this model (its step limits).

    The exponential is exact for any step; what limits it is what must be resolved (module doc
    of ``simulation.simulate``): here 10 steps per period of the fastest resolved mode.  Prints
    the step, the compiled run's CPU time and real-time factor, the numpy loop's and the
    difference of ``tool.u`` from the run at ``dt`` on their common samples (the coarser step's
    own error: the held friction force).
    """
    from chatterlab.simulation.simulate import _friction_port, _step_limits

    port = _friction_port(ss, friction)
    limits = _step_limits(
        ss, dt, resolve_hz=2000.0, steps_per_period=10.0, frictions=[(friction, port.inverse_mass)], cut=None
    )
    h_max, reason = min(limits)
    every = int(np.floor(h_max / dt * (1 + 1e-12)))  # a whole multiple of dt: the runs share samples
    coarse = every * dt

    def at_coarse(engine):
        return run(engine, step=coarse)

    c_best, c_median, _, ours = timed(7, lambda: at_coarse("compiled"))
    c_numpy, _, _, reference = timed(1, lambda: at_coarse("numpy"))
    duration = ours.t[-1]
    peak = np.max(np.abs(fine["tool.u"]))
    error = np.max(np.abs(ours["tool.u"] - fine["tool.u"][::every])) / peak
    agree = np.max(np.abs(ours["tool.u"] - reference["tool.u"])) / peak
    print(f"at the model's own step: {coarse:g} s ({every} x dt; simulate accepts <= {h_max:.3g} s: {reason})")
    print(
        f"  compiled {c_best * 1e3:.1f} ms CPU best, {c_median * 1e3:.1f} ms median ({ours.t.size} steps): "
        f"real-time factor {duration / c_best:.0f}x best, {duration / c_median:.0f}x median (target >= 50x); "
        f"numpy {c_numpy * 1e3:.0f} ms: {c_numpy / c_best:.0f}x"
    )
    print(f"  tool.u against the run at dt = {dt:g} s: {error:.1e} of its peak; compiled / numpy {agree:.1e}")


def reference_spread(run) -> None:
    """The dense reference against itself with the exponential of the balanced matrix (equally exact)."""
    import sys

    from scipy import linalg

    from chatterlab.simulation.discretize import Discretization, discretize

    def balanced_step(A, B, hs):
        _, (scale, _) = linalg.matrix_balance(A, permute=False, separate=True)
        d = discretize(A * scale[None, :] / scale[:, None], B / scale[:, None], float(hs))
        return Discretization(
            d.dt_s, d.hold, scale[:, None] * d.Phi / scale[None, :], scale[:, None] * d.G_now, scale[:, None] * d.G_next
        )

    module = sys.modules["chatterlab.simulation.simulate"]
    reference = run(engine="numpy")
    original, module.foh_step = module.foh_step, balanced_step
    try:
        other = run(engine="numpy")
    finally:
        module.foh_step = original
    for label in reference.names:
        top = max(np.max(np.abs(reference[label])), 1e-300)
        print(
            f"  the dense reference's own spread (balanced exponential), {label}: "
            f"{np.max(np.abs(other[label] - reference[label])) / top:.1e} of its peak"
        )


def sdof_cut(dt: float) -> None:
    """Regenerative turning of one mode, growing: engines and the drift against a tight solve_ivp."""
    from chatterlab.dynamics import Structure
    from chatterlab.process import OrthogonalCut
    from chatterlab.simulation import RegenerativeCut

    structure = Structure.from_modal([100.0], [0.02], k=[1e7], directions=("y",))
    ss = structure.to_state_space()
    cut = RegenerativeCut(
        OrthogonalCut.single(2e9), 1.1 * 0.7991e-3, 2700.0, loss_of_contact=False, interpolation="cubic"
    )
    x0 = np.array([0.0, 1e-3 / ss.C[0, 0]])  # 1 mm/s at the tool
    duration = 3.0

    def run(engine, short=False):
        return simulate(structure, duration_s=0.01 if short else duration, dt_s=dt, forces=[cut], x0=x0, engine=engine)

    t_compiled, ours = engines("SDOF regenerative cut (linear, cubic read, growing)", run, duration, "tool.y")
    b_f, c_n, k_c, delay = ss.B[:, 0], ss.C[0], cut.stiffness_n_m, cut.delay_s
    A_cut = ss.A - k_c * np.outer(b_f, c_n)
    t0 = time.perf_counter()
    revolutions, x, start, n_eval = [], x0, 0.0, 0
    while start < duration:
        end = min(start + delay, duration)
        before = revolutions[-1].sol if revolutions else None

        def rhs(t, state, before=before):
            delayed = 0.0 if before is None else float(c_n @ before(t - delay))
            return A_cut @ state + b_f * (k_c * delayed)

        sol = solve_ivp(rhs, (start, end), x, method="DOP853", rtol=1e-10, atol=1e-22, dense_output=True)
        revolutions.append(sol)
        x, start, n_eval = sol.y[:, -1], end, n_eval + sol.nfev
    t_ivp = time.perf_counter() - t0
    which = np.minimum((ours.t // delay).astype(int), len(revolutions) - 1)
    y_ref = np.array([c_n @ revolutions[j].sol(t) for j, t in zip(which, ours.t)])
    drift = np.max(np.abs(ours["tool.y"] - y_ref)) / np.max(np.abs(y_ref))
    print(f"scipy solve_ivp (DOP853, rtol 1e-10, {n_eval} evaluations): {t_ivp * 1e3:8.1f} ms")
    print(f"ratio solve_ivp / compiled: {t_ivp / t_compiled:.0f}x")
    print(f"drift of the tool displacement from solve_ivp: {drift:.2e} of its peak (target < 1e-4)")


def cross_slide_friction(dt: float) -> None:
    """The cross slide with both drives and Stribeck friction at the tool's u, driven by a sine."""
    from chatterlab.models import cross_slide
    from chatterlab.simulation import GuidewayFriction

    ss = cross_slide().system()
    friction = GuidewayFriction(
        "tool.u",
        normal_load_n=2000.0,
        mu=0.1,
        mu_static=0.15,
        stribeck_velocity_m_s=1e-3,
        regularization_velocity_m_s=1e-3,
    )

    def force(t):
        return 400.0 * np.sin(2 * np.pi * 150.0 * t)

    duration, ivp_duration = 0.5, 0.02

    def run(engine, short=False, step=dt):
        return simulate(
            ss,
            duration_s=ivp_duration if short else duration,
            dt_s=step,
            inputs={"tool.u": force},
            forces=[friction],
            outputs=["tool.u"],
            resolve_hz=2000.0,
            engine=engine,
        )

    name = f"cross slide with drives ({ss.n_states} states), Stribeck friction at tool.u, 400 N at 150 Hz"
    t_compiled, ours = engines(name, run, duration, "tool.u")
    reference_spread(run)
    own_step(ss, friction, run, ours, dt)
    A = np.asarray(ss.A)
    j = ss.input_index(["tool.u"])[0]
    b = np.asarray(ss.B[:, j])
    c = np.asarray(ss.C[ss.output_index(["tool.u"])[0]])
    velocity_row = c @ A
    law = friction.force_law()
    slope = 1e-7  # a central difference of the friction law for the Jacobian, m/s

    def rhs(t, x):
        return A @ x + b * (force(t) + law(float(velocity_row @ x)))

    def jac(t, x):
        vel = float(velocity_row @ x)
        d_force = (law(vel + slope) - law(vel - slope)) / (2 * slope)
        return A + d_force * np.outer(b, velocity_row)

    n_ivp = int(round(ivp_duration / dt)) + 1
    t0 = time.perf_counter()
    ref = solve_ivp(
        rhs,
        (0.0, ivp_duration),
        np.zeros(ss.n_states),
        method="BDF",
        rtol=1e-6,
        atol=1e-15,
        jac=jac,
        t_eval=ours.t[:n_ivp],
    )
    t_ivp = time.perf_counter() - t0
    y_ref = c @ ref.y
    diff = np.max(np.abs(ours["tool.u"][:n_ivp] - y_ref)) / np.max(np.abs(y_ref))
    per_second = (t_ivp / ivp_duration) / (t_compiled / duration)
    print(f"scipy solve_ivp (BDF, rtol 1e-6, {ivp_duration:g} s, {ref.nfev} evaluations): {t_ivp * 1e3:8.1f} ms")
    print(f"ratio solve_ivp / compiled, per simulated second: {per_second:.0f}x")
    print(f"largest difference of the tool displacement over {ivp_duration:g} s: {diff:.2e} of its peak")


if __name__ == "__main__":
    # numba's compile is timed from scratch: an empty cache, set before numba is imported
    with tempfile.TemporaryDirectory(prefix="chatterlab-bench-numba-") as cache:
        os.environ.setdefault("NUMBA_CACHE_DIR", cache)
        main()
