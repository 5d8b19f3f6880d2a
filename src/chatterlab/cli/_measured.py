"""Reading a measured FRF for a command (``--frf``): the file, how it was read, the cut's directions."""

from __future__ import annotations

import sys

__all__ = ["read_measured_frf"]


def read_measured_frf(path: str, *, convention: str | None):
    """The FRF of ``--frf FILE`` (receptance), printing one line per note on how it was read.

    The notes (a detected separator or header, magnitude/phase columns, a conjugation for
    ``--convention minus``) go to stderr, so that the results on stdout stay the same.
    """
    from chatterlab.io import load_frf

    loaded = load_frf(path, convention=convention)
    for note in loaded.notes:
        print(f"{path}: {note}", file=sys.stderr)
    return loaded.frf
