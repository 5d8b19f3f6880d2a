"""What a long command tells the user while it runs, and how warnings look on the command line.

:class:`Progress` is the callback the long API functions take (``progress(stage, done, total)``,
e.g. :func:`~chatterlab.models.paper.paper_results`): on a terminal it writes one line per stage to
stderr — ``chatterlab paper: lobes 5/27, 4 s, about 9 s left`` — and nothing at all when stderr is
piped or redirected or with ``--quiet``, so scripts see only the results.  Counted stages are
shown at most once a second; the estimate of the time left assumes the remaining steps take as
long as the ones done.

:func:`short_warnings` makes every warning one line, ``chatterlab lobes: warning: ...``, shown once,
instead of Python's ``file:line: UserWarning`` followed by a line of source; ``main()`` installs it
for the command's run only, so the API and the tests keep Python's format.
"""

from __future__ import annotations

import contextlib
import sys
import time
import warnings
from collections.abc import Iterator
from typing import TextIO

__all__ = ["Progress", "short_warnings"]

#: Shortest interval between two lines of the same counted stage, s.
_MIN_INTERVAL_S = 1.0


class Progress:
    """Stage, count, elapsed time and time left of a command, on stderr when it is a terminal.

    Call it as the API does: ``progress("lobes", 5, 27)`` (step 5 of 27 done) or
    ``progress("writing the report")`` (a stage without a count).
    """

    def __init__(self, command: str, *, quiet: bool = False, stream: TextIO | None = None) -> None:
        self.command = command
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = not quiet and callable(isatty) and bool(isatty())
        self.start = time.monotonic()
        self._stage: str | None = None
        self._last = -float("inf")
        self._count_origin: tuple[int, float, int] | None = None  # (total, time, done) of the first count

    def __call__(self, stage: str, done: int | None = None, total: int | None = None) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        count = (done, total) if done is not None and total is not None and total > 0 else None
        final = count is not None and count[0] >= count[1]
        if stage == self._stage and now - self._last < _MIN_INTERVAL_S and not final:
            return
        elapsed = now - self.start
        line = f"chatterlab {self.command}: {stage}"
        if count is not None:
            n_done, n_total = count
            if self._count_origin is None or self._count_origin[0] != n_total:
                self._count_origin = (n_total, now, n_done)
            _, t0, done0 = self._count_origin
            line += f" {n_done}/{n_total}, {elapsed:.0f} s"
            if done0 < n_done < n_total:
                line += f", about {(now - t0) / (n_done - done0) * (n_total - n_done):.0f} s left"
        else:
            line += f", {elapsed:.0f} s"
        self.stream.write(line + "\n")
        self.stream.flush()
        self._stage, self._last = stage, now


def _one_line(command: str):
    shown: set[str] = set()

    def formatwarning(message, category, filename, lineno, line=None) -> str:
        text = " ".join(str(message).split())
        if text in shown:  # the same doubt raised again from another line of code
            return ""
        shown.add(text)
        return f"chatterlab {command}: warning: {text}\n"

    return formatwarning


@contextlib.contextmanager
def short_warnings(command: str) -> Iterator[None]:
    """Format warnings as one line naming the command, each text once, inside the block only.

    Replaces :func:`warnings.formatwarning` (not ``showwarning``), so that warnings recorded by
    ``warnings.catch_warnings(record=True)`` or ``pytest.warns`` are still recorded.
    """
    saved = warnings.formatwarning
    warnings.formatwarning = _one_line(command)
    try:
        yield
    finally:
        warnings.formatwarning = saved
