"""The package's import structure: no private name is imported across modules, and no two
modules import each other at import time (docs/architecture.md)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "modevolve"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(module: str, node: ast.ImportFrom, is_package: bool) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _modules() -> dict[str, tuple[Path, ast.Module]]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        out[_module_name(path)] = (path, ast.parse(path.read_text(encoding="utf-8")))
    return out


def private_imports() -> list[str]:
    """`from modevolve.x import _name` where x is another module (anywhere in the file)."""
    problems = []
    for module, (path, tree) in _modules().items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom):
                continue
            source = _resolve(module, node, is_package)
            if not source.startswith("modevolve") or source == module:
                continue
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    rel = path.relative_to(SRC)
                    problems.append(f"{rel}:{node.lineno} imports {source}.{alias.name}")
    return problems


def _all_imports(tree: ast.Module) -> list[ast.stmt]:
    """Every import of a file: lazy ones in functions and those under `TYPE_CHECKING` too (a
    type-only cycle still ties the two files together)."""
    return [node for node in ast.walk(tree) if isinstance(node, ast.Import | ast.ImportFrom)]


def _reexports(modules: dict[str, tuple[Path, ast.Module]]) -> dict[tuple[str, str], str]:
    """(package, name) -> the submodule a package's `__init__` takes `name` from."""
    out: dict[tuple[str, str], str] = {}
    for module, (path, tree) in modules.items():
        if path.name != "__init__.py":
            continue
        for node in tree.body:
            if isinstance(node, ast.ImportFrom):
                source = _resolve(module, node, True)
                for alias in node.names:
                    out[(module, alias.asname or alias.name)] = source
    return out


def import_cycles() -> list[str]:
    """Groups of files that import each other (a package's `__init__` re-exporting is not a
    file of its own here: a name taken from a package counts as taken from its submodule)."""
    modules = _modules()
    reexports = _reexports(modules)

    def owner(target: str, name: str | None) -> str | None:
        if name is not None and f"{target}.{name}" in modules:
            target = f"{target}.{name}"
        elif name is not None:
            for _ in range(5):
                nxt = reexports.get((target, name))
                if nxt is None or nxt == target:
                    break
                target = nxt
        if target not in modules or modules[target][0].name == "__init__.py":
            return None
        return target

    graph: dict[str, set[str]] = {
        m: set() for m, (path, _) in modules.items() if path.name != "__init__.py"
    }
    for module in graph:
        tree = modules[module][1]
        for node in _all_imports(tree):
            if isinstance(node, ast.Import):
                found = [owner(a.name, None) for a in node.names]
            else:
                source = _resolve(module, node, False)
                found = [owner(source, a.name) for a in node.names]
            graph[module].update(t for t in found if t is not None and t != module)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[str] = []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(" <-> ".join(sorted(component)))

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    return sorted(cycles)


def test_no_private_name_crosses_modules() -> None:
    problems = private_imports()
    assert not problems, "\n".join(problems)


def test_no_import_cycles_between_files() -> None:
    cycles = import_cycles()
    assert not cycles, "\n".join(cycles)


if __name__ == "__main__":
    for line in private_imports():
        print("private:", line)
    for line in import_cycles():
        print("cycle:", line)
