"""Benchmark: throughput of a parameter study (issue 7, item 6).

A Monte Carlo study of N points (default 10,000) of a representative model — the built-in cross
slide (``--model cross_slide``, when it builds) or a 2-mode modal model at the tool point
(``--model modal``, the default) — recording b_lim,min, the chatter frequency and the lobe envelope on
60 speeds.  In the same run it times:

* the direct loop: ``evaluate_model(set_path(data, point))`` for every point, nothing else, in
  this process with BLAS pinned to one thread like the workers;
* ``run_sweep`` with 1 and 2 local worker processes (store, batching, progress off);
* ``run_sweep`` on a 2-worker ``distributed.LocalCluster`` (1 thread per worker).

It prints points per second, the speed-up over the loop and the overhead per point of the
1-worker run against the loop (the cost of processes, pickling and the HDF5 store), and checks
that all runs stored the same numbers.

    .venv/bin/python benchmarks/sweep.py [--points 10000] [--model modal|cross_slide]
"""

from __future__ import annotations

import argparse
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


def direct_loop(sweep: Sweep) -> tuple[float, np.ndarray]:
    """Seconds for evaluating every point in a plain loop, and the b_lim,min column."""
    column = next(iter(sweep.record.columns()))
    values = np.empty(sweep.n_points)
    start = time.perf_counter()
    for i, point in enumerate(sweep.points()):
        data = set_path(sweep.model_data, dict(zip(sweep.paths, point.tolist())))
        values[i] = evaluate_model(data, sweep.record, builder=sweep.builder)[column]
    return time.perf_counter() - start, values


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
        t_loop, reference = direct_loop(sweep)
        rows = [("direct loop (no store, 1 process)", t_loop, None)]
        for workers in (1, 2):
            summary = run_sweep(sweep, folder / f"local{workers}", workers=workers, progress=False)
            rows.append((f"run_sweep, {workers} local worker(s)", summary.seconds, summary.batch_size))
            stored = read_store(folder / f"local{workers}").outputs[column]
            np.testing.assert_allclose(stored, reference, rtol=1e-12)
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40) as cluster:
            summary = run_sweep(sweep, folder / "dask", scheduler=cluster.scheduler_address, progress=False)
        rows.append(("run_sweep, LocalCluster 2 workers", summary.seconds, summary.batch_size))
        np.testing.assert_allclose(read_store(folder / "dask").outputs[column], reference, rtol=1e-12)
    n = sweep.n_points
    print(f"{'run':40s} {'seconds':>9s} {'points/s':>9s} {'vs loop':>8s} {'batch':>6s}")
    for name, seconds, batch in rows:
        print(f"{name:40s} {seconds:9.2f} {n / seconds:9.1f} {t_loop / seconds:7.2f}x {batch or '':>6}")
    overhead = (rows[1][1] - t_loop) / n
    print(f"per point: {1e3 * t_loop / n:.2f} ms in the loop; overhead of a 1-worker run_sweep "
          f"{1e3 * overhead:+.3f} ms/point ({100 * overhead * n / t_loop:+.1f} %); all runs stored the same numbers")


if __name__ == "__main__":
    main()
