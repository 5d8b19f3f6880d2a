"""The ``chatterlab`` command: parse, call the public API, print, return an exit code.

Each sub-command lives in its own module of this package with two functions,
``register(subparsers)`` (adds its parser and ``set_defaults(run=...)``) and the ``run(args) -> int``
it names.  Modules are discovered by name, so a new command is a new file.  Bad input of any kind
(:class:`~chatterlab.errors.ChatterlabError`, a ``ValueError``) ends with one line on stderr and
exit code 2, never a traceback.

Every command declares its input and output files (:func:`._common.file_options`); :func:`main`
checks all outputs before the command computes anything and writes them together when it succeeds
(:class:`chatterlab._files.OutputSet`): a failing or interrupted command leaves no output behind, and
no output replaces an input.  When an output is ``-`` (standard output) the command's messages go to
stderr, so the output can be piped.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from chatterlab import __version__
from chatterlab.cli._common import error_message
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
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name; default ``sys.argv[1:]``.
    """
    from chatterlab.cli._common import declared_outputs

    parser = build_parser()
    words = list(sys.argv[1:] if argv is None else argv)
    command = next((w for w in words if not w.startswith("-")), "")
    try:
        with short_warnings(command):  # a value's unit is checked, and warned about, while parsing
            args = parser.parse_args(words)
    except SystemExit as exc:  # a usage error (exit 2, e.g. a bad unit in --c0), --help or --version (0)
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return 0
    # Long commands report their stages through args.progress (a no-op unless stderr is a terminal).
    args.progress = Progress(args.command, quiet=args.quiet)
    outputs = None
    try:
        args.outputs = outputs = declared_outputs(args)
        messages = contextlib.redirect_stdout(sys.stderr) if outputs.uses_stdout else contextlib.nullcontext()
        with messages, short_warnings(args.command):
            code = int(args.run(args) or 0)
        if code == 0:
            outputs.commit()
        return code
    except (ChatterlabError, ValueError, OSError) as exc:
        # OSError: a missing or unreadable file; ValueError: a bad option value.  API argument
        # names become the command's flags (docs/conventions.md "Errors").
        print(f"chatterlab {args.command}: error: {error_message(exc, args)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"chatterlab {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        if outputs is not None:
            outputs.discard()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
