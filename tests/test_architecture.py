"""The shape of the package: no import cycle, a light ``import rled``, small modules."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import rled

PACKAGE = Path(rled.__file__).parent
#: Heavy dependencies that must load only when first used (the restructuring issue).
HEAVY = ("numba", "scipy.integrate", "pinocchio", "mujoco", "dask", "matplotlib")


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def import_graph() -> dict[str, set[str]]:
    """rled module -> the rled modules it imports, at top level or inside any function
    (``from a.b import c`` counts as a.b.c when that is a module, else as a.b)."""
    modules = _modules()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        edges: set[str] = set()
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                    base = f"{base}.{node.module}" if node.module else base
                targets = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                    for a in node.names
                ]
            edges |= {t for t in targets if t in modules and t != name}
        graph[name] = edges
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph``, or None (iterative depth-first search)."""
    colour = dict.fromkeys(graph, 0)  # 0 new, 1 on the stack, 2 done
    for root in graph:
        if colour[root]:
            continue
        stack = [(root, iter(sorted(graph[root])))]
        colour[root] = 1
        path = [root]
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                colour[node] = 2
                stack.pop()
                path.pop()
            elif colour[child] == 1:
                return [*path[path.index(child) :], child]
            elif colour[child] == 0:
                colour[child] = 1
                path.append(child)
                stack.append((child, iter(sorted(graph[child]))))
    return None


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_the_import_graph_sees_function_level_imports() -> None:
    graph = import_graph()
    # rled.cli.common imports rled.sim.plan inside a function
    assert "rled.sim.plan" in graph["rled.cli.common"]
    assert "rled.model.plant" in graph["rled.sim.kernels"]


#: The layers, lowest first: a module may import its own layer and those below it.
#: Plant, controller and solver meet in sim (the scenario record with them); analysis
#: computes on them; io reads and writes files, export makes code, cli is the commands.
LAYERS = ("core", "model", "control", "sim", "analysis", "io", "export", "cli")


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def upward_imports(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Every import of a module from a layer above its own (``rled`` itself, the facade
    that re-exports the public names, has no layer)."""
    found = []
    for module, targets in sorted(graph.items()):
        low = _layer(module)
        for target in sorted(targets):
            high = _layer(target)
            if low is not None and high is not None and high > low:
                found.append((module, target))
    return found


def test_the_order_check_finds_an_upward_import() -> None:
    graph = {"rled.sim.api": {"rled.model.plant", "rled.analysis.metrics"},
             "rled.model.plant": {"rled.core.errors"}}  # fmt: skip
    assert upward_imports(graph) == [("rled.sim.api", "rled.analysis.metrics")]


def test_no_module_imports_from_a_layer_above_it() -> None:
    assert upward_imports(import_graph()) == []


def test_no_module_imports_one_that_imports_it_back() -> None:
    assert _cycle(import_graph()) is None


def test_import_rled_loads_no_heavy_dependency() -> None:
    code = f"import sys, rled\nprint(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == ""


def test_every_public_name_loads() -> None:
    for name in rled.__all__:
        assert getattr(rled, name) is not None


@pytest.mark.parametrize("name", sorted(_modules()))
def test_no_module_over_450_lines(name: str) -> None:
    lines = _modules()[name].read_text(encoding="utf-8").count("\n")
    assert lines <= 450, f"{name} has {lines} lines"
