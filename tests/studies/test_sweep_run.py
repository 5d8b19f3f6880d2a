"""Running studies on local executors: closed-form results, failures, interruption and resume."""

import multiprocessing
import os
import re
import signal
import socket
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.cli import main
from chatterlab.errors import ConfigError, DataFormatError
from chatterlab.studies import Sweep, read_store, run_sweep
from chatterlab.studies.store import FAILED, FINISHED

STUDY = """
[study]
model = "sdof_model.toml"
combination = "grid"
[[parameters]]
path = "structure.modes[0].zeta"
linspace = [0.01, 0.1, {n_zeta}]
[[parameters]]
path = "cut.c0"
values = [1e9, 2e9, 5e9]
[record]
outputs = ["b_lim_min", "chatter_freq_hz", "envelope", "natural_freq_hz", "damping_ratio"]
speed_rpm = [2000, 9000, 8]
n_modes = 2
"""


def _check_closed_form(results, closed_form_b_lim_min):
    zeta, c0 = results.parameters.T
    assert_array_equal(results.status, FINISHED)
    assert_allclose(results.outputs["b_lim_min"], closed_form_b_lim_min(zeta, c0), rtol=1e-9)
    assert_allclose(results.outputs["damping_ratio"][:, 0], zeta, rtol=1e-9)
    assert_allclose(results.outputs["natural_freq_hz"][:, 0], 150.0, rtol=1e-12)
    assert np.all(np.isnan(results.outputs["natural_freq_hz"][:, 1]))  # one mode: padded
    # chatter at b_lim,min is above the natural frequency: f = f_n·sqrt(1 + 2ζ) for the SDOF minimum
    assert_allclose(results.outputs["chatter_freq_hz"], 150.0 * np.sqrt(1.0 + 2.0 * zeta), rtol=1e-6)
    env = results.outputs["envelope"]
    assert env.shape == (zeta.size, 8)
    assert np.all(env >= results.outputs["b_lim_min"][:, None] * (1.0 - 1e-9))


@pytest.mark.parametrize("workers", [0, 2])
def test_sdof_study_matches_the_closed_form_point_by_point(write_study, tmp_path, workers, closed_form_b_lim_min):
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=10)))
    summary = run_sweep(sweep, tmp_path / "out", workers=workers, progress=False)
    assert (summary.n_points, summary.n_computed, summary.n_failed, summary.n_already) == (30, 30, 0, 0)
    results = read_store(tmp_path / "out")
    _check_closed_form(results, closed_form_b_lim_min)
    assert results.output_units == {
        "b_lim_min": "m",
        "chatter_freq_hz": "Hz",
        "envelope": "m",
        "natural_freq_hz": "Hz",
        "damping_ratio": "1",
    }
    assert results.study_hash == sweep.study_hash and results.model_hash == sweep.model_hash
    assert_allclose(results.speed_rpm, np.linspace(2000, 9000, 8), rtol=0)
    # a finished study computes nothing when run again
    again = run_sweep(sweep, tmp_path / "out", workers=workers, progress=False)
    assert (again.n_computed, again.n_already) == (0, 30)


def test_a_failing_point_is_recorded_and_the_study_goes_on(write_study, tmp_path, closed_form_b_lim_min):
    text = STUDY.format(n_zeta=3).replace("linspace = [0.01, 0.1, 3]", "values = [0.02, -0.01, 0.05]")
    sweep = Sweep.from_toml(write_study(text))
    summary = run_sweep(sweep, tmp_path / "out", workers=0, batch_size=2, progress=False)
    assert (summary.n_computed, summary.n_failed) == (9, 3)
    results = read_store(tmp_path / "out")
    bad = results.parameters[:, 0] < 0
    assert_array_equal(results.status[bad], FAILED)
    assert_array_equal(results.status[~bad], FINISHED)
    for message in results.errors[bad]:
        assert "ConfigError" in message and "zeta" in message and "point" in message
    assert np.all(np.isnan(results.outputs["b_lim_min"][bad]))
    zeta, c0 = results.parameters[~bad].T
    assert_allclose(results.outputs["b_lim_min"][~bad], closed_form_b_lim_min(zeta, c0), rtol=1e-9)
    # failed points count as done: a re-run does not retry them
    assert run_sweep(sweep, tmp_path / "out", workers=0, progress=False).n_computed == 0


class _Stop(Exception):
    pass


def test_interrupted_study_resumes_without_losing_or_repeating_points(write_study, tmp_path, closed_form_b_lim_min):
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=10)))

    def stop_after_three_batches(n_done, n_points):
        calls.append(n_done)
        if len(calls) == 3:
            raise _Stop

    calls: list[int] = []
    with pytest.raises(_Stop):
        run_sweep(sweep, tmp_path / "out", workers=0, batch_size=4, progress=False, on_batch=stop_after_three_batches)
    first = read_store(tmp_path / "out")
    done = first.status == FINISHED
    # two single probe points, then one batch of 4
    assert calls == [1, 2, 6] and int(done.sum()) == 6
    assert np.all(np.isnan(first.outputs["b_lim_min"][~done]))

    summary = run_sweep(sweep, tmp_path / "out", workers=2, progress=False)
    assert (summary.n_already, summary.n_computed) == (6, 24)
    final = read_store(tmp_path / "out")
    _check_closed_form(final, closed_form_b_lim_min)
    assert_array_equal(final.seconds[done], first.seconds[done])  # finished points were not recomputed


def _sweep_command(study, out, *, workers: int, batch_size: int) -> list[str]:
    """``chatterlab sweep`` as a separate process, quiet, for the tests that kill it."""
    return [
        sys.executable,
        "-m",
        "chatterlab.cli",
        "sweep",
        str(study),
        "--out",
        str(out),
        "--workers",
        str(workers),
        "--batch-size",
        str(batch_size),
        "--quiet",
    ]


def test_killed_process_resumes(write_study, tmp_path, closed_form_b_lim_min):
    """SIGKILL the `chatterlab sweep` process once it has stored points; the store resumes."""
    sweep_file = write_study(STUDY.format(n_zeta=200))
    out = tmp_path / "out"
    cmd = _sweep_command(sweep_file, out, workers=0, batch_size=20)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    finished = 0
    deadline = time.monotonic() + 60
    while finished < 100 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        if (out / "study.h5").exists():
            try:
                with h5py.File(out / "study.h5", "r", locking=False) as f:
                    finished = int(np.sum(f["status"][:] == FINISHED))
            except OSError:  # the file is being created
                pass
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    stored = read_store(out)
    n_done = int(np.sum(stored.status == FINISHED))
    assert 100 <= n_done < 600, "the study should have been killed midway"
    summary = run_sweep(Sweep.from_toml(sweep_file), out, workers=0, progress=False)
    assert summary.n_already == n_done and summary.n_computed == 600 - n_done
    _check_closed_form(read_store(out), closed_form_b_lim_min)


def test_store_of_another_study_is_refused(write_study, tmp_path):
    run_sweep(
        Sweep.from_toml(write_study(STUDY.format(n_zeta=2), "a.toml")), tmp_path / "out", workers=0, progress=False
    )
    other = Sweep.from_toml(write_study(STUDY.format(n_zeta=3), "b.toml"))
    with pytest.raises(ConfigError, match=r"study.h5: holds another study \(hash [0-9a-f]{12}…, this one"):
        run_sweep(other, tmp_path / "out", workers=0, progress=False)


def test_bad_runner_options(write_study, tmp_path):
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=2)))
    with pytest.raises(ConfigError, match=r"batch_size: expected an integer >= 1, got 0"):
        run_sweep(sweep, tmp_path / "a", batch_size=0)
    with pytest.raises(ConfigError, match=r"--workers: expected an integer >= 0"):
        run_sweep(sweep, tmp_path / "b", workers=-1, progress=False)
    with pytest.raises(ConfigError, match=r"no study store here"):
        read_store(tmp_path / "nowhere")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()  # no store before the workers


def test_an_unreachable_scheduler_leaves_no_store(write_study, tmp_path, capsys):
    import dask

    study = write_study(STUDY.format(n_zeta=2))
    with socket.socket() as closed:  # a port nobody listens on
        closed.bind(("127.0.0.1", 0))
        port = closed.getsockname()[1]
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        rc = main(["sweep", str(study), "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(tmp_path / "out")])
    assert rc == 2
    assert f"--scheduler tcp://127.0.0.1:{port}: cannot reach the Dask scheduler" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def blas_threads(data, record, *, builder, source):
    """An evaluation that records the number of BLAS threads of the process that runs it."""
    from threadpoolctl import threadpool_info

    n = float(max(i["num_threads"] for i in threadpool_info()))
    return {column: np.full(record.shape(column), n) for column in record.columns()}


def test_one_blas_thread_per_worker_and_the_caller_untouched(write_study, tmp_path):
    threadpoolctl = pytest.importorskip("threadpoolctl")
    before = [i["num_threads"] for i in threadpoolctl.threadpool_info()]
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=4)))
    for workers in (0, 2):
        run_sweep(sweep, tmp_path / f"w{workers}", workers=workers, batch_size=2, progress=False, evaluate=blas_threads)
        assert_array_equal(read_store(tmp_path / f"w{workers}").outputs["b_lim_min"], 1.0)
    assert [i["num_threads"] for i in threadpoolctl.threadpool_info()] == before


def test_the_callers_environment_stays_its_own_while_local_workers_run(write_study, tmp_path, monkeypatch):
    """The workers' BLAS thread variables and PYTHONPATH are set only while their forkserver starts: the
    caller's process (a thread of it starting a subprocess, here the on_batch callback) keeps its own
    environment throughout the run, while the workers still run one BLAS thread each."""
    import multiprocessing.forkserver

    from chatterlab.studies.execute import BLAS_THREAD_VARIABLES

    names = (*BLAS_THREAD_VARIABLES, "PYTHONPATH")
    for name in BLAS_THREAD_VARIABLES:
        monkeypatch.setenv(name, "3")
    monkeypatch.setenv("PYTHONPATH", os.environ.get("PYTHONPATH", ""))
    own = {name: os.environ[name] for name in names}
    seen: list[dict] = []
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=4)))
    if multiprocessing.forkserver._forkserver._forkserver_pid is not None:  # let this run start its own
        multiprocessing.forkserver._forkserver._stop()
    run_sweep(
        sweep,
        tmp_path / "out",
        workers=2,
        batch_size=2,
        progress=False,
        evaluate=blas_threads,
        on_batch=lambda done, total: seen.append({name: os.environ.get(name) for name in names}),
    )
    assert len(seen) >= 2 and all(environment == own for environment in seen)
    assert_array_equal(read_store(tmp_path / "out").outputs["b_lim_min"], 1.0)  # the workers' one thread


def test_the_runner_evaluates_points_while_its_workers_start(write_study, tmp_path):
    """The first submission to a forkserver pool waits until the server has imported its preload (~0.3 s):
    the runner submits from a thread and evaluates points meanwhile (before: it waited, then evaluated its
    2 probe points and at most a chunk or two of ~50 ms before its worker answered)."""
    import multiprocessing.forkserver

    from _worker_pid import pid_of_evaluator

    if multiprocessing.forkserver._forkserver._forkserver_pid is not None:  # this run starts its own server
        multiprocessing.forkserver._forkserver._stop()
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=100)))
    run_sweep(sweep, tmp_path / "out", workers=1, progress=False, evaluate=pid_of_evaluator)
    pids = read_store(tmp_path / "out").outputs["b_lim_min"]
    by_runner = int(np.sum(pids == os.getpid()))
    point_s = 2e-3  # about: the chunk is ~50 ms of the probe's CPU time
    assert by_runner > 2 + 3 * 0.05 / point_s, f"the runner evaluated {by_runner} of {pids.size} points"
    assert by_runner < pids.size  # and the worker the rest


def test_a_finished_study_starts_no_worker(write_study, tmp_path):
    """Resuming a finished study with local workers starts neither a worker nor their forkserver."""
    import multiprocessing.forkserver

    server = multiprocessing.forkserver._forkserver
    if server._forkserver_pid is not None:
        server._stop()
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=2)))
    run_sweep(sweep, tmp_path / "out", workers=0, progress=False)
    again = run_sweep(sweep, tmp_path / "out", workers=2, progress=False)
    assert (again.n_computed, again.n_already) == (0, 6)
    assert server._forkserver_pid is None and multiprocessing.active_children() == []


def test_batches_shrink_towards_the_end_of_a_run():
    """Guided batches: every point once, in order, sizes falling from ``size`` to ``least``, each at most a
    quarter of each worker's share of the points left (before: equal batches, the last one a worker's
    quarter share, while the other worker idled)."""
    from chatterlab.studies.execute import _guided_batches

    pending = np.arange(5, 2605)
    batches = _guided_batches(pending, 325, 28, 2)
    assert_array_equal(np.concatenate(batches), pending)
    sizes = np.array([b.size for b in batches])
    assert sizes[0] == 325 and np.all(np.diff(sizes[:-1]) <= 0) and sizes[-1] <= 28
    left = pending.size - np.concatenate([[0], np.cumsum(sizes)[:-1]])
    assert np.all(sizes[:-1] <= np.maximum(28, np.ceil(left[:-1] / 8)))
    assert np.all(sizes[-4:] <= 28) and len(batches) < 40


def test_an_output_of_the_wrong_shape_fails_that_point_only(write_study, tmp_path):
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=2)))
    run_sweep(sweep, tmp_path / "out", workers=0, progress=False, evaluate=scalar_envelope)
    results = read_store(tmp_path / "out")
    assert_array_equal(results.status, FAILED)
    assert "ModelError: evaluation: output 'envelope' has shape (), expected (8,)" in results.errors[0]


def scalar_envelope(data, record, *, builder, source):
    return {
        column: np.zeros(()) if column == "envelope" else np.zeros(record.shape(column)) for column in record.columns()
    }


def test_killed_local_worker_breaks_the_pool_and_the_study_completes(write_study, tmp_path, closed_form_b_lim_min):
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=20)))
    killed = []

    def kill_a_worker_once(n_done, n_points):
        children = multiprocessing.active_children()
        if n_done > 10 and not killed and children:
            os.kill(children[0].pid, signal.SIGKILL)
            killed.append(children[0].pid)

    summary = run_sweep(sweep, tmp_path / "out", workers=2, batch_size=3, progress=False, on_batch=kill_a_worker_once)
    assert killed and summary.n_retried_batches >= 1
    assert summary.n_computed == 60 and summary.n_failed == 0
    _check_closed_form(read_store(tmp_path / "out"), closed_form_b_lim_min)


def test_progress_bar_shows_rate_and_eta(write_study, tmp_path, capsys):
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=2)))
    run_sweep(sweep, tmp_path / "out", workers=0, batch_size=2, progress=True)
    err = capsys.readouterr().err
    assert "] 6/6 " in err and " pt/s  ETA " in err
    run_sweep(sweep, tmp_path / "quiet", workers=0, progress=False)
    assert capsys.readouterr().err == ""


def doubtful(data, record, *, builder, source):
    """The real evaluation, plus two warnings."""
    import warnings

    from chatterlab.studies import evaluate_model

    warnings.warn("first doubt", UserWarning, stacklevel=2)
    warnings.warn("second doubt", RuntimeWarning, stacklevel=2)
    return evaluate_model(data, record, builder=builder, source=source)


def test_warnings_are_stored_per_point_not_printed(write_study, tmp_path, capsys, closed_form_b_lim_min):
    sweep = Sweep.from_toml(write_study(STUDY.format(n_zeta=2)))
    summary = run_sweep(sweep, tmp_path / "out", workers=0, progress=False, evaluate=doubtful)
    assert (summary.n_computed, summary.n_failed, summary.n_warned) == (6, 0, 6)
    assert capsys.readouterr().err == ""
    results = read_store(tmp_path / "out")
    assert list(results.warnings) == ["UserWarning: first doubt (+1 more)"] * 6
    assert results.to_dict()["n_with_warnings"] == 6
    _check_closed_form(results, closed_form_b_lim_min)


def _alive(process) -> bool:
    """True while ``process`` (psutil) runs; a zombie left to a non-reaping init counts as ended."""
    import psutil

    try:
        return process.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _local_workers(runner) -> list:
    """The local workers of ``runner`` (psutil): spawned children, or forks of its forkserver (its grandchildren)."""
    import psutil

    workers = []
    for process in runner.children(recursive=True):
        try:
            command = " ".join(process.cmdline())
            if "spawn_main" in command or ("forkserver" in command and process.ppid() != runner.pid):
                workers.append(process)
        except psutil.Error:  # ended meanwhile
            continue
    return workers


def test_killed_runner_takes_its_local_workers_with_it(write_study, tmp_path):
    """kill -9 of `chatterlab sweep --workers 2` mid-study: its two workers, and its forkserver, end within seconds.

    (They used to wait for their next task forever: each holds the task pipe's write end itself.)"""
    psutil = pytest.importorskip("psutil")
    sweep_file = write_study(STUDY.format(n_zeta=2000))
    out = tmp_path / "out"
    cmd = _sweep_command(sweep_file, out, workers=2, batch_size=5)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runner = psutil.Process(proc.pid)
    workers, finished = [], 0
    deadline = time.monotonic() + 30
    while (len(workers) < 2 or finished < 20) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
        workers = _local_workers(runner)
        if (out / "study.h5").exists():
            try:
                with h5py.File(out / "study.h5", "r", locking=False) as f:
                    finished = int(np.sum(f["status"][:] == FINISHED))
            except OSError:  # the file is being created
                pass
    assert proc.poll() is None and len(workers) == 2 and finished >= 20, "the study should be running on 2 workers"
    workers = runner.children(recursive=True)  # the workers, and the forkserver and resource tracker with them
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    killed_at = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() < killed_at + 10:
        time.sleep(0.1)
    try:
        assert not any(_alive(w) for w in workers)
        assert time.monotonic() - killed_at < 5.0
    finally:
        for w in workers:
            if _alive(w):
                w.kill()
    assert read_store(out).status.size == 6000  # the store is intact, resumable


def test_a_store_another_process_holds_is_named_in_one_line(write_study, tmp_path, capsys):
    study = write_study(STUDY.format(n_zeta=2))
    out = tmp_path / "out"
    run_sweep(Sweep.from_toml(study), out, workers=0, progress=False)
    store = out / "study.h5"
    hold = "import h5py, sys, time; f = h5py.File(sys.argv[1], 'r+'); print('open', flush=True); time.sleep(60)"
    holder = subprocess.Popen([sys.executable, "-c", hold, str(store)], stdout=subprocess.PIPE)
    try:
        assert holder.stdout.readline().strip() == b"open"
        expected = rf"^{re.escape(str(store))}: another process holds this study store open \(HDF5 file lock\); wait"
        with pytest.raises(ConfigError, match=expected):
            run_sweep(Sweep.from_toml(study), out, workers=0, progress=False)
        assert main(["sweep", str(study), "--out", str(out), "--workers", "0", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "another process holds this study store open" in err and "errno" not in err
    finally:
        holder.kill()
        holder.wait()


def _not_hdf5(store):
    store.write_bytes(b"not an HDF5 file\n" * 10)


def _truncated(store):
    store.write_bytes(store.read_bytes()[: store.stat().st_size // 2])


def _without_status(store):
    with h5py.File(store, "r+") as f:
        del f["status"]


def _study_text_cut_short(store):
    with h5py.File(store, "r+") as f:
        f.attrs["study"] = f.attrs["study"][:20]


@pytest.mark.parametrize(
    ("damage", "reason"),
    [
        (_not_hdf5, "file signature not found"),
        (_truncated, "truncated file"),
        (_without_status, "'status' doesn't exist"),
        (_study_text_cut_short, "Unterminated string"),
    ],
)
def test_a_damaged_store_is_refused_in_one_line_naming_it(write_study, tmp_path, capsys, damage, reason):
    study = write_study(STUDY.format(n_zeta=2))
    out = tmp_path / "out"
    run_sweep(Sweep.from_toml(study), out, workers=0, progress=False)
    store = out / "study.h5"
    damage(store)
    expected = re.escape(f"{store}: not a readable chatterlab study store (expected an HDF5 file of format ")
    with pytest.raises(DataFormatError, match=expected + ".*" + re.escape(reason)):
        read_store(out)
    if damage is not _study_text_cut_short:  # a run reads no stored JSON: it compares the hashes
        with pytest.raises(DataFormatError, match=expected):
            run_sweep(Sweep.from_toml(study), out, workers=0, progress=False)
    capsys.readouterr()
    for argv in (["sweep", "--report", str(out)], ["sweep", str(study), "--out", str(out), "--quiet"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert err.startswith(f"chatterlab sweep: error: {store}: not a readable chatterlab study store")
