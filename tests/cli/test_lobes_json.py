"""``lobes --json`` holds the envelope and the lobes as drawn; ``--json-full`` every lobe point."""

import json

import numpy as np
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import FRF
from chatterlab.io import write_frf


def test_json_full_writes_every_lobe_point_and_json_the_drawn_ones(tmp_path):
    f = np.linspace(1.0, 1500.0, 6000)
    r = f / 500.0
    rng = np.random.default_rng(0)
    g = (1 + 0.01 * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size))) / (2e7 * (1 - r**2 + 0.06j * r))
    csv = tmp_path / "noisy.csv"
    write_frf(csv, FRF(f, g[None, None, :]))
    drawn, full = tmp_path / "drawn.json", tmp_path / "full.json"
    base = ["lobes", "--frf", str(csv), "--c0", "1e9", "--speed-rpm", "3000:12000"]
    assert main([*base, "--json", str(drawn)]) == 0
    assert main([*base, "--json", str(full), "--json-full"]) == 0
    a, b = json.loads(drawn.read_text()), json.loads(full.read_text())
    assert a["b_lim_min_m"] == b["b_lim_min_m"]
    assert a["b_lim_envelope_m"] == b["b_lim_envelope_m"]
    assert b["lobes_drawn"] is None and a["lobes_drawn"]["tolerance"] == 2e-3
    assert a["axial_depth"] is False and b["axial_depth"] is False  # a turning width b_lim
    # Full: each branch holds every frequency of its run (consecutive samples of the file).
    for lobe in b["lobes"]:
        i = np.searchsorted(f, lobe["chatter_freq_hz"][0])
        assert_allclose(lobe["chatter_freq_hz"], f[i : i + len(lobe["chatter_freq_hz"])], rtol=1e-12)
    n_full = sum(len(lobe["b_lim_m"]) for lobe in b["lobes"])
    n_drawn = sum(len(lobe["b_lim_m"]) for lobe in a["lobes"])
    assert n_drawn < n_full / 4
    assert drawn.stat().st_size < full.stat().st_size / 4
