"""Imports run one way: down the layers of docs/architecture.md.

The layer table is read from that document (the one place it is written).  Every
module under ``eemc/``, ``spacetime/`` and ``gui/`` is parsed with :mod:`ast`, so an
import inside a function counts as much as one at the top of the file.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path
from typing import NamedTuple

import pytest

REPO = Path(__file__).resolve().parents[1]
ARCHITECTURE = REPO / "docs" / "architecture.md"
PACKAGES = ("eemc", "spacetime", "gui")


class Import(NamedTuple):
    """One project module importing another, at a line of its file."""

    module: str
    target: str
    path: Path
    line: int


def read_layers(text: str) -> list[tuple[str, tuple[str, ...]]]:
    """(layer name, module names) lowest first, from the table between the layers markers."""
    match = re.search(r"<!-- layers:[^>]*-->\n(.*?)<!-- /layers -->", text, re.S)
    assert match, f"{ARCHITECTURE} has no layer table between <!-- layers: --> markers"
    rows = [line for line in match.group(1).splitlines() if line.startswith("|")]
    layers = []
    for row in rows[2:]:   # after the header and its --- line
        name, modules = (cell.strip() for cell in row.strip().strip("|").split("|"))
        layers.append((name, tuple(re.findall(r"`([^`]+)`", modules))))
    return layers


LAYERS = read_layers(ARCHITECTURE.read_text(encoding="utf-8"))


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the project's packages."""
    return {module_name(path): path for package in PACKAGES
            for path in sorted((REPO / package).rglob("*.py"))
            if "__pycache__" not in path.parts}


MODULES = project_modules()


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> list[Import]:
    """Every project module that ``module`` imports, anywhere in its file."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([node.module] if node.module else []))
            # ``from a import b`` imports the module a.b when there is one, else a's name b
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                       for alias in node.names]
        else:
            continue
        for target in dict.fromkeys(targets):   # once per statement and module
            if target.split(".")[0] in PACKAGES:
                found.append(Import(module, target, path, node.lineno))
    return found


def layer_of(module: str) -> int | None:
    """The index in :data:`LAYERS` of the entry naming ``module`` most precisely, or None."""
    best, best_length = None, -1
    for index, (_, names) in enumerate(LAYERS):
        for name in names:
            package = name[:-2] if name.endswith(".*") else None
            covers = module == name if package is None else (
                module == package or module.startswith(package + "."))
            length = len(package or name)
            if covers and length > best_length:
                best, best_length = index, length
    return best


def upward_imports(scanned: dict[str, Path], known: dict[str, Path] = MODULES) -> list[str]:
    """One line per import, in the ``scanned`` modules, of a module of a higher layer."""
    lines = []
    for module, path in scanned.items():
        for found in imports_of(module, path, known):
            low, high = layer_of(module), layer_of(found.target)
            if low is not None and high is not None and high > low:
                where = path.relative_to(REPO) if path.is_relative_to(REPO) else path.name
                lines.append(f"{where}:{found.line}: {module} ({LAYERS[low][0]}) imports "
                             f"{found.target} ({LAYERS[high][0]})")
    return lines


def test_every_module_has_a_layer():
    unplaced = [module for module in MODULES if layer_of(module) is None]
    assert not unplaced, ("modules in no layer of docs/architecture.md: " + ", ".join(unplaced))


def test_the_layer_table_names_modules_that_exist():
    missing = [name for _, names in LAYERS for name in names
               if not name.endswith(".*") and name not in MODULES]
    assert not missing, "docs/architecture.md names modules that do not exist: " + ", ".join(missing)


def test_imports_run_down_the_layers():
    lines = upward_imports(MODULES)
    assert not lines, "imports of a higher layer:\n" + "\n".join(lines)


def test_no_import_cycles():
    """No cycle among the modules (within one layer; across layers the test above fails)."""
    graph = {module: {found.target for found in imports_of(module, path, MODULES)
                      if found.target in MODULES and found.target != module}
             for module, path in MODULES.items()}
    cycles = [sorted(component) for component in strongly_connected(graph) if len(component) > 1]
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components of a directed graph, iteratively."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, successors = work[-1]
            successor = next(successors, None)
            if successor is not None:
                if successor not in index:
                    index[successor] = low[successor] = len(index)
                    stack.append(successor)
                    on_stack.add(successor)
                    work.append((successor, iter(sorted(graph[successor]))))
                elif successor in on_stack:
                    low[node] = min(low[node], index[successor])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                components.append(component)
    return components


@pytest.mark.parametrize("source, expected", [
    ("from eemc.sim import scene\n", ["eemc.sim.scene"]),                 # a module of a package
    ("from eemc.sim.scene import GREEN\n", ["eemc.sim.scene"]),           # a name of a module
    ("import eemc.sim.scene as scene\n", ["eemc.sim.scene"]),
    ("def f():\n    from spacetime.runner import play\n", ["spacetime.runner"]),   # in a function
    ("from . import feet\n", ["eemc.synthesis.feet"]),                    # relative
    ("import numpy\nfrom os import path\n", []),                          # not the project's
])
def test_imports_are_found_wherever_they_are(tmp_path, source, expected):
    path = tmp_path / "ik.py"
    path.write_text(source)
    found = imports_of("eemc.synthesis.ik", path, MODULES)
    assert [item.target for item in found] == expected


def test_an_upward_import_fails(tmp_path):
    """A lower layer importing a higher one inside a function is reported with its line."""
    path = tmp_path / "motion.py"
    path.write_text("import numpy\n\n\ndef show(motion):\n    from eemc.sim import scene\n")
    assert upward_imports({"eemc.motion": path}) == [
        "motion.py:5: eemc.motion (motion data) imports eemc.sim.scene (simulation)"]
