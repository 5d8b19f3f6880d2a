"""The compiled milling step loop (numba): :func:`._milling_stepping.numpy_loop` in one machine-code loop.

Imported only when :func:`~.milling.simulate_milling` runs with ``engine="compiled"``.  The
arguments are the fields of :class:`~._milling_stepping.MillingArrays` (float64/int64 arrays, a
bool, two scalars): one signature for every model, cutter and cut (``cache=True`` keeps it on disk).
The scheme and the order of every sum follow the numpy loop, so both agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _window_fraction(phi, start, exit_, half):  # pragma: no cover - compiled
    """Fraction of ``[φ − half, φ + half]`` inside ``[start, exit] (mod 2π)`` (as ``window_fraction``)."""
    two_pi = 2.0 * math.pi
    lo = phi - half
    lo = lo - two_pi * math.floor(lo / two_pi)
    hi = lo + 2.0 * half
    inside = max(0.0, min(hi, exit_) - max(lo, start))
    inside += max(0.0, min(hi, exit_ + two_pi) - max(lo, start + two_pi))
    return inside / (2.0 * half)


@njit(cache=True)
def _geometry(k, theta, psi, runout, previous, lag, taps, feed_advance, coefficients, window, omega_h, ring, surface,
              g, sn, cs, bx, by, sigma):  # pragma: no cover - compiled  # fmt: skip
    """Angles, window weights, force directions and the surfaces met at sample ``k`` into (N, S) arrays."""
    kt, kr = coefficients[0], coefficients[1]
    for j in range(theta.size):
        jp = previous[j]
        for i in range(psi.size):
            phi = k * omega_h + (theta[j] - psi[i])
            g[j, i] = _window_fraction(phi, window[0], window[1], window[2])
            s, c = math.sin(phi), math.cos(phi)
            sn[j, i], cs[j, i] = s, c
            bx[j, i], by[j, i] = -kt * c - kr * s, kt * s - kr * c
            read = 0.0
            for m in range(4):
                read += taps[j, m] * surface[jp, i, (k - lag[j] - m) % ring]
            sigma[j, i] = read - feed_advance[j] * s


@njit(cache=True)
def _contact(qx, qy, runout, loss_of_contact, g, sn, cs, sigma, cutting, chip):  # pragma: no cover - compiled
    """Chip h of every (tooth, slice) at the displacement (qx, qy) and whether it cuts."""
    for j in range(g.shape[0]):
        for i in range(g.shape[1]):
            h = runout[j] + sn[j, i] * qx + cs[j, i] * qy - sigma[j, i]
            chip[j, i] = h
            cutting[j, i] = g[j, i] > 0.0 and (not loss_of_contact or h > 0.0)


@njit(cache=True)
def _linear_force(depth, runout, g, sn, cs, bx, by, sigma, cutting, K, e):  # pragma: no cover - compiled
    """``K`` (2, 2) and ``e`` (2,) of ``F = K q − e`` over the teeth in contact."""
    k00 = k01 = k10 = k11 = e0 = e1 = 0.0
    for j in range(g.shape[0]):
        for i in range(g.shape[1]):
            c = g[j, i] * depth[i] if cutting[j, i] else 0.0
            static = c * (sigma[j, i] - runout[j])
            k00 += c * bx[j, i] * sn[j, i]
            k01 += c * bx[j, i] * cs[j, i]
            k10 += c * by[j, i] * sn[j, i]
            k11 += c * by[j, i] * cs[j, i]
            e0 += static * bx[j, i]
            e1 += static * by[j, i]
    K[0, 0], K[0, 1], K[1, 0], K[1, 1] = k00, k01, k10, k11
    e[0], e[1] = e0, e1


@njit(cache=True)
def _store(k, ring, ka, depth, g, sigma, cutting, chip, surface):  # pragma: no cover - compiled
    """Store ``L(t_k)``; return the axial force (N) and the share of the teeth in the cut."""
    axial = 0.0
    used_total = 0.0
    for j in range(g.shape[0]):
        for i in range(g.shape[1]):
            rho = chip[j, i] + sigma[j, i]
            surface[j, i, k % ring] = sigma[j, i] if (g[j, i] > 0.5 and not cutting[j, i]) else rho
            used = g[j, i] if cutting[j, i] else 0.0
            axial += used * depth[i] * chip[j, i]
            used_total += used
    return ka * axial, used_total / g.shape[1]


@njit(cache=True)
def run_milling(Phi, G_now, G_next, C, M, theta, runout, previous, lag, taps, feed_advance, psi, depth, coefficients,
                window, omega_h, loss_of_contact, ring, x, n, Q, F, engaged):  # pragma: no cover - compiled  # fmt: skip
    """Advance ``x`` over ``n`` samples, writing ``Q`` (2, n), ``F`` (3, n) and ``engaged`` (n,) (see the numpy loop)."""
    n_teeth, n_slices, n_s = theta.size, psi.size, x.size
    surface = np.empty((n_teeth, n_slices, ring))
    for j in range(n_teeth):
        for i in range(n_slices):
            for m in range(ring):
                surface[j, i, m] = runout[j]
    shape = (n_teeth, n_slices)
    g, sn, cs = np.empty(shape), np.empty(shape), np.empty(shape)
    bx, by, sigma, chip = np.empty(shape), np.empty(shape), np.empty(shape), np.empty(shape)
    cutting = np.empty(shape, dtype=np.bool_)
    K, e, r = np.empty((2, 2)), np.empty(2), np.empty(n_s)
    qx = qy = 0.0
    for i in range(n_s):
        qx += C[0, i] * x[i]
        qy += C[1, i] * x[i]
    _geometry(
        0,
        theta,
        psi,
        runout,
        previous,
        lag,
        taps,
        feed_advance,
        coefficients,
        window,
        omega_h,
        ring,
        surface,
        g,
        sn,
        cs,
        bx,
        by,
        sigma,
    )
    _contact(qx, qy, runout, loss_of_contact, g, sn, cs, sigma, cutting, chip)
    _linear_force(depth, runout, g, sn, cs, bx, by, sigma, cutting, K, e)
    fx = K[0, 0] * qx + K[0, 1] * qy - e[0]
    fy = K[1, 0] * qx + K[1, 1] * qy - e[1]
    Q[0, 0], Q[1, 0], F[0, 0], F[1, 0] = qx, qy, fx, fy
    F[2, 0], engaged[0] = _store(0, ring, coefficients[2], depth, g, sigma, cutting, chip, surface)
    for k in range(n - 1):
        for row in range(n_s):
            total = G_now[row, 0] * fx + G_now[row, 1] * fy
            for i in range(n_s):
                total += Phi[row, i] * x[i]
            r[row] = total
        crx = cry = 0.0
        for i in range(n_s):
            crx += C[0, i] * r[i]
            cry += C[1, i] * r[i]
        _geometry(
            k + 1,
            theta,
            psi,
            runout,
            previous,
            lag,
            taps,
            feed_advance,
            coefficients,
            window,
            omega_h,
            ring,
            surface,
            g,
            sn,
            cs,
            bx,
            by,
            sigma,
        )
        _contact(crx + M[0, 0] * fx + M[0, 1] * fy, cry + M[1, 0] * fx + M[1, 1] * fy, runout, loss_of_contact, g,
                 sn, cs, sigma, cutting, chip)  # fmt: skip
        _linear_force(depth, runout, g, sn, cs, bx, by, sigma, cutting, K, e)
        # (I − M K) q = C r − M e, a 2 × 2 solve
        a00 = 1.0 - (M[0, 0] * K[0, 0] + M[0, 1] * K[1, 0])
        a01 = -(M[0, 0] * K[0, 1] + M[0, 1] * K[1, 1])
        a10 = -(M[1, 0] * K[0, 0] + M[1, 1] * K[1, 0])
        a11 = 1.0 - (M[1, 0] * K[0, 1] + M[1, 1] * K[1, 1])
        b0 = crx - (M[0, 0] * e[0] + M[0, 1] * e[1])
        b1 = cry - (M[1, 0] * e[0] + M[1, 1] * e[1])
        det = a00 * a11 - a01 * a10
        qx = (a11 * b0 - a01 * b1) / det
        qy = (a00 * b1 - a10 * b0) / det
        fx = K[0, 0] * qx + K[0, 1] * qy - e[0]
        fy = K[1, 0] * qx + K[1, 1] * qy - e[1]
        for row in range(n_s):
            x[row] = r[row] + G_next[row, 0] * fx + G_next[row, 1] * fy
        for j in range(n_teeth):  # the chips at the solved displacement (contact stays as decided)
            for i in range(n_slices):
                chip[j, i] = runout[j] + sn[j, i] * qx + cs[j, i] * qy - sigma[j, i]
        Q[0, k + 1], Q[1, k + 1], F[0, k + 1], F[1, k + 1] = qx, qy, fx, fy
        F[2, k + 1], engaged[k + 1] = _store(k + 1, ring, coefficients[2], depth, g, sigma, cutting, chip, surface)
