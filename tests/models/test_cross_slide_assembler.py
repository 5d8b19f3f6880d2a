"""The cross slide's small linear assembler against closed forms."""

import numpy as np
from numpy.testing import assert_allclose

from chatterlab.dynamics import modes
from chatterlab.fe.section import Material, Section
from chatterlab.models._assembly import LinearAssembly


def test_rigid_body_on_springs_has_the_closed_form_frequencies():
    asm = LinearAssembly()
    asm.rigid("block", mass=10.0, com=[0.0, 0.0, 0.0], inertia=[0.1, 0.2, 0.3])
    # Springs k along x at (0, ±a, 0): translation x at sqrt(2k/m), rotation about z at sqrt(2k a²/Izz).
    k, a = 1e6, 0.2
    for y in (-a, a):
        asm.spring_between("frame", "block", [0.0, y, 0.0], [1.0, 0.0, 0.0], k=k, d=0.0)
    for direction in ([0, 1, 0], [0, 0, 1]):
        asm.spring_between("frame", "block", [0.0, 0.0, 0.0], direction, k=k, d=0.0)
    for axis in range(2):  # hold rx, ry with rotational links
        asm.link(asm.coordinate("block", ("rx", "ry")[axis]), k=1e3, d=0.0)
    s = asm.structure()
    f = np.sort(modes(s).freq_hz)
    expected = np.sort(
        np.array([np.sqrt(2 * k / 10.0), np.sqrt(k / 10.0), np.sqrt(k / 10.0), np.sqrt(2 * k * a**2 / 0.3),
                  np.sqrt(1e3 / 0.1), np.sqrt(1e3 / 0.2)]) / (2 * np.pi)
    )
    assert_allclose(f, expected, rtol=1e-9)


def test_point_of_a_rigid_body_moves_with_its_rotation():
    asm = LinearAssembly()
    asm.rigid("b", mass=1.0, com=[0.0, 0.0, 0.0], inertia=[1.0, 1.0, 1.0])
    asm.point("tip", "b", [0.0, 0.5, 0.0])
    rz = asm.coordinate("b", "rz")
    # A small rotation θ about z moves the point at (0, 0.5, 0) by (-0.5 θ, 0, 0).
    assert_allclose(asm.structure().point("tip").matrix @ rz, [-0.5, 0.0, 0.0], atol=1e-15)


def test_fe_body_modal_damping_gives_each_elastic_mode_its_ratio():
    asm = LinearAssembly()
    steel = Material(E=2.1e11, rho=7850.0, nu=0.3)
    section = Section.rectangle(0.05, 0.08, nu=0.3)
    nodes = np.array([[0.0, 0.0, 0.0], [0.25, 0.0, 0.0], [0.5, 0.0, 0.0]])
    n_elastic = asm.fe_body("beam", nodes=nodes, elements=[(0, 1, section), (1, 2, section)], material=steel, zeta=0.2)
    assert n_elastic == 18 - 6
    m = modes(asm.structure())
    # Free-free: six rigid-body modes (zero roots), every elastic mode damped at exactly ζ = 0.2.
    assert m.n_rigid_body == 12
    elastic = m.freq_hz > 1.0
    assert_allclose(m.zeta[elastic], 0.2, rtol=1e-8)
