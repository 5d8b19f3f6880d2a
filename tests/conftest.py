"""Fixtures shared across the test packages: expensive results computed once per session."""

import numpy as np
import pytest


@pytest.fixture(scope="session")
def paper_quick_progress():
    """The paper's analyses on a reduced grid and the ``(stage, done, total)`` progress calls they made."""
    from chatterlab.models.paper import paper_results

    calls = []
    results = paper_results(
        n_freq=80,
        n_speeds=40,
        delta=np.array([1e9, 1e11]),
        n_stroke=2,
        progress=lambda stage, done, total: calls.append((stage, done, total)),
    )
    return results, tuple(calls)


@pytest.fixture(scope="session")
def paper_quick(paper_quick_progress):
    """The paper's analyses on the built-in cross slide on a reduced grid (as ``paper --quick`` and smaller).

    Shared by every test that needs a :class:`~chatterlab.models.paper.PaperResults`; treat it as read-only.
    """
    return paper_quick_progress[0]


@pytest.fixture(scope="session")
def paper_quick_out(tmp_path_factory, paper_quick):
    """``chatterlab paper --quick`` run once on :func:`paper_quick`: its output folder and printed text.

    The one test run that draws every figure of the report (PNG, SVG and report.html); the tests of
    the figures, the HTML and the command's files read what it wrote.
    """
    import contextlib
    import io
    from types import SimpleNamespace

    import chatterlab.models.paper
    from chatterlab.cli import main

    folder = tmp_path_factory.mktemp("paper") / "results"
    stdout = io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(stdout):
        mp.setattr(chatterlab.models.paper, "paper_results", lambda model, **sizes: paper_quick)
        code = main(["paper", "--out", str(folder), "--quick"])
    assert code == 0
    return SimpleNamespace(folder=folder, stdout=stdout.getvalue())
