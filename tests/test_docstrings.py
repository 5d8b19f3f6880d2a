"""The public API documents itself: every parameter, with its unit (after python-control's docstrings_test).

Every name in the ``__all__`` of every public chatterlab module — functions, classes (their
constructor) and the public methods of those classes — must have a numpydoc ``Parameters``
section (a class may write ``Attributes``) that

- names every parameter of the signature (``a, b : type`` documents both; ``*args``/``**kwargs``
  are written with their stars or without),
- names no parameter the signature does not have (a stale entry), and
- gives a unit for every *dimensional* parameter — one documented as ``float``, ``array_like``,
  ``ndarray`` or ``complex`` (not ``of int``/``of bool``/``of str``): its name ends in a unit
  (``freq_hz``, ``width_m``, ``delay_s``, ``speed_rpm``, ``amplitude_n``, …, the project's rule
  for names at the boundary), or its description or type states one, or says it has none
  (``dimensionless``, ``[-]``, ``ratio``, ``relative``, ``number of``, ``unit of``…).  A unit is
  any expression :func:`chatterlab.units.parse_unit` reads (``Hz``, ``N/m``, ``m/(s²·N)``,
  ``rad/s``, ``%``); one-letter units (``m``, ``s``, ``N``) count only after a comma, ``in``, a
  number or an opening bracket, so the article "A" is not an ampere.

The canonical form is described in docs/DEVELOPING.md ("Docstrings").  The doctests of the five
main entry points are run here too (``lobes``, ``frf``, ``modes``, ``fit_modes``,
``estimate_frf``).
"""

from __future__ import annotations

import doctest
import enum
import importlib
import inspect
import pkgutil
import re

import pytest

import chatterlab
from chatterlab import units

# Public modules whose documentation is not finished yet (each: why).  Keep it short; empty is the goal.
# Keyed by the package or module that defines the object (a re-export elsewhere is skipped too).
NOT_YET_CHECKED: dict[str, str] = {}

_SECTION_NAMES = ("Parameters", "Attributes", "Other Parameters")
_UNIT_SUFFIXES = (
    "_hz",
    "_m",
    "_mm",
    "_um",
    "_s",
    "_ms",
    "_rpm",
    "_n",
    "_kg",
    "_rad",
    "_deg",
    "_a",
    "_v",
    "_nm",
    "_n_per_m",
    "_m_per_n",
    "_pa",
    "_per_s",
    "_m2",
    "_kgm2",
    "_ohm",
    "_h",
    "_mh",
    "_w",
    "_j",
    "_percent",
)
_DIMENSIONAL_TYPES = re.compile(r"\b(float|array_like|ndarray|complex)\b")
_NON_DIMENSIONAL_TYPES = re.compile(
    r"^\s*(int|bool|str|callable|dict|path|sequence of str|tuple of str)\b|\bof (int|bool|str)\b", re.I
)
_NO_UNIT = re.compile(
    r"\b(dimensionless|ratios?|fraction|relative|count|index|indices|number of|units? of|own units?|SI|any unit)\b"
    r"|\[-\]|\(-\)|\[1\]",
    re.I,
)
_TOKEN = re.compile(r"(?P<lead>^|[\s,(\[\"'`])(?P<unit>[A-Za-zµμ°Ω%1][A-Za-z0-9µμ°Ω%/^²³·*()\-]*)")
_SHORT_UNIT_LEAD = re.compile(r"(,\s*|\bin\s+|[(\[]\s*|\d\s*)$")
_ENGLISH = {"h", "min", "rev"}  # words, or too rare as units to tell from words


def _has_unit(text: str) -> bool:
    for match in _TOKEN.finditer(text):
        token = match.group("unit").rstrip(".,;:]")
        while token.count(")") > token.count("("):
            token = token[:-1]
        if not token or token == "1" or token in _ENGLISH:
            continue
        try:
            units.parse_unit(token)
        except (KeyError, IndexError, ValueError):
            continue
        if len(token) > 1 or _SHORT_UNIT_LEAD.search(text[: match.start("unit")]):
            return True
    return False


_ENTRY = re.compile(r"^(?P<names>\*{0,2}[A-Za-z_]\w*(?:\s*,\s*\*{0,2}[A-Za-z_]\w*)*)\s*(?::\s*(?P<rest>.*))?$")


def _underlined(lines: list[str], i: int) -> bool:
    """Whether line ``i`` is a section header (the next line is a rule of dashes)."""
    return i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}


def documented_parameters(doc: str) -> dict[str, tuple[str, str]]:
    """``{name: (type, description)}`` from the Parameters/Attributes sections of a numpydoc docstring."""
    lines = inspect.cleandoc(doc or "").splitlines()
    found: dict[str, tuple[str, str]] = {}
    i = 0
    while i < len(lines):
        if lines[i].strip() in _SECTION_NAMES and _underlined(lines, i):
            i += 2
            while i < len(lines) and not (_underlined(lines, i) and lines[i].strip()):
                line = lines[i]
                header = _ENTRY.match(line)
                if line and not line[0].isspace() and header:
                    rest = header.group("rest") or ""
                    kind, _, inline = rest.partition(" — ")
                    body = []
                    i += 1
                    while i < len(lines) and (not lines[i].strip() or lines[i][0].isspace()):
                        if lines[i].strip() and not _underlined(lines, i):
                            body.append(lines[i].strip())
                        elif lines[i].strip():
                            break
                        i += 1
                    text = " ".join([inline, *body]).strip()
                    for name in header.group("names").split(","):
                        found[name.strip().lstrip("*")] = (kind.strip(), text)
                    continue
                i += 1
            continue
        i += 1
    return found


def _is_dimensional(kind: str) -> bool:
    return bool(_DIMENSIONAL_TYPES.search(kind)) and not _NON_DIMENSIONAL_TYPES.search(kind)


def _states_unit(name: str, kind: str, text: str) -> bool:
    if kind.startswith("as ") or text.startswith("as "):  # "x : as :class:`Other`" — documented there
        return True
    if name.lower().endswith(_UNIT_SUFFIXES):
        return True
    return _has_unit(text) or _has_unit(kind) or bool(_NO_UNIT.search(f"{text} {kind}"))


def problems_of(label: str, func, doc: str | None, *, skip_first: bool = False) -> list[str]:
    """What ``doc`` fails to say about the parameters of ``func``'s signature."""
    try:
        signature = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    params = list(signature.parameters.values())
    if skip_first and params:
        params = params[1:]
    if not params:
        return []
    documented = documented_parameters(doc or "")
    out = []
    for p in params:
        if p.name not in documented:
            out.append(f"{label}: parameter {p.name!r} undocumented")
    names = {p.name for p in params}
    for name, (kind, text) in documented.items():
        if name not in names:
            out.append(f"{label}: documented parameter {name!r} is not in the signature (stale)")
        elif _is_dimensional(kind) and not _states_unit(name, kind, text):
            out.append(f"{label}: parameter {name!r} ({kind or 'no type'}) has no unit in its description")
    return out


def public_modules() -> list[str]:
    names = [m.name for m in pkgutil.iter_modules(chatterlab.__path__) if not m.name.startswith("_")]
    return ["chatterlab", *(f"chatterlab.{n}" for n in sorted(names))]


def _own(obj) -> bool:
    return getattr(obj, "__module__", "").startswith("chatterlab")


def _class_problems(label: str, cls) -> list[str]:
    out = []
    if not issubclass(cls, (enum.Enum, BaseException)):
        init = cls.__dict__.get("__init__")
        if init is not None or "__dataclass_fields__" in cls.__dict__:
            init_doc = init.__doc__ if init is not None else None
            # A subclass documents what it adds; the fields it inherits are documented by its bases.
            docs = [c.__doc__ for c in cls.__mro__ if _own(c)] + [init_doc]
            doc = "\n\n".join(inspect.cleandoc(d) for d in docs if d)
            out += problems_of(label, cls, doc)
    for name, attr in vars(cls).items():
        if name.startswith("_"):
            continue
        func = attr.__func__ if isinstance(attr, (classmethod, staticmethod)) else attr
        if inspect.isfunction(func):
            doc = inspect.getdoc(getattr(cls, name))  # an override without a docstring inherits its base's
            out += problems_of(f"{label}.{name}", func, doc, skip_first=not isinstance(attr, staticmethod))
    return out


def api_problems() -> list[str]:
    for key in NOT_YET_CHECKED:
        importlib.import_module(key)  # an entry must name a real module
    seen: set[int] = set()
    out = []
    for module_name in public_modules():
        module = importlib.import_module(module_name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if id(obj) in seen or not _own(obj):
                continue
            seen.add(id(obj))
            owner = obj.__module__
            if any(owner == key or owner.startswith(key + ".") for key in NOT_YET_CHECKED):
                continue
            if inspect.isclass(obj):
                out += _class_problems(f"{owner}.{obj.__qualname__}", obj)
            elif inspect.isfunction(obj):
                out += problems_of(f"{owner}.{obj.__qualname__}", obj, obj.__doc__)
    return out


def test_every_public_parameter_is_documented_with_its_unit():
    problems = api_problems()
    assert not problems, f"{len(problems)} docstring problems:\n" + "\n".join(problems)


# --- the checker itself must catch what it is for ------------------------------------------------


def _sample(f, zeta, k, *, mode="modal"):
    """A sample.

    Parameters
    ----------
    f : float
        Natural frequency.
    zeta : float
        Damping ratio.
    k : float
        Stiffness, N/m.
    stale : int
        Not a parameter.
    """


def test_checker_reports_missing_stale_and_unitless_parameters():
    problems = problems_of("sample", _sample, _sample.__doc__)
    assert problems == [
        "sample: parameter 'mode' undocumented",
        "sample: parameter 'f' (float) has no unit in its description",
        "sample: documented parameter 'stale' is not in the signature (stale)",
    ]


def test_checker_reads_grouped_inline_and_starred_entries():
    def f(outputs, inputs, c0, delay_s, *args, **kwargs):
        """F.

        Parameters
        ----------
        outputs, inputs : tuple of str
            Channel names.
        c0 : float — cutting force constant, N/m²
        delay_s : float
            Delay of one revolution.
        *args, **kwargs
            Passed on.
        """

    assert problems_of("f", f, f.__doc__) == []


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("Natural frequency, Hz.", True),
        ("Stiffness in N/m", True),
        ("Receptance (m/N), complex", True),
        ("Width, m.", True),
        ("A measured FRF of the machine", False),
        ("Inductance of one phase, H (> 0).", True),
        ("Damping ratio, dimensionless", False),  # no unit token; the dimensionless marker is checked apart
        ("Spindle speeds (min, max)", False),
        ("Steps per iteration (default 1)", False),
        ("Angle in deg", True),
        ("Residue of the receptance, m/(N·s).", True),
        ("Tolerance (default 1 %)", True),
    ],
)
def test_unit_tokens(text, expected):
    assert _has_unit(text) is expected


# --- doctests of the main entry points ------------------------------------------------------------

_DOCTESTED = [
    "chatterlab.process.lobes",
    "chatterlab.dynamics.frf",
    "chatterlab.dynamics.modes",
    "chatterlab.identification.fit_modes",
    "chatterlab.identification.estimate_frf",
    "chatterlab.why.why",
    "chatterlab.why.limiting_mode",
    "chatterlab.process.milling.milling_stability",
]


@pytest.mark.parametrize("path", _DOCTESTED)
def test_examples_run(path):
    module_name, _, name = path.rpartition(".")
    obj = getattr(importlib.import_module(module_name), name)
    finder = doctest.DocTestFinder(recurse=False)
    assert "Examples\n    --------" in (obj.__doc__ or ""), f"{path}: no Examples section"
    tests = [t for t in finder.find(obj, name, globs=vars(inspect.getmodule(obj)).copy()) if t.examples]
    assert tests, f"{path}: its Examples hold no doctest"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    for test in tests:
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{path}: {result.failed} of {result.attempted} examples failed"
