"""The code's shape: no import cycles between roomenv's, agents' and eval's modules, modules and
functions of a readable size, and every mutant of scripts/mutation_check.py still finds its snippet."""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("roomenv", "agents", "eval")
#: where the size limits hold besides the packages: every Python file outside tests
SCRIPTS = ("benchmarks", "scripts")
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 60


def module_files() -> dict[str, Path]:
    modules = {}
    for package in PACKAGES:
        for path in (REPO / package).rglob("*.py"):
            parts = path.relative_to(REPO).with_suffix("").parts
            modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return modules


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """module -> the package modules it imports anywhere in its code (top level or in a function)."""
    graph = {name: set() for name in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
            else:
                continue
            graph[name] |= {t for t in targets if t in modules and t != name and not name.startswith(t + ".")}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph[node]):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                other = stack.pop()
                on_stack.discard(other)
                component.append(other)
                if other == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_cycle_finder_finds_a_two_module_cycle_and_passes_a_chain():
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_no_import_cycles():
    assert cycles(import_graph(module_files())) == []


def sized_files() -> dict[str, Path]:
    """The package modules and the benchmark and script files, by name."""
    scripts = {str(path.relative_to(REPO)): path for folder in SCRIPTS for path in (REPO / folder).glob("*.py")}
    return {**module_files(), **scripts}


def test_no_module_over_the_line_limit():
    long = {name: n for name, path in sized_files().items() if (n := len(path.read_text().splitlines())) > MAX_MODULE_LINES}
    assert long == {}


def test_no_function_over_the_line_limit():
    long = {}
    for name, path in sized_files().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if (n := node.end_lineno - node.lineno + 1) > MAX_FUNCTION_LINES:
                    long[f"{name}.{node.name}"] = n
    assert long == {}


def mutants():
    spec = importlib.util.spec_from_file_location("mutation_check", REPO / "scripts" / "mutation_check.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("mutation_check", module)
    spec.loader.exec_module(module)
    return module.MUTANTS


@pytest.mark.parametrize("number, mutant", list(enumerate(mutants(), start=1)))
def test_every_mutant_finds_its_snippet_once_and_its_tests_exist(number, mutant):
    what, path, old, new, tests = mutant
    assert (REPO / path).read_text().count(old) == 1, f"mutant {number} ({what}): snippet not once in {path}"
    assert old != new
    assert all((REPO / test).is_file() for test in tests), tests
