"""libm-free ``exp``, ``expm1`` and ``tanh`` for the compiled step loops (numba).

The Stribeck friction law of the step loop, ``F(v) = −(F_C + (F_S − F_C)·exp(−(v/v_St)²))·
tanh(v/v_reg) − c_v·v``, is evaluated once per step.  ``math.exp`` and ``math.tanh`` compile to
calls into libm, and a call makes the loop around it spill its registers: measured, the law costs
the loop ~23 ns a step, inline arithmetic of the same size ~5 ns.  The functions here are that
inline arithmetic — additions, multiplications, one division (``tanh``), comparisons and
constant tables (powers of two, ``2^(j/64)``); ``@njit(inline="always")`` pastes them into the
caller, and ``tests/simulation/test_elementary.py`` checks that the caller's LLVM IR calls no ``exp``,
``expm1`` or ``tanh``.

Method (Tang 1989, ACM TOMS 15(2), "Table-driven implementation of the exponential function";
the double-double bookkeeping after Dekker 1971):

* reduction: ``x = (64·m + j)·ln 2/64 + r``, ``N = 64·m + j = round(64·x/ln 2)``,
  ``|r| ≤ ln 2/128`` (to rounding), with ``ln 2/64`` in two parts, the first of 32 significant
  bits, so ``x − N·LN2_64_HI`` is exact (Cody & Waite 1980);
* ``2^(j/64) = T_hi + T_lo`` from a 64-entry table computed once at import (40-digit ``decimal``;
  ``T_hi`` correctly rounded, the pair good to ~2⁻¹⁰⁶);
* ``e^r − 1 = r + r²·p(r)``, ``p`` the Taylor series to ``r⁴`` (degree 6 in all; truncation
  ``r⁷/7! ≤ 2.7e-20``, 1e-4 ulp), in Estrin's pairs;
* reconstruction: ``e^x = S_hi + (S_lo + S_hi·r + S_hi·r²·p)``, ``S = 2ᵐ·T`` (``2ᵐ`` from
  :data:`_POW2` folded into the pair, exact, for ``|x| < 690``; near overflow and for subnormal
  results applied last, in two exact factors), so the result is rounded once; ``e^x − 1`` as
  ``(S_hi − 1) + tail`` with the difference split exactly (Knuth's 2Sum) for ``|x| ≥ 1/16``,
  its Taylor series to ``x¹⁰`` below;
* ``tanh`` follows the branches of glibc's ``sysdeps/ieee754/dbl-64/s_tanh.c`` (from fdlibm)
  down to ``|x| = 1/16``, its quotient below 1 corrected by the exact residual (Dekker's
  product), so it is nearly correctly rounded where glibc's is off by up to ~2 ulp; below 1/16
  its odd Taylor series to ``x¹³``.

Accuracy against glibc's ``math.*`` (``tests/simulation/test_elementary.py``: 10⁶ random
arguments each, and the special values): ``exp`` max 1 ulp, 99.8 % bit-equal (glibc's is
nearly correctly rounded, by the same method); ``expm1`` max 1 ulp, 94.7 % bit-equal over
``[−40, 40]`` (glibc's is fdlibm's, within 1 ulp: correctly rounded in only ~90 %), 100 % over
``±[1e-300, 1e-5]``; ``tanh`` max 2 ulp, 98.1 % bit-equal over ``[−25, 25]``, 99.2 % over
``±[1e-300, 1e-5]``.  Against the exact values (40-digit ``decimal``, 2·10⁴ random points; 4000
in the tests): ``exp`` ≤ 0.51 ulp on ``[−700, 700]``, ``expm1`` ≤ 0.59 ulp on ``[−3, 3]``,
``tanh`` ≤ 0.89 ulp on ``[−2, 2]`` (its branch ``1 ≤ |x| < 19.1``; ≤ 0.54 below 1).

Speed (``benchmarks/elementary.py``, the Stribeck law over a sine of velocities, ns an
evaluation, these / libm's): 11.5 / 21.3 with independent evaluations, 28.3 / 43.8 chained (each
velocity waiting on the previous force, as in the step loop: latency); the Cody–Waite version
before, with a degree-13 polynomial, took 23.5 and 40.5.  ``exp`` alone, summed over random
``x ∈ [−700, 700]``: 4.3 ns, libm's 9.0 (the Cody–Waite one 8.0).  In the step loop, whose
registers a libm call makes it spill: the cross slide's block loop with friction, 181 → 169 ns a
step (a stand-in law of a few flops and two divisions: 149; the three kernels timed alternately,
the middle of three runs' bests).  What is left is mostly latency: ``tanh`` on ``1 ≤ |x| < 19.1``
waits on an ``exp`` and then a division.

Callers must be compiled **without fastmath**: ``inline="always"`` pastes this code into the
caller, which then compiles it under its own flags, and the rounding shift, the exact sums and
the two-factor scaling rely on IEEE order (under ``fastmath=True`` ``exp`` is off by up to 1 %;
no weaker set of flags is checked).  Inlining also hides a change here
from numba's on-disk cache of the caller (it checks only the caller's own file): after an edit
here, touch ``_kernel.py`` (or clear its cache); ``test_the_step_loop_uses_these_functions_as_they_are``
fails on a stale one.
"""

from __future__ import annotations

import decimal
import math

import numpy as np
from numba import njit

# ln 2 = _LN2_HI + _LN2_LO: _LN2_HI is ln 2 rounded to 32 significant bits (21 trailing zeros),
# so N·_LN2_HI (and N·_LN2_HI/64) is exact for |N| < 2**21; _LN2_LO = ln 2 − _LN2_HI rounded.
_LN2_HI = float.fromhex("0x1.62e42ff000000p-1")
_LN2_LO = float.fromhex("-0x1.718432a1b0e26p-35")
# Adding and subtracting 1.5·2⁵² rounds a float of magnitude < 2⁵¹ to the nearest integer
# (ties to even): the float-unit's own rounding, no call.
_ROUND_SHIFT = 1.5 * 2.0**52
# The largest x with a finite e^x: ln(DBL_MAX) = 709.78271289338399673… rounded down.
_EXP_OVERFLOW = float.fromhex("0x1.62e42fefa39efp+9")
# Below this e^x < 2^-1076, below half the smallest subnormal: 0.0 (the scaling is exact above).
_EXP_ZERO_BELOW = -746.0
# Below |x| = 690, 2ᵐ (m ∈ [−996, 995]) scales the table's pair before the sums, off the critical
# path: T_hi·2ᵐ exactly, T_lo·2ᵐ (≥ 2^-1050 or so) exactly or to < 2^-1075, 2^-27 ulp of the result.
_EXP_FOLDED_BELOW = 690.0
# Below −38, e^x < 2^-54.8 and e^x − 1 rounds to −1 (its spacing just above −1 is 2^-53).
_EXPM1_MINUS_ONE_BELOW = -38.0
# |x| ≥ 19.1: 1 − tanh|x| = 2/(e^{2|x|} + 1) < 5.1e-17, below 2^-54 ≈ 5.55e-17, half the spacing
# of the floats just below 1: 1 − 2/(e^{2|x|} + 1) rounds to 1 (from 19.06 on; glibc's bound is 22,
# the same results), and ±1 is returned without the exp and the division.
_TANH_ONE_ABOVE = 19.1
# |x| < 2^-54: e^x − 1 = x (x²/2 is below half an ulp of x), and tanh x = x (x³/3 even more so):
# returned as x, which keeps the sign of −0.0 (the series would turn it into +0.0).
_TINY = 2.0**-54
# Below 1/16, expm1 and tanh are their Taylor series (no reduction): the first omitted term is
# < 2.3e-20 of the result (expm1 to x¹⁰, tanh to x¹³).  Above, the table's e^x − 1 has no
# cancellation to fear: |e^x − 1| ≥ 0.06 > 10·|r|.
_SERIES_BELOW = 1.0 / 16.0

# 2**k for k = −1022 … 1023, the normal powers of two; numba freezes the global as a constant.
_POW2_MIN_EXP = -1022
_POW2 = np.array([math.ldexp(1.0, k) for k in range(_POW2_MIN_EXP, 1024)])
# Where 2ᵐ is subnormal (m < −1022) it is applied as 2^(m+64) and then 2^-64: one rounding only.
_SUBNORMAL_SHIFT = 64
_TWO_M64 = 2.0**-64
# Veltkamp's split of a float into two 26-bit halves: 2²⁷ + 1.
_SPLIT = 134217729.0

# Table-driven reduction (Tang 1989): x = (64·m + j)·ln 2/64 + r, |r| ≤ ln 2/128 (to rounding).
_TABLE_BITS = 6
_TABLE_SIZE = 1 << _TABLE_BITS
_TABLE_MASK = _TABLE_SIZE - 1
_INV_LN2_64 = _TABLE_SIZE / math.log(2.0)  # 64/ln 2 rounded: it only picks N, any rounding is fine
_LN2_64_HI = _LN2_HI / _TABLE_SIZE  # exact (a power of two)
_LN2_64_LO = _LN2_LO / _TABLE_SIZE
_TABLE_DIGITS = 40


def _pow2_fraction_table():
    """``2^(j/64) = hi + lo`` for ``j = 0 … 63``, shape (64, 2), from 40-digit ``decimal``.

    ``hi`` is ``2^(j/64)`` rounded to nearest, ``lo`` the remainder rounded (``|lo| ≤ ulp(hi)/2``,
    so the pair carries ~106 bits); the two sit side by side, one lookup touches one cache line.
    """
    with decimal.localcontext() as context:
        context.prec = _TABLE_DIGITS
        ln2 = decimal.Decimal(2).ln()
        table = np.empty((_TABLE_SIZE, 2))
        for j in range(_TABLE_SIZE):
            exact = (j * ln2 / _TABLE_SIZE).exp()
            hi = float(exact)  # correctly rounded (Python converts via the decimal string)
            table[j] = hi, float(exact - decimal.Decimal(hi))
    return table


_POW2_FRACTION = _pow2_fraction_table()
# e^r − 1 = r + r²·(1/2! + r/3! + … + r⁴/6!) on |r| ≤ ln 2/128 (Taylor, degree 6): the first
# omitted term r⁷/7! ≤ 2.7e-20, 1.2e-4 ulp of the result.
_P2, _P3, _P4, _P5, _P6 = (1.0 / math.factorial(k) for k in range(2, 7))
# e^x − 1 = x + x·x·Σ x^j/(j + 2)!, j = 0 … 8, for |x| < 1/16 (Taylor, degree 10).
_Q0, _Q1, _Q2, _Q3, _Q4, _Q5, _Q6, _Q7, _Q8 = (1.0 / math.factorial(j + 2) for j in range(9))
# tanh x = x + x·x²·Σ c_k x^(2k) for |x| < 1/16 (Taylor, degree 13; c_k = 2^(2n)(2^(2n) − 1)B_2n/(2n)!
# with n = k + 2, the exact fractions rounded once).
_T3, _T5, _T7, _T9, _T11, _T13 = (-1 / 3, 2 / 15, -17 / 315, 62 / 2835, -1382 / 155925, 21844 / 6081075)


@njit(cache=True, inline="always")
def _table_reduce(x):
    """``x = (64·m + j)·ln 2/64 + r``: ``(m, j, r)``, ``|r| ≤ ln 2/128 + ε``, for ``|x| ≤ 746``."""
    big_n = (x * _INV_LN2_64 + _ROUND_SHIFT) - _ROUND_SHIFT
    r = (x - big_n * _LN2_64_HI) - big_n * _LN2_64_LO  # the first difference is exact (Cody–Waite)
    n = int(big_n)
    return n >> _TABLE_BITS, n & _TABLE_MASK, r  # floor division and the remainder in [0, 64)


@njit(cache=True, inline="always")
def _exp_tail(s_hi, s_lo, r):
    """``s·e^r − s_hi`` for ``s = s_hi + s_lo`` and ``|r| ≤ ln 2/128``: ``s_lo + s_hi·(e^r − 1)``.

    ``e^r − 1 = r + r²·p(r)`` (truncation < 2⁻⁶⁵ of ``e^r``), summed so that ``s_hi·r`` and the
    polynomial (Estrin's pairs) are computed side by side: the step loop waits on this latency.
    """
    r2 = r * r
    p = (_P2 + _P3 * r) + r2 * ((_P4 + _P5 * r) + r2 * _P6)
    return (s_lo + s_hi * r) + (s_hi * r2) * p


@njit(cache=True, inline="always")
def _times_pow2(y, k):
    """``y·2ᵏ`` for ``0.5 < y < 2.5`` and an integer ``k ∈ [−1086, 1024]``, rounded once."""
    if k > 1023:
        return (y * 2.0) * _POW2[1023 - _POW2_MIN_EXP]
    if k < _POW2_MIN_EXP:
        return (y * _POW2[k + _SUBNORMAL_SHIFT - _POW2_MIN_EXP]) * _TWO_M64
    return y * _POW2[k - _POW2_MIN_EXP]


@njit(cache=True, inline="always")
def exp(x):
    """``e^x`` of a float64, without libm (inline in the compiled step loop).

    Parameters
    ----------
    x : float
        The exponent, dimensionless; any float64.

    Returns
    -------
    float
        ``e^x``: ``inf`` for ``x > 709.782712893384`` (``ln DBL_MAX`` rounded down) and for
        ``+inf``; ``0.0`` for ``x < −746`` and ``−inf``; NaN for NaN.  Between ``−745.13`` and
        ``−708.4`` the result is subnormal and correctly scaled (one rounding, at the subnormal's
        spacing: ≤ 1 ulp of the subnormal, i.e. an absolute error ≤ 5e-324).

    Notes
    -----
    Tang's table-driven reduction, ``e^x = 2ᵐ·2^(j/64)·e^r``, with ``2^(j/64)`` in two parts and
    a degree-6 polynomial for ``e^r − 1`` (module docstring).  Measured against glibc's ``exp``
    over 10⁶ random ``x ∈ [−745, 709.7]``: max 1 ulp, bit-equal in 99.8 % (``test_elementary.py``).
    """
    if abs(x) < _EXP_FOLDED_BELOW:  # false for NaN
        return _exp_folded(x)
    return _exp_edge(x)


@njit(cache=True, inline="always")
def _exp_folded(x):
    """``e^x`` for ``|x| < 690``: ``2ᵐ`` folded into the table's pair, ``s_hi + (s_lo + s_hi·(e^r − 1))``."""
    m, j, r = _table_reduce(x)
    scale = _POW2[m - _POW2_MIN_EXP]
    s_hi = _POW2_FRACTION[j, 0] * scale  # exact (2ᵐ ≥ 2^-996); s_lo too, or off by < 2^-1075
    s_lo = _POW2_FRACTION[j, 1] * scale
    return s_hi + _exp_tail(s_hi, s_lo, r)


@njit(cache=True, inline="always")
def _exp_edge(x):
    """``e^x`` for ``|x| ≥ 690`` and NaN: ``inf``, ``0`` or ``2ᵐ·y`` with ``y = T·e^r`` scaled last."""
    if not x <= _EXP_OVERFLOW:  # also NaN: the comparison is false
        return x + math.inf if x == x else x
    if x < _EXP_ZERO_BELOW:
        return 0.0
    m, j, r = _table_reduce(x)
    t_hi = _POW2_FRACTION[j, 0]
    return _times_pow2(t_hi + _exp_tail(t_hi, _POW2_FRACTION[j, 1], r), m)  # y in (0.99, 2.02)


@njit(cache=True, inline="always")
def expm1(x):
    """``e^x − 1`` of a float64, accurate near 0, without libm (inline in the compiled step loop).

    Parameters
    ----------
    x : float
        The exponent, dimensionless; any float64.

    Returns
    -------
    float
        ``e^x − 1``: ``x`` itself for ``|x| < 2⁻⁵⁴`` (signs of zero kept), ``−1.0`` for
        ``x < −38`` and ``−inf``, ``inf`` above ``709.782712893384`` and for ``+inf``, NaN for NaN.

    Notes
    -----
    Below ``|x| = 1/16`` its Taylor series to ``x¹⁰`` (no cancellation: nearly correctly rounded
    however small ``x``); above, :func:`exp`'s table-driven reduction with the sum
    ``2ᵐ·T_hi − 1`` split exactly (Knuth's 2Sum), so the result is rounded once.  Measured
    against glibc's ``expm1`` over 10⁶ random ``x ∈ [−40, 40]`` and ``±[1e-300, 1e-5]``
    (log-uniform): max 1 ulp, bit-equal in 94.7 % and 100 % (``test_elementary.py``).
    """
    if not x <= _EXP_OVERFLOW:
        return x + math.inf if x == x else x
    if x < _EXPM1_MINUS_ONE_BELOW:
        return -1.0
    if abs(x) < _SERIES_BELOW:
        return x if abs(x) < _TINY else _expm1_series(x)
    if x > 700.0:  # the −1 is far below an ulp; 2ᵐ may need two factors
        return _exp_edge(x)
    return _expm1_parts(x)[0]


@njit(cache=True, inline="always")
def _expm1_series(x):
    """``e^x − 1`` for ``|x| < 1/16``: ``x + x·(x·q(x))``."""
    x2 = x * x
    x4 = x2 * x2
    q = ((_Q0 + _Q1 * x) + x2 * (_Q2 + _Q3 * x)) + x4 * (((_Q4 + _Q5 * x) + x2 * (_Q6 + _Q7 * x)) + x4 * _Q8)
    return x + x * (x * q)


@njit(cache=True, inline="always")
def _expm1_parts(x):
    """``e^x − 1 = hi + lo`` for ``1/16 ≤ |x| ≤ 700``: ``hi`` rounded once, ``lo`` its remainder."""
    m, j, r = _table_reduce(x)
    scale = _POW2[m - _POW2_MIN_EXP]
    y_hi = _POW2_FRACTION[j, 0] * scale  # exact, as is the scaled lo
    y_lo = _exp_tail(y_hi, _POW2_FRACTION[j, 1] * scale, r)
    d = y_hi - 1.0
    # 2Sum (Knuth): y_hi − 1 = d + d_err exactly, whichever is larger.
    y_virtual = d + 1.0
    d_err = (y_hi - y_virtual) + (-1.0 - (d - y_virtual))
    w = d_err + y_lo
    hi = d + w
    return hi, w - (hi - d)  # Fast2Sum (|w| < 0.1 |d| for |x| ≥ 1/16)


@njit(cache=True, inline="always")
def _two_product(a, b):
    """``a·b = p + p_err`` exactly (Dekker 1971, Veltkamp's split; no FMA needed)."""
    p = a * b
    a_big = _SPLIT * a
    a_hi = a_big - (a_big - a)
    a_lo = a - a_hi
    b_big = _SPLIT * b
    b_hi = b_big - (b_big - b)
    b_lo = b - b_hi
    return p, ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo


@njit(cache=True, inline="always")
def tanh(x):
    """``tanh x`` of a float64, without libm (inline in the compiled step loop).

    Parameters
    ----------
    x : float
        The argument, dimensionless; any float64.

    Returns
    -------
    float
        ``tanh x``: ``±1`` for ``|x| ≥ 19.1`` and ``±inf``, ``x`` for ``|x| < 2⁻⁵⁴`` (signs of zero
        kept), NaN for NaN.

    Notes
    -----
    With ``a = |x|``: ``1 − 2/(e^{2a} + 1)`` for ``1 ≤ a < 19.1`` (glibc's ``s_tanh.c``, from
    fdlibm, has ``1 − 2/(expm1(2a) + 2)``, the same number; an error of ``e^{2a}`` enters ×0.24
    at most); ``−t/(t + 2)``, ``t = expm1(−2a)`` for ``1/16 ≤ a < 1``, with ``t`` in two parts
    and the quotient corrected by its exact residual (plain, the rounding of ``t`` and ``t + 2``
    is magnified to 1.8 ulp); the sign restored; below ``1/16`` the odd Taylor series to ``x¹³``.
    Measured against glibc's ``tanh`` over 10⁶ random ``x ∈ [−25, 25]`` and
    ``±[1e-300, 1e-5]``: max 2 ulp, bit-equal in 98.1 % and 99.2 % (``test_elementary.py``);
    glibc's own error reaches 2 ulp.
    """
    if x != x:
        return x
    a = abs(x)
    if a >= _TANH_ONE_ABOVE:
        z = 1.0
    elif a >= 1.0:
        z = 1.0 - 2.0 / (_exp_folded(a + a) + 1.0)
    elif a >= _SERIES_BELOW:
        # −t/(t + 2) magnifies the errors of t and of t + 2 (up to 1.8 ulp if both are rounded):
        # t is carried in two parts and the quotient corrected by its exact residual.
        t_hi, t_lo = _expm1_parts(-(a + a))
        den = t_hi + 2.0
        den_lo = ((2.0 - den) + t_hi) + t_lo  # Fast2Sum (|t| < 1 < 2)
        inv = 1.0 / den
        q = -t_hi * inv
        p, p_err = _two_product(q, den)
        residual = ((-t_hi - p) - p_err) - t_lo - q * den_lo  # −t − q·(den + den_lo)
        z = q + residual * inv
    elif a < _TINY:
        return x
    else:  # x + x·(x²·c(x²))
        x2 = x * x
        x4 = x2 * x2
        c = (_T3 + _T5 * x2) + x4 * ((_T7 + _T9 * x2) + x4 * (_T11 + _T13 * x2))
        return x + x * (x2 * c)
    return -z if x < 0.0 else z
