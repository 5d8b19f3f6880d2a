"""Benchmark: throughput of a parameter study (issue 7, item 6).

A Monte Carlo study of N points (default 10,000) of a representative model — the built-in cross
slide (``--model cross_slide``, when it builds) or a 2-mode modal model at the tool point
(``--model modal``, the default) — recording b_lim,min, the chatter frequency and the lobe envelope on
60 speeds.  In the same run it times:

* the direct loop: ``evaluate_model(set_path(data, point))`` for every point, nothing else, in
  this process with BLAS pinned to one thread like the workers;
* ``run_sweep`` with 1 and 2 local worker processes (store, batching, progress off);
* ``run_sweep`` on a 2-worker ``distributed.LocalCluster`` (1 thread per worker).

It prints points per second, the speed-up over the loop, the CPU time per point (this process and
its local worker processes; not measured for Dask's workers) and the overhead per point of the
1-worker run against the loop (the cost of processes, pickling and the HDF5 store), and checks
that all runs stored the same numbers.  On a machine shared with other jobs, wall-clock rates
follow the load; the CPU times do not.

    .venv/bin/python benchmarks/sweep.py [--points 10000] [--model modal|cross_slide]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from chatterlab.studies import Sweep, evaluate_model, pin_blas_threads, read_store, run_sweep, set_path

MODAL_MODEL = """
[structure]
kind = "modal"
point = "tool"
directions = ["u", "w"]
[[structure.modes]]
freq_hz = 118.0
zeta = 0.028
k = 4.0e7
direction = [1.0, 0.3]
[[structure.modes]]
freq_hz = 260.0
zeta = 0.026
k = 6.0e7
direction = [0.8, -0.6]
[cut]
c0 = 2.0e9
beta_deg = 22.5
normal = "u"
tangent = "w"
"""

STUDY = """
[study]
name = "benchmark: {model}"
model = "{ref}"
combination = "monte_carlo"
samples = {points}
seed = 7
{parameters}
[record]
outputs = ["b_lim_min", "chatter_freq_hz", "envelope"]
speed_rpm = [500, 5000, 60]
"""

MODAL_PARAMETERS = """
[[parameters]]
path = "structure.modes[0].zeta"
distribution = "lognormal"
median = 0.028
sigma = 0.3
[[parameters]]
path = "structure.modes[1].k"
distribution = "normal"
mean = 6.0e7
std = 0.6e7
[[parameters]]
path = "cut.c0"
distribution = "normal"
mean = 2.0e9
std = 0.2e9
"""

CROSS_SLIDE_PARAMETERS = """
[[parameters]]
path = "dovetail.U.delta.value"
distribution = "lognormal"
median = 5e10
sigma = 0.5
[[parameters]]
path = "cut.c0.value"
distribution = "normal"
mean = 2.0e9
std = 0.2e9
"""


def study(folder: Path, model: str, points: int) -> Sweep:
    if model == "modal":
        (folder / "modal.toml").write_text(MODAL_MODEL)
        text = STUDY.format(model=model, ref="modal.toml", points=points, parameters=MODAL_PARAMETERS)
    else:
        text = STUDY.format(model=model, ref=model, points=points, parameters=CROSS_SLIDE_PARAMETERS)
    (folder / "study.toml").write_text(text)
    return Sweep.from_toml(folder / "study.toml")


def cpu_seconds() -> float:
    """User + system CPU time of this process and of its finished child processes, s."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def direct_loop(sweep: Sweep) -> tuple[float, float, np.ndarray]:
    """Wall and CPU seconds for evaluating every point in a plain loop, and the b_lim,min column."""
    column = next(iter(sweep.record.columns()))
    values = np.empty(sweep.n_points)
    start, cpu = time.perf_counter(), cpu_seconds()
    for i, point in enumerate(sweep.points()):
        data = set_path(sweep.model_data, dict(zip(sweep.paths, point.tolist())))
        values[i] = evaluate_model(data, sweep.record, builder=sweep.builder)[column]
    return time.perf_counter() - start, cpu_seconds() - cpu, values


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=10_000, help="points of the study (default 10000)")
    parser.add_argument("--model", choices=("modal", "cross_slide"), default="modal")
    args = parser.parse_args()
    pin_blas_threads()  # the loop does the single-thread work of a worker
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweep = study(folder, args.model, args.points)
        column = next(iter(sweep.record.columns()))
        print(f"study: {sweep.n_points} points of the {args.model} model, outputs {list(sweep.record.columns())}")
        t_loop, cpu_loop, reference = direct_loop(sweep)
        rows = [("direct loop (no store, 1 process)", t_loop, cpu_loop, None)]
        for workers in (1, 2):
            cpu = cpu_seconds()
            summary = run_sweep(sweep, folder / f"local{workers}", workers=workers, progress=False)
            # the pool's processes have ended when run_sweep returns: their CPU time is counted
            rows.append(
                (f"run_sweep, {workers} local worker(s)", summary.seconds, cpu_seconds() - cpu, summary.batch_size)
            )
            stored = read_store(folder / f"local{workers}").outputs[column]
            np.testing.assert_allclose(stored, reference, rtol=1e-12)
        from distributed import LocalCluster

        with LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
        ) as cluster:
            summary = run_sweep(sweep, folder / "dask", scheduler=cluster.scheduler_address, progress=False)
        rows.append(("run_sweep, LocalCluster 2 workers", summary.seconds, None, summary.batch_size))
        np.testing.assert_allclose(read_store(folder / "dask").outputs[column], reference, rtol=1e-12)
    n = sweep.n_points
    print(f"{'run':40s} {'seconds':>9s} {'points/s':>9s} {'vs loop':>8s} {'CPU ms/pt':>10s} {'batch':>6s}")
    for name, seconds, cpu, batch in rows:
        cpu_text = f"{1e3 * cpu / n:10.2f}" if cpu is not None else f"{'-':>10s}"
        print(f"{name:40s} {seconds:9.2f} {n / seconds:9.1f} {t_loop / seconds:7.2f}x {cpu_text} {batch or '':>6}")
    wall, cpu = (rows[1][1] - t_loop) / n, (rows[1][2] - cpu_loop) / n
    print(
        f"per point: {1e3 * t_loop / n:.2f} ms wall, {1e3 * cpu_loop / n:.2f} ms CPU in the loop; overhead of a "
        f"1-worker run_sweep {1e3 * wall:+.3f} ms wall ({100 * wall * n / t_loop:+.1f} %), "
        f"{1e3 * cpu:+.3f} ms CPU ({100 * cpu * n / cpu_loop:+.1f} %); all runs stored the same numbers"
    )


if __name__ == "__main__":
    main()
