"""Exact sensitivities of b_lim (chatterlab.why.sensitivities) against closed forms and central
finite differences of the full b_lim,min (``process.lobes`` / ``process.b_lim_min``) of rebuilt models.

Tolerances: the exact values against closed forms to rtol 1e-6; against central differences with
a relative step of 1e-4 (truncation ~1e-8 relative, the refined minimum ~1e-10) to rtol 1e-5 and
atol 1e-6 on ∂ln b/∂ln p — a missing frequency-shift term or a wrong dZ/dp is off by far more.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Point, Structure
from chatterlab.errors import ModelError
from chatterlab.io import model_from_dict
from chatterlab.machine import Machine
from chatterlab.paths import get_path, set_path
from chatterlab.process import OrthogonalCut, b_lim_min, lobes
from chatterlab.why import sensitivities, what_if

STEP = 1e-4
C0 = 2e9


def _central(b_of, x: float) -> float:
    """∂ln b/∂ln p by central differences of ln b over ln p (relative step STEP)."""
    hi, lo = b_of(x * (1 + STEP)), b_of(x * (1 - STEP))
    return float(np.log(hi / lo) / np.log((1 + STEP) / (1 - STEP)))


# ----------------------------------------------------------------------------- SDOF, closed forms
@pytest.fixture(scope="module")
def sdof():
    return Machine(Structure.from_modal([500.0], [0.03], k=[2e7]), OrthogonalCut.single(C0))


def test_sdof_element_parameters_match_the_closed_form(sdof):
    # b_lim,min = 2kζ(1+ζ)/C0 with ζ = c/(2√(km)): at fixed c and m, ∂ln b/∂ln k = 1/2 − ζ/(2(1+ζ)),
    # ∂ln b/∂ln m = −1/2 − ζ/(2(1+ζ)), ∂ln b/∂ln c = 1 + ζ/(1+ζ), ∂ln b/∂ln C0 = −1.
    r = sensitivities(sdof)
    z = 0.03
    expected = {"mode1.k": 0.5 - z / (2 * (1 + z)), "mode1.m": -0.5 - z / (2 * (1 + z)), "mode1.c": 1 + z / (1 + z)}
    expected["cut.c0"] = -1.0
    for name, value in expected.items():
        assert_allclose(r.get(name).d_ln_b_d_ln_p, value, rtol=1e-6, err_msg=name)
    assert_allclose(r.b_lim_m, 2 * 2e7 * z * (1 + z) / C0, rtol=1e-9)
    assert_allclose(r.chatter_freq_hz, 500.0 * np.sqrt(1 + 2 * z), rtol=1e-6)
    k = r.get("mode1.k")
    assert_allclose(k.d_b_dp, k.d_ln_b_d_ln_p * r.b_lim_m / 2e7, rtol=1e-12)
    assert not r.switching


def test_tornado_shows_the_top_parameters(sdof):
    import matplotlib.pyplot as plt

    r = sensitivities(sdof)
    ax = r.plot(n=3)
    assert len(ax.patches) == 3
    assert [t.get_text() for t in ax.get_yticklabels()] == [p.name for p in r.parameters[:3]][::-1]
    assert_allclose([bar.get_width() for bar in ax.patches][::-1], [p.d_ln_b_d_ln_p for p in r.parameters[:3]])
    plt.close(ax.figure)


def test_modal_file_values_give_d_ln_b_d_ln_k_one():
    # In the model file's own parameters (f, ζ, k held in turn) b = 2kζ(1+ζ)/C0: ∂ln b/∂ln k = 1 exactly,
    # ∂ln b/∂ln ζ = 1 + ζ/(1+ζ), ∂ln b/∂ln f = 0.
    data = {
        "structure": {"kind": "modal", "directions": ["y"], "modes": [{"freq_hz": 500.0, "zeta": 0.03, "k": 2e7}]},
        "cut": {"c0": C0, "normal": [1.0], "force": [1.0]},
    }
    paths = ["structure.modes[0].k", "structure.modes[0].zeta", "structure.modes[0].freq_hz"]
    r = sensitivities(model_from_dict(data), paths=paths)
    got = [r.get(p).d_ln_b_d_ln_p for p in paths]
    assert_allclose(got, [1.0, 1 + 0.03 / 1.03, 0.0], rtol=1e-6, atol=1e-7)
    # Only the values asked for (the paper report's case): the same numbers, nothing else computed.
    only = sensitivities(model_from_dict(data), paths=paths, only_paths=True)
    assert sorted(q.name for q in only.parameters) == sorted(paths)
    for q in only.parameters:
        assert_allclose(
            [q.d_b_dp, q.d_ln_b_d_ln_p], [r.get(q.name).d_b_dp, r.get(q.name).d_ln_b_d_ln_p], rtol=0, atol=0
        )
    assert_allclose([only.b_lim_m, only.chatter_freq_hz], [r.b_lim_m, r.chatter_freq_hz], rtol=0, atol=0)


# ----------------------------------------------------------------------------- 2-DOF, lobes
def _two_mode(k2: float, zeta2: float = 0.04) -> Structure:
    return Structure.from_modal(
        [300.0, 800.0], [0.03, zeta2], k=[4e7, k2], mode_directions=[[1.0, 0.3], [0.4, 1.0]], directions=("x", "y")
    )


CUT_2D = OrthogonalCut(C0, np.array([1.0, 0.0]), np.array([0.8, 0.6]), ("x", "y"))


def test_two_mode_minimum_matches_central_differences_of_lobes():
    s = _two_mode(3e7)
    r = sensitivities(Machine(s, CUT_2D))

    def b_with(i: int, key: str, x: float) -> float:
        M, D, K = (np.array(a) for a in (s.M, s.D, s.K))
        {"m": M, "c": D, "k": K}[key][i, i] = x
        changed = Structure(M, D, K, s.dofs, dict(s.points))
        return lobes(changed, CUT_2D, speed_rpm=(2000.0, 6000.0), n_speeds=20).b_lim_min_m

    assert_allclose(r.b_lim_m, b_lim_min(s, CUT_2D), rtol=1e-10)
    for i in (0, 1):
        for key, matrix in (("m", s.M), ("c", s.D), ("k", s.K)):
            exact = r.get(f"mode{i + 1}.{key}").d_ln_b_d_ln_p
            fd = _central(lambda x, i=i, key=key: b_with(i, key, x), float(matrix[i, i]))
            assert_allclose(exact, fd, rtol=1e-5, atol=1e-6, err_msg=f"mode{i + 1}.{key}")


def test_envelope_at_a_speed_includes_the_frequency_shift():
    # On the envelope ω moves with p along the lobe (eq. 8): the exact value must match central
    # differences of the envelope itself, and the envelope must be lobes()' own at that speed.
    s = _two_mode(3e7)
    speed = 4100.0
    r = sensitivities(Machine(s, CUT_2D), speed_rpm=speed)
    d = lobes(s, CUT_2D, speed_rpm=np.array([speed - 1.0, speed, speed + 1.0]), n_lobes=30)
    # lobes() interpolates its lobes linearly between grid frequencies (3e-4 high here); this is the root.
    assert_allclose(r.b_lim_m, d.b_lim_envelope_m[np.searchsorted(d.speed_rpm, speed)], rtol=1e-3)

    def envelope(k1: float) -> float:
        K = np.array(s.K)
        K[0, 0] = k1
        changed = Machine(Structure(s.M, s.D, K, s.dofs, dict(s.points)), CUT_2D)
        return sensitivities(changed, speed_rpm=speed).b_lim_m

    exact = r.get("mode1.k").d_ln_b_d_ln_p
    assert_allclose(exact, _central(envelope, 4e7), rtol=1e-5, atol=1e-6)
    # The shift term matters here: the fixed-frequency part alone is far off.
    at_min = sensitivities(Machine(s, CUT_2D)).get("mode1.k").d_ln_b_d_ln_p
    assert abs(exact - at_min) > 0.05


def test_mode_switch_is_reported_with_the_competing_limits():
    # Mode 2's own lobe minimum 0.5 % above mode 1's: b_lim,min switches mode under a small change.
    base = sensitivities(Machine(_two_mode(3e7), CUT_2D))
    f_second = [c.chatter_freq_hz for c in base.competing]
    assert not base.switching and f_second == []
    # Tune k2 so that the mode-2 minimum is 1.005 × the mode-1 minimum (b ∝ k2 near mode 2, ζ2 held).
    k2 = 1.5e7
    for _ in range(3):
        wide = sensitivities(Machine(_two_mode(k2), CUT_2D), switch_tolerance=0.5)
        b = {point.chatter_freq_hz < 500.0: point.b_lim_m for point in (wide, *wide.competing)}
        k2 *= 1.005 * b[True] / b[False]
    tuned = Machine(_two_mode(k2), CUT_2D)
    r = sensitivities(tuned, switch_tolerance=0.02)
    assert r.switching and len(r.competing) == 1
    assert_allclose(r.competing[0].b_lim_m / r.b_lim_m, 1.005, rtol=2e-3)
    assert 700.0 < r.competing[0].chatter_freq_hz < 900.0 < 1000.0 and r.chatter_freq_hz < 400.0
    # The competing mode's own sensitivity is its own lobe minimum's (b2 ∝ k2 to first order there).
    assert r.competing[0].get("mode2.k").d_ln_b_d_ln_p > 0.3 > abs(r.get("mode2.k").d_ln_b_d_ln_p)
    assert not sensitivities(tuned, switch_tolerance=0.001).switching
    assert "may switch" in r.format()
    assert r.to_dict()["competing"][0]["chatter_freq_hz"] == r.competing[0].chatter_freq_hz


def test_bad_arguments_are_refused(sdof):
    with pytest.raises(ModelError, match="switch_tolerance"):
        sensitivities(sdof, switch_tolerance=1.5)
    with pytest.raises(ModelError, match="unknown parameter 'mode9.k'"):
        sensitivities(sdof).get("mode9.k")
    with pytest.raises(ModelError, match="no \\[cut\\]"):
        sensitivities(Machine(sdof.structure))
    undamped = Machine(Structure.from_modal([500.0], [0.0], k=[2e7]), OrthogonalCut.single(C0))
    with pytest.raises(ModelError, match="not stable without cutting"):
        sensitivities(undamped)
    with pytest.raises(ModelError, match="unknown parameter 'mode1.q'"):
        what_if(sdof, {"mode1.q": 1.0})
    with pytest.raises(ModelError, match="expected a finite number"):
        what_if(sdof, {"mode1.k": float("nan")})


def test_what_if_matches_the_closed_form(sdof):
    # k 2e7 → 2.2e7 at fixed m and c: exact b = 2kζ'(1+ζ')/C0 with ζ' = c/(2√(k'm)); first order b₀ + ∂b/∂k Δk.
    w = what_if(sdof, {"mode1.k": 2.2e7})
    m, c = float(sdof.structure.M[0, 0]), float(sdof.structure.D[0, 0])
    z = c / (2 * np.sqrt(2.2e7 * m))
    assert_allclose(w.b_lim_exact_m, 2 * 2.2e7 * z * (1 + z) / C0, rtol=1e-9)
    d_b = sensitivities(sdof).get("mode1.k").d_b_dp
    assert_allclose(w.b_lim_first_order_m, w.b_lim_before_m + d_b * 2e6, rtol=1e-12)
    assert abs(w.b_lim_first_order_m / w.b_lim_exact_m - 1) < 2e-3  # 10 % change: second order small
    assert "first order" in w.table() and w.to_dict()["changes"][0]["after"] == 2.2e7


# ----------------------------------------------------------------------------- a small assembly
ASSEMBLY = {
    "structure": {
        "kind": "assembly",
        "point": "tool",
        "bodies": [
            {"name": "base", "mass": 60.0, "com": [0.0, 0.0, 0.0], "inertia": [2.0, 2.5, 3.0]},
            {"name": "head", "mass": 8.0, "com": [0.0, 0.0, 0.2], "inertia": [0.06, 0.05, 0.04]},
        ],
        "connectors": [
            {
                "type": "bushing",
                "name": "mount",
                "body_a": "frame",
                "body_b": "base",
                "position": [0.0, 0.0, 0.0],
                "K": np.diag([3e8, 2e8, 4e8, 3e6, 3e6, 4e6]).tolist(),
                "D": np.diag([6e3, 5e3, 8e3, 60.0, 60.0, 80.0]).tolist(),
            },
            {
                "type": "spring",
                "name": "clamp_x",
                "body_a": "base",
                "body_b": "head",
                "position": [0.0, 0.0, 0.1],
                "direction": [1.0, 0.0, 0.0],
                "k": 6e7,
                "d": 900.0,
            },
        ],
        "joints": [
            {
                "type": "prismatic",
                "name": "slide",
                "body_a": "base",
                "body_b": "head",
                "position": [0.0, 0.0, 0.1],
                "axis": [1.0, 0.0, 0.0],
            },
        ],
        "points": {"tool": {"body": "head", "position": [0.05, 0.0, 0.25]}},
    },
    "cut": {"c0": C0, "beta_deg": 22.5, "normal": "u", "tangent": "w"},
}

# element parameter → the model-data value it is (changed through the file's own builder)
ASSEMBLY_PATHS = {
    "head.mass": "structure.bodies[1].mass",
    "base.mass": "structure.bodies[0].mass",
    "clamp_x.k": "structure.connectors[1].k",
    "clamp_x.d": "structure.connectors[1].d",
    "mount.K.x": "structure.connectors[0].K.0.0",
    "mount.D.z": "structure.connectors[0].D.2.2",
}


def test_assembly_matches_central_differences_of_rebuilt_models():
    machine = model_from_dict(ASSEMBLY)
    r = sensitivities(machine)
    assert_allclose(r.b_lim_m, b_lim_min(machine.structure, machine.cut), rtol=1e-10)
    for name, path in ASSEMBLY_PATHS.items():
        x = get_path(ASSEMBLY, path)

        def b_of(value, path=path):
            changed = model_from_dict(set_path(ASSEMBLY, {path: value}))
            return b_lim_min(changed.structure, changed.cut)

        p = r.get(name)
        assert p.method == "analytic" and p.value == x
        assert_allclose(p.d_ln_b_d_ln_p, _central(b_of, x), rtol=1e-5, atol=1e-6, err_msg=name)
    # The same values named as model-data paths go through matrix differences: the same numbers.
    by_path = sensitivities(machine, paths=list(ASSEMBLY_PATHS.values()))
    for name, path in ASSEMBLY_PATHS.items():
        assert_allclose(by_path.get(path).d_ln_b_d_ln_p, r.get(name).d_ln_b_d_ln_p, rtol=1e-5, atol=1e-7)
    assert {e.element for e in r.by_element()} >= {"head", "base", "mount", "clamp_x", "cut"}
    # The assembly itself (with the cut) gives the same numbers.
    direct = sensitivities(machine.assembly, cut=machine.cut)
    assert_allclose(direct.get("clamp_x.k").d_ln_b_d_ln_p, r.get("clamp_x.k").d_ln_b_d_ln_p, rtol=1e-12)
    with pytest.raises(ModelError, match="expected a Machine, Assembly or Structure, got str"):
        sensitivities("model.toml")


def test_matrices_model_scales_obey_the_exact_identities():
    # A non-diagonal M, D, K: the parameters are their scale factors.  Scaling all three by s scales
    # G_y by 1/s, so b_lim ∝ s: the three ∂ln b/∂ln p sum to 1.  Scaling K and D as (s², s) with M held
    # is the same structure in a time unit 1/s: G_y(ω) → G_y(ω/s)/s², b_lim,min ∝ s², so 2·K + D = 2.
    M = np.array([[3.0, 0.4], [0.4, 1.2]])
    K = 1e7 * np.array([[5.0, -2.0], [-2.0, 3.0]])
    D = 2e-5 * K + 0.5 * M
    tool = Point("tool", ("a", "b"), np.eye(2))
    s = Structure.from_matrices(M, D, K, dofs=("qa", "qb"), points={"tool": tool})
    cut = OrthogonalCut(C0, np.array([1.0, 0.0]), np.array([0.6, 0.8]), ("a", "b"))
    r = sensitivities(Machine(s, cut, point="tool"))
    m, d, k = (r.get(f"structure.{key}").d_ln_b_d_ln_p for key in "MDK")
    assert_allclose(m + d + k, 1.0, rtol=1e-9)
    assert_allclose(2 * k + d, 2.0, rtol=1e-9)
    assert r.get("structure.K").unit == "-" and r.get("structure.K").value == 1.0
