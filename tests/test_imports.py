"""The package's import graph: no cycle between its parts, no import of another part's private module.

Every module of ``src/chatterlab`` is parsed (``ast``); every import in it — at the top and inside
functions — is an edge between the *parts* of the package, a part being the first name below
``chatterlab`` (a subpackage such as ``io``, or a top-level module such as ``machine``).

* No cycle: a lazy import inside a function is still a dependency, so it counts.  (A format
  provider named as a string in :data:`chatterlab.machine.BUILT_IN_FORMAT_PROVIDERS` and imported
  with ``importlib`` is a plug-in lookup, not an import, and is not seen here.)
* No private import across parts: ``chatterlab.A._x`` (or a name ``_y`` from ``chatterlab.A``) is
  imported only from inside ``A``.  The top-level private modules ``chatterlab._files``,
  ``chatterlab._reading``, ``chatterlab._limits``, ``chatterlab._validation``, ``chatterlab._config``
  (and any other ``chatterlab._name``) belong to the package itself and are shared by all its parts.
"""

from __future__ import annotations

import ast
from pathlib import Path

import chatterlab

ROOT = Path(chatterlab.__file__).parent
PACKAGE = "chatterlab"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(dotted: str) -> bool:
    """Whether ``dotted`` (``chatterlab.…``) is a module or package of the source tree."""
    base = ROOT.parent.joinpath(*dotted.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def _imports(path: Path) -> list[tuple[str, int]]:
    """``(imported chatterlab module or module.name, line)`` for every import in the file."""
    module = _module_name(path)
    is_package = path.name == "__init__.py"
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            out += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                anchor = module.split(".") if is_package else module.split(".")[:-1]
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            for alias in node.names:
                candidate = f"{base}.{alias.name}"
                # ``from chatterlab.io import _columns`` imports a module; ``from m import name`` a name of m
                out.append((candidate if _is_module(candidate) else f"{base}:{alias.name}", node.lineno))
    return [(target, line) for target, line in out if target.split(".")[0].split(":")[0] == PACKAGE]


def _part(dotted: str) -> str:
    """``chatterlab.io.model_file`` → ``io``; ``chatterlab`` (the package's own namespace) → ``""``."""
    names = dotted.split(":")[0].split(".")
    return names[1] if len(names) > 1 else ""


def _private_owner(target: str) -> str | None:
    """The part whose private module or name ``target`` is, or None if it is public or package-wide."""
    module, _, name = target.partition(":")
    names = module.split(".")[2:] + ([name] if name else [])  # below the part
    if _part(target).startswith("_"):
        return None  # chatterlab._files and friends: private to the package, shared by its parts
    private = [n for n in names if n.startswith("_") and not n.startswith("__")]
    return _part(target) if private else None


def _graph() -> tuple[dict[str, set[str]], list[str]]:
    edges: dict[str, set[str]] = {}
    private: list[str] = []
    for path in sorted(ROOT.rglob("*.py")):
        source = _part(_module_name(path))
        for target, line in _imports(path):
            part = _part(target)
            if source and part and part != source:
                edges.setdefault(source, set()).add(part)
            owner = _private_owner(target)
            if owner is not None and owner != source:
                private.append(
                    f"{path.relative_to(ROOT.parent)}:{line} imports {target.replace(':', '.')}, "
                    f"private to chatterlab.{owner}"
                )
    return edges, private


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component with more than one part (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(edges):
        if node not in index:
            visit(node)
    return found


def test_the_part_graph_has_no_cycle():
    edges, _ = _graph()
    cycles = _cycles(edges)
    detail = [" ↔ ".join(c) + ": " + "; ".join(f"{a} → {sorted(edges[a] & set(c))}" for a in c) for c in cycles]
    assert not cycles, "import cycles between parts of chatterlab:\n" + "\n".join(detail)


def test_no_part_imports_another_parts_private_module():
    _, private = _graph()
    assert not private, "imports of another part's private module:\n" + "\n".join(private)


def test_the_checks_see_a_cycle_and_a_private_import():
    # The checker itself: a two-part loop is one cycle, a chain is none; private names are found.
    assert _cycles({"io": {"models"}, "models": {"io", "machine"}}) == [["io", "models"]]
    assert _cycles({"io": {"machine"}, "models": {"machine", "io"}}) == []
    assert _private_owner("chatterlab.mechanics._kinematics") == "mechanics"
    assert _private_owner("chatterlab.io:_toml_writer") == "io"
    assert _private_owner("chatterlab._reading") is None and _private_owner("chatterlab.io:load_model") is None


def test_the_layer_order_of_the_package_docstring_is_the_import_order():
    # chatterlab/__init__.py lists the layers lowest first ("a → b/c → d"); no part imports a later layer.
    doc = chatterlab.__doc__
    layers_text = doc[doc.index("Layers") : doc.index("\n\n", doc.index("Layers"))]
    layers = [
        [name.strip("`., \n") for name in group.split("/")]
        for group in layers_text.split(":", 1)[1].replace("\n", " ").split("→")
    ]
    rank = {name: i for i, group in enumerate(layers) for name in group}
    edges, _ = _graph()
    upward = [
        f"{a} → {b}" for a, targets in edges.items() for b in targets if a in rank and b in rank and rank[b] > rank[a]
    ]
    assert not upward, f"imports against the layer order of chatterlab/__init__.py: {sorted(upward)}"
    shared = ("errors", "paths", "units")  # below every layer, as the docstring says
    missing = sorted(p for p in edges if not p.startswith("_") and p not in rank and p not in shared)
    assert not missing, f"parts missing from the layer order of chatterlab/__init__.py: {missing}"
