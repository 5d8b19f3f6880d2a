"""The TOML writer of model files: what it writes, tomllib reads back identically."""

import math
import tomllib

import numpy as np
import pytest

from chatterlab.errors import ConfigError
from chatterlab.io._toml_writer import dumps


def test_values_round_trip_bit_for_bit():
    data = {
        "title": 'a "quoted" name\twith tab\\ and ünïcode \x01',
        "flag": True,
        "count": -3,
        "floats": [0.1, -0.0, 1e-300, 2.5e16, 1 / 3, math.inf, -math.inf],
        "matrix": [[1.0, 2.0], [3.0, 4.5]],
        "inline": [{"a": 1}, 2],
        "weird key": 1,
        "numpy": np.array([1.5, 2.5]),
        "table": {"nested": {"deep": "yes"}, "x": 1},
        "modes": [{"freq_hz": 250.0, "sub": {"k": 3e8}}, {"freq_hz": 410.0}],
    }
    text = dumps(data)
    back = tomllib.loads(text)
    expected = dict(data, numpy=[1.5, 2.5])
    assert back == expected
    assert [math.copysign(1.0, x) for x in back["floats"][:2]] == [1.0, -1.0]


def test_nan_is_written_as_toml_nan():
    assert math.isnan(tomllib.loads(dumps({"x": math.nan}))["x"])


def test_a_table_of_tables_gets_no_empty_header():
    text = dumps({"structure": {"points": {"tool": {"directions": ["u"]}}}})
    assert "[structure.points.tool]" in text and "[structure]" not in text and "[structure.points]" not in text


def test_values_toml_cannot_hold_are_refused():
    with pytest.raises(ConfigError, match=r"x\.y: cannot write a complex to TOML"):
        dumps({"x": {"y": 1j}})
    with pytest.raises(ConfigError, match="expected a table"):
        dumps([1, 2])
