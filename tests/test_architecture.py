"""docs/architecture.md matches the code: its layer diagram lists every package and top-level
module, every import in `src/` (lazy and type-only ones included) goes down the layers or stays
in its own package or module, and its module map names exactly the files there are."""

from __future__ import annotations

import ast
import fnmatch
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = SRC / "modevolve"
DOC = ROOT / "docs" / "architecture.md"

#: A unit of the diagram: a package (`sim/`) or a top-level module (`errors.py`).
_UNIT = re.compile(r"^(\w+/|\w+\.py)$")


def layers() -> list[list[str]]:
    """The diagram's layers, top first: each is the units named at the start of a line of the
    first fenced block of the doc (a line that starts with a space continues a description)."""
    text = DOC.read_text(encoding="utf-8")
    block = text.split("```text\n", 1)[1].split("```", 1)[0]
    out = []
    for line in block.splitlines():
        if not line or line[0].isspace():
            continue
        units = []
        for token in line.split():
            if not _UNIT.match(token):
                break
            units.append(token)
        assert units, f"a diagram line names no package or module: {line!r}"
        out.append(units)
    return out


def _unit_of(module: str) -> str:
    """`modevolve.sim.engine` -> `sim/`; `modevolve.errors` -> `errors.py`; the root package
    -> `__init__.py`."""
    parts = module.split(".")
    if len(parts) == 1:
        return "__init__.py"
    return f"{parts[1]}/" if (PACKAGE / parts[1]).is_dir() else f"{parts[1]}.py"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imported(module: str, node: ast.Import | ast.ImportFrom, is_package: bool) -> list[str]:
    """The `modevolve` modules an import statement loads (a name taken from the root package
    that is not a submodule, such as `__version__`, loads nothing more than the root)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name.startswith("modevolve.")]
    if node.level == 0:
        source = node.module or ""
    else:
        base = module.split(".")[: None if is_package else -1]
        base = base[: len(base) - (node.level - 1)]
        source = ".".join(base + ([node.module] if node.module else []))
    if source == "modevolve":
        return [
            f"modevolve.{a.name}"
            for a in node.names
            if (PACKAGE / a.name).is_dir() or (PACKAGE / f"{a.name}.py").is_file()
        ]
    return [source] if source.startswith("modevolve.") else []


def upward_imports() -> list[str]:
    """Every import that goes up the layers or across one (units named on one line do not
    import each other), as `file:line: unit (layer) imports unit (layer)`."""
    rank = {unit: i for i, names in enumerate(layers()) for unit in names}
    problems = []
    for path in sorted(PACKAGE.rglob("*.py")):
        module = _module_name(path)
        here = _unit_of(module)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if not isinstance(node, ast.Import | ast.ImportFrom):
                continue
            for target in _imported(module, node, path.name == "__init__.py"):
                there = _unit_of(target)
                if rank[there] < rank[here] or (rank[there] == rank[here] and there != here):
                    where = "a layer above it" if rank[there] < rank[here] else "its own layer"
                    problems.append(
                        f"{path.relative_to(SRC)}:{node.lineno}: {here} (layer {rank[here]}) "
                        f"imports {there} (layer {rank[there]}), {where}"
                    )
    return problems


def test_the_diagram_lists_every_package_and_module_once() -> None:
    listed = [unit for names in layers() for unit in names]
    assert len(listed) == len(set(listed)), "a unit is listed twice"
    actual = {f"{p.name}/" for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    actual |= {p.name for p in PACKAGE.glob("*.py")}
    assert set(listed) == actual, (
        f"docs/architecture.md lists {sorted(set(listed) - actual)} that do not exist and "
        f"misses {sorted(actual - set(listed))}"
    )


def test_every_import_goes_down_the_layers() -> None:
    assert upward_imports() == []


def _module_map() -> dict[str, list[str]]:
    """The module map's rows: package folder (`sim`, `baselines/llm_search`, `` for the package
    root) -> the file names and patterns it lists."""
    text = DOC.read_text(encoding="utf-8").split("## Module map", 1)[1]
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 2 or not cells[0] or set(cells[0]) <= set("-"):
            continue
        folder = "" if cells[0] == "package root" else cells[0].strip("`").rstrip("/")
        if folder != "package":
            rows[folder] = re.findall(r"`([\w*]+\.py)`", cells[1])
    return rows


def test_the_module_map_names_the_files_there_are() -> None:
    rows = _module_map()
    assert rows, "no module map in docs/architecture.md"
    problems = []
    for folder, patterns in rows.items():
        files = {
            p.name
            for p in (PACKAGE / folder).glob("*.py")
            if p.name not in ("__init__.py", "__main__.py")
        }
        for pattern in patterns:
            if not fnmatch.filter(files, pattern):
                problems.append(f"{folder or 'package root'}: `{pattern}` names no file")
        for name in sorted(files):
            if not any(fnmatch.fnmatch(name, pattern) for pattern in patterns):
                problems.append(f"{folder or 'package root'}: `{name}` is not in the map")
    packages = {
        str(p.parent.relative_to(PACKAGE))
        for p in PACKAGE.rglob("__init__.py")
        if p.parent != PACKAGE
    }
    problems += [f"package {p}/ has no row" for p in sorted(packages - set(rows))]
    assert problems == []


if __name__ == "__main__":
    print("\n".join(upward_imports()) or "every import goes down the layers")
