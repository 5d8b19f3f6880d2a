"""simulation._elementary: libm-free exp, expm1, tanh against libm (math.*), in ulps.

The reference is libm itself: ``math.exp`` etc. inside a numba loop compile to calls of the C
library, the same functions Python's ``math`` calls (numpy's ``np.tanh`` differs from glibc's in
~15 % of the arguments on this machine, so numpy is not used as the reference).
"""

from __future__ import annotations

import decimal
import math
import re

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from chatterlab.simulation import _elementary  # noqa: E402

# Arguments per random sample (the brief of issue 17: 10⁶ over the useful range of each).
N_RANDOM = 1_000_000
# Ulps allowed against libm, and the least fraction of arguments that must agree bit for bit
# (measured: exp 99.8 %, expm1 94.7 % / 100 % tiny, tanh 98.1 % / 99.2 % tiny; exp's floor is
# the table-driven reduction's: the Cody–Waite one before it reached 98.7 %).
MAX_ULP = {"exp": 1, "expm1": 1, "tanh": 2}
MIN_BIT_EQUAL = {"exp": 0.995, "expm1": 0.94, "tanh": 0.97}
MIN_BIT_EQUAL_TINY = 0.98
FUNCTIONS = ("exp", "expm1", "tanh")


# Not cached: numba neither re-validates a cache when an inlined callee changes, nor inspects
# the IR of cached code.
@numba.njit(cache=False)
def _ours(x, out):
    for i in range(x.size):
        out[0, i] = _elementary.exp(x[i])
        out[1, i] = _elementary.expm1(x[i])
        out[2, i] = _elementary.tanh(x[i])


@numba.njit(cache=False)
def _libm(x, out):
    for i in range(x.size):
        out[0, i] = math.exp(x[i])
        out[1, i] = math.expm1(x[i])
        out[2, i] = math.tanh(x[i])


def _evaluate(x):
    ours, libm = np.empty((3, x.size)), np.empty((3, x.size))
    _ours(x, ours)
    _libm(x, libm)
    return ours, libm


def _ulp_distance(a, b):
    """Number of floats between ``a`` and ``b`` (0: bit-equal; ±0 are one apart), int64 array."""

    def ordered(v):
        bits = v.view(np.int64)
        return np.where(bits < 0, np.int64(-(2**63)) - bits, bits)

    return np.abs(ordered(a) - ordered(b))


def _log_uniform_tiny(rng):
    """Arguments of both signs, log-uniform over [1e-300, 1e-5]."""
    return 10.0 ** rng.uniform(-300.0, -5.0, N_RANDOM) * rng.choice([-1.0, 1.0], N_RANDOM)


SAMPLES = {
    "exp": lambda rng: rng.uniform(-745.0, 709.7, N_RANDOM),
    "expm1": lambda rng: rng.uniform(-40.0, 40.0, N_RANDOM),
    "tanh": lambda rng: rng.uniform(-25.0, 25.0, N_RANDOM),
}


@pytest.mark.parametrize("name", FUNCTIONS)
def test_random_arguments_within_ulps_of_libm(name):
    x = SAMPLES[name](np.random.default_rng(17))
    ours, libm = _evaluate(x)
    row = FUNCTIONS.index(name)
    ulps = _ulp_distance(ours[row], libm[row])
    worst = int(np.argmax(ulps))
    assert ulps[worst] <= MAX_ULP[name], f"{name}({x[worst]!r}): {ulps[worst]} ulp from libm"
    assert np.mean(ulps == 0) >= MIN_BIT_EQUAL[name]


@pytest.mark.parametrize("name", ["expm1", "tanh"])
def test_tiny_arguments_keep_full_relative_accuracy(name):
    x = _log_uniform_tiny(np.random.default_rng(18))
    ours, libm = _evaluate(x)
    row = FUNCTIONS.index(name)
    ulps = _ulp_distance(ours[row], libm[row])
    assert ulps.max() <= 1
    assert np.mean(ulps == 0) >= MIN_BIT_EQUAL_TINY
    # No cancellation: e^x − 1 and tanh x are x·(1 + O(x)) to 1e-5 relative here.
    np.testing.assert_allclose(ours[row], x, rtol=1e-5, atol=0.0)


def _special_arguments():
    half_ln2 = 0.5 * math.log(2.0)
    edges = [
        0.0,
        5e-324,
        2.0**-1022,
        2.0**-55,
        2.0**-54,
        1.0,
        half_ln2,
        np.nextafter(half_ln2, 0.0),
        np.nextafter(half_ln2, 1.0),
        3.0 * half_ln2,
        19.0,
        19.1,  # tanh: ±1 from here on
        22.0,
        np.nextafter(22.0, 0.0),
        37.4,
        38.0,
        700.0,
        708.39,
        709.78,
        709.782712893384,  # ln(DBL_MAX) rounded down: the largest finite e^x
        np.nextafter(709.782712893384, 800.0),  # overflows
        690.0,  # exp: the end of the folded scaling
        1.0 / 16.0,  # expm1 and tanh: the end of the series
        745.13,
        745.1332191019411,
        745.1332191019412,  # e^−x ≈ 2^-1075: rounds to 0 or the least subnormal
        746.0,
        1e300,
        math.inf,
    ]
    edges += [np.nextafter(e, 0.0) for e in edges if 0.0 < e < math.inf]
    edges += [k * math.log(2.0) for k in range(-1074, 1025, 7)]
    # Either side of the table's steps ln 2/64 and of the midpoints between them (j and m change).
    edges += [k * math.log(2.0) / 128.0 for k in range(-300, 301)]
    values = np.array(edges, dtype=float)
    return np.concatenate([values, -values, [math.nan]])


def test_special_values_match_libm():
    x = _special_arguments()
    ours, libm = _evaluate(x)
    for row, name in enumerate(FUNCTIONS):
        nan = np.isnan(libm[row])
        np.testing.assert_array_equal(np.isnan(ours[row]), nan, err_msg=name)
        ulps = _ulp_distance(ours[row][~nan], libm[row][~nan])
        worst = int(np.argmax(ulps))
        assert ulps[worst] <= MAX_ULP[name], f"{name}({x[~nan][worst]!r}): {ulps[worst]} ulp"
        # Infinities, ±1, 0 and the sign of zero exactly (one ulp apart would pass the count).
        exact = np.isinf(libm[row]) | (libm[row] == 0.0) | (np.abs(libm[row]) == 1.0)
        np.testing.assert_array_equal(ours[row][exact].view(np.int64), libm[row][exact].view(np.int64))


def test_subnormal_results_of_exp_are_scaled():
    x = np.linspace(-745.13, -708.4, 10_001)
    ours, libm = _evaluate(x)
    assert np.all(ours[0] > 0.0)
    np.testing.assert_allclose(ours[0], libm[0], rtol=1e-12, atol=5e-324)


def test_table_of_two_to_the_j_64ths_is_correctly_rounded():
    # Reference: 2^(j/64) as Decimal's power at 50 digits (the module uses exp(j·ln 2/64) at 40).
    table = _elementary._POW2_FRACTION
    assert table.shape == (64, 2)
    with decimal.localcontext() as context:
        context.prec = 50
        for j, (hi, lo) in enumerate(table):
            exact = decimal.Decimal(2) ** (decimal.Decimal(j) / 64)
            assert hi == float(exact), f"2^({j}/64): hi is not the rounded value"
            assert abs(lo) <= 0.5 * math.ulp(hi)
            # hi + lo carries ~106 bits: within 2^-104 of 2^(j/64), relative.
            error = abs(decimal.Decimal(hi) + decimal.Decimal(lo) - exact) / exact
            assert error < decimal.Decimal(2) ** -104, f"2^({j}/64): hi + lo off by {error:.1e}"


def _tanh_exact(x):
    e2x = (2 * x).exp()
    return (e2x - 1) / (e2x + 1)


# Ulps against the exact values (40-digit decimal), measured on the samples below: exp 0.51,
# expm1 0.59, tanh 0.89 (glibc's own: 0.50, 0.81, 1.97).
EXACT = {
    "exp": (-700.0, 700.0, decimal.Decimal.exp, 0.52),
    "expm1": (-0.5, 0.5, lambda x: x.exp() - 1, 0.62),
    "tanh": (-2.0, 2.0, _tanh_exact, 0.92),
}


@pytest.mark.parametrize("name", FUNCTIONS)
def test_nearly_correctly_rounded_against_exact_values(name):
    low, high, exact_of, max_ulp = EXACT[name]
    x = np.random.default_rng(19).uniform(low, high, 4000)
    ours = _evaluate(x)[0][FUNCTIONS.index(name)]
    with decimal.localcontext() as context:
        context.prec = 40
        errors = [
            abs(decimal.Decimal(value) - exact) / decimal.Decimal(math.ulp(float(exact)))
            for value, exact in ((v, exact_of(decimal.Decimal(float(a)))) for v, a in zip(ours, x))
        ]
    assert float(max(errors)) <= max_ulp


_LIBM_CALL = re.compile(r"call [^\n]*@(?:llvm\.)?(exp|expm1|tanh)(?:\.f64)?\(")


def _called_functions(func):
    (ir,) = func.inspect_llvm().values()
    return set(_LIBM_CALL.findall(ir))


def test_compiled_loop_calls_no_libm():
    _evaluate(np.zeros(1))
    # The detector sees the calls where math.* is used ...
    assert _called_functions(_libm) == {"exp", "expm1", "tanh"}
    # ... and none in the same loop with the inline functions.
    assert _called_functions(_ours) == set()


@numba.njit(cache=False)
def _stribeck(vel, f_c, dip, v_st, v_reg, c_v):
    out = np.empty(vel.size)
    for i in range(vel.size):
        out[i] = (
            -(f_c + dip * _elementary.exp(-((vel[i] / v_st) ** 2))) * _elementary.tanh(vel[i] / v_reg) - c_v * vel[i]
        )
    return out


def test_the_step_loop_uses_these_functions_as_they_are():
    """The friction force the compiled loop logs is the Stribeck law of these functions, bit for bit.

    numba's on-disk cache of the loop does not notice a change of this module (inlined into it):
    a cache compiled with an earlier version fails here — clear it (touch ``_kernel.py``)."""
    from chatterlab.dynamics import Structure
    from chatterlab.simulation import GuidewayFriction, simulate

    structure = Structure.from_modal([60.0, 140.0], [0.03, 0.03], k=[2e6, 5e6], directions=("u",))
    friction = GuidewayFriction(
        "tool.u",
        normal_load_n=500.0,
        mu=0.1,
        mu_static=0.15,
        stribeck_velocity_m_s=1e-3,
        regularization_velocity_m_s=1e-3,
    )
    run = simulate(
        structure,
        duration_s=0.05,
        dt_s=2e-5,
        inputs={"tool.u": lambda t: 120.0 * np.sin(2 * np.pi * 40.0 * t)},
        forces=[friction],
        engine="compiled",
    )
    vel, force = run["friction[tool.u].velocity_m_s"], run["friction[tool.u].force_n"]
    f_c, f_s = friction.coulomb_force_n, friction.static_force_n
    v_st, v_reg = friction.stribeck_velocity_m_s, friction.regularization_velocity_m_s
    law = _stribeck(vel, f_c, f_s - f_c, v_st, v_reg, friction.viscous_n_s_m)
    assert np.min(np.abs(vel)) < friction.regularization_velocity_m_s < np.max(np.abs(vel))  # every branch of tanh
    np.testing.assert_array_equal(force, law)
