"""Inputs shared by the web tests: the docs' measured FRF, a two-mode model, the page's form, the library's lobes."""

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
TOOL_FRF = ROOT / "examples" / "data" / "turning_tool_uu.csv"  # tool.u/tool.u of examples/turning_tool.toml
TWO_MODE_MODEL = ROOT / "examples" / "turning_tool.toml"
#: The page's defaults (src/chatterlab/web/static/index.html): C0 2000 N/mm², β 22.5°, 1000–8000 rpm.
FORM = {"--c0": "2000N/mm^2", "--beta": "22.5", "--speed-rpm": "1000:8000", "--speed-points": "2000"}
#: A milling form: a 3-tooth 20 mm cutter at half immersion, down milling (the page's defaults, typed otherwise).
MILLING_FORM = {
    "operation": "milling",
    "--kt": "600N/mm^2",
    "--kr": "200MPa",
    "--teeth": "3",
    "--diameter": "20mm",
    "--radial-depth": "10",
    "--mode": "",
    "--speed-rpm": "5000:30000",
    "--speed-points": "400",
}
#: The same cut as ``chatterlab lobes`` flags.
MILLING_FLAGS = [
    "--kt",
    "600N/mm^2",
    "--kr",
    "200MPa",
    "--teeth",
    "3",
    "--diameter",
    "20mm",
    "--radial-depth",
    "10",
    "--speed-rpm",
    "5000:30000",
    "--speed-points",
    "400",
]


def library_lobes(path, *, c0=2e9, beta_deg=22.5, speed_rpm=(1000.0, 8000.0), n_speeds=2000):
    """The lobes of a 1×1 FRF file as ``chatterlab lobes --frf FILE --c0 --beta`` computes them."""
    from chatterlab.io import read_frf
    from chatterlab.process import OrthogonalCut, lobes

    frf = read_frf(path)
    cut = OrthogonalCut.single(c0, factor=float(np.sin(np.radians(beta_deg))))
    return frf, cut, lobes(frf, cut, speed_rpm=speed_rpm, n_speeds=n_speeds, point=None)


def cli_error(args, capsys) -> str:
    """The one-line error of ``chatterlab lobes ARGS`` (exit 2), as the page shows it (no prefix)."""
    from chatterlab.cli import main

    assert main(["lobes", *args]) == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    return line.removeprefix("chatterlab lobes: error: ").removeprefix("argument ")


def cli_warnings(args) -> list[str]:
    """The warnings ``chatterlab lobes ARGS`` gives (exit 0), each as its one line."""
    import warnings

    from chatterlab.cli import main

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["lobes", *args]) == 0
    return [str(w.message) for w in caught]
