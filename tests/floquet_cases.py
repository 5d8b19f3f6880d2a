"""Shared cases of the exact milling tests (tests/process/milling): the delayed Mathieu equation, the milling benchmarks."""

import math
from functools import cache

import numpy as np

from chatterlab.dynamics import Structure
from chatterlab.process.milling import MillingCut, MillingTool
from chatterlab.process.milling._floquet import Mesh, sdm_monodromy, spectral_monodromy

# Insperger & Stépán (2004), and Bayly et al. (2003): one mode along y (and the 2-DOF version: the
# same mode along x too), 2 teeth, K_t = 6·10⁸ N/m², K_n = 2·10⁸ N/m², a_e/D = 0.05 down-milling.
FREQ_HZ, ZETA, MASS_KG = 922.0, 0.011, 0.03993
KT, KN, DIAMETER = 6e8, 2e8, 0.02


# Converged limits of the benchmark (a_e/D = 0.05 down-milling, 2 teeth), m, at these speeds: spectral
# elements at rtol 1e-7 (estimated error ≤ 2e-6) and SDM at 32 intervals per natural period, rtol 2e-4,
# agree to 2e-4 (the SDM's own estimated error); test_semi_discretisation.py and test_spectral.py recompute both.
SPEEDS_RPM = np.array([6000.0, 9000.0, 12000.0, 15000.0, 18750.0, 21000.0])
REF_1DOF_M = np.array([0.000798018, 0.0048590999, 0.0043632259, 0.0008478654, 0.0004791224, 0.0034875586])
REF_1DOF_KIND = ("hopf", "flip", "hopf", "hopf", "flip", "flip")
REF_2DOF_M = np.array([0.0015362694, 0.0112932354, 0.0078578648, 0.0016512145, 0.0008513364, 0.0061339903])
REF_2DOF_KIND = ("hopf", "hopf", "hopf", "hopf", "flip", "flip")


def delayed_oscillator_boundary(omega, kappa=0.1):
    """(δ, b) where x'' + κx' + δx = b x(t − 2π) has the roots ±iω (D-subdivision), exactly."""
    t = 2 * math.pi
    b = -kappa * omega / math.sin(omega * t)
    return omega**2 + b * math.cos(omega * t), b


def benchmark_cut(immersion=0.05, mode="down", teeth=2, **tool):
    return MillingCut(MillingTool(teeth, DIAMETER, **tool), KT, KN, immersion * DIAMETER, mode)


@cache
def one_dof() -> Structure:
    return Structure.from_modal([FREQ_HZ], [ZETA], m=[MASS_KG], directions=("x", "y"), mode_directions=[[0, 1]])


@cache
def two_dof() -> Structure:
    return Structure.from_modal(
        [FREQ_HZ, FREQ_HZ], [ZETA, ZETA], m=[MASS_KG, MASS_KG], directions=("x", "y"), mode_directions=[[1, 0], [0, 1]]
    )


def mathieu_multipliers(delta, eps, kappa, b, *, method, steps=40, order=8):
    """Floquet multipliers of x'' + κx' + (δ + ε cos t) x = b x(t − 2π) (period and delay 2π), by modulus.

    First-order form: x = (x, x'), A = [[0, 1], [−δ, −κ]], B = (0, 1), C = (1, 0), K_0 = −ε cos t, K_1 = b.
    """
    period = 2 * math.pi
    a = np.array([[0.0, 1.0], [-delta, -kappa]])
    bm, cm = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    omega = np.array([1.0])
    if method == "sdm":
        mesh = Mesh.build(period, [period], [(0.0, period, True)], [], max_step=period / steps, order=1)
        width = mesh.hi - mesh.lo
        k0 = (-eps * (np.sin(mesh.hi) - np.sin(mesh.lo)) / width)[None, :, None, None]
        kg = np.full((1, mesh.n_elements, 1, 1, 1), float(b))
        phi = sdm_monodromy(mesh, a, bm, cm, omega, k0, kg)
    else:
        mesh = Mesh.build(period, [period], [(0.0, period, True)], [], max_step=period / steps, order=order)
        angles = mesh.coefficient_angles()
        k0 = (-eps * np.cos(angles))[None, :, :, None, None]
        kg = np.full((1, mesh.n_elements, order, 1, 1, 1), float(b))
        phi = spectral_monodromy(mesh, a, bm, cm, omega, k0, kg)
    mu = np.linalg.eigvals(phi[0])
    return mu[np.argsort(-np.abs(mu))]
