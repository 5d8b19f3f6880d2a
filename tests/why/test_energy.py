"""The energy split of the chatter vibration: hand-derived two-mass case, totals, the energy balance."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut
from chatterlab.why import why

AMPLITUDE_M = 1e-6  # the split's vibration has this amplitude at the tool along n


def test_two_springs_in_series_share_the_modal_strain_energy_as_derived_by_hand(two_mass, two_mass_parameters):
    # frame —k1— m1 —k2— m2 (tool).  Undamped modes: m1 m2 ω⁴ − (m1 k2 + m2 (k1 + k2)) ω² + k1 k2 = 0;
    # with the tool at φ2 = 1: φ1 = k2 / (k1 + k2 − m1 ω²).  D = βK keeps the modes real, so over a
    # cycle at ω_c: V_i = ¼ k_i Δ_i², T_i = ¼ ω_c² m_i φ_i², W_i = π ω_c β k_i Δ_i² (Δ: spring stretch).
    m1, m2, k1, k2, beta = two_mass_parameters
    a, b, c = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    w2 = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)  # the low mode, which limits
    phi1 = k2 / (k1 + k2 - m1 * w2)
    result = why(two_mass)
    e = result.energy
    w = 2 * np.pi * result.limiting.chatter_freq_hz
    assert_allclose(result.limiting.freq_hz[result.limiting.index], np.sqrt(w2) / (2 * np.pi), rtol=1e-10)
    assert e.basis == "elements" and e.names == ("base", "head", "k1", "k2")
    stretch = AMPLITUDE_M * np.array([phi1, 1.0 - phi1])
    assert_allclose(e.strain_j, [0.0, 0.0, 0.25 * k1 * stretch[0] ** 2, 0.25 * k2 * stretch[1] ** 2], rtol=1e-9)
    assert_allclose(
        e.kinetic_j, [0.25 * w**2 * m1 * (AMPLITUDE_M * phi1) ** 2, 0.25 * w**2 * m2 * AMPLITUDE_M**2, 0, 0], rtol=1e-9
    )
    assert_allclose(e.dissipation_j[2:], np.pi * w * beta * np.array([k1, k2]) * stretch**2, rtol=1e-9)
    # Soft k2 in series with stiff k1: the ratio of strain energies is the inverse of a static
    # series pair's (k2/k1) corrected by the base's inertia — here as derived above.
    assert_allclose(e.strain_j[2] / e.strain_j[3], k1 * phi1**2 / (k2 * (1 - phi1) ** 2), rtol=1e-9)


def test_the_forced_vibration_of_the_two_masses_is_their_receptance_column(two_mass, two_mass_parameters):
    m1, m2, k1, k2, beta = two_mass_parameters
    result = why(two_mass, vibration="forced")
    w = 2 * np.pi * result.limiting.chatter_freq_hz
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    Z = K - w**2 * np.diag([m1, m2]) + 1j * w * beta * K
    column = np.linalg.solve(Z, [0.0, 1.0])
    q = AMPLITUDE_M * column / column[1]
    stretch = np.array([q[0], q[1] - q[0]])
    assert_allclose(result.energy.strain_j[2:], 0.25 * np.array([k1, k2]) * np.abs(stretch) ** 2, rtol=1e-9)
    assert_allclose(result.energy.input_j, result.energy.dissipation_j.sum(), rtol=1e-10)


def test_entries_sum_to_the_totals_of_the_cross_slide_with_drives(cross_slide_machine):
    result = why(cross_slide_machine)
    e, lm = result.energy, result.limiting
    s = cross_slide_machine.structure
    q = AMPLITUDE_M * lm.shapes[:, lm.index]
    w = 2 * np.pi * lm.chatter_freq_hz
    mech = np.array([k != "drive" for k in e.kinds])
    assert sorted(np.array(e.names)[~mech]) == ["U", "W"]
    assert_allclose(e.kinetic_j.sum(), 0.25 * w**2 * np.real(q.conj() @ s.M @ q), rtol=1e-10)
    assert_allclose(e.strain_j[mech].sum(), 0.25 * np.real(q.conj() @ s.K @ q), rtol=1e-10)
    assert_allclose(e.dissipation_j[mech].sum(), np.pi * w * np.real(q.conj() @ s.D @ q), rtol=1e-10)
    groups = e.grouped()
    assert_allclose(groups.strain_j.sum(), e.strain_j.sum(), rtol=1e-12)
    assert_allclose(groups.share("strain").sum(), 1.0, rtol=1e-12)
    assert groups.names[groups.top("strain", 1)[0]] == "tool_holder"


def test_forced_chatter_vibration_balances_the_cuts_work_with_the_dissipation_drives_included(cross_slide_machine):
    # At b_lim the regenerative force feeds in, per cycle, what the dampers and the drives take out.
    e = why(cross_slide_machine, vibration="forced").energy
    drives = np.array([k == "drive" for k in e.kinds])
    assert e.share("dissipation")[drives].sum() > 1e-7  # the balance below would see them missing
    assert_allclose(e.input_j, e.dissipation_j.sum(), rtol=1e-10)


def test_a_modal_model_is_split_per_mode():
    # Decoupled modes: q_r = F/(k_r (1 − r² + 2jζ_r r)) under the cut's force; V_r = ¼ k_r |q_r|².
    f, zeta, k = np.array([500.0, 800.0]), np.array([0.03, 0.02]), np.array([2e7, 1e7])
    result = why(Structure.from_modal(f, zeta, k=k), cut=OrthogonalCut.single(2e9), vibration="forced")
    r = result.limiting.chatter_freq_hz / f
    q = 1.0 / (k * (1 - r**2 + 2j * zeta * r))
    q *= AMPLITUDE_M / q.sum()  # the tool moves by the sum of the modal coordinates
    assert result.energy.basis == "dofs" and "per DOF" in result.energy.note
    assert_allclose(result.energy.strain_j, 0.25 * k * np.abs(q) ** 2, rtol=1e-9)


def test_a_bare_state_space_has_no_energy_split_and_says_so(two_mass):
    system = two_mass.structure.to_state_space()
    result = why(system, cut=two_mass.cut)
    assert result.energy is None and "no mass or stiffness matrices" in result.energy_note
    assert result.to_dict()["energy"] is None


def test_an_unknown_vibration_is_refused(two_mass):
    with pytest.raises(ModelError, match=r"vibration: expected 'mode' or 'forced', got 'static'"):
        why(two_mass, vibration="static")


def test_the_cross_slide_without_drives_is_split_over_the_elements_on_its_held_rotor_dofs(cross_slide_machine):
    # system(with_drive=False) holds the rotors: the element matrices are taken on the remaining DOFs.
    result = why(cross_slide_machine, with_drive=False)
    e, lm = result.energy, result.limiting
    locked = cross_slide_machine.system(with_drive=False)
    assert e.basis == "elements" and "drive" not in e.kinds and lm.coordinates == locked.dofs
    q = AMPLITUDE_M * lm.shapes[:, lm.index]
    assert_allclose(e.strain_j.sum(), 0.25 * np.real(q.conj() @ locked.K @ q), rtol=1e-10)


def test_a_matrices_model_is_split_per_dof_summing_to_the_totals(two_mass):
    # The two-mass structure alone (no assembly): K is not diagonal, the per-DOF split still sums up.
    result = why(two_mass.structure, cut=two_mass.cut)
    e, lm = result.energy, result.limiting
    q = AMPLITUDE_M * lm.shapes[:, lm.index]
    w = 2 * np.pi * lm.chatter_freq_hz
    assert e.basis == "dofs" and e.names == ("base.x", "head.x")
    assert_allclose(e.strain_j.sum(), 0.25 * np.real(q.conj() @ two_mass.structure.K @ q), rtol=1e-12)
    assert_allclose(e.kinetic_j, 0.25 * w**2 * np.diag(two_mass.structure.M) * np.abs(q) ** 2, rtol=1e-12)


def test_the_result_is_json_and_draws_its_figures(two_mass, tmp_path):
    result = why(two_mass)
    text = json.dumps(result.to_dict(), allow_nan=False)
    assert json.loads(text)["energy_by_group"]["entries"][2]["name"] == "k1"
    written = result.plot(tmp_path / "figures")
    assert [p.name for p in written] == ["mode_shape.png", "energy.png", "sensitivity.png"]
    assert all(p.stat().st_size > 1000 for p in written)
    assert "\n" not in repr(result) and "array(" not in repr(result)
