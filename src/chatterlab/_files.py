"""Safe output files: nothing half-written, nothing of the user's replaced or deleted.

Two layers share one set of rules:

* :func:`atomic_write` — one file from the API: written next to its target and renamed onto it.
* :class:`OutputSet` — every output of one command: each checked *before* any computation (not an
  input, not another output, not a folder, its folder creatable), staged while the command runs, and
  committed together at the end, or discarded together when the command fails.

The rules, the same for both:

* ``-`` is standard output (for text outputs of an :class:`OutputSet`).
* A symbolic link is followed: its target is replaced, the link stays.
* A device node, FIFO or socket (``/dev/null``, ``/dev/stdout``) is written in place, never replaced.
* A new file gets the permissions the user's umask gives (0666 & ~umask), a replaced file keeps its
  own; a new folder 0777 & ~umask.
* A folder output (``paper --out``) replaces an existing folder only when that folder is empty or a
  previous chatterlab output (it holds the marker file :data:`OUTPUT_MARKER`, or only files the new
  output writes too).  The current folder, an ancestor of it, the home folder and ``/`` are refused.
  The swap is two renames with SIGINT/SIGTERM held off between them, so an interrupt leaves either the
  old or the new folder whole.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import stat
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from chatterlab.errors import ConfigError

__all__ = ["atomic_write", "OutputSet", "OUTPUT_MARKER", "STDOUT"]

STDOUT = "-"
OUTPUT_MARKER = ".chatterlab-output"

OutputKind = Literal["text", "binary", "folder", "files"]


def _umask() -> int:
    """The process umask, read without changing it where the system allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # elsewhere: the classic read-by-setting, restored at once
    os.umask(mask)
    return mask


def _is_special(path: Path) -> bool:
    """A device node, FIFO or socket: written in place, never replaced by a regular file."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _settle_mode(tmp: Path, target: Path) -> None:
    """Give ``tmp`` the mode of the file it replaces, or the umask's for a new file."""
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except OSError:
        mode = 0o666 & ~_umask()
    os.chmod(tmp, mode)


def _copy_into(source: Path, target: Path | None) -> None:
    """Write the bytes of ``source`` in place into ``target`` (a device) or to stdout (``None``)."""
    data = source.read_bytes()
    if target is None:
        sys.stdout.flush()
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
    else:
        with open(target, "wb") as sink:
            sink.write(data)


def atomic_write(path: str | os.PathLike, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file in the target's folder, then rename it to ``path``.

    ``tmp_path`` keeps the target's suffix (writers pick the format from it).  A symbolic link is
    followed; a device node is written in place.  On any error the target is untouched and the
    temporary file removed.  Returns ``path``.
    """
    given = Path(path)
    target = Path(os.path.realpath(given))
    if target.is_dir():
        raise ConfigError(f"output {str(given)!r}: is a folder; give a file name")
    folder = target.parent
    if not folder.is_dir():
        raise ConfigError(f"output {str(given)!r}: folder {str(given.parent)!r} does not exist")
    special = _is_special(target)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=target.suffix, dir=tempfile.gettempdir() if special else folder
    )
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        if special:
            _copy_into(tmp_path, target)
        else:
            _settle_mode(tmp_path, target)
            os.replace(tmp_path, target)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()
    return given


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Defer SIGINT and SIGTERM while a few renames run; they take effect, in order, right after.

    Python's handlers run in the main thread only, so swapping them defers a signal whichever
    thread the system delivers it to (a thread's signal mask would not).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    held = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda signum, frame: received.append(signum)) for s in held}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        for signum in dict.fromkeys(received):
            signal.raise_signal(signum)


def _same_place(a: Path, b: Path) -> bool:
    """``a`` and ``b`` name one file (through links, ``..`` or hard links)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _creatable_folder(folder: Path, label: str) -> None:
    """``folder`` exists as a folder, or its nearest existing ancestor is a writable folder."""
    probe = folder
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"{label}: {str(probe)!r} is not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(f"{label}: cannot write in folder {str(probe)!r}")


@dataclass
class _Output:
    """One declared output: where it goes and what has been staged for it."""

    flag: str
    given: str
    kind: OutputKind
    target: Path | None  # resolved path; None for stdout
    special: bool = False
    staged: list[tuple[Path, Path | None]] = field(default_factory=list)  # (temporary, final; None: stdout)
    folder: Path | None = None  # a staged folder (kind "folder")

    @property
    def label(self) -> str:
        return f"{self.flag} {self.given!r}" if self.flag != self.given else repr(self.given)


class OutputSet:
    """The outputs of one command: declared and checked first, written at the end, all or none.

    >>> outputs = OutputSet(command="lobes")
    >>> outputs.add_input("--frf", "m.csv")                    # doctest: +SKIP
    >>> outputs.declare("--csv", "lobes.csv", kind="text")     # checked now   # doctest: +SKIP
    >>> outputs.write("--csv", diagram.to_csv)                  # staged         # doctest: +SKIP
    >>> outputs.commit()                                        # all renamed    # doctest: +SKIP

    A command that fails calls :meth:`discard` (the CLI does both): no output file appears, no folder
    it created remains.
    """

    def __init__(self, *, command: str) -> None:
        self.command = command
        self._inputs: list[tuple[str, Path]] = []
        self._outputs: dict[str, _Output] = {}
        self._created: list[Path] = []
        self._scratch: Path | None = None

    # -- declaring -------------------------------------------------------------------------------

    def add_input(self, flag: str, path: str | os.PathLike) -> None:
        """Record an input file; no output may be written onto it."""
        self._inputs.append((flag, Path(path)))

    @property
    def uses_stdout(self) -> bool:
        """Some output goes to standard output (the command's messages then go to stderr)."""
        return any(o.target is None for o in self._outputs.values())

    def declare(self, flag: str, path: str | os.PathLike, *, kind: OutputKind) -> None:
        """Check the output of ``flag`` now, before anything is computed.

        ``kind``: ``"text"`` (may be ``-``), ``"binary"`` (a file whose format follows its suffix),
        ``"folder"`` (a folder written whole and swapped in), ``"files"`` (a folder that files are
        written into; created when missing).
        """
        given = os.fspath(path)
        if given == STDOUT:
            if kind != "text":
                raise ConfigError(
                    f"{flag} -: standard output takes text; give a file name (its suffix sets the format)"
                )
            if self.uses_stdout:
                raise ConfigError(f"{flag} -: another output already goes to standard output")
            self._outputs[flag] = _Output(flag, given, kind, None)
            return
        if not given:
            raise ConfigError(f"{flag}: expected a path, got an empty string")
        target = Path(os.path.realpath(given))
        output = _Output(flag, given, kind, target, special=_is_special(target))
        if output.special and kind in ("folder", "files"):
            raise ConfigError(f"{output.label}: is not a folder")
        for in_flag, in_path in self._inputs:
            if _same_place(target, in_path) or (kind == "folder" and _inside(in_path, target)):
                raise ConfigError(
                    f"{output.label}: would overwrite the input {in_flag} {str(in_path)!r}; choose another output name"
                )
        for other in self._outputs.values():
            if other.target is None:
                continue
            if (
                target == other.target
                or (other.kind == "folder" and _inside(target, other.target))
                or (kind == "folder" and _inside(other.target, target))
            ):
                raise ConfigError(f"{output.label}: the same path as {other.label}; give each output its own")
        if kind == "folder":
            self._check_replaceable_folder(output)
        elif kind == "files":
            if target.exists() and not target.is_dir():
                raise ConfigError(f"{output.label}: exists and is not a folder")
            _creatable_folder(target, output.label)
        else:
            if target.is_dir():
                raise ConfigError(f"{output.label}: is a folder; give a file name")
            if not output.special:
                _creatable_folder(target.parent, output.label)
        self._outputs[flag] = output

    def _check_replaceable_folder(self, output: _Output) -> None:
        target = output.target
        assert target is not None
        here = Path(os.path.realpath(os.getcwd()))
        home = Path(os.path.realpath(Path.home()))
        if target == here or _inside(here, target) or target == home or target.parent == target:
            raise ConfigError(
                f"{output.label}: refusing to replace the current, home or root folder; "
                "give a folder of its own, e.g. results"
            )
        if target.exists():
            if not target.is_dir():
                raise ConfigError(f"{output.label}: exists and is not a folder")
            if not _previous_output(target, None):
                raise ConfigError(
                    f"{output.label}: exists and is not a chatterlab output folder (it holds other "
                    "files); give a new or empty folder"
                )
        _creatable_folder(target.parent, output.label)

    def __contains__(self, flag: str) -> bool:
        return flag in self._outputs

    # -- staging ---------------------------------------------------------------------------------

    def _scratch_dir(self) -> Path:
        if self._scratch is None:
            self._scratch = Path(tempfile.mkdtemp(prefix=f"chatterlab-{self.command}-"))
        return self._scratch

    def _make_folder(self, folder: Path) -> None:
        """Create ``folder`` and its missing parents, remembering them for :meth:`discard`."""
        missing = []
        probe = folder
        while not probe.exists():
            missing.append(probe)
            probe = probe.parent
        for path in reversed(missing):
            path.mkdir()
            self._created.append(path)

    def _output(self, flag: str) -> _Output:
        try:
            return self._outputs[flag]
        except KeyError:
            raise KeyError(f"output {flag!r} was not declared") from None

    def write(self, flag: str, write: Callable[[Path], object], *, name: str | None = None) -> None:
        """Stage the output of ``flag``: ``write(tmp_path)`` writes the file (``tmp_path`` keeps the suffix).

        ``name``: the file's name inside a ``"files"`` folder output.
        """
        output = self._output(flag)
        if output.kind == "folder":
            raise TypeError(f"{flag}: a folder output is filled through folder()")
        if (output.kind == "files") != (name is not None):
            raise TypeError(f"{flag}: give name= exactly for a 'files' output")
        if output.target is None or output.special:
            final = output.target
            suffix = final.suffix if final is not None else ""
            tmp_dir = self._scratch_dir()
        else:
            final = output.target / name if name is not None else output.target
            if name is not None and (Path(name).name != name or name in ("", ".", "..")):
                raise ValueError(f"{flag}: {name!r} is not a plain file name")
            if any(f == final for _, f in output.staged):
                raise ValueError(f"{flag}: {name!r} written twice")
            self._make_folder(final.parent)
            suffix, tmp_dir = final.suffix, final.parent
        fd, tmp = tempfile.mkstemp(prefix=f".{final.name if final else 'stdout'}.", suffix=suffix, dir=tmp_dir)
        os.close(fd)
        tmp_path = Path(tmp)
        output.staged.append((tmp_path, final))  # registered first, so discard() removes it on failure
        write(tmp_path)

    def write_text(self, flag: str, text: str, *, name: str | None = None) -> None:
        """Stage ``text`` (UTF-8) as the output of ``flag``."""
        self.write(flag, lambda p: p.write_text(text, encoding="utf-8"), name=name)

    def folder(self, flag: str) -> Path:
        """The staging folder of a ``"folder"`` output: fill it, and :meth:`commit` swaps it in."""
        output = self._output(flag)
        if output.kind != "folder":
            raise TypeError(f"{flag}: not a folder output")
        if output.folder is None:
            assert output.target is not None
            self._make_folder(output.target.parent)
            output.folder = Path(tempfile.mkdtemp(prefix=f".{output.target.name}.", dir=output.target.parent))
        return output.folder

    # -- committing ------------------------------------------------------------------------------

    def commit(self) -> None:
        """Move every staged output into place; the staged files of undeclared writes are none."""
        try:
            for output in self._outputs.values():
                if output.kind == "folder" and output.folder is not None:
                    self._swap_folder(output)
                for tmp, final in output.staged:
                    if final is None or _is_special(final):
                        _copy_into(tmp, final)
                        tmp.unlink()
                    else:
                        _settle_mode(tmp, final)
                        os.replace(tmp, final)
                output.staged.clear()
            self._created.clear()
        finally:
            self.discard()

    def _swap_folder(self, output: _Output) -> None:
        staged, target = output.folder, output.target
        assert staged is not None and target is not None
        if target.exists() and not _previous_output(target, staged):
            raise ConfigError(
                f"{output.label}: exists and is not a chatterlab output folder (it holds other "
                "files); give a new or empty folder"
            )
        (staged / OUTPUT_MARKER).write_text(f"written by chatterlab {self.command}\n", encoding="utf-8")
        os.chmod(staged, 0o777 & ~_umask())
        aside = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.", dir=target.parent))
        try:
            with _signals_held():  # an interrupt waits until one whole folder stands at ``target``
                if target.exists():
                    os.rename(target, aside / target.name)
                try:
                    os.rename(staged, target)
                except OSError:
                    if (aside / target.name).exists():
                        os.rename(aside / target.name, target)
                    raise
                output.folder = None
        finally:
            shutil.rmtree(aside, ignore_errors=True)

    def discard(self) -> None:
        """Remove everything staged and every folder this set created; outputs already committed stay."""
        for output in self._outputs.values():
            for tmp, _ in output.staged:
                tmp.unlink(missing_ok=True)
            output.staged.clear()
            if output.folder is not None:
                shutil.rmtree(output.folder, ignore_errors=True)
                output.folder = None
        for folder in reversed(self._created):
            with contextlib.suppress(OSError):
                folder.rmdir()  # only when empty: never a file of the user's
        self._created.clear()
        if self._scratch is not None:
            shutil.rmtree(self._scratch, ignore_errors=True)
            self._scratch = None


def _inside(path: Path, folder: Path) -> bool:
    """``path`` lies inside ``folder`` (after resolving both)."""
    p, f = Path(os.path.realpath(path)), Path(os.path.realpath(folder))
    return p != f and f in p.parents


def _previous_output(folder: Path, staged: Path | None) -> bool:
    """``folder`` may be replaced: empty, marked as a chatterlab output, or holding only what ``staged`` holds."""
    entries = {e.name for e in folder.iterdir()}
    if not entries or OUTPUT_MARKER in entries:
        return True
    if staged is None:
        # Before the run: an unmarked folder of an older chatterlab holds its report and summary,
        # files only; the exact check against the new output's names comes at commit.
        return {"report.html", "summary.json"} <= entries and all((folder / e).is_file() for e in entries)
    return entries <= {e.name for e in staged.iterdir()}
