"""The documents' console blocks are run and their shown outputs compared, so no document goes stale.

Every fenced ```console block of README.md and docs/*.md holds commands (``$ ...`` lines, continued
with a trailing ``\\``), each followed by the output it prints.  Each block runs in a fresh folder
holding a copy of ``examples/`` and of any other repository file its commands name; its commands run
in order in that folder (so a block may fit a model and then use it).  Commands:

* ``chatterlab ...``, ``.venv/bin/chatterlab ...``: this checkout's ``python -m chatterlab.cli``;
* ``python -m ...``, ``python examples/...`` (also ``python3``, ``.venv/bin/python``);
* ``make run``: ``chatterlab paper --out results``, run once per test session (it takes ~15 s),
  started in the background when the module starts, so the other blocks run meanwhile.

``chatterlab`` commands run as ``chatterlab.cli.main(argv)`` in a child forked from one interpreter
that has imported numpy, scipy and matplotlib already (the same as ``python -m chatterlab.cli``,
~1 s cheaper a command); stdout and stderr are files, not a terminal.

A shown output is compared with the printed stdout (for a command that fails, stdout then stderr)
line by line: the text with its numbers masked must match (runs of blanks count as one blank), and
each number must agree with the printed one to the precision shown — a shown ``17.99`` stands for
17.99 ± 0.005.  ``...`` in a shown line stands for any text (timings), a line ``...`` for any number
of lines.  A command without shown output must exit 0.  HTML comments right before a block:

* ``<!-- docs-test: skip (reason) -->``: the block is not run (only for what cannot run in a test);
* ``<!-- docs-test: file NAME -->``: the block's text is written to NAME in the folder of every later
  console block of the same document (a model file shown in full, then used).
"""

from __future__ import annotations

import json
import os
import re
import select
import shlex
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
COMMAND_TIMEOUT_S = 300

_FENCE = re.compile(r"^(?P<indent> {0,3})(?P<fence>`{3,}|~{3,})(?P<info>.*)$")
_DIRECTIVE = re.compile(r"^<!--\s*docs-test:\s*(?P<body>.*?)\s*-->$")
# A number as the CLI prints it: not glued to a word (tool.u, mode1) on either side.
_NUMBER = r"\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
_NUMBER_IN_TEXT = re.compile(rf"(?<![\w.]){_NUMBER}(?!\w)")
_WILDCARD = "..."


def _shown_path(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


@dataclass
class Command:
    """One ``$`` command of a block, with the output lines shown after it."""

    line: int  # 1-based line of the ``$`` in the document
    text: str  # continuation lines joined
    shown: list[tuple[int, str]] = field(default_factory=list)  # (document line, text)


@dataclass
class Block:
    """One fenced code block of a document."""

    path: Path
    line: int  # 1-based line of the opening fence
    info: str  # the fence's info string, e.g. "console"
    lines: list[str]
    directives: list[str]  # bodies of the docs-test comments right before the fence

    @property
    def where(self) -> str:
        return f"{_shown_path(self.path)}:{self.line}"

    @property
    def skip_reason(self) -> str | None:
        reasons = [d for d in self.directives if d.startswith("skip")]
        return reasons[0] if reasons else None

    @property
    def is_console(self) -> bool:
        return self.info.split()[:1] == ["console"]

    def commands(self) -> list[Command]:
        commands: list[Command] = []
        continued = False
        for offset, text in enumerate(self.lines, start=self.line + 1):
            if continued:
                commands[-1].text += " " + text.strip().removesuffix("\\").strip()
                continued = text.rstrip().endswith("\\")
            elif text.startswith("$ "):
                commands.append(Command(offset, text[2:].strip().removesuffix("\\").strip()))
                continued = text.rstrip().endswith("\\")
            elif commands:
                commands[-1].shown.append((offset, text))
            elif text.strip():
                raise AssertionError(f"{self.where}: console block shows output before its first '$ ' command")
        for command in commands:
            while command.shown and not command.shown[-1][1].strip():
                command.shown.pop()
        return commands


def parse_document(path: Path) -> tuple[list[Block], list[tuple[int, str]]]:
    """The fenced blocks of a markdown file and its indented lines (line, text) outside them."""
    blocks: list[Block] = []
    indented: list[tuple[int, str]] = []
    lines = path.read_text(encoding="utf-8").splitlines()
    directives: list[str] = []
    open_fence: re.Match | None = None
    for number, text in enumerate(lines, start=1):
        if open_fence is not None:
            closing = _FENCE.match(text)
            if (
                closing
                and closing["fence"][0] == open_fence["fence"][0]
                and len(closing["fence"]) >= len(open_fence["fence"])
                and not closing["info"].strip()
            ):
                open_fence = None
            else:
                blocks[-1].lines.append(text)
            continue
        opening = _FENCE.match(text)
        directive = _DIRECTIVE.match(text.strip())
        if opening:
            open_fence = opening
            blocks.append(Block(path, number, opening["info"].strip(), [], directives))
            directives = []
        elif directive:
            directives = [*directives, directive["body"]]
        elif text.strip():
            directives = []
            if text.startswith("    "):
                indented.append((number, text))
    return blocks, indented


def _all_blocks() -> list[Block]:
    return [block for path in DOCUMENTS for block in parse_document(path)[0]]


CONSOLE_BLOCKS = [block for block in _all_blocks() if block.is_console]


# --- comparing a shown output with the printed one -----------------------------------------------


def _half_unit(number: str) -> float:
    """Half a unit of the last digit written: "17.99" -> 0.005, "2.7140e+07" -> 50, "88" -> 0.5."""
    mantissa, _, exponent = number.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def _line_pattern(shown: str) -> tuple[re.Pattern, list[str]]:
    """A shown line as a regular expression (numbers captured, blanks flexible, ``...`` any text)
    and the numbers it shows."""
    parts, numbers = [], []
    pieces = re.split(rf"({re.escape(_WILDCARD)}|\s+|{_NUMBER_IN_TEXT.pattern})", shown.strip())
    for index, piece in enumerate(pieces):
        if index % 2 == 0:  # text between separators
            parts.append(re.escape(piece))
        elif piece == _WILDCARD:
            parts.append(".*?")
        elif piece.isspace():
            parts.append(r"\s+")
        else:
            parts.append(f"({_NUMBER})")
            numbers.append(piece)
    return re.compile("".join(parts)), numbers


def compare_line(shown: str, printed: str) -> str | None:
    """None when ``printed`` shows what ``shown`` says, else why not."""
    pattern, shown_numbers = _line_pattern(shown)
    match = pattern.fullmatch(printed.strip())
    if match is None:
        return "the text differs"
    for position, (expected, actual) in enumerate(zip(shown_numbers, match.groups()), start=1):
        if abs(float(actual) - float(expected)) > _half_unit(expected) * (1 + 1e-9):
            return f"number {position}: shown {expected}, printed {actual} (allowed ±{_half_unit(expected):g})"
    return None


def compare_output(shown: list[str], printed: list[str]) -> tuple[int, int, str] | None:
    """None when the printed lines show the shown ones, else (shown index, printed index, reason).

    A shown line ``...`` matches any number of printed lines; the reported mismatch is the one that
    got furthest through the shown lines.
    """
    furthest: list[tuple[int, int, str]] = []

    def fail(i: int, j: int, reason: str) -> bool:
        if not furthest or (i, j) > furthest[0][:2]:
            furthest[:] = [(i, j, reason)]
        return False

    def match(i: int, j: int) -> bool:
        if i == len(shown):
            return j == len(printed) or fail(i, j, "the command printed more lines than shown")
        if shown[i].strip() == _WILDCARD:
            return any(match(i + 1, k) for k in range(j, len(printed) + 1))
        if j == len(printed):
            return fail(i, j, "the command printed fewer lines than shown")
        reason = compare_line(shown[i], printed[j])
        return match(i + 1, j + 1) if reason is None else fail(i, j, reason)

    return None if match(0, 0) else furthest[0]


# --- running a block ------------------------------------------------------------------------------


def _environment() -> dict[str, str]:
    """This checkout's sources first, no plotting window, no cluster from the user's environment.

    One BLAS thread unless the caller chose otherwise: the warm server forks, which is unsafe with a
    BLAS thread pool running, and the documents' problems are small.
    """
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    for threads in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(threads, "1")
    paths = [str(ROOT / "src")] + [str(Path(p).resolve()) for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join(paths)
    return env


def argv_of(command: str, where: str) -> list[str]:
    """The argument vector that runs a document's command in this checkout."""
    words = shlex.split(command, comments=True)
    if any(word in {"|", "&&", "||", ";", ">", "<"} for word in words):
        raise AssertionError(f"{where}: shell syntax is not supported in a checked block: $ {command}")
    head, rest = (words[0], words[1:]) if words else ("", [])
    if head in {"chatterlab", ".venv/bin/chatterlab"}:
        return [sys.executable, "-m", "chatterlab.cli", *rest]
    if head in {"python", "python3", ".venv/bin/python"} and (
        rest[:1] == ["-m"] or rest[:1] and rest[0].startswith("examples/")
    ):
        return [sys.executable, *rest]
    raise AssertionError(
        f"{where}: cannot run '$ {command}' — a checked block runs chatterlab, make run, python -m or "
        "python examples/...; mark a block that cannot run with <!-- docs-test: skip (reason) -->"
    )


def _copy_inputs(argv: list[str], folder: Path) -> None:
    """Copy the repository files a command names (besides examples/, copied always) into its folder."""
    for word in argv[1:]:
        for candidate in {word, word.partition("=")[2]}:
            if not candidate or Path(candidate).is_absolute() or ".." in Path(candidate).parts:
                continue
            source, target = ROOT / candidate, folder / candidate
            if source.is_file() and not target.exists():
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(source, target)


def _prepare_folder(folder: Path, files: dict[str, str]) -> None:
    shutil.copytree(ROOT / "examples", folder / "examples", ignore=shutil.ignore_patterns("__pycache__"))
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")


_CLI = [sys.executable, "-m", "chatterlab.cli"]

# A fresh interpreter that imports the heavy libraries once and forks one child per chatterlab command:
# the child runs `chatterlab.cli.main(argv)` as `python -m chatterlab.cli` would, without paying ~1 s
# of numpy/scipy/matplotlib imports each time.  Protocol: one JSON request a line on stdin, one reply.
_WARM_CLI_SERVER = r"""
import json, os, sys, traceback
for name in ("numpy", "scipy.linalg", "scipy.signal", "scipy.optimize", "scipy.interpolate",
             "scipy.sparse", "matplotlib.pyplot", "h5py", "tomllib"):
    try:
        __import__(name)
    except ImportError:
        pass
for line in sys.stdin:
    job = json.loads(line)
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            os.chdir(job["cwd"])
            os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
            out = open(job["stdout"], "w", encoding="utf-8")
            err = open(job["stderr"], "w", encoding="utf-8")
            os.dup2(out.fileno(), 1)
            os.dup2(err.fileno(), 2)
            sys.stdin, sys.stdout, sys.stderr = open(os.devnull), out, err
            sys.argv = ["chatterlab", *job["argv"]]
            from chatterlab.cli import main
            code = main(job["argv"])
        except SystemExit as exc:
            if isinstance(exc.code, str):
                print(exc.code, file=sys.stderr)
            code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
        except BaseException:
            traceback.print_exc()
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    print(json.dumps({"returncode": os.waitstatus_to_exitcode(status)}), flush=True)
"""


class _WarmCli:
    """Runs ``chatterlab`` commands in children forked from one pre-warmed server process."""

    def __init__(self, scratch: Path) -> None:
        self.scratch = scratch
        self.server: subprocess.Popen | None = None

    def run(self, args: list[str], folder: Path) -> subprocess.CompletedProcess:
        if self.server is None or self.server.poll() is not None:
            self.server = subprocess.Popen(
                [sys.executable, "-c", _WARM_CLI_SERVER],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                text=True,
                env=_environment(),
                start_new_session=True,  # its own process group: a timeout kills the command too
            )
        stdout, stderr = self.scratch / "stdout", self.scratch / "stderr"
        job = {"argv": args, "cwd": str(folder), "stdout": str(stdout), "stderr": str(stderr)}
        self.server.stdin.write(json.dumps(job) + "\n")
        self.server.stdin.flush()
        ready, _, _ = select.select([self.server.stdout], [], [], COMMAND_TIMEOUT_S)
        reply = self.server.stdout.readline() if ready else ""
        if not reply:
            ended = self.server.poll()
            self.kill()
            why = f"the server ended (exit {ended})" if ended is not None else f"no result within {COMMAND_TIMEOUT_S} s"
            raise AssertionError(f"chatterlab {' '.join(args)}: {why}; killed")
        returncode = json.loads(reply)["returncode"]
        return subprocess.CompletedProcess(
            [*_CLI, *args], returncode, stdout.read_text(encoding="utf-8"), stderr.read_text(encoding="utf-8")
        )

    def kill(self) -> None:
        if self.server is not None and self.server.poll() is None:
            os.killpg(self.server.pid, signal.SIGKILL)
            self.server.wait()

    def close(self) -> None:
        if self.server is not None and self.server.poll() is None:
            self.server.stdin.close()
            try:
                self.server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture(scope="session")
def run_command(tmp_path_factory):
    """``run_command(argv, folder) -> CompletedProcess``: chatterlab through the warm server, the rest directly."""
    warm = _WarmCli(tmp_path_factory.mktemp("warm_cli")) if hasattr(os, "fork") else None

    def run(argv: list[str], folder: Path) -> subprocess.CompletedProcess:
        if warm is not None and argv[: len(_CLI)] == _CLI:
            return warm.run(argv[len(_CLI) :], folder)
        return subprocess.run(
            argv, check=False, cwd=folder, env=_environment(), capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S
        )

    yield run
    if warm is not None:
        warm.close()


class _MakeRun:
    """``make run`` (``chatterlab paper --out results``) started once, in the background, in its own folder."""

    def __init__(self, folder: Path) -> None:
        _prepare_folder(folder, {})
        self.folder = folder
        self.process = subprocess.Popen(
            [*_CLI, "paper", "--out", "results"],
            cwd=folder,
            env=_environment(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self._result: subprocess.CompletedProcess | None = None

    def result(self) -> subprocess.CompletedProcess:
        if self._result is None:
            try:
                stdout, stderr = self.process.communicate(timeout=COMMAND_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.process.kill()
                stdout, stderr = self.process.communicate()
                stderr += f"\n(killed after {COMMAND_TIMEOUT_S} s)"
            self._result = subprocess.CompletedProcess(self.process.args, self.process.returncode, stdout, stderr)
        return self._result


def _uses_make_run(block: Block) -> bool:
    try:
        commands = block.commands()
    except AssertionError:  # a malformed block: its own test says so
        return False
    return not block.skip_reason and any(shlex.split(c.text, comments=True) == ["make", "run"] for c in commands)


@pytest.fixture(scope="session")
def make_run(tmp_path_factory):
    handle = _MakeRun(tmp_path_factory.mktemp("make_run"))
    yield handle
    handle.result()  # never leave it running


@pytest.fixture(scope="module", autouse=True)
def _start_make_run_early(request):
    """Start ``make run`` (~15 s) before the other blocks, which run meanwhile on the other core."""
    blocks = [getattr(item, "callspec", None) for item in request.session.items]
    if any(
        spec is not None and isinstance(spec.params.get("block"), Block) and _uses_make_run(spec.params["block"])
        for spec in blocks
    ):
        request.getfixturevalue("make_run")


def _document_files(block: Block) -> dict[str, str]:
    """The files declared with ``docs-test: file NAME`` in the block's document before the block."""
    files = {}
    for earlier in parse_document(block.path)[0]:
        if earlier.line >= block.line:
            break
        for directive in earlier.directives:
            if directive.startswith("file "):
                files[directive.removeprefix("file ").strip()] = "\n".join(earlier.lines) + "\n"
    return files


def _failure(block: Block, command: Command, result: subprocess.CompletedProcess, detail: str) -> str:
    stderr_tail = "\n".join(result.stderr.splitlines()[-15:]) or "(empty)"
    return (
        f"{block.where}: '$ {command.text}' (line {command.line}) {detail}\n"
        f"--- printed (exit {result.returncode}):\n{result.stdout.rstrip()}\n"
        f"--- stderr (last lines):\n{stderr_tail}\n"
        "Paste the printed output into the document; write ... for what varies from run to run (timings)."
    )


def _check(block: Block, command: Command, result: subprocess.CompletedProcess) -> None:
    shown = [text for _, text in command.shown]
    if not shown:
        assert result.returncode == 0, _failure(block, command, result, "shows no output but failed")
        return
    printed = result.stdout.splitlines()
    if result.returncode != 0:
        printed += result.stderr.splitlines()
    mismatch = compare_output(shown, printed)
    if mismatch is None:
        return
    i, j, reason = mismatch
    shown_at = f"{_shown_path(block.path)}:{command.shown[i][0]}" if i < len(shown) else "(end)"
    detail = (
        f"does not print what is shown: {reason}\n"
        f"  shown   ({shown_at}): {shown[i] if i < len(shown) else '(nothing more)'}\n"
        f"  printed (line {j + 1}): {printed[j] if j < len(printed) else '(nothing more)'}"
    )
    pytest.fail(_failure(block, command, result, detail), pytrace=False)


def _in_run_order(blocks: list[Block]) -> list[Block]:
    """The blocks that wait for ``make run`` last, so that the others run while it computes."""
    return sorted(blocks, key=_uses_make_run)


@pytest.mark.parametrize("block", _in_run_order(CONSOLE_BLOCKS), ids=lambda block: block.where)
def test_console_block_prints_what_it_shows(block: Block, tmp_path, request, run_command):
    if block.skip_reason:
        pytest.skip(f"{block.where}: {block.skip_reason}")
    _run_block(block, tmp_path, run_command, lambda: request.getfixturevalue("make_run"))


def _run_block(block: Block, folder: Path, run_command, make_run) -> None:
    """Run the block's commands in order in ``folder`` and check each one's output."""
    commands = block.commands()
    assert commands, f"{block.where}: console block without a '$ ' command"
    _prepare_folder(folder, _document_files(block))
    for command in commands:
        where = f"{_shown_path(block.path)}:{command.line}"
        if shlex.split(command.text, comments=True) == ["make", "run"]:
            shared = make_run()
            result = shared.result()
            if not (folder / "results").exists():
                (folder / "results").symlink_to(shared.folder / "results", target_is_directory=True)
        else:
            argv = argv_of(command.text, where)
            _copy_inputs(argv, folder)
            result = run_command(argv, folder)
        _check(block, command, result)


# --- the documents follow the convention the test relies on ---------------------------------------


def test_shown_commands_are_in_console_blocks():
    """A ``$`` command shown anywhere but in a ```console block would escape this test."""
    escaped = []
    for path in DOCUMENTS:
        blocks, indented = parse_document(path)
        for number, text in indented:
            if text.strip().startswith("$ "):
                escaped.append(f"{_shown_path(path)}:{number}: {text.strip()}")
        for block in blocks:
            if not block.is_console:
                escaped += [
                    f"{block.where}: ```{block.info} block: {text.strip()}"
                    for text in block.lines
                    if text.strip().startswith("$ ")
                ]
    assert not escaped, "show commands with their output in ```console blocks:\n" + "\n".join(escaped)


def test_directives_are_known():
    unknown = [
        f"{block.where}: <!-- docs-test: {directive} -->"
        for block in _all_blocks()
        for directive in block.directives
        if not re.fullmatch(r"skip \(.+\)|file [\w.-]+", directive)
    ]
    assert not unknown, "unknown docs-test comments (use 'skip (reason)' or 'file NAME'):\n" + "\n".join(unknown)


# --- the comparison itself ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("shown", "printed", "expected"),
    [
        ("b_lim,min: 17.99 mm", "b_lim,min: 17.994 mm", None),
        ("b_lim,min: 17.99 mm", "b_lim,min: 17.99 mm", None),
        ("b_lim,min: 17.99 mm", "b_lim,min: 18.31 mm", "number 1: shown 17.99, printed 18.31 (allowed ±0.005)"),
        ("b_lim,min: 17.99 mm", "b_lim,min: 17.996 mm", "number 1: shown 17.99, printed 17.996 (allowed ±0.005)"),
        ("k 2.7140e+07 N/m", "k 2.71404e+07 N/m", None),
        ("k 2.7140e+07 N/m", "k 2.7141e+07 N/m", "number 1: shown 2.7140e+07, printed 2.7141e+07 (allowed ±500)"),
        ("DOF: 88 (paper 108)", "DOF: 89 (paper 108)", "number 1: shown 88, printed 89 (allowed ±0.5)"),
        ("   1      612.00      611.87", "1 612.00 611.87", None),
        ("lobes N = 4…119", "lobes N = 4…120", "number 2: shown 119, printed 120 (allowed ±0.5)"),
        ("tool.u/tool.u, mode1", "tool.v/tool.u, mode1", "the text differs"),
        ("24 points in ... s (... points/s)", "24 points in 0.9 s (26.9 points/s)", None),
        ("stable: yes", "stable: no", "the text differs"),
    ],
)
def test_compare_line(shown, printed, expected):
    assert compare_line(shown, printed) == expected


def test_compare_output_lines_and_wildcard_lines():
    assert compare_output(["a 1", "...", "z 3"], ["a 1", "b", "c", "z 3"]) is None
    assert compare_output(["a 1", "...", "z 3"], ["a 1", "z 3"]) is None
    assert compare_output(["a 1"], ["a 1", "b"]) == (1, 1, "the command printed more lines than shown")
    assert compare_output(["a 1", "b"], ["a 1"]) == (1, 1, "the command printed fewer lines than shown")
    assert compare_output(["a 1", "b 2"], ["a 1", "b 3"]) == (1, 1, "number 1: shown 2, printed 3 (allowed ±0.5)")


def test_commands_join_continuations_and_keep_their_output(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text(
        "<!-- docs-test: file m.toml -->\n```toml\nx = 1\n```\n\n"
        "```console\n$ chatterlab lobes --frf a.csv \\\n      --c0 2e9\nb = 1 mm\n\n$ chatterlab modes\n```\n",
        encoding="utf-8",
    )
    blocks, _ = parse_document(doc)
    assert [b.directives for b in blocks] == [["file m.toml"], []]
    commands = blocks[1].commands()
    assert [(c.line, c.text, c.shown) for c in commands] == [
        (7, "chatterlab lobes --frf a.csv --c0 2e9", [(9, "b = 1 mm")]),
        (11, "chatterlab modes", []),
    ]
    assert argv_of(commands[1].text, "doc.md:11") == [sys.executable, "-m", "chatterlab.cli", "modes"]
    with pytest.raises(AssertionError, match=r"doc\.md:3: cannot run '\$ rm -rf /'"):
        argv_of("rm -rf /", "doc.md:3")


def test_a_stale_block_fails_with_its_line_and_an_error_shown_passes(tmp_path, run_command):
    doc = tmp_path / "doc.md"
    doc.write_text(
        "```console\n"
        "$ chatterlab modes --model missing.toml\n"
        "chatterlab modes: error: ...\n"
        "$ chatterlab modes --model examples/turning_tool.toml\n"
        "mode    f_n [Hz]    f_d [Hz]  zeta [%]\n"
        "   1      612.00      611.87     2.200\n"
        "...\n"
        "```\n",
        encoding="utf-8",
    )
    (block,), _ = parse_document(doc)
    folder = tmp_path / "run"
    folder.mkdir()
    expected = (
        rf"{re.escape(str(doc))}:1: '\$ chatterlab modes --model examples/turning_tool.toml' \(line 4\) does not "
        rf"print what is shown: number 4: shown 2.200, printed 2.100 \(allowed ±0.0005\)\n"
        rf"  shown   \({re.escape(str(doc))}:6\):    1      612.00      611.87     2.200\n"
        r"  printed \(line 2\):    1      612.00      611.87     2.100"
    )
    with pytest.raises(pytest.fail.Exception, match=expected):
        _run_block(block, folder, run_command, make_run=None)
