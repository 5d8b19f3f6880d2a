"""A point evaluation that records which process evaluated it, in a module a worker imports in milliseconds
(a test module's own imports would delay a worker's first answer by a few tenths of a second)."""

import os

import numpy as np


def pid_of_evaluator(data, record, *, builder, source):
    """A point's outputs: the id of the process that evaluated it, after ~2 ms of CPU."""
    sum(i * i for i in range(30_000))
    return {column: np.full(record.shape(column), float(os.getpid())) for column in record.columns()}
