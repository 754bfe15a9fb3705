"""The stub ``fxtc/_fxtc.pyi`` matches the compiled module (``mypy.stubtest``), documents
every parameter in numpydoc style, and carries the same docstrings as the module itself."""

from __future__ import annotations

import ast
import inspect
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import fxtc
import fxtc._fxtc as ext
import pytest

STUB = Path(fxtc.__file__).parent / "_fxtc.pyi"


def _stub_items() -> list[tuple[str, ast.AST]]:
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    items: list[tuple[str, ast.AST]] = [("", tree)]
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            items.append((node.name, node))
        if isinstance(node, ast.ClassDef):
            items.extend(
                (f"{node.name}.{sub.name}", sub)
                for sub in node.body
                if isinstance(sub, ast.FunctionDef)
            )
    return items


ITEMS = _stub_items()
FUNCTIONS = [(q, n) for q, n in ITEMS if isinstance(n, ast.FunctionDef)]


def _runtime(qualname: str) -> Any:
    obj: Any = ext
    for part in filter(None, qualname.split(".")):
        obj = getattr(obj, part)
    return obj


def test_stubtest(tmp_path: Path) -> None:
    env = dict(os.environ)
    package_root = str(Path(fxtc.__file__).parents[1])
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [package_root, env.get("PYTHONPATH")]))
    proc = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "fxtc._fxtc"],
        cwd=tmp_path,  # keeps mypy's cache out of the work tree
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success" in proc.stdout


@pytest.mark.parametrize(("qualname", "node"), ITEMS, ids=[q or "<module>" for q, _ in ITEMS])
def test_stub_docstring_equals_runtime_docstring(qualname: str, node: ast.AST) -> None:
    stub_doc = ast.get_docstring(node, clean=True)  # type: ignore[arg-type]
    assert stub_doc, f"{qualname or 'module'}: no docstring in the stub"
    if qualname in ("", "__new__") or qualname.endswith(".__new__"):
        return  # the module docstring and __new__ are documented in the stub only
    runtime_doc = inspect.getdoc(_runtime(qualname))
    assert runtime_doc == stub_doc, f"{qualname}: runtime and stub docstrings differ"


def _section(doc: str, title: str) -> list[str]:
    lines = doc.splitlines()
    for i, line in enumerate(lines[:-1]):
        if line.strip() == title and set(lines[i + 1].strip()) == {"-"}:
            out = []
            for body in lines[i + 2 :]:
                if body.strip() and set(body.strip()) == {"-"}:
                    out.pop()  # the title of the next section
                    break
                out.append(body)
            return out
    return []


@pytest.mark.parametrize(("qualname", "node"), FUNCTIONS, ids=[q for q, _ in FUNCTIONS])
def test_stub_documents_every_parameter(qualname: str, node: ast.FunctionDef) -> None:
    is_property = any(isinstance(d, ast.Name) and d.id == "property" for d in node.decorator_list)
    doc = ast.get_docstring(node, clean=True) or ""
    if is_property:
        assert len(doc) > 10
        return
    args = [a.arg for a in (*node.args.posonlyargs, *node.args.args, *node.args.kwonlyargs)]
    params = [a for a in args if a not in ("self", "cls")]
    section = _section(doc, "Parameters")
    documented = {line.split(" : ")[0].strip() for line in section if " : " in line}
    missing = [p for p in params if p not in documented]
    assert not missing, f"{qualname}: parameters not documented: {missing}"
    extra = documented - set(params)
    assert not extra, f"{qualname}: documents unknown parameters {extra}"
    returns_none = isinstance(node.returns, ast.Constant) and node.returns.value is None
    if not returns_none and node.name != "__init__":
        assert _section(doc, "Returns"), f"{qualname}: no Returns section"


def test_runtime_signatures_match_the_stub() -> None:
    for qualname, node in FUNCTIONS:
        if node.name == "__new__" or any(
            isinstance(d, ast.Name) and d.id == "property" for d in node.decorator_list
        ):
            continue
        obj = _runtime(qualname)
        runtime = [
            p.name
            for p in inspect.signature(obj).parameters.values()
            if p.name not in ("self", "cls", "$self")
        ]
        stub = [
            a.arg
            for a in (*node.args.posonlyargs, *node.args.args, *node.args.kwonlyargs)
            if a.arg not in ("self", "cls")
        ]
        assert runtime == stub, qualname


def test_every_public_runtime_item_has_its_docstring_from_the_stub() -> None:
    # The stub is the single source of the docstrings: the build copies each one into the
    # extension, so every public item of the module carries exactly the stub's text.
    documented = {q for q, _ in ITEMS}
    stub_docs = {q: ast.get_docstring(n, clean=True) for q, n in ITEMS}  # type: ignore[arg-type]
    for name in dir(ext):
        obj = getattr(ext, name)
        if name.startswith("__") or not (callable(obj) or isinstance(obj, type)):
            continue
        assert name in documented, f"{name}: not in the stub"
        assert inspect.getdoc(obj) == stub_docs[name], name
        if isinstance(obj, type):
            for attr in vars(obj):
                if attr.startswith("_"):
                    continue
                qual = f"{name}.{attr}"
                assert qual in documented, f"{qual}: not in the stub"
                assert inspect.getdoc(getattr(obj, attr)) == stub_docs[qual], qual
