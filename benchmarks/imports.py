"""Benchmark: import times of the main modules, ``chatterlab --help`` and a study worker's start-up (issue 17).

Before (the sources of ``--baseline``, default ``_bench.BASELINE_COMMIT``, exported with
``git archive``) and after (this tree), in the same run, each case in a fresh interpreter, before
and after alternating: the best of ``--repeat`` runs (default 5) of the wall time and of the CPU
time (user + system of the child), and the heavy libraries the import left loaded.

* ``import M`` for the main modules (``python -c "import M"``, interpreter start included);
* ``chatterlab --help`` (``python -m chatterlab.cli --help``: every command registers its options);
* a worker's start-up: from creating ``run_sweep``'s local pool of one worker (a fork of its
  forkserver where the platform has one, else spawned) to the result of its first (empty) task,
  measured inside the child — the forkserver's own start-up, paid once per pool, is not in it
  (``tests/test_import_time.py`` bounds the two together); and with a first point (a model file's
  model and its lobes: the imports of every study point).

    .venv/bin/python benchmarks/imports.py [--repeat 5] [--baseline COMMIT]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

MODULES = (
    "chatterlab",
    "chatterlab.cli",
    "chatterlab.dynamics",
    "chatterlab.process",
    "chatterlab.simulation",
    "chatterlab.studies",
    "chatterlab.io",
    "chatterlab.why",
    "chatterlab.web",
)
HEAVY = ("scipy.optimize", "scipy.signal", "scipy.stats", "matplotlib", "numba", "plotly", "starlette", "h5py")
WORKER = """
import time
t0 = time.perf_counter()
from chatterlab.studies.execute import _local_pool
pool = _local_pool(1)
{submit}.result()
print(time.perf_counter() - t0)
pool.shutdown()
"""
# A first point's imports: a model file read, lobes of an SDOF (the chain every study point runs).
FIRST_POINT = (
    "from chatterlab.io import model_from_dict\n"
    "from chatterlab.process import lobes\n"
    "m = model_from_dict({'structure': {'kind': 'modal', 'directions': ['y'], "
    "'modes': [{'freq_hz': 150.0, 'zeta': 0.03, 'k': 2e7}]}, 'cut': {'c0': 2e9, 'normal': [1.0], 'force': [1.0]}})\n"
    "lobes(m.system(with_drive=True), m.cut, speed_rpm=(1000.0, 12000.0), n_speeds=60)"
)


def timed(args: list[str], env: dict) -> tuple[float, float, str]:
    """Wall and CPU seconds of a child interpreter, and its standard output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, check=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime, done.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per case, the best counts (default 5)")
    parser.add_argument(
        "--baseline", default=None, help="commit of the 'before' side (default: _bench.BASELINE_COMMIT)"
    )
    args = parser.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _bench import BASELINE_COMMIT, REPO, baseline_sources, python_env

    commit = args.baseline or BASELINE_COMMIT
    report = f"import json, sys; print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    cases = [(f"import {m}", ["-c", f"import {m}\n{report}"]) for m in MODULES]
    cases += [
        ("chatterlab --help", ["-m", "chatterlab.cli", "--help"]),
        ("worker start-up", ["-c", WORKER.format(submit="pool.submit(int)")]),
        ("worker start-up + 1st point", ["-c", WORKER.format(submit=f"pool.submit(exec, {FIRST_POINT!r})")]),
    ]
    print(f"before = commit {commit}, after = this tree; best of {args.repeat} runs, s (interpreter start included)")
    print(
        f"{'case':28s} {'before wall':>11s} {'after wall':>10s} {'before CPU':>10s} {'after CPU':>9s}  heavy modules loaded after"
    )
    with baseline_sources(commit) as old_src:
        envs = {"before": python_env(old_src), "after": python_env(REPO / "src")}
        for name, argv in cases:
            best = {side: [float("inf"), float("inf")] for side in envs}
            loaded = {}
            for _ in range(args.repeat):
                for side, env in envs.items():  # alternating, so that a change of load hits both
                    wall, cpu, out = timed(argv, env)
                    if name.startswith("worker"):
                        wall = float(out.strip())
                    best[side] = [min(best[side][0], wall), min(best[side][1], cpu)]
                    if name.startswith("import"):
                        loaded[side] = json.loads(out.strip().splitlines()[-1])
            heavy = f"{loaded['before']} -> {loaded['after']}" if loaded else ""
            print(
                f"{name:28s} {best['before'][0]:11.3f} {best['after'][0]:10.3f} "
                f"{best['before'][1]:10.3f} {best['after'][1]:9.3f}  {heavy}"
            )
    print("worker start-up: wall from creating the pool to the first result; CPU of the whole child with its worker")


if __name__ == "__main__":
    main()
