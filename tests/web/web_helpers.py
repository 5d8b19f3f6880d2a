"""Inputs shared by the web tests: the docs' measured FRF, a two-mode model, the page's form, the library's lobes."""

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
TOOL_FRF = ROOT / "examples" / "data" / "turning_tool_uu.csv"  # tool.u/tool.u of examples/turning_tool.toml
TWO_MODE_MODEL = ROOT / "examples" / "turning_tool.toml"
#: The page's defaults (src/chatterlab/web/static/index.html): C0 2000 N/mm², β 22.5°, 1000–8000 rpm.
FORM = {"--c0": "2000N/mm^2", "--beta": "22.5", "--speed-rpm": "1000:8000", "--speed-points": "2000"}


def library_lobes(path, *, c0=2e9, beta_deg=22.5, speed_rpm=(1000.0, 8000.0), n_speeds=2000):
    """The lobes of a 1×1 FRF file as ``chatterlab lobes --frf FILE --c0 --beta`` computes them."""
    from chatterlab.io import read_frf
    from chatterlab.process import OrthogonalCut, lobes

    frf = read_frf(path)
    cut = OrthogonalCut.single(c0, factor=float(np.sin(np.radians(beta_deg))))
    return frf, cut, lobes(frf, cut, speed_rpm=speed_rpm, n_speeds=n_speeds, point=None)
