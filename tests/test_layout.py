"""The shape of the package: no import cycle, small files, lazy imports only where optional."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "python" / "fxtc"

#: Longest file of the package [lines].
MAX_LINES = 600

#: Modules that may be imported inside a function: optional, or costly to import and used by
#: a few functions only (figures, progress bars).
LAZY_IMPORTS = (
    *("matplotlib", "tqdm", "pandas", "pyarrow", "scipy"),
    *("control", "dask", "distributed", "numba", "optuna"),
)


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


MODULES = _modules()

#: Compiled modules of the package (leaves of the import graph).
EXTENSIONS = {"fxtc._fxtc"}


def _module_level_imports(name: str, path: Path) -> set[str]:
    """The fxtc modules that ``name`` imports when it is executed (not under TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                visit(node.orelse)
                continue
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                    base = f"{parent}.{base}" if base else parent
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    found.add(sub if sub in MODULES or sub in EXTENSIONS else base)
            elif isinstance(node, ast.If | ast.Try | ast.With):
                for field in ("body", "orelse", "finalbody"):
                    visit(getattr(node, field, []) or [])
                for handler in getattr(node, "handlers", []):
                    visit(handler.body)

    visit(tree.body)
    return {m for m in found if m in MODULES and m != name}


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """Return one cycle of the directed graph, or ``None``."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state and (found := dfs(nxt)) is not None:
                return found
        stack.pop()
        state[node] = 2
        return None

    for name in sorted(graph):
        if name not in state and (cycle := dfs(name)) is not None:
            return cycle
    return None


def test_there_is_no_module_level_import_cycle() -> None:
    graph = {name: _module_level_imports(name, path) for name, path in MODULES.items()}
    assert graph["fxtc.case"] >= {"fxtc.config", "fxtc.baselines"}  # the parser sees imports
    cycle = _find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_cycle_check_can_fail() -> None:
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


#: Modules whose optional dependency imports matplotlib itself (python-control does).
MATPLOTLIB_THROUGH_DEPENDENCY = {"fxtc.control"}


@pytest.mark.parametrize("name", sorted(MODULES), ids=sorted(MODULES))
def test_every_module_imports_in_a_fresh_interpreter(name: str) -> None:
    code = f"import {name}; import sys; assert 'matplotlib' not in sys.modules, 'matplotlib'"
    if name in MATPLOTLIB_THROUGH_DEPENDENCY:
        code = f"import {name}"
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]


@pytest.mark.parametrize("name", sorted(MODULES), ids=sorted(MODULES))
def test_no_file_is_longer_than_600_lines(name: str) -> None:
    path = MODULES[name]
    lines = len(path.read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_LINES, f"{path.name}: {lines} lines"


@pytest.mark.parametrize("name", sorted(MODULES), ids=sorted(MODULES))
def test_imports_inside_functions_are_for_lazy_dependencies_only(name: str) -> None:
    path = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bad = []
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                mods = [node.module or ""]
            else:
                continue
            bad += [
                f"{path.name}:{node.lineno} {m}"
                for m in mods
                if m.split(".")[0] not in LAZY_IMPORTS
            ]
    assert not bad, bad
