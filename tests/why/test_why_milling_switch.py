"""``why`` of a milling cut: competing ZOA minima (mode switches), coupled feed drives and ``what_if``.

References: a_lim,min of :func:`chatterlab.process.milling.zoa_lobes` (also of the coupled state
space), each branch's own maximum of Re μ from an independent FRF evaluation, and central
differences of both.
"""

import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import optimize

from chatterlab.cli import main
from chatterlab.dynamics import Structure, frf
from chatterlab.io import model_from_dict
from chatterlab.process import MillingCut, MillingTool
from chatterlab.process.milling import zoa_lobes
from chatterlab.why import what_if, why

CUT = MillingCut(MillingTool(3, 0.02), kt=6e8, kr=2e8, radial_depth=0.01, mode="down")
K_X = 6.8e6  # N/m: the x mode's lobe minimum (512 Hz) within 2 % of the y mode's (710 Hz)


def tool(k_x=K_X, c_y=None):
    s = Structure.from_modal(
        [520.0, 690.0], [0.025, 0.03], k=[1.8e7, 1.8e7], mode_directions=[[1.0, 0.0], [0.0, 1.0]], directions=("x", "y")
    )
    M, D, K = s.M.copy(), s.D.copy(), s.K.copy()
    K[0, 0], M[0, 0], D[0, 0] = k_x, k_x / (2 * np.pi * 520.0) ** 2, 2 * 0.025 * k_x / (2 * np.pi * 520.0)
    if c_y is not None:
        D[1, 1] = c_y
    return Structure(M, D, K, s.dofs, dict(s.points))


def branch_limit(structure, f0_hz):
    """1/(2 max Re μ) of the eigenvalue branch of A0·G whose maximum lies near f0 (FRF by frf())."""
    a0 = CUT.mean_directional_matrix()

    def minus_re(f):
        g = frf(structure, [f], outputs=["tool.x", "tool.y"], inputs=["tool.x", "tool.y"]).values[:, :, 0]
        return -float(np.max(np.linalg.eigvals(a0 @ g).real))

    fit = optimize.minimize_scalar(
        minus_re, bounds=(0.99 * f0_hz, 1.01 * f0_hz), method="bounded", options={"xatol": 1e-10 * f0_hz}
    )
    return -1.0 / (2 * fit.fun)


@pytest.fixture(scope="module")
def switching():
    return why(tool(), cut=CUT)


def test_a_competing_zoa_minimum_is_reported_with_its_own_limit(switching):
    sens = switching.sensitivity
    assert sens.switching and len(sens.competing) == 1
    other = sens.competing[0]
    assert_allclose(
        sens.b_lim_m, zoa_lobes(tool(), CUT, speed_rpm=(1e3, 1e5), n_speeds=16, n_lobes=0).b_lim_min_m, rtol=1e-9
    )
    assert_allclose(sens.chatter_freq_hz, 710.4, rtol=1e-3)
    assert_allclose(other.chatter_freq_hz, 512.0, rtol=2e-3)
    assert_allclose(other.b_lim_m, branch_limit(tool(), other.chatter_freq_hz), rtol=1e-8)
    assert sens.b_lim_m < other.b_lim_m <= 1.02 * sens.b_lim_m
    # its own sensitivity to the x mode's stiffness: a central difference of that branch's limit
    p = other.get("mode1.k")
    h = 1e-4 * K_X

    def limit(k):
        base = tool()
        K = base.K.copy()
        K[0, 0] = k
        return branch_limit(Structure(base.M, base.D, K, base.dofs, dict(base.points)), other.chatter_freq_hz)

    assert_allclose(p.d_b_dp, (limit(K_X + h) - limit(K_X - h)) / (2 * h), rtol=1e-4)
    assert "limiting mode may switch: 511.78 Hz has a_lim 8.832 mm (+0.43 %" in sens.format()
    assert not why(tool(k_x=1.2e7), cut=CUT).sensitivity.switching


def lobe_limit(structure, speed_rpm, lobe, f0_hz, mu0):
    """a_lim (m) and f (Hz) where lobe k of the branch of μ0 passes through the speed (FRF by frf(), Brent)."""
    a0 = CUT.mean_directional_matrix()

    def mu(f):
        g = frf(structure, [f], outputs=["tool.x", "tool.y"], inputs=["tool.x", "tool.y"]).values[:, :, 0]
        both = np.linalg.eigvals(a0 @ g)
        return both[np.argmin(np.abs(both - mu0))]

    def phase(f):
        return 60 * f / (speed_rpm * 3) - lobe - (np.pi + 2 * np.angle(mu(f))) / (2 * np.pi)

    f = optimize.brentq(phase, 0.995 * f0_hz, 1.005 * f0_hz, xtol=1e-13 * f0_hz, rtol=1e-15)
    return 1 / (2 * mu(f).real), f


def test_a_competing_lobe_at_a_speed_is_reported_with_its_own_limit():
    speed = 16640.0  # the y mode's lobe 0 limits, the x mode's lobe 0 is 0.4 % above it
    sens = why(tool(), cut=CUT, speed_rpm=speed).sensitivity
    assert_allclose(sens.b_lim_m, zoa_lobes(tool(), CUT, speed_rpm=[speed]).b_lim_envelope_m[0], rtol=5e-4)
    assert len(sens.competing) == 1
    other = sens.competing[0]
    mu0 = 1 / (2 * other.b_lim_m) + 0j
    a, f = lobe_limit(tool(), speed, other.lobe, other.chatter_freq_hz, mu0)
    assert other.lobe == 0 and other.speed_rpm == speed
    assert_allclose([other.b_lim_m, other.chatter_freq_hz], [a, f], rtol=1e-9)
    assert sens.b_lim_m < other.b_lim_m <= 1.02 * sens.b_lim_m
    # its own sensitivity on the lobe (the frequency's shift along it included)
    p = other.get("mode1.k")
    h = 1e-5 * K_X

    def limit(k):
        base = tool()
        K = base.K.copy()
        K[0, 0] = k
        changed = Structure(base.M, base.D, K, base.dofs, dict(base.points))
        return lobe_limit(changed, speed, other.lobe, other.chatter_freq_hz, mu0)[0]

    assert_allclose(p.d_b_dp, (limit(K_X + h) - limit(K_X - h)) / (2 * h), rtol=1e-4)


def test_what_if_across_the_switch_shows_first_order_and_exact(switching):
    sens = switching.sensitivity
    c_y = sens.get("mode2.c").value
    result = what_if(tool(), {"mode2.c": 1.2 * c_y}, cut=CUT, sensitivity=sens)
    exact = zoa_lobes(tool(c_y=1.2 * c_y), CUT, speed_rpm=(1e3, 1e5), n_speeds=16, n_lobes=0).b_lim_min_m
    assert_allclose(result.b_lim_exact_m, exact, rtol=1e-9)
    # the x mode's branch takes over: the exact limit is that branch's own first-order prediction
    other = sens.competing[0]
    assert_allclose(result.b_lim_exact_m, other.b_lim_m + other.get("mode2.c").d_b_dp * 0.2 * c_y, rtol=5e-3)
    assert_allclose(result.chatter_freq_hz_after, sens.competing[0].chatter_freq_hz, rtol=1e-3)
    assert result.b_lim_first_order_m > 1.1 * result.b_lim_exact_m
    assert "a_lim,min" in result.table()
    # a small change stays on the branch: first order and exact agree to second order
    small = what_if(tool(), {"mode2.c": 1.001 * c_y, "cut.kt": 6.006e8}, cut=CUT, sensitivity=sens)
    change = small.b_lim_exact_m - small.b_lim_before_m
    assert_allclose(small.b_lim_first_order_m - small.b_lim_before_m, change, rtol=5e-3)


EXAMPLE = Path(__file__).parents[2] / "examples" / "screw_axis.toml"
MILLING = {"kind": "milling", "directions": ["w", "u"], "teeth": 2, "diameter": 0.02}
MILLING |= {"kt": 6e8, "kr": 2e8, "radial_depth": 0.01, "mode": "down"}


def screw_axis(carriage_mass=None):
    data = tomllib.loads(EXAMPLE.read_text(encoding="utf-8"))
    data["cut"] = MILLING
    if carriage_mass is not None:
        data["structure"]["bodies"][0]["mass"] = carriage_mass
    return model_from_dict(data, base_dir=EXAMPLE.parent)


def zoa_min(system, cut):
    return zoa_lobes(system, cut, speed_rpm=(1e3, 1e5), n_speeds=16, n_lobes=0, point="tool").b_lim_min_m


@pytest.mark.filterwarnings("ignore:frf. the modal superposition is inaccurate:UserWarning")
def test_milling_with_coupled_feed_drives():
    machine = screw_axis()
    assert machine.drives
    result = why(machine)
    assert "drives W" in result.format()
    assert_allclose(result.limiting.b_lim_m, zoa_min(machine.system(), machine.cut), rtol=1e-9)
    sens = result.sensitivity
    drive = [p for p in sens.parameters if p.element == "drive.W"]
    assert {"drive.W.speed.K", "drive.W.motor.K_T", "drive.W.lead_m"} <= {p.name for p in drive}
    assert all(p.method == "matrix difference" for p in drive)
    # a structural parameter through the coupled state space: central difference of the coupled ZOA limit
    p = sens.get("carriage.mass")
    h = 1e-4 * p.value
    plus, minus = (screw_axis(p.value + s) for s in (h, -h))
    reference = (zoa_min(plus.system(), plus.cut) - zoa_min(minus.system(), minus.cut)) / (2 * h)
    assert_allclose(p.d_b_dp, reference, rtol=1e-3)
    # what-if of a drive gain: exact and first order agree (the gain barely moves the limit at 914 Hz)
    gain = sens.get("drive.W.speed.K")
    changed = what_if(machine, {"drive.W.speed.K": 2 * gain.value}, sensitivity=sens)
    assert_allclose(changed.b_lim_exact_m, changed.b_lim_first_order_m, rtol=1e-6)
    m2 = replace(
        machine,
        drives=tuple(
            replace(d, cascade=replace(d.cascade, speed=replace(d.cascade.speed, K=2 * gain.value)))
            for d in machine.drives
        ),
    )
    assert_allclose(changed.b_lim_exact_m, zoa_min(m2.system(), m2.cut), rtol=1e-9)


def test_cli_what_if_for_milling(tmp_path, capsys):
    from milling_models import DOCS_TOOL

    model = tmp_path / "mill.toml"
    model.write_text(DOCS_TOOL, encoding="utf-8")
    assert main(["why", "--model", str(model), "--top", "2", "--what-if", "cut.kt=6.6e8"]) == 0
    out = capsys.readouterr().out
    machine = model_from_dict(tomllib.loads(DOCS_TOOL))
    exact = zoa_min(machine.structure, replace(machine.cut, kt=6.6e8))
    assert f"exact {1e3 * exact:.4g} mm ({100 * (exact / 6.649e-3 - 1):+.2f} %)" in out
    assert "a_lim,min: 6.649 mm -> first order 6.376 mm (-4.10 %), exact 6.389 mm (-3.91 %)" in out
    assert main(["why", "--model", str(model), "--what-if", "tool.mass=3"]) == 2
    assert (
        "error: --what-if: 'tool.mass' is not a parameter of the milling cut's sensitivities" in capsys.readouterr().err
    )
