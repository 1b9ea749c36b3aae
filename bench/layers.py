"""The import graph of ``netsim/``, and the layers its imports must respect.

Every ``import`` and ``from ... import`` of a module counts, wherever it stands: at the top,
inside a function (a lazy import), or under ``if TYPE_CHECKING:`` (a circle for the type
checker is a circle for the reader too). :data:`LAYERS` lists the layers from the bottom up;
a module may import its own layer and the ones below it, never one above, and no chain of
imports may come back to where it started. ``protocol/`` and ``scenarios/`` import no
``netsim`` at all.

Run: ``python bench/layers.py`` prints each layer's modules with their line counts and what
they import from ``netsim``, then every violation; exit status 1 if there is one.
``tests/test_layers.py`` asserts there is none.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parents[1]

LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("base", ("netsim.errors", "netsim.version")),
    ("radio", ("netsim.radio",)),
    ("flight", ("netsim.flight",)),
    ("swarm", ("netsim.swarm",)),
    ("run", ("netsim.runner",)),
    ("recording", ("netsim.recording",)),
    ("command line", ("netsim.commands", "netsim.cli")),
    ("api", ("netsim",)),
)
"""(layer, module prefixes), from the bottom up. ``netsim`` itself (``netsim/__init__.py``) is
the top: ``netsim.run`` and ``netsim.RunConfig`` import the run on first use."""

PURE_PACKAGES = ("protocol", "scenarios")
"""Packages that must not import ``netsim``."""


def module_name(path: Path, root: Path = ROOT) -> str:
    """The dotted name of the module at ``path`` (a package's ``__init__`` is the package)."""
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(package: str, root: Path = ROOT) -> dict[str, Path]:
    """Every module of ``package`` under ``root``, by dotted name."""
    return {module_name(p, root): p for p in sorted((root / package).rglob("*.py"))}


def imported(path: Path, known: Iterable[str], prefix: str = "netsim") -> set[str]:
    """The modules of ``known`` (and other ``prefix`` names) that the module at ``path`` imports.

    ``from netsim.flight import kinematics`` imports the module ``netsim.flight.kinematics``
    when that is a module, else the package ``netsim.flight``.
    """
    known = set(known)
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == prefix)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] != prefix:
                continue
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in known else node.module)
    return found


def import_graph(root: Path = ROOT) -> nx.DiGraph:
    """Module -> module it imports, for every module of ``netsim/`` (node attribute
    ``lines``: the module's line count)."""
    found = modules("netsim", root)
    graph = nx.DiGraph()
    for name, path in found.items():
        graph.add_node(name, lines=len(path.read_text().splitlines()))
    for name, path in found.items():
        graph.add_edges_from((name, dep) for dep in imported(path, found) if dep != name)
    return graph


def layer_of(module: str) -> int:
    """The index in :data:`LAYERS` of the layer ``module`` belongs to (longest prefix)."""
    best, best_len = -1, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = index, len(prefix)
    if best < 0:
        raise ValueError(f"{module} is in no layer of LAYERS")
    return best


def violations(graph: nx.DiGraph, root: Path = ROOT) -> list[str]:
    """Every broken rule, in words: an upward import, a circle, a pure package importing
    ``netsim``, a module in no layer. Empty when the layers hold."""
    found = []
    for module in graph:
        try:
            layer_of(module)
        except ValueError as err:
            found.append(str(err))
    for a, b in graph.edges:
        if a in graph and b in graph and layer_of(a) < layer_of(b):
            found.append(
                f"upward import: {a} ({LAYERS[layer_of(a)][0]}) imports {b} "
                f"({LAYERS[layer_of(b)][0]})"
            )
    found += [f"circle: {' -> '.join([*c, c[0]])}" for c in nx.simple_cycles(graph)]
    for package in PURE_PACKAGES:
        for name, path in modules(package, root).items():
            for dep in sorted(imported(path, ())):
                found.append(f"{name} imports {dep}: {package}/ must not import netsim")
    return found


def report(graph: nx.DiGraph) -> Mapping[str, list[str]]:
    """Each layer's modules, as ``name (lines): imports``, from the top layer down."""
    rows: dict[str, list[str]] = {name: [] for name, _ in reversed(LAYERS)}
    for module in sorted(graph):
        deps = ", ".join(sorted(graph.successors(module))) or "-"
        rows[LAYERS[layer_of(module)][0]].append(
            f"{module} ({graph.nodes[module]['lines']}): {deps}"
        )
    return rows


def main() -> int:
    """Print the layers and the violations; exit status 1 if there is any."""
    graph = import_graph()
    for layer, rows in report(graph).items():
        print(f"{layer}:")
        for row in rows:
            print(f"  {row}")
    problems = violations(graph)
    for problem in problems:
        print(problem)
    print(f"{len(problems)} violations")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
