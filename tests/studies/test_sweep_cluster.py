"""The same study on a real dask.distributed LocalCluster (2 worker processes, 1 thread each)."""

import os
import signal

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.studies import Sweep, read_store, run_sweep
from chatterlab.studies.store import FINISHED

distributed = pytest.importorskip("distributed")

STUDY = """
[study]
model = "sdof_model.toml"
combination = "monte_carlo"
samples = {samples}
seed = 11
[[parameters]]
path = "structure.modes[0].zeta"
distribution = "uniform"
low = 0.01
high = 0.1
[[parameters]]
path = "cut.c0"
distribution = "lognormal"
median = 2e9
sigma = 0.2
[record]
outputs = ["b_lim_min", "envelope", "damping_ratio"]
speed_rpm = [2000, 9000, 15]
n_modes = 1
"""


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    ) as local:
        yield local


def test_cluster_gives_the_local_results(write_study, tmp_path, cluster, closed_form_b_lim_min):
    sweep = Sweep.from_toml(write_study(STUDY.format(samples=60)))
    run_sweep(sweep, tmp_path / "local", workers=0, progress=False)
    summary = run_sweep(sweep, tmp_path / "dask", scheduler=cluster.scheduler_address, batch_size=5, progress=False)
    assert (summary.n_computed, summary.n_failed) == (60, 0)
    local, dask = read_store(tmp_path / "local"), read_store(tmp_path / "dask")
    assert_array_equal(dask.status, FINISHED)
    assert_array_equal(dask.parameters, local.parameters)
    for name in local.outputs:
        assert_allclose(dask.outputs[name], local.outputs[name], rtol=1e-12, atol=0)
    zeta, c0 = dask.parameters.T
    assert_allclose(dask.outputs["b_lim_min"], closed_form_b_lim_min(zeta, c0), rtol=1e-9)


def test_scheduler_from_environment(write_study, tmp_path, cluster, monkeypatch):
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", cluster.scheduler_address)
    sweep = Sweep.from_toml(write_study(STUDY.format(samples=12)))
    assert run_sweep(sweep, tmp_path / "out", batch_size=4, progress=False).n_computed == 12


def test_worker_killed_mid_study_every_point_once(write_study, tmp_path, cluster, closed_form_b_lim_min):
    sweep = Sweep.from_toml(write_study(STUDY.format(samples=400)))
    client = distributed.Client(cluster.scheduler_address, set_as_default=False)
    killed = []
    stored = []

    def kill_a_worker_once(n_done, n_points):
        stored.append(n_done)
        if len(stored) == 4 and not killed:  # two probe points, then two batches from the cluster
            address, pid = sorted(client.run(os.getpid).items())[0]
            os.kill(pid, signal.SIGKILL)  # the nanny starts a new worker; the lost tasks are rescheduled
            killed.append(address)

    try:
        summary = run_sweep(
            sweep,
            tmp_path / "out",
            scheduler=cluster.scheduler_address,
            batch_size=4,
            progress=False,
            on_batch=kill_a_worker_once,
        )
    finally:
        client.close()
    assert killed
    # every point stored exactly once: the stored counts step by the batch sizes up to n_points
    assert stored[-1] == 400 and summary.n_computed == 400 and np.all(np.diff(stored) > 0)
    results = read_store(tmp_path / "out")
    assert_array_equal(results.status, FINISHED)
    zeta, c0 = results.parameters.T
    assert_allclose(results.outputs["b_lim_min"], closed_form_b_lim_min(zeta, c0), rtol=1e-9)
