"""Reading input files with limits: the one way chatterlab opens a file it did not write.

Every reader of a user's file goes through here, so that a corrupt, hostile or simply wrong file
ends in one :class:`~chatterlab.errors.DataFormatError` (data files) or
:class:`~chatterlab.errors.ConfigError` (TOML model and study files) that names the file — never a
traceback, a hang or an exhausted memory:

* only regular files are read: a device (``/dev/zero``), FIFO, socket or folder is refused before
  it is opened, so nothing reads forever;
* each :class:`FileKind` has a size limit, checked on the file's size and again while reading
  (a file may grow, ``/proc`` files report size 0);
* text is UTF-8, with or without a byte-order mark (``utf-8-sig``), for CSV and TOML alike;
* TOML: dotted keys are limited to :data:`MAX_TOML_KEY_PARTS` parts before :mod:`tomllib` sees
  them (it takes quadratic time and memory on long ones), the parsed data to
  :data:`MAX_TOML_DEPTH` levels of nesting and its integers to the 64-bit range the TOML
  specification sets (a 401-digit integer overflows ``float()`` later);
* ``.npz``: each array's header is read first and its size checked against the bytes the archive
  holds and :data:`MAX_NPZ_ARRAY_BYTES`, so a header claiming a 200000 × 200000 array allocates
  nothing; pickled (object) arrays are refused;
* :func:`library_errors` translates what a parsing library raises on bad content (pyuff's bare
  ``Exception``, ``zipfile.BadZipFile``, numpy's ``ValueError``, ``UnicodeDecodeError``,
  ``RecursionError``, ``MemoryError``) into our error with the file's name.

Messages never quote a file's content — at most its line number and what was expected there —
because a path given by mistake (an FE matrix path of ``/etc/shadow``) must not be printed.
"""

from __future__ import annotations

import math
import os
import re
import stat
import tomllib
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chatterlab.errors import ChatterlabError, ConfigError, DataFormatError

__all__ = [
    "FileKind",
    "FRF_FILE",
    "MATRIX_FILE",
    "MODEL_FILE",
    "STUDY_FILE",
    "NPZ_ARCHIVE",
    "MAX_TOML_DEPTH",
    "MAX_TOML_KEY_PARTS",
    "MAX_NPZ_ARRAY_BYTES",
    "MAX_NPZ_TOTAL_BYTES",
    "checked_path",
    "read_bytes",
    "read_text",
    "read_toml",
    "read_npz_arrays",
    "library_errors",
]

_MiB = 1 << 20


@dataclass(frozen=True)
class FileKind:
    """What a file is for messages (``"FRF file"``), its size limit in bytes and its error class."""

    name: str
    max_bytes: int
    error: type[ChatterlabError] = DataFormatError

    @property
    def a_name(self) -> str:
        """The name with its article: "an FRF file", "a model file"."""
        return f"{'an' if self.name[0] in 'AEFHILMNORSX.' else 'a'} {self.name}"


# A CSV FRF row is ~60 bytes: 1 GiB holds ~17 M frequencies; a dense 10 000-DOF Matrix Market
# file ~2.5 GB would not be an FE matrix anyone writes as text; model and study files are
# hand-written and a few kB.
FRF_FILE = FileKind("FRF file", 1024 * _MiB)
MATRIX_FILE = FileKind("matrix file", 1024 * _MiB)
MODEL_FILE = FileKind("model file", 16 * _MiB, ConfigError)
STUDY_FILE = FileKind("study file", 16 * _MiB, ConfigError)
NPZ_ARCHIVE = FileKind(".npz archive", 4096 * _MiB)

#: Nesting levels of tables and arrays in a parsed TOML file (chatterlab's files use ≤ 7).
MAX_TOML_DEPTH = 32
#: Parts of one dotted key (``a.b.c`` has 3), checked on the text before it is parsed.
MAX_TOML_KEY_PARTS = 32
#: Bytes of one array of an ``.npz`` archive: a dense 11 585-DOF matrix of float64.
MAX_NPZ_ARRAY_BYTES = 1024 * _MiB
#: Bytes of all arrays read from one archive (a dense M and K at the limit, and their DOF map).
MAX_NPZ_TOTAL_BYTES = 3 * MAX_NPZ_ARRAY_BYTES

_INT64 = (-(2**63), 2**63 - 1)


def _size(n_bytes: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{int(n_bytes)} bytes"


def checked_path(path: str | os.PathLike, kind: FileKind) -> Path:
    """``path`` if it names a regular file within ``kind``'s size limit; else ``kind.error``.

    A missing or unreadable file is a ``kind.error`` too, with the system's reason.
    """
    file = Path(path)
    try:
        info = os.stat(file)  # follows symbolic links: what matters is what would be read
    except OSError as exc:
        raise kind.error(f"{file}: cannot read the {kind.name}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise kind.error(f"{file}: is a folder, expected {kind.a_name}")
    if not stat.S_ISREG(info.st_mode):
        raise kind.error(f"{file}: not a regular file (a device, pipe or socket), expected {kind.a_name}")
    if info.st_size > kind.max_bytes:
        raise kind.error(f"{file}: {_size(info.st_size)} is more than {kind.a_name} may hold ({_size(kind.max_bytes)})")
    return file


def read_bytes(path: str | os.PathLike, kind: FileKind) -> bytes:
    """The content of a regular file, at most ``kind.max_bytes``."""
    file = checked_path(path, kind)
    try:
        with open(file, "rb") as handle:
            data = handle.read(kind.max_bytes + 1)
    except OSError as exc:
        raise kind.error(f"{file}: cannot read the {kind.name}: {exc.strerror or exc}") from None
    if len(data) > kind.max_bytes:
        raise kind.error(f"{file}: more than {kind.a_name} may hold ({_size(kind.max_bytes)})")
    return data


def read_text(path: str | os.PathLike, kind: FileKind) -> str:
    """The UTF-8 text of a file (a leading byte-order mark is dropped), checked as :func:`read_bytes`."""
    data = read_bytes(path, kind)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise kind.error(f"{path}: not UTF-8 text (line {line}, byte {exc.start}); expected {kind.a_name}") from None


@contextmanager
def library_errors(where: str, kind: FileKind, *, any_exception: bool = False) -> Iterator[None]:
    """Turn what a parsing library raises on bad content into ``kind.error`` naming ``where``.

    The library's own message is dropped: it may quote the file (numpy's ``could not convert
    string to float: '…'``).  ``any_exception=True`` is for libraries that raise bare
    ``Exception`` (pyuff), so that every failure of theirs is the file's fault, not a traceback.
    Our own errors pass through unchanged.
    """
    try:
        yield
    except ChatterlabError:
        raise
    except UnicodeDecodeError as exc:
        raise kind.error(f"{where}: cannot read the {kind.name}: not UTF-8 text (byte {exc.start})") from None
    except RecursionError:
        raise kind.error(f"{where}: cannot read the {kind.name}: nested too deeply") from None
    except MemoryError:
        raise kind.error(f"{where}: cannot read the {kind.name}: needs more memory than is available") from None
    except (zipfile.BadZipFile, zlib.error, EOFError):
        raise kind.error(f"{where}: cannot read the {kind.name}: corrupt or truncated") from None
    except (ValueError, OverflowError, KeyError, IndexError, TypeError):
        raise kind.error(f"{where}: cannot read the {kind.name}: malformed content") from None
    except OSError as exc:
        raise kind.error(f"{where}: cannot read the {kind.name}: {exc.strerror or type(exc).__name__}") from None
    except Exception:
        if not any_exception:
            raise
        raise kind.error(f"{where}: cannot read the {kind.name}: malformed content") from None


# ----------------------------------------------------------------------------- TOML
# A bare, "basic" or 'literal' key part; possessive (++, *+) so that no part is scanned twice.
_KEY_PART = r"""(?:[A-Za-z0-9_-]++|"(?:[^"\\\n]|\\.)*+"|'[^'\n]*+')"""
# More than MAX_TOML_KEY_PARTS parts.  A chain starts only where no part, dot or quote precedes, so
# the search is linear in the text (0.8 s for 15 MB of numbers); a string holding 33 dotted words
# after a space would be refused too, which no chatterlab file has.
_LONG_DOTTED_KEY = re.compile(
    rf"""(?<![A-Za-z0-9_.'"-]){_KEY_PART}(?:[ \t]*+\.[ \t]*+{_KEY_PART}){{{MAX_TOML_KEY_PARTS}}}"""
)


def read_toml(path: str | os.PathLike, kind: FileKind = MODEL_FILE) -> dict:
    """Parse a TOML file with the limits of the module docstring; errors are ``kind.error``.

    A syntax error is reported with tomllib's line and column (its messages never quote the text).
    """
    text = read_text(path, kind)
    source = os.fspath(path)
    long_key = _LONG_DOTTED_KEY.search(text)
    if long_key is not None:
        line = text.count("\n", 0, long_key.start()) + 1
        raise kind.error(f"{source}:{line}: a dotted key of more than {MAX_TOML_KEY_PARTS} parts")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise kind.error(f"{source}: invalid TOML: {exc}") from None
    except ValueError:  # int() of more digits than Python converts (sys.get_int_max_str_digits)
        raise kind.error(f"{source}: invalid TOML: an integer of thousands of digits") from None
    except RecursionError:
        raise kind.error(f"{source}: arrays or tables nested more than {MAX_TOML_DEPTH} deep") from None
    check_toml_values(data, source, kind)
    return data


def check_toml_values(data: Mapping, source: str, kind: FileKind = MODEL_FILE) -> None:
    """Refuse nesting deeper than :data:`MAX_TOML_DEPTH` and integers outside 64 bits.

    The TOML specification requires integers to fit 64 bits and an error otherwise; tomllib
    returns Python integers of any size.  The walk is iterative: depth is what is being checked.
    """
    pending: list[tuple[object, str, int]] = [(data, "", 0)]
    while pending:
        value, key, depth = pending.pop()
        if depth > MAX_TOML_DEPTH:
            raise kind.error(f"{source}: {key}: arrays or tables nested more than {MAX_TOML_DEPTH} deep")
        if isinstance(value, Mapping):
            pending.extend((v, f"{key}.{k}" if key else str(k), depth + 1) for k, v in value.items())
        elif isinstance(value, list):
            pending.extend((v, f"{key}[{i}]", depth + 1) for i, v in enumerate(value))
        elif isinstance(value, int) and not isinstance(value, bool) and not _INT64[0] <= value <= _INT64[1]:
            digits = len(str(abs(value)))  # tomllib refuses more than Python's 4300 digits
            raise kind.error(
                f"{source}: {key}: an integer of {digits} digits is outside the 64-bit range of TOML "
                f"(|n| < 9.2e18); write a float (e.g. 1.5e20) if that is the value"
            )


# ----------------------------------------------------------------------------- .npz
def _array_header(member, where: str) -> tuple[tuple[int, ...], np.dtype]:
    version = np.lib.format.read_magic(member)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(member)
    elif version in ((2, 0), (3, 0)):
        shape, _, dtype = np.lib.format.read_array_header_2_0(member)
    else:
        raise DataFormatError(f"{where}: .npy format version {version} is not supported")
    return tuple(int(n) for n in shape), dtype


def read_npz_arrays(
    path: str | os.PathLike, *, names: tuple[str, ...] | None = None, kind: FileKind = NPZ_ARCHIVE
) -> dict[str, np.ndarray]:
    """The arrays ``names`` (default: all) of an ``.npz`` archive by name, each checked before it is loaded.

    Refused (``kind.error`` naming the file and the array): not a zip archive, a corrupt or
    truncated member, a pickled (object) array, an array larger than :data:`MAX_NPZ_ARRAY_BYTES`
    or than the bytes the archive holds for it, arrays of more than :data:`MAX_NPZ_TOTAL_BYTES`
    together.  A name the archive lacks is simply absent from the result.
    """
    file = checked_path(path, kind)
    arrays: dict[str, np.ndarray] = {}
    total = 0
    with library_errors(str(file), kind), zipfile.ZipFile(file) as archive:
        for info in archive.infolist():
            name = info.filename[: -len(".npy")]
            if not info.filename.endswith(".npy") or (names is not None and name not in names):
                continue
            where = f"{file}: array {name!r}"
            with archive.open(info) as member:
                shape, dtype = _array_header(member, where)
                header_bytes = member.tell()
            if dtype.hasobject:
                raise kind.error(f"{where}: holds Python objects (pickled data), expected numbers")
            n_bytes = math.prod(shape) * dtype.itemsize
            if n_bytes > MAX_NPZ_ARRAY_BYTES:
                raise kind.error(
                    f"{where}: shape {shape} of {dtype} is {_size(n_bytes)}, more than the "
                    f"{_size(MAX_NPZ_ARRAY_BYTES)} an array may have"
                )
            total += n_bytes
            if total > MAX_NPZ_TOTAL_BYTES:
                raise kind.error(f"{where}: the arrays read so far hold more than {_size(MAX_NPZ_TOTAL_BYTES)}")
            if header_bytes + n_bytes > info.file_size:
                raise kind.error(
                    f"{where}: its header announces shape {shape} ({_size(n_bytes)}) but the archive holds "
                    f"{_size(max(info.file_size - header_bytes, 0))} of data"
                )
            with archive.open(info) as member:
                arrays[name] = np.lib.format.read_array(member, allow_pickle=False)
    return arrays
