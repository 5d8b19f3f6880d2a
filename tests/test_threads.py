"""small_blas: one BLAS thread inside the library's hot paths, the caller's thread count outside."""

import importlib
from collections import OrderedDict

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose
from threadpoolctl import threadpool_info, threadpool_limits

from chatterlab._threads import SMALL_BLAS_MAX_SIZE, small_blas
from chatterlab.dynamics import Structure, frf, modes
from chatterlab.process import OrthogonalCut, _oriented, characteristic_roots, lobes
from chatterlab.simulation import simulate


def blas_threads() -> list[int]:
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


@pytest.fixture
def two_threads():
    """The caller's setting: two BLAS threads (the default of OpenBLAS on a 2-core PC)."""
    with threadpool_limits(limits=2, user_api="blas"):
        if set(blas_threads()) != {2}:
            pytest.skip("this BLAS cannot be set to 2 threads")
        yield


@pytest.fixture
def spy(monkeypatch):
    """Record the BLAS thread counts each time a wrapped function of ``module`` runs."""
    seen = []

    def wrap(module, name):
        original = getattr(module, name)

        def recorded(*args, **kwargs):
            seen.append(blas_threads())
            return original(*args, **kwargs)

        monkeypatch.setattr(module, name, recorded)

    wrap.seen = seen
    return wrap


def sdof(f_n=150.0, zeta=0.04, k=1e7):
    return Structure.from_modal([f_n], [zeta], k=[k], directions=("u",))


def test_one_thread_inside_and_the_callers_count_restored(two_threads):
    with small_blas(182):
        assert set(blas_threads()) == {1}
        with small_blas():  # nested: the inner exit keeps the outer limit
            assert set(blas_threads()) == {1}
        assert set(blas_threads()) == {1}
    assert set(blas_threads()) == {2}


def test_large_problems_keep_their_threads(two_threads):
    with small_blas(SMALL_BLAS_MAX_SIZE + 1):
        assert set(blas_threads()) == {2}
    assert set(blas_threads()) == {2}


def test_restored_after_an_exception(two_threads):
    with pytest.raises(RuntimeError, match="inside"), small_blas(10):
        raise RuntimeError("inside")
    assert set(blas_threads()) == {2}


def test_modes_and_frf_eigensolution_run_on_one_thread(two_threads, spy):
    spy(scipy.linalg, "eig")
    s = sdof()
    m = modes(s)
    g = frf(s, [150.0])
    assert spy.seen and all(set(threads) == {1} for threads in spy.seen)
    assert set(blas_threads()) == {2}
    # the answers are those of the closed form: f_n, and -1/(2ζk) at resonance
    assert_allclose(m.freq_hz, [150.0], rtol=1e-12)
    assert_allclose(g.values[0, 0, 0].imag, -1.0 / (2 * 0.04 * 1e7), rtol=1e-9)


def test_lobes_and_delay_roots_run_on_one_thread(two_threads, spy, monkeypatch):
    # an empty eigendecomposition cache: an earlier test of the same SDOF would leave nothing to spy on
    monkeypatch.setattr(_oriented, "_EIGEN", OrderedDict())
    spy(scipy.linalg, "eig")
    spy(scipy.linalg, "eigvals")
    # as a state space: a modal structure's G_y is in closed form, with no eigensolution to watch
    s = sdof(500.0, 0.03, 2e7).to_state_space(inputs=["tool.u"], outputs=["tool.u"])
    cut = OrthogonalCut(1e9, [1.0], [1.0], ("u",))
    diagram = lobes(s, cut, speed_rpm=(3000.0, 6000.0), n_speeds=20)
    roots = characteristic_roots(s, cut, speed_rpm=4000.0, width_m=0.5 * diagram.b_lim_min_m)
    # One eigensolution of the system is shared by the lobes and the roots (which need no collocation
    # eigenproblem for an SDOF): it ran on one thread.
    assert len(spy.seen) >= 1 and all(set(threads) == {1} for threads in spy.seen)
    assert set(blas_threads()) == {2}
    # SDOF: b_lim,min = 2kζ(1+ζ)/C0, and half of it is stable
    assert_allclose(diagram.b_lim_min_m, 2 * 2e7 * 0.03 * 1.03 / 1e9, rtol=1e-3)
    assert roots.rightmost_real < 0


def test_simulate_time_loop_runs_on_one_thread(two_threads, spy):
    sim = importlib.import_module("chatterlab.simulation.simulate")  # the module, not the function
    spy(sim, "_linear")
    s = sdof()
    response = simulate(s, duration_s=0.05, dt_s=1e-4, inputs={"tool.u": np.ones(501)})
    assert spy.seen == [[1] * len(blas_threads())]
    assert set(blas_threads()) == {2}
    # a unit step settles towards the static deflection 1/k
    assert_allclose(response.values[0, -1], 1e-7, rtol=0.2)
