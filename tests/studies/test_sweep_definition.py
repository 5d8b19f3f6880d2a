"""Study definitions: parameter paths, grids, seeded distributions, validation messages, hashes."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.errors import ConfigError
from chatterlab.studies import Sweep, get_path, parse_path, set_path

GRID = """
[study]
model = "sdof_model.toml"
combination = "grid"
[[parameters]]
path = "structure.modes[0].zeta"
values = [0.01, 0.02]
[[parameters]]
path = "cut.c0"
linspace = [1e9, 3e9, 3]
[record]
outputs = ["b_lim_min"]
speed_rpm = [1000, 5000, 5]
"""

MONTE_CARLO = """
[study]
model = "sdof_model.toml"
combination = "monte_carlo"
samples = 20000
seed = {seed}
[[parameters]]
path = "structure.modes[0].zeta"
distribution = "lognormal"
median = 0.03
sigma = 0.2
[[parameters]]
path = "cut.c0"
distribution = "normal"
mean = 2e9
std = 1e8
[[parameters]]
path = "structure.modes[0].k"
distribution = "uniform"
low = 1e7
high = 3e7
[record]
outputs = ["natural_freq_hz"]
"""


def test_paths_parse_get_and_set_without_touching_the_original():
    data = {"structure": {"modes": [{"zeta": 0.03}, {"zeta": 0.05}]}, "cut": {"c0": 2e9}, "v": [1.0, 2.0]}
    assert parse_path("structure.modes[1].zeta") == ("structure", "modes", 1, "zeta")
    assert parse_path("v[1]") == ("v", 1)
    assert get_path(data, "structure.modes[1].zeta") == 0.05
    changed = set_path(data, {"structure.modes[1].zeta": 0.1, "v[0]": 3.0, "cut.c0": 1e9})
    assert changed["structure"]["modes"][1]["zeta"] == 0.1 and changed["v"] == [3.0, 2.0]
    assert data["structure"]["modes"][1]["zeta"] == 0.05 and data["v"] == [1.0, 2.0] and data["cut"]["c0"] == 2e9


@pytest.mark.parametrize(
    "path, message",
    [
        ("structure.modes[2].zeta", r"has 2 entries, no index 2"),
        ("structure.mode[0].zeta", r"structure has no key 'mode'"),
        ("cut", r"expected a number in the model"),
        ("cut..c0", r"bad part ''"),
        ("cut.c0[0]", r"cut.c0 is not a list"),
    ],
)
def test_bad_paths_name_the_step(path, message):
    data = {"structure": {"modes": [{"zeta": 0.03}, {"zeta": 0.05}]}, "cut": {"c0": 2e9}}
    with pytest.raises(ConfigError, match=message):
        get_path(data, path)


def test_full_factorial_grid_in_c_order(write_study):
    sweep = Sweep.from_toml(write_study(GRID))
    expected = [[z, c] for z in (0.01, 0.02) for c in (1e9, 2e9, 3e9)]
    assert_allclose(sweep.points(), expected, rtol=0, atol=0)
    assert sweep.paths == ("structure.modes[0].zeta", "cut.c0")
    assert [p.base for p in sweep.parameters] == [0.03, 2e9]
    point = sweep.model_data_at(sweep.points()[4])
    assert point["structure"]["modes"][0]["zeta"] == 0.02 and point["cut"]["c0"] == 2e9
    assert sweep.model_data["structure"]["modes"][0]["zeta"] == 0.03


def test_one_at_a_time_holds_the_others_at_base(write_study):
    text = GRID.replace('"grid"', '"one_at_a_time"').replace("linspace = [1e9, 3e9, 3]", "logspace = [1e9, 4e9, 3]")
    sweep = Sweep.from_toml(write_study(text))
    expected = [[0.01, 2e9], [0.02, 2e9], [0.03, 1e9], [0.03, 2e9], [0.03, 4e9]]
    assert_allclose(sweep.points(), expected, rtol=1e-15)


def test_seeds_reproduce_and_distributions_have_their_laws(write_study):
    a = Sweep.from_toml(write_study(MONTE_CARLO.format(seed=7), "a.toml")).points()
    b = Sweep.from_toml(write_study(MONTE_CARLO.format(seed=7), "b.toml")).points()
    c = Sweep.from_toml(write_study(MONTE_CARLO.format(seed=8), "c.toml")).points()
    assert_array_equal(a, b)
    assert not np.allclose(a, c)
    zeta, c0, k = a.T
    # 20000 samples: sampling errors of ~1 % (3 standard errors) at most
    assert_allclose(np.median(zeta), 0.03, rtol=0.01)
    assert_allclose(np.std(np.log(zeta)), 0.2, rtol=0.03)
    assert_allclose([np.mean(c0), np.std(c0)], [2e9, 1e8], rtol=0.03)
    assert 1e7 <= k.min() and k.max() <= 3e7
    assert_allclose(np.mean(k), 2e7, rtol=0.01)


def test_hash_follows_the_definition_and_the_model(write_study, tmp_path):
    s1 = Sweep.from_toml(write_study(GRID, "a.toml"))
    s2 = Sweep.from_toml(write_study(GRID.replace("[study]", '[study]\nname = "renamed"'), "b.toml"))
    s3 = Sweep.from_toml(write_study(GRID.replace("0.02]", "0.025]"), "c.toml"))
    assert s1.study_hash == s2.study_hash  # the name does not change the results
    assert s1.study_hash != s3.study_hash
    model = tmp_path / "sdof_model.toml"
    model.write_text(model.read_text().replace("k = 2.0e7", "k = 3.0e7"))
    s4 = Sweep.from_toml(write_study(GRID, "d.toml"))
    assert s4.model_hash != s1.model_hash and s4.study_hash != s1.study_hash


@pytest.mark.parametrize(
    "change, message",
    [
        (
            ('"grid"', '"random"'),
            r"study.toml: \[study\].combination: expected one of \['grid', 'one_at_a_time', 'monte_carlo'\], got 'random'",
        ),
        (
            ('"sdof_model.toml"', '"nowhere.toml"'),
            r"study.toml: \[study\].model: model file .*nowhere.toml' does not exist",
        ),
        (
            ('"sdof_model.toml"', '"no_such_builtin"'),
            r"\[study\].model: 'no_such_builtin' is neither a .toml file nor a built-in",
        ),
        (
            ("modes[0].zeta", "modes[3].zeta"),
            r"\[\[parameters\]\]\[0\].path \(model .*sdof_model.toml\): .*has 1 entries, no index 3",
        ),
        (
            ("linspace = [1e9, 3e9, 3]", "linspace = [1e9, 3e9]"),
            r"\[\[parameters\]\]\[1\].linspace: expected \[first, last, n\]",
        ),
        (
            ("linspace = [1e9, 3e9, 3]", "linspace = [1e9, 3e9, 0]"),
            r"\[\[parameters\]\]\[1\].linspace: the count n must be an integer >= 1",
        ),
        (
            ("linspace = [1e9, 3e9, 3]", "logspace = [0, 3e9, 3]"),
            r"\[\[parameters\]\]\[1\].logspace: expected \[first, last, n\] with first, last > 0",
        ),
        (
            ("linspace = [1e9, 3e9, 3]", 'distribution = "uniform"\nlow = 1\nhigh = 2'),
            r"a grid study needs values/linspace/logspace; \['cut.c0'\] have distributions",
        ),
        (
            ("values = [0.01, 0.02]", "values = [0.01]\nlinspace = [1, 2, 2]"),
            r"\[\[parameters\]\]\[0\]: expected exactly one of values, linspace, logspace or distribution",
        ),
        (('"b_lim_min"', '"b_lim_max"'), r"record.outputs: expected distinct names from"),
        (("speed_rpm = [1000, 5000, 5]", ""), r"record.speed_rpm: required to record lobe outputs"),
        (
            ("[record]", '[record]\ncuts = ["grooving"]'),
            r"\[record\].cuts: expected a list of the model's cuts \['cut'\], got \['grooving'\]",
        ),
        (("[record]", "[records]"), r"unknown table\(s\) \['records'\]"),
    ],
)
def test_validation_names_file_table_key_and_expectation(write_study, change, message):
    with pytest.raises(ConfigError, match=message):
        Sweep.from_toml(write_study(GRID.replace(*change)))


@pytest.mark.parametrize(
    "change, message",
    [
        (("seed = 3", ""), r"\[study\].seed: expected an integer >= 0 for monte_carlo"),
        (("samples = 20000", "samples = 0"), r"\[study\].samples: expected an integer >= 1"),
        (("sigma = 0.2", "sigma = -0.2"), r"\[\[parameters\]\]\[0\].sigma: expected a number > 0"),
        (("low = 1e7", "low = 4e7"), r"\[\[parameters\]\]\[2\]: uniform needs low < high"),
        (("std = 1e8", "sigma = 1e8"), r"\[\[parameters\]\]\[1\].sigma: not an argument of a normal distribution"),
        (
            ('"normal"', '"beta"'),
            r"\[\[parameters\]\]\[1\].distribution: expected one of \['uniform', 'normal', 'lognormal'\]",
        ),
    ],
)
def test_monte_carlo_validation(write_study, change, message):
    with pytest.raises(ConfigError, match=message):
        Sweep.from_toml(write_study(MONTE_CARLO.format(seed=3).replace(*change)))
