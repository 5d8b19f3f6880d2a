"""Test helper: UFF 58 time-record data sets (function type 1) as acquisition systems write them."""

from __future__ import annotations

import numpy as np


def time_set(node, direction, code, unit, data, *, dt_s, func_type=1, binary=0):
    """One UFF 58 data set for pyuff: a time record of ``data`` sampled every ``dt_s`` s.

    ``code`` is the ordinate's specific data type (13 force, 12 acceleration, 11 velocity,
    8 displacement) and ``unit`` its axis label as written in the file.
    """
    return {
        "type": 58,
        "binary": binary,
        "func_type": func_type,
        "rsp_node": node,
        "rsp_dir": direction,
        "ref_node": 1,
        "ref_dir": 3,
        "abscissa_spacing": 1,
        "abscissa_spec_data_type": 17,
        "abscissa_axis_units_lab": "s",
        "ordinate_spec_data_type": code,
        "ordinate_axis_units_lab": unit,
        "orddenom_spec_data_type": 0,
        "x": np.arange(len(data)) * dt_s,
        "data": np.asarray(data, dtype=float),
    }


def write_uff(path, dsets):
    """Write the data sets into a new UFF file at ``path``; returns ``path``."""
    import pyuff

    with open(path, "w", encoding="utf-8"):
        pass
    pyuff.UFF(str(path)).write_sets(dsets, mode="add")
    return path
