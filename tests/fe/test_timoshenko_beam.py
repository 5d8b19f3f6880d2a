"""The Timoshenko beam element against closed forms, an exact Timoshenko solution and its convergence rate."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import linalg, optimize

from chatterlab import fe
from chatterlab.errors import ModelError
from chatterlab.fe.beam import _bending_matrices, bending_shape_functions

STEEL = fe.Material.steel()
# Clamped-free roots β_n L of cos βL cosh βL = -1, and free-free of cos βL cosh βL = 1 (Blevins,
# Formulas for Natural Frequency and Mode Shape, Table 8-1).
CANTILEVER_BETA_L = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613])
FREE_FREE_BETA_L = 4.730040744862704


def frequencies(model, *, clamped=(), only=None, n=None):
    """Natural frequencies (Hz, ascending) with the nodes ``clamped``, optionally of the local DOFs ``only``."""
    M, K = model.dense()
    held = {row for node in clamped for row in model.node_dofs(node)}
    keep = [i for i, (_, d) in enumerate(model.dofs) if i not in held and (only is None or d in only)]
    omega2 = linalg.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    f = np.sqrt(np.abs(omega2)) / (2 * np.pi)
    return f if n is None else f[:n]


def euler_bernoulli_hz(beta_l, length, EI, rho_area):
    return np.asarray(beta_l) ** 2 / (2 * np.pi * length**2) * math.sqrt(EI / rho_area)


def timoshenko_cantilever_hz(n_modes, *, length, EI, kGA, rho_area, rho_inertia):
    """Exact clamped-free frequencies of the Timoshenko beam ODE, by shooting with the matrix exponential.

    State ``[w, θ, M, Q]`` with ``M = EI θ'`` and ``Q = κGA (w' − θ)``; harmonic motion gives
    ``w' = θ + Q/κGA``, ``θ' = M/EI``, ``M' = −Q − ρI ω² θ``, ``Q' = −ρA ω² w``.  Clamped at 0 (w = θ = 0),
    free at L (M = Q = 0): the frequencies are the roots of det of the (M, Q) block of expm(A L).
    ``kGA = inf`` gives the Rayleigh beam (Euler–Bernoulli with rotary inertia).
    """
    shear = 0.0 if math.isinf(kGA) else 1.0 / kGA

    def det(omega):
        A = np.array(
            [
                [0.0, 1.0, 0.0, shear],
                [0.0, 0.0, 1.0 / EI, 0.0],
                [0.0, -rho_inertia * omega**2, 0.0, -1.0],
                [-rho_area * omega**2, 0.0, 0.0, 0.0],
            ]
        )
        Y = linalg.expm(A * length)
        return np.linalg.det(Y[2:, 2:])

    roots = []
    # Shear and rotary inertia only lower the frequencies: bracket below 1.2 × the Euler–Bernoulli value.
    omega_max = 1.2 * ((n_modes - 0.5) * np.pi + 1.0) ** 2 / length**2 * math.sqrt(EI / rho_area)
    grid = np.linspace(1e-6 * omega_max, omega_max, 60 * n_modes)
    omega_lo, d_lo = grid[0], det(grid[0])
    for omega in grid[1:]:
        d = det(omega)
        if np.sign(d) != np.sign(d_lo):
            roots.append(optimize.brentq(det, omega_lo, omega, xtol=1e-12, rtol=1e-14))
            if len(roots) == n_modes:
                return np.array(roots) / (2 * np.pi)
        omega_lo, d_lo = omega, d
    raise AssertionError("not enough roots")


def slender_rod(n_elements=30, *, diameter=2e-3, length=1.0, section=None):
    section = section or fe.Section.solid_circle(diameter, nu=0.3)
    return fe.beam_mesh([0, 0, 0], [length, 0, 0], n_elements, section, STEEL), section


# --------------------------------------------------------------------------------------- bending
def test_slender_cantilever_matches_euler_bernoulli_closed_form():
    model, sec = slender_rod(30)
    f = frequencies(model, clamped=[1])
    expected = euler_bernoulli_hz(CANTILEVER_BETA_L, 1.0, STEEL.E * sec.Iz, STEEL.rho * sec.area)
    # a circle bends alike in both planes: the spectrum starts with three degenerate pairs
    assert_allclose(f[:6:2], expected, rtol=1e-4)
    assert_allclose(f[1:6:2], expected, rtol=1e-4)


def bending_xy_hz(model, n):
    """The lowest ``n`` frequencies of x–y bending alone (DOFs uy, rz) with node 1 clamped, Hz."""
    return frequencies(model, clamped=[1], only=(2, 6), n=n)


def test_free_beam_has_six_rigid_body_modes_then_the_free_free_bending_pair(rigid_body_modes):
    sec = fe.Section.rectangle(0.004, 0.002, nu=0.3)
    R = rotation([0.3, 1.0, -0.5], 0.8)
    model = fe.beam_mesh([0.1, 0.2, 0.3], R @ [1.0, 0, 0] + [0.1, 0.2, 0.3], 20, sec, STEEL)
    modes = rigid_body_modes(model)
    M, K = model.dense()
    # K annihilates every rigid motion (to round-off of its largest entries) while M does not
    assert_allclose(K @ modes, 0.0, atol=1e-10 * np.abs(K).max())
    assert np.linalg.matrix_rank(modes.T @ M @ modes) == 6
    f = frequencies(model)
    slow = euler_bernoulli_hz(FREE_FREE_BETA_L, 1.0, STEEL.E * sec.Iy, STEEL.rho * sec.area)  # weak axis
    assert np.all(f[:6] < 1e-3 * slow)  # round-off of eigh on a matrix spanning 10 decades
    assert_allclose(f[6], slow, rtol=1e-4)


def test_short_thick_cantilever_matches_exact_timoshenko_solution():
    length, diameter = 0.2, 0.05  # L/d = 4: shear and rotary inertia matter
    sec = fe.Section.solid_circle(diameter, nu=0.3)
    model = fe.beam_mesh([0, 0, 0], [length, 0, 0], 64, sec, STEEL)
    exact = timoshenko_cantilever_hz(
        3,
        length=length,
        EI=STEEL.E * sec.Iz,
        kGA=STEEL.G * sec.shear_area_y,
        rho_area=STEEL.rho * sec.area,
        rho_inertia=STEEL.rho * sec.Iz,
    )
    assert_allclose(bending_xy_hz(model, 3), exact, rtol=2e-4)
    # the test discriminates: Euler–Bernoulli is off by more than 5 % from the second mode on
    eb = euler_bernoulli_hz(CANTILEVER_BETA_L, length, STEEL.E * sec.Iz, STEEL.rho * sec.area)
    assert np.all(eb[1:] > 1.05 * exact[1:])


def test_exact_reference_reduces_to_euler_bernoulli_without_shear_and_rotary_inertia():
    ref = timoshenko_cantilever_hz(3, length=1.0, EI=2.0, kGA=math.inf, rho_area=3.0, rho_inertia=0.0)
    assert_allclose(ref, euler_bernoulli_hz(CANTILEVER_BETA_L, 1.0, 2.0, 3.0), rtol=1e-9)


@pytest.mark.parametrize(
    "shear, meshes, rate",
    [(False, (8, 16, 32), 4.0), (True, (8, 16, 32), 2.0)],
    ids=["euler-bernoulli", "timoshenko"],
)
def test_bending_frequency_error_rate_as_the_mesh_refines(shear, meshes, rate):
    """Consistent-mass cubic Hermite element: eigenvalue error O(h^{2(p+1-m)}) = O(h⁴) with p = 3,
    m = 2 (Strang & Fix, An Analysis of the Finite Element Method, ch. 6).  Where shear matters the
    interdependent element's shear strain is constant per element, so the error is O(h²)."""
    length, diameter = (0.3, 0.05) if shear else (1.0, 2e-3)
    sec = fe.Section.solid_circle(diameter, nu=0.3)
    if not shear:
        sec = sec.euler_bernoulli()
    exact = timoshenko_cantilever_hz(
        2,
        length=length,
        EI=STEEL.E * sec.Iz,
        kGA=STEEL.G * sec.shear_area_y if shear else math.inf,
        rho_area=STEEL.rho * sec.area,
        rho_inertia=STEEL.rho * sec.Iz,
    )
    errors = []
    for n in meshes:
        model = fe.beam_mesh([0, 0, 0], [length, 0, 0], n, sec, STEEL)
        errors.append(bending_xy_hz(model, 2)[1] / exact[1] - 1.0)  # mode 2: above round-off on all meshes
    errors = np.array(errors)
    assert np.all(errors > 0)  # consistent mass: Rayleigh–Ritz upper bounds
    measured = np.log2(errors[:-1] / errors[1:])
    assert_allclose(measured, rate, atol=0.1)


def test_element_stiffness_is_the_strain_energy_of_its_interpolation():
    L, EI, kGA = 0.3, 5.0e4, 2.0e7
    phi = 12 * EI / (kGA * L**2)
    xi, w = np.polynomial.legendre.leggauss(4)
    xi, w = 0.5 * (xi + 1), 0.5 * w
    # exact derivatives from an exact polynomial fit (the shape functions are cubic at most)
    grid = np.linspace(0, 1, 9)
    Nv_grid, Nt_grid = bending_shape_functions(grid, L, phi)
    dNv = np.array([np.polyval(np.polyder(np.polyfit(grid, row, 3)), xi) / L for row in Nv_grid])
    dNt = np.array([np.polyval(np.polyder(np.polyfit(grid, row, 3)), xi) / L for row in Nt_grid])
    _, Nt = bending_shape_functions(xi, L, phi)
    gamma = dNv - Nt
    energy = L * (EI * np.einsum("q,iq,jq->ij", w, dNt, dNt) + kGA * np.einsum("q,iq,jq->ij", w, gamma, gamma))
    k, _ = _bending_matrices(L, EI, phi, 1.0, 1.0)
    assert_allclose(k, energy, rtol=1e-9, atol=1e-9 * np.abs(k).max())
    Nv0, Nt0 = bending_shape_functions(np.array([0.0, 1.0]), L, phi)
    assert_allclose(np.vstack([Nv0[:, 0], Nt0[:, 0], Nv0[:, 1], Nt0[:, 1]]), np.eye(4), atol=1e-14)


# --------------------------------------------------------------------------------------- axial, torsion
@pytest.mark.parametrize("dof, speed", [(1, "axial"), (4, "torsion")])
def test_fixed_free_rod_axial_and_torsion_frequencies(dof, speed):
    """Linear elements with consistent mass on a uniform fixed-free rod: the modes are sin(k x) at
    k = (2j − 1)π/2L exactly, with the discrete dispersion ω² = 6c²/h² (1 − cos kh)/(2 + cos kh);
    the continuum f = (2j − 1) c / 4L is reached as O(h²)."""
    sec = fe.Section.solid_circle(0.02, nu=0.3)
    wave = math.sqrt(STEEL.E / STEEL.rho) if speed == "axial" else math.sqrt(STEEL.G * sec.J / (STEEL.rho * sec.Ip))
    k = (2 * np.arange(1, 4) - 1) * np.pi / 2.0
    continuum = k * wave / (2 * np.pi)
    errors = []
    for n in (20, 40, 80):
        h = 1.0 / n
        discrete = np.sqrt(6 * wave**2 / h**2 * (1 - np.cos(k * h)) / (2 + np.cos(k * h))) / (2 * np.pi)
        f = frequencies(fe.beam_mesh([0, 0, 0], [1.0, 0, 0], n, sec, STEEL), clamped=[1], only=(dof,), n=3)
        assert_allclose(f, discrete, rtol=1e-10)
        errors.append(f[0] / continuum[0] - 1.0)
    assert_allclose(f, continuum, rtol=5e-4)
    assert_allclose(np.log2(errors[1] / errors[2]), 2.0, atol=0.01)


def test_straight_beam_decouples_axial_torsion_and_the_two_bending_planes():
    model, _ = slender_rod(3, section=fe.Section.rectangle(0.03, 0.01, nu=0.3))
    M, K = model.dense()
    groups = [(1,), (4,), (2, 6), (3, 5)]
    for a in groups:
        for b in groups:
            if a != b:
                rows = [i for i, (_, d) in enumerate(model.dofs) if d in a]
                cols = [i for i, (_, d) in enumerate(model.dofs) if d in b]
                assert np.all(K[np.ix_(rows, cols)] == 0.0) and np.all(M[np.ix_(rows, cols)] == 0.0)


# --------------------------------------------------------------------------------------- invariance
def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return linalg.expm(angle * np.cross(np.eye(3), axis))


def test_frequencies_do_not_change_when_the_beam_is_rotated_and_moved():
    sec = fe.Section.rectangle(0.04, 0.015, nu=0.3)  # Iy ≠ Iz: the orientation matters
    straight = fe.beam_mesh([0, 0, 0], [0.8, 0, 0], 12, sec, STEEL, orientation=[0, 1, 0])
    R = rotation([1.0, -2.0, 0.7], 1.1)
    shift = np.array([0.3, -1.2, 2.0])
    xyz = np.array([straight.nodes[i] for i in straight.node_ids]) @ R.T + shift
    turned = fe.beam(xyz, section=sec, material=STEEL, orientation=R @ [0, 1, 0])
    f0 = frequencies(straight, clamped=[1], n=12)
    assert_allclose(frequencies(turned, clamped=[1], n=12), f0, rtol=1e-9)
    # a polyline frame (an L-shaped console) is invariant too
    frame = np.array([[0, 0, 0], [0.2, 0, 0], [0.4, 0, 0], [0.4, 0.2, 0], [0.4, 0.4, 0]])
    f1 = frequencies(fe.beam(frame, section=sec, material=STEEL, orientation=[0, 0, 1]), clamped=[1], n=8)
    f2 = frequencies(fe.beam(frame @ R.T, section=sec, material=STEEL, orientation=R @ [0, 0, 1]), clamped=[1], n=8)
    assert_allclose(f2, f1, rtol=1e-9)


def test_local_axes_default_and_orientation():
    assert_allclose(fe.local_axes([0, 0, 0], [2, 0, 0]), np.eye(3), atol=1e-15)
    # along global y the default local y is global z
    assert_allclose(fe.local_axes([0, 0, 0], [0, 3, 0]), [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-15)
    axes = fe.local_axes([0, 0, 0], [1, 1, 0], [0, 0, 5])
    assert_allclose(axes @ axes.T, np.eye(3), atol=1e-15)
    assert_allclose(axes[1], [0, 0, 1], atol=1e-15)


# --------------------------------------------------------------------------------------- sections
def test_section_properties_against_published_values():
    D, d = 0.04, 0.03
    tube = fe.Section.tube(D, d, nu=0.3)
    assert_allclose(
        [tube.area, tube.Iy, tube.J],
        [np.pi * (D**2 - d**2) / 4, np.pi * (D**4 - d**4) / 64, np.pi * (D**4 - d**4) / 32],
        rtol=1e-14,
    )
    # Cowper (1966), Table 1 at ν = 0.3: solid circle 0.886, rectangle 0.850; thin tube → 2(1+ν)/(4+3ν)
    circle = fe.Section.solid_circle(0.01, nu=0.3)
    assert_allclose(circle.shear_area_y / circle.area, 0.886, atol=5e-4)
    rect = fe.Section.rectangle(0.02, 0.01, nu=0.3)
    assert_allclose(rect.shear_area_z / rect.area, 0.850, atol=5e-4)
    thin = fe.Section.tube(1.0, 0.9999, nu=0.3)
    assert_allclose(thin.shear_area_y / thin.area, 2 * 1.3 / 4.9, rtol=1e-6)
    # Saint-Venant torsion (Timoshenko & Goodier, Theory of Elasticity, ch. 10, table): J = k1 a c³, k1 = 0.141 (a/c = 1), 0.312 (a/c = 10)
    assert_allclose(fe.Section.rectangle(0.01, 0.01, nu=0.3).J / 0.01**4, 0.1406, atol=1e-4)
    assert_allclose(fe.Section.rectangle(0.001, 0.01, nu=0.3).J / (0.01 * 0.001**3), 0.312, atol=1e-3)
    assert_allclose([rect.Iy, rect.Iz], [0.02 * 0.01**3 / 12, 0.01 * 0.02**3 / 12], rtol=1e-14)
    eb = rect.euler_bernoulli()
    assert eb.shear_area_y is None and eb.shear_area_z is None and eb.Iy == rect.Iy
    assert fe.Section(1e-4, 1e-9, 1e-9, 2e-9, math.inf, math.inf) == fe.Section(1e-4, 1e-9, 1e-9, 2e-9)


def test_material_relates_nu_and_g():
    assert_allclose(fe.Material(E=200e9, rho=7800, nu=0.25).G, 80e9, rtol=1e-14)
    assert_allclose(fe.Material(E=200e9, rho=7800, G=80e9).nu, 0.25, rtol=1e-12)


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda: fe.Material(E=-1.0, rho=7800, nu=0.3), "E: expected a number > 0"),
        (lambda: fe.Material(E=1e9, rho=7800), "give Poisson's ratio nu or the shear modulus G"),
        (lambda: fe.Material(E=1e9, rho=7800, nu=0.7), "Poisson's ratio must lie in"),
        (lambda: fe.Material(E=200e9, rho=7800, nu=0.3, G=81e9), "disagree"),
        (lambda: fe.Section.tube(0.02, 0.03, nu=0.3), "inner_diameter: must be smaller"),
        (lambda: fe.Section(area=1e-4, Iy=0.0, Iz=1e-9, J=1e-9), "Iy: expected a number > 0"),
        (lambda: fe.beam([[0, 0, 0]], section=fe.Section.solid_circle(0.01, nu=0.3), material=STEEL), "n_nodes >= 2"),
        (
            lambda: fe.beam([[0, 0, 0], [0, 0, 0]], section=fe.Section.solid_circle(0.01, nu=0.3), material=STEEL),
            "coincide",
        ),
        (
            lambda: fe.beam_mesh(
                [0, 0, 0], [1, 0, 0], 2, fe.Section.solid_circle(0.01, nu=0.3), STEEL, orientation=[2, 0, 0]
            ),
            "parallel to the element axis",
        ),
        (lambda: fe.beam_mesh([0, 0, 0], [1, 0, 0], 0, fe.Section.solid_circle(0.01, nu=0.3), STEEL), "n_elements"),
        (lambda: fe.beam([[0, 0, 0], [1, 0, 0]], section="round", material=STEEL), "section: expected"),
        (
            lambda: fe.beam(
                [[0, 0, 0], [1, 0, 0]], section=fe.Section.solid_circle(0.01, nu=0.3), material=STEEL, node_ids=[1]
            ),
            "node_ids: expected 2",
        ),
        (
            lambda: fe.beam(
                [[0, 0, 0], [1, 0, 0], [1, 1, 0]],
                section=fe.Section.solid_circle(0.01, nu=0.3),
                material=STEEL,
                node_ids=[4, 5, 4],
            ),
            r"node_ids: node id\(s\) \[4\] repeated",
        ),
    ],
)
def test_bad_beam_input_is_refused(build, match):
    with pytest.raises(ModelError, match=match):
        build()
