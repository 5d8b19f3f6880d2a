"""Regenerative chatter of the built-in cross slide (with its drives) in time vs its exact root."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

cross_slide_module = pytest.importorskip("chatterlab.models.cross_slide")

from chatterlab.process import characteristic_roots, lobes  # noqa: E402
from chatterlab.simulation import simulate_chatter  # noqa: E402


def test_grooving_above_the_lobe_grows_at_the_exact_root():
    # 1.5 s: the slow real root of the drives (about -1 1/s) must fade from the envelope fit
    cs = cross_slide_module.cross_slide()
    ss, cut = cs.system(), cs.cuts["grooving"]
    diagram = lobes(ss, cut, speed_rpm=(3000.0, 4000.0), n_speeds=101, point=cs.point)
    speed = diagram.speed_rpm_at_min
    b = 1.1 * float(diagram.envelope_at(speed))
    root = characteristic_roots(ss, cut, speed_rpm=speed, width_m=b, point=cs.point).roots[0]
    run = simulate_chatter(
        ss,
        cut,
        point=cs.point,
        speed_rpm=speed,
        width_m=b,
        feed_m=1e-4,
        duration_s=1.5,
        loss_of_contact=False,
        resolve_hz=2000.0,
        drives=cs.drives,
    )
    assert root.real > 0 and not run.stable
    assert_allclose(run.growth.growth_rate_per_s, root.real, rtol=0, atol=0.1)
    assert_allclose(run.growth.freq_hz, abs(root.imag) / (2 * np.pi), rtol=1e-3)
