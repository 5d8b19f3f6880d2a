"""The ``chatterlab`` command: parse, call the public API, print, return an exit code.

Each sub-command lives in its own module of this package with two functions,
``register(subparsers)`` (adds its parser and ``set_defaults(run=...)``) and the ``run(args) -> int``
it names.  Modules are discovered by name, so a new command is a new file.  Bad input of any kind
(:class:`~chatterlab.errors.ChatterlabError`, a ``ValueError``) ends with one line on stderr and
exit code 2, never a traceback; no output file is left half-written (see :mod:`._common`).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from chatterlab import __version__
from chatterlab.cli._progress import Progress, short_warnings
from chatterlab.errors import ChatterlabError

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors in one line with exit code 2 (as argparse does)."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


_QUIET_HELP = "no progress lines on the terminal (they are never written when stderr is not a terminal)"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="chatterlab", description="Regenerative chatter before the cut: modes, FRFs, lobes.")
    parser.add_argument("--version", action="version", version=f"chatterlab {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help=_QUIET_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        module.register(sub)
    for command in sub.choices.values():
        # also after the command (``chatterlab paper --quiet``); SUPPRESS keeps the global value
        command.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help=_QUIET_HELP)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    # Long commands report their stages through args.progress (a no-op unless stderr is a terminal).
    args.progress = Progress(args.command, quiet=args.quiet)
    try:
        with short_warnings(args.command):
            return int(args.run(args) or 0)
    except (ChatterlabError, ValueError, OSError) as exc:
        # OSError: a missing or unreadable file; ValueError: a bad option value.
        print(f"chatterlab {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"chatterlab {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
