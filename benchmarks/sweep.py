"""Benchmark: throughput of a parameter study, before and after issue 17 (items 2 and 5).

A Monte Carlo study of N points (default 3,000) of a representative model — a 2-mode modal model
at the tool point (``--model modal``, 4 states, the default) or the built-in cross slide
(``--model cross_slide``) — recording b_lim,min, the chatter frequency and the lobe envelope on
60 speeds.  Each side runs in its own interpreter, with the same script:

* **before** — the sources of ``--baseline`` (default: main before this work, see
  ``_bench.BASELINE_COMMIT``), exported with ``git archive``: full lobe diagrams, ``modes()``
  twice per point, a deep copy of the model data per point, one envelope pass per lobe;
* **after** — this tree: ``process.lobe_envelope`` (no lobe branches, no refinement), one modal
  analysis per point, ``paths.PathTemplate``, the envelope in one pass per block of lobes (one
  compiled loop with ``chatterlab[fast]``), a modal structure's G_y in closed form (no eigensolution),
  the swept numbers patched into the compiled model, local workers forked from a forkserver.

Per side it times the point itself (``evaluate_model`` in a plain loop: CPU ms per point) and
``run_sweep`` with 0, 1 and 2 local workers (store, batching, progress off; each run starts its
workers afresh, its forkserver too): wall seconds, points per second, CPU ms per point (the process
and all its descendants, sampled with psutil after each batch).  Around each run it measures the
machine's own ratio: what two processes of pure CPU load get together against one — the ceiling
of 2 workers / 1 worker on a machine shared with other jobs.  It checks that every run of both
sides stored the same numbers (rtol 1e-12) and prints the speed-ups.  On a machine shared with
other jobs the wall-clock rates follow the load; the CPU times much less.

    .venv/bin/python benchmarks/sweep.py [--points 3000] [--model modal|cross_slide] [--baseline COMMIT] [--after-only]
        [--repeats R] [--cli]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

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
WORKERS = (0, 1, 2)
#: Stored columns that may differ from the baseline by more than rounding, and by how much.  The minima of
#: Re G_y were found by a bounded Brent search, which stops at sqrt(eps) = 1.5e-8 of f; Newton's method on
#: the analytic dG_y/df now finds them to the last bits (the SDOF closed form to 1e-16).  The chatter
#: frequency at b_lim,min moves by that much, and so does the envelope at the few speeds whose segment
#: ends at a refined minimum (a lobe point); b_lim,min itself, flat there, by rounding only.
COLUMN_RTOL = {"chatter_freq_hz": 5e-8, "envelope": 5e-8}


def study(folder: Path, model: str, points: int):
    from chatterlab.studies import Sweep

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


class ProcessTreeCPU:
    """CPU time of this process and of all its descendants, s, sampled (psutil).

    A forkserver's workers are its children, not this process's, and the forkserver lives on:
    ``os.times()`` counts neither.  Each :meth:`sample` reads every descendant's own CPU time;
    :meth:`seconds` adds the last reading of each (a worker's CPU after the last sample — its
    shutdown — is missed).  Without psutil: :func:`cpu_seconds` (finished children only).
    """

    def __init__(self) -> None:
        try:
            import psutil
        except ImportError:
            psutil = None
        self._psutil = psutil
        self._seen: dict[tuple[int, float], float] = {}
        self.sample()

    def sample(self) -> None:
        if self._psutil is None:
            return
        for process in self._psutil.Process().children(recursive=True):
            try:
                with process.oneshot():
                    key, t = (process.pid, process.create_time()), process.cpu_times()
            except self._psutil.Error:  # ended meanwhile: its last sample stands
                continue
            self._seen[key] = t.user + t.system

    def seconds(self) -> float:
        if self._psutil is None:
            return cpu_seconds()
        t = os.times()
        return t.user + t.system + sum(self._seen.values())


def _spin(n: int) -> float:
    """A pure-Python CPU load of ``n`` steps (no memory traffic): the machine's own scaling."""
    total = 0
    for i in range(n):
        total += i * i
    return float(total)


def machine_throughput(processes: int, seconds: float = 0.5) -> float:
    """Steps per second that ``processes`` spawned processes running :func:`_spin` get together now.

    On a machine shared with other jobs the second core is often not free: this says how much of
    it there was while a run with 2 workers was timed.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    n = int(8e6 * seconds)
    with ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_spin, [1000] * processes))  # started
        start = time.perf_counter()
        list(pool.map(_spin, [n] * (2 * processes)))
        return 2 * processes * n / (time.perf_counter() - start)


LOOP_REPEATS = 5


def point_evaluator(sweep):
    """One point as a worker evaluates it: the compiled model (after issue 17) or the data re-parsed (before)."""
    from chatterlab.studies import evaluate_model, set_path

    try:
        from chatterlab.studies.evaluate import PointModels, evaluate_machine
    except ImportError:  # the baseline: set_path + evaluate_model, as its workers did

        def evaluate_data(point):
            data = set_path(sweep.model_data, dict(zip(sweep.paths, point.tolist())))
            return evaluate_model(data, sweep.record, builder=sweep.builder)

        return evaluate_data
    models = PointModels(sweep.model_data, sweep.paths, builder=sweep.builder, source=sweep.source)
    return lambda point: evaluate_machine(models.build(point.tolist()), sweep.record)


def point_loops(evaluate, points, repeats: int = LOOP_REPEATS) -> dict:
    """CPU and wall time per point of ``repeats`` loops over ``points`` (the machine is shared: best and median)."""
    runs = []
    for _ in range(repeats):
        start, cpu = time.perf_counter(), cpu_seconds()
        for point in points:
            evaluate(point)
        runs.append(((time.perf_counter() - start) / len(points), (cpu_seconds() - cpu) / len(points)))
    cpu_runs = sorted(c for _, c in runs)
    return {"wall_s": min(w for w, _ in runs), "cpu_s": cpu_runs[0], "cpu_median_s": cpu_runs[len(cpu_runs) // 2]}


def envelope_loops(evaluate, points) -> dict:
    """:func:`point_loops` with the numpy envelope (numba hidden from ``process._envelope``) and with the compiled
    one (numba loaded), where the side has both; a side without the switch (``_numba_available``) gets neither."""
    import importlib.util

    envelope = importlib.import_module("chatterlab.process._envelope")
    available = getattr(envelope, "_numba_available", None)
    if available is None:
        return {}
    envelope._numba_available = lambda: False
    try:
        out = {"point_numpy": point_loops(evaluate, points)}
    finally:
        envelope._numba_available = available
    if available() and importlib.util.find_spec("chatterlab.process._envelope_kernel") is not None:
        importlib.import_module("chatterlab.process._envelope_kernel")  # numba loaded: the compiled loop
        evaluate(points[0])
        out["point_compiled"] = point_loops(evaluate, points)
    return out


def measure(model: str, points: int, out: Path, repeats: int = 1) -> None:
    """One side: the point loop and run_sweep with 0 workers, then 1 and 2 alternately ``repeats`` times;
    times to ``out`` (JSON: the fastest run of each, and every run), columns to .npz."""
    from chatterlab.studies import pin_blas_threads, read_store, run_sweep

    pin_blas_threads()  # the loop does the single-thread work of a worker
    times, columns = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweep = study(folder, model, points)
        n_loop = min(points, 500)
        evaluate = point_evaluator(sweep)
        evaluate(sweep.points()[0])
        times["point"] = point_loops(evaluate, sweep.points()[:n_loop])
        # 0 workers once, then 1 and 2 workers alternately ``repeats`` times: the machine is shared, and its
        # load changes between runs; each pair of runs is compared with the machine's ratio around it.
        order = [0] + [w for _ in range(repeats) for w in (1, 2)]
        for k, workers in enumerate(order):
            machine = machine_throughput(max(workers, 1))
            _stop_forkserver()  # each run starts its workers from scratch, as a `chatterlab sweep` does
            tree = ProcessTreeCPU()
            cpu = tree.seconds()
            stored: list[tuple[float, int]] = []  # (time, points done) after each stored batch
            start = time.perf_counter()
            folder_k = folder / f"w{workers}.{k}"
            summary = run_sweep(sweep, folder_k, workers=workers, progress=False, on_batch=_recorder(stored, tree))
            run = {
                "wall_s": summary.seconds,
                "cpu_s": tree.seconds() - cpu,
                "batch": summary.batch_size,
                "failed": summary.n_failed,
                "machine": (machine + machine_throughput(max(workers, 1))) / 2,  # before and after the run
                "second_half_pt_s": _second_half_rate(stored, start),
            }
            times.setdefault(f"runs={workers}", []).append(run)
            best = times.get(f"workers={workers}")
            if best is None or run["wall_s"] < best["wall_s"]:
                times[f"workers={workers}"] = run
            if f"w{workers}:b_lim_min" not in columns:
                stored_columns = read_store(folder_k).outputs
                columns.update({f"w{workers}:{name}": np.asarray(values) for name, values in stored_columns.items()})
        # Last (it may load numba into this process): the point with each envelope, numpy and compiled.
        times.update(envelope_loops(evaluate, sweep.points()[:n_loop]))
    out.write_text(json.dumps(times))
    np.savez(out.with_suffix(".npz"), **columns)


def _stop_forkserver() -> None:
    """Stop this process's forkserver, if one runs (``run_sweep``'s local workers are forked from it)."""
    import multiprocessing.forkserver

    server = getattr(multiprocessing.forkserver, "_forkserver", None)
    if server is not None and hasattr(server, "_stop"):
        server._stop()  # multiprocessing's own stop (used by its tests); the next pool starts a new one


def _recorder(stored: list[tuple[float, int]], tree: ProcessTreeCPU):
    """An ``on_batch`` callback appending (time, points done) to ``stored`` and sampling ``tree``."""

    def record(done: int, _total: int) -> None:
        stored.append((time.perf_counter(), done))
        tree.sample()

    return record


def _second_half_rate(stored: list[tuple[float, int]], start: float) -> float:
    """Points per second over the second half of a run's wall time: the workers' start-up is over by then."""
    if len(stored) < 2:
        return float("nan")
    times = np.array([start] + [t for t, _ in stored])
    done = np.array([0] + [n for _, n in stored])
    half = start + 0.5 * (times[-1] - start)
    k = int(np.searchsorted(times, half))  # the first batch stored after half time
    k = min(max(k, 1), len(times) - 1)
    return float((done[-1] - done[k - 1]) / (times[-1] - times[k - 1]))


def _envelopes(side: str, t: dict) -> str:
    """One point with the numpy and with the compiled envelope, CPU ms best (median) of the loops."""
    cells = [
        f"{label} {1e3 * t[key]['cpu_s']:.2f} ({1e3 * t[key]['cpu_median_s']:.2f}) ms"
        for key, label in (("point_numpy", "numpy envelope"), ("point_compiled", "compiled envelope"))
        if key in t
    ]
    return f"{side}: one point, CPU best (median) of {LOOP_REPEATS} loops: " + (
        ", ".join(cells) or "no envelope switch"
    )


def _start_up(side: str, t: dict, n: int) -> str:
    """The CPU a run with workers costs beyond the in-process run: their start-up (spawn, imports, first point)."""
    base = t["workers=0"]["cpu_s"]
    extra = [t[f"workers={w}"]["cpu_s"] - base for w in (1, 2)]
    return (
        f"{side}: CPU beyond the in-process run: 1 worker {extra[0]:+.2f} s, 2 workers {extra[1]:+.2f} s "
        f"({1e3 * extra[0] / n:+.2f} / {1e3 * extra[1] / n:+.2f} ms per point)"
    )


def _scaling(side: str, t: dict) -> str:
    """2 workers / 1 worker over the whole run and its second half, per pair of runs (best and median of the
    pairs when repeated), against the machine's own ratio around the same runs."""
    pairs = list(zip(t.get("runs=1", [t["workers=1"]]), t.get("runs=2", [t["workers=2"]])))
    whole = sorted(one["wall_s"] / two["wall_s"] for one, two in pairs)
    steady = sorted(two["second_half_pt_s"] / one["second_half_pt_s"] for one, two in pairs)
    machine = sorted(two["machine"] / one["machine"] for one, two in pairs)

    def spread(values: list[float]) -> str:
        if len(values) == 1:
            return f"{values[0]:.2f}x"
        return f"{values[-1]:.2f}x best, {values[len(values) // 2]:.2f}x median of {len(values)}"

    in_process = t["workers=0"]["wall_s"] / t["workers=1"]["wall_s"]
    return (
        f"{side}: 2 workers / 1 worker = {spread(whole)} over the run, {spread(steady)} over its second half "
        f"(start-up done); the machine's own ratio (2 processes of pure CPU load / 1, measured around the runs) "
        f"{spread(machine)} (fastest 1 worker / in-process = {in_process:.2f}x)"
    )


def run_side(label: str, src: Path, args, folder: Path) -> tuple[dict, dict]:
    """Run :func:`measure` in a fresh interpreter importing chatterlab from ``src``."""
    from _bench import python_env

    out = folder / f"{label}.json"
    cmd = [sys.executable, __file__, "--child", str(out), "--points", str(args.points), "--model", args.model]
    cmd += ["--repeats", str(args.repeats)]
    subprocess.run(cmd, env=python_env(src), check=True)
    with np.load(out.with_suffix(".npz")) as data:
        return json.loads(out.read_text()), dict(data)


def cli_runs(sides: dict[str, Path], args) -> None:
    """``chatterlab sweep STUDY --workers N`` in a fresh interpreter per run, as a user runs it: its runner
    has imported nothing of the points yet (no numba: :func:`measure`'s runner has, from its point loop).
    0 (in the runner), 1 and 2 workers alternately, ``--repeats`` times, each side in turn; wall seconds (the forkserver and
    its workers are not all reaped by the runner, so their CPU is not counted), with the machine's ratio."""
    from _bench import python_env

    n, walls = args.points, {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweep = study(folder, args.model, n)  # writes study.toml (and the model) into folder
        for k in range(args.repeats):
            for label, src in sides.items():
                for workers in (0, 1, 2):
                    machine = machine_throughput(max(workers, 1))
                    out = folder / f"{label}.{workers}.{k}"
                    cmd = [
                        sys.executable,
                        "-m",
                        "chatterlab.cli",
                        "sweep",
                        str(sweep.source),
                        "--workers",
                        str(workers),
                    ]
                    start = time.perf_counter()
                    subprocess.run(
                        [*cmd, "--out", str(out), "-q"], env=python_env(src), check=True, capture_output=True
                    )
                    wall = time.perf_counter() - start
                    walls.setdefault(label, []).append(
                        (workers, wall, (machine + machine_throughput(max(workers, 1))) / 2)
                    )
    for label, runs in walls.items():
        one = [(w, m) for k, w, m in runs if k == 1]
        two = [(w, m) for k, w, m in runs if k == 2]
        ratios = sorted(a[0] / b[0] for a, b in zip(one, two))
        machines = sorted(b[1] / a[1] for a, b in zip(one, two))
        best = {workers: min(w for k, w, _ in runs if k == workers) for workers in (0, 1, 2)}
        print(
            f"{label} (chatterlab sweep, fresh interpreter): in the runner {n / best[0]:.0f} pt/s, 1 worker "
            f"{n / best[1]:.0f} pt/s, 2 workers "
            f"{n / best[2]:.0f} pt/s (fastest of {len(one)}); 2 workers / 1 worker per pair: "
            f"{', '.join(f'{r:.2f}x' for r in ratios)}; the machine's own ratio {', '.join(f'{m:.2f}x' for m in machines)}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=3000, help="points of the study (default 3000)")
    parser.add_argument("--model", choices=("modal", "cross_slide"), default="modal")
    parser.add_argument(
        "--baseline", default=None, help="commit of the 'before' side (default: _bench.BASELINE_COMMIT)"
    )
    parser.add_argument("--after-only", action="store_true", help="measure this tree only (no baseline)")
    parser.add_argument(
        "--repeats", type=int, default=1, help="runs with 1 and 2 workers, alternately (default 1 each)"
    )
    parser.add_argument("--cli", action="store_true", help="time `chatterlab sweep` runs in fresh interpreters")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)  # one side, run by main()
    args = parser.parse_args()
    if args.child:
        measure(args.model, args.points, args.child, args.repeats)
        return
    from _bench import BASELINE_COMMIT, REPO, baseline_sources

    commit = args.baseline or BASELINE_COMMIT
    n = args.points
    if args.cli:
        print(f"study: {n} points of the {args.model} model")
        if args.after_only:
            cli_runs({"after": REPO / "src"}, args)
            return
        with baseline_sources(commit) as old_src:
            cli_runs({f"before ({commit})": old_src, "after": REPO / "src"}, args)
        return
    if args.after_only:
        print(f"study: {n} points of the {args.model} model; this tree only")
        with tempfile.TemporaryDirectory() as tmp:
            after, _ = run_side("after", REPO / "src", args, Path(tmp))
        print(f"one point: {1e3 * after['point']['cpu_s']:.2f} ms CPU ({1e3 * after['point']['wall_s']:.2f} ms wall)")
        print(_envelopes("after", after))
        for workers in WORKERS:
            a = after[f"workers={workers}"]
            print(
                f"{workers} workers: {n / a['wall_s']:.1f} pt/s, {1e3 * a['cpu_s'] / n:.2f} CPU ms/pt, batch {a['batch']}"
            )
        print(_scaling("after", after))
        print(_start_up("after", after, n))
        return
    print(f"study: {n} points of the {args.model} model; before = commit {commit}, after = this tree")
    with tempfile.TemporaryDirectory() as tmp, baseline_sources(commit) as old_src:
        before, before_cols = run_side("before", old_src, args, Path(tmp))
        after, after_cols = run_side("after", REPO / "src", args, Path(tmp))
    for key in after_cols:  # every run of this tree stored the same numbers as its in-process run, bit for bit
        np.testing.assert_array_equal(after_cols[key], after_cols["w0:" + key.split(":", 1)[1]], err_msg=key)
    print("\nlargest relative difference after/before over all points and runs:")
    for key in [k for k in before_cols if k.startswith("w0:")]:
        column = key.split(":", 1)[1]
        rtol = COLUMN_RTOL.get(column, 1e-12)
        for workers in WORKERS:
            np.testing.assert_allclose(
                after_cols[f"w{workers}:{column}"], before_cols[key], rtol=rtol, atol=0, err_msg=column
            )
        diff = np.abs(after_cols[key] / before_cols[key] - 1.0)
        print(f"  {column:16s} {np.nanmax(diff):.2e} (checked to rtol {rtol:g})")
    pb, pa = before["point"], after["point"]
    print(
        f"\none point, CPU ms best (median) of {LOOP_REPEATS} loops: before {1e3 * pb['cpu_s']:.2f} "
        f"({1e3 * pb.get('cpu_median_s', pb['cpu_s']):.2f}), after {1e3 * pa['cpu_s']:.2f} "
        f"({1e3 * pa.get('cpu_median_s', pa['cpu_s']):.2f}): {pb['cpu_s'] / pa['cpu_s']:.1f}x"
    )
    print(
        f"\n{'run_sweep':12s} {'before pt/s':>12s} {'after pt/s':>11s} {'speed-up':>9s} "
        f"{'before CPU ms/pt':>17s} {'after CPU ms/pt':>16s} {'batch':>6s}"
    )
    for workers in WORKERS:
        b, a = before[f"workers={workers}"], after[f"workers={workers}"]
        print(
            f"{workers} workers    {n / b['wall_s']:12.1f} {n / a['wall_s']:11.1f} {b['wall_s'] / a['wall_s']:8.2f}x "
            f"{1e3 * b['cpu_s'] / n:17.2f} {1e3 * a['cpu_s'] / n:16.2f} {a['batch']:>6}"
        )
    for side, t in (("before", before), ("after", after)):
        print(_envelopes(side, t))
    for side, t in (("before", before), ("after", after)):
        print(_scaling(side, t))
    for side, t in (("before", before), ("after", after)):
        print(_start_up(side, t, n))
    print("every run of this tree stored the numbers of its in-process run, bit for bit")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))  # _bench, also from another working directory
    main()
