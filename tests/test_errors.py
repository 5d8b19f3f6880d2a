"""The one rule for error classes (docs/conventions.md, "Errors"), walked through every package.

A bad argument of a computing package (dynamics, fe, mechanics, drive, process, simulation,
identification) is a ``ModelError`` that names the argument; what a user wrote — a model or study
file, an option of a reader, a parameter path — is a ``ConfigError``; a broken data file is a
``DataFormatError``.  All are ``ValueError``s.
"""

import ast
from pathlib import Path

import numpy as np
import pytest

import chatterlab
from chatterlab.drive import PI, PMSM
from chatterlab.dynamics import FRF, Point, Structure, frf, modes
from chatterlab.errors import ChatterlabError, ConfigError, DataFormatError, ModelError
from chatterlab.fe import Material, beam
from chatterlab.identification import ModeTarget, StabilizationCriteria, fit_modes, update_model
from chatterlab.identification.updating import pair_modes
from chatterlab.io import load_frf, model_from_dict
from chatterlab.mechanics import RigidBody
from chatterlab.paths import set_path
from chatterlab.process import OrthogonalCut, b_lim_min, lobes
from chatterlab.simulation import chirp, simulate
from chatterlab.studies import Sweep


def sdof() -> Structure:
    return Structure.from_modal([100.0], [0.02], k=[1e7])


def sdof_frf() -> FRF:
    return frf(sdof(), np.linspace(50.0, 150.0, 201))


# (package, call, message start): every call passes one bad argument of a public function.
MODEL_ERRORS = [
    (
        "dynamics",
        lambda: Structure(np.eye(2), np.zeros((2, 2)), np.array([[2.0, 1.0], [0.0, 2.0]])),
        "K: not symmetric",
    ),
    ("dynamics", lambda: Point("tool", ("u", "u"), np.eye(2)), "point 'tool': directions must be unique"),
    ("dynamics", lambda: frf(sdof(), [[1.0, 2.0]]), "freq_hz"),
    ("fe", lambda: Material(E=-2.1e11, rho=7850.0, nu=0.3), "E"),
    ("fe", lambda: beam([[0.0, 0.0, 0.0]], section=None, material=None), "nodes_xyz"),
    ("mechanics", lambda: RigidBody("slide", -5.0, np.zeros(3), np.eye(3)), "body 'slide' mass"),
    ("drive", lambda: PI(-1.0, 0.01), "PI.K"),
    ("drive", lambda: PMSM(R_s=0.0, L_s=1e-3, K_E=0.1, K_T=0.1, p_p=4), "PMSM.R_s"),
    ("process", lambda: OrthogonalCut.single(-2e9), "c0"),
    ("process", lambda: lobes(sdof(), OrthogonalCut.single(2e9), speed_rpm=(-100.0, 100.0), n_speeds=5), "speed_rpm"),
    ("process", lambda: b_lim_min(sdof(), 2e9), "cut"),
    ("simulation", lambda: chirp(50.0, -400.0, 1.0), "rate_hz_per_s"),
    ("simulation", lambda: simulate(sdof(), duration_s=-1.0, dt_s=1e-4), "duration_s"),
    ("identification", lambda: fit_modes(sdof_frf(), n_modes=0), "n_modes"),
    ("identification", lambda: fit_modes(sdof_frf(), residuals=True), "residuals"),
    ("identification", lambda: StabilizationCriteria(n_stable=0), "criteria.n_stable"),
    ("identification", lambda: ModeTarget(100.0, shape=[1.0, 2.0], shape_channels=("tool.y",)), "target"),
    ("identification", lambda: update_model(lambda values: sdof(), [], [ModeTarget(100.0)]), "parameters"),
    ("identification", lambda: pair_modes(sdof(), [ModeTarget(100.0)], pairing="closest"), "pairing"),
    ("identification", lambda: fit_modes(sdof_frf()).driving_point("tool.u"), "channel"),
]


@pytest.mark.parametrize("package, call, start", MODEL_ERRORS, ids=[f"{p}: {s}" for p, _, s in MODEL_ERRORS])
def test_a_bad_argument_of_a_computing_package_is_a_model_error(package, call, start):
    with pytest.raises(ModelError, match=f"^{start}") as caught:
        call()
    assert type(caught.value) is ModelError  # not a ConfigError or another subclass in disguise


def test_what_a_user_wrote_is_a_config_error_and_a_broken_data_file_a_data_format_error(tmp_path):
    with pytest.raises(ConfigError, match=r"^parameter path 'structure\.masses': structure has no key 'masses'"):
        set_path({"structure": {}}, {"structure.masses": 1.0})
    with pytest.raises(ConfigError, match="^<data>: "):
        model_from_dict({"structure": 3}, source="<data>")
    with pytest.raises(ConfigError, match="^study.toml: "):
        Sweep.from_dict({}, source="study.toml")
    bad = tmp_path / "meas.csv"
    bad.write_text("freq_hz,re,im\n10,1,oops\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="^form: expected one of"):
        load_frf(bad, form="compliance")
    with pytest.raises(DataFormatError, match="meas.csv"):
        load_frf(bad)


def test_every_class_is_caught_as_a_value_error():
    for cls in (ModelError, ConfigError, DataFormatError):
        assert issubclass(cls, ChatterlabError) and issubclass(cls, ValueError)
    with pytest.raises(ValueError):
        fit_modes(sdof_frf(), n_modes=0)
    assert len(modes(sdof())) == 1  # the fixtures above are valid models: only the bad argument fails


COMPUTING_PACKAGES = ("dynamics", "fe", "mechanics", "drive", "process", "simulation", "identification")


def test_no_computing_package_raises_a_config_error_outside_its_model_file_reader():
    # The rule, for every raise and not only the calls above: a computing package's own checks are
    # ModelErrors; only its reader of model-file tables (model_file.py) speaks of what a user wrote.
    root = Path(chatterlab.__file__).parent
    found = []
    for package in COMPUTING_PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            if path.name == "model_file.py":
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Raise) and node.exc is not None:
                    call = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                    if isinstance(call, ast.Name) and call.id == "ConfigError":
                        found.append(f"{path.relative_to(root)}:{node.lineno}")
    assert not found, "ConfigError raised for an argument of a computing package: " + ", ".join(found)
