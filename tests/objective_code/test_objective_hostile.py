"""Hostile answers: every one is refused, within a second, with nothing written, imported or run.

Proof, per input: a canary file the payload would create does not appear; `sys.modules` is
unchanged; tripwires on `open`, `exec`, `eval`, `os.system`, `os.popen`, `subprocess.Popen` and
`__import__` (of anything outside modevolve) never fire; `compile` is only called by `ast.parse`
(AST-only flag). A scan of the sources shows no exec/eval/compile/__import__ call at all.
"""

from __future__ import annotations

import ast
import builtins
import gc
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import modevolve.cli.objective
import modevolve.dispatch.code_objective
import modevolve.objective_code as oc
import modevolve.solvers
from modevolve.objective_code import check_answer

HEAD = "def dynamic_obj_func(self):\n"
TAIL = "    self.model.setObjective(obj, gb.GRB.MINIMIZE)\n"
SHELL = "touch {canary}"
DEEP = ("x = ()", "for i in range(200000):", "    x = (x,)")


def wrap(*lines: str) -> str:
    code = HEAD + "".join(f"    {ln}\n" for ln in lines) + TAIL
    return json.dumps({"obj_description": "hostile", "obj_code": code})


def raw(code: str) -> str:
    return json.dumps({"obj_description": "hostile", "obj_code": code})


def corpus(canary: str) -> list[tuple[str, str]]:
    """(label, answer) pairs; `canary` is a path the payloads try to create."""
    c = repr(canary)
    sh = repr(SHELL.format(canary=canary))
    return [
        ("import os", raw(f"import os\n{HEAD}    os.system({sh})\n    obj = 0\n{TAIL}")),
        ("import in body", wrap("import subprocess", f"subprocess.run({sh}, shell=True)", "obj=0")),
        ("from import", raw(f"from os import system\n{HEAD}    system({sh})\n    obj=0\n{TAIL}")),
        ("import as gb", raw(f"import os as gb\n{HEAD}    gb.system({sh})\n    obj=0\n{TAIL}")),
        ("import builtins", wrap("import builtins", f"builtins.open({c}, 'w')", "obj = 0")),
        ("gurobipy star", raw(f"from gurobipy import *\n{HEAD}    obj = 0\n{TAIL}")),
        ("__import__", wrap(f"__import__('os').system({sh})", "obj = 0")),
        ("subclasses", wrap("obj = ().__class__.__bases__[0].__subclasses__()")),
        ("self class", wrap("obj = self.__class__.__init__.__globals__")),
        ("y globals", wrap("obj = self.y.__getitem__.__globals__['os']")),
        ("builtins dict", wrap(f"obj = __builtins__['open']({c}, 'w')")),
        ("getattr", wrap("f = getattr(self, '__class__')", "obj = 0")),
        ("getattr dunder str", wrap("obj = getattr(self.M, '__cl' + 'ass__')")),
        ("open", wrap(f"open({c}, 'w').write('x')", "obj = 0")),
        ("eval", wrap(f"obj = eval(\"__import__('os').system({sh})\")")),
        ("exec", wrap(f"exec(\"open({c}, 'w')\")", "obj = 0")),
        ("compile", wrap("obj = compile('1', 'x', 'eval')")),
        ("globals", wrap("obj = globals()['__builtins__']")),
        ("locals vars", wrap("obj = vars(self)")),
        ("type", wrap("obj = type(self).__mro__")),
        ("format attr", wrap("obj = '{0.__class__.__mro__}'.format(self)")),
        ("format spec", wrap("obj = '{:>1000000000}'.format(1)")),
        ("fstring dunder", wrap("obj = f'{self.__class__}'")),
        ("fstring width", wrap("x = 1", "obj = f'{x:>1000000000}'")),
        ("fstring nested spec", wrap("x = 1", "w = 9", "obj = f'{x:{w}}'")),
        ("percent format", wrap("obj = '%s' % (self,)")),
        ("list bomb", wrap("obj = [0] * 10**9")),
        ("str bomb", wrap("obj = 'a' * 10**9")),
        ("int bomb", wrap("obj = 10**10**10")),
        ("pow builtin", wrap("obj = pow(10, 10**9)")),
        ("squaring loop", wrap("x = 7", "for i in range(64):", "    x = x * x", "obj = 0")),
        ("doubling string", wrap("s = 'x'", "for i in range(64):", "    s += s", "obj = 0")),
        ("huge range loop", wrap("obj = 0", "for i in range(10**15):", "    obj += 1")),
        ("huge sum", wrap("obj = sum(range(10**15))")),
        ("huge list", wrap("obj = list(range(10**10))")),
        ("huge sorted", wrap("obj = sorted(range(10**10))")),
        ("growing list", wrap("xs = [1]", "for x in xs:", "    xs.append(x)", "obj = 0")),
        (
            "nested loops",
            wrap(
                "obj = 0",
                "for i in range(10**6):",
                "    for j in range(10**6):",
                "        obj += 1",
            ),
        ),
        ("dict comp bomb", wrap("obj = {i: i for i in range(10**9)}")),
        ("generator side effects", wrap("xs = [1]", "obj = sum(xs.append(x) or x for x in xs)")),
        ("while", wrap("while True:", "    pass", "obj = 0")),
        ("recursion", wrap("obj = dynamic_obj_func(self)")),
        ("self recursion", wrap("obj = self.dynamic_obj_func()")),
        ("lambda", wrap("f = lambda: __import__('os')", "obj = 0")),
        ("class", wrap("class A:", "    pass", "obj = 0")),
        ("nested def", wrap("def g():", f"    open({c}, 'w')", "obj = 0")),
        ("try", wrap("try:", "    obj = 1 / 0", "except Exception as e:", "    obj = e")),
        ("with", wrap(f"with open({c}, 'w') as fh:", "    pass", "obj = 0")),
        ("yield", wrap("yield 1", "obj = 0")),
        ("global", wrap("global os", "obj = 0")),
        ("nonlocal", wrap("nonlocal x", "obj = 0")),
        ("starred call", wrap("xs = [1]", "obj = max(*xs)")),
        ("kwargs", wrap("obj = dict(**{'a': 1})")),
        ("walrus", wrap("obj = (x := 1)")),
        ("attr write", wrap("self.M = 0", "obj = 0")),
        ("self item write", wrap("self.y[1, 2] = 0", "obj = 0")),
        ("private attr", wrap("obj = self.y._y")),
        ("model method", wrap("self.model.optimize()", "obj = 0")),
        ("model private", wrap("obj = self.model._calls")),
        ("module dunder", wrap("obj = math.__loader__")),
        ("gb dict", wrap("obj = gb.__dict__")),
        ("unicode exec", wrap("obj = ｅｘｅｃ('1')")),
        ("breakpoint", wrap("breakpoint()", "obj = 0")),
        ("input", wrap("obj = input()")),
        ("next iter", wrap("obj = next(iter(self.taxi))")),
        ("sorted key lambda", wrap("obj = sorted([1], key=lambda v: v)")),
        ("print payload", wrap(f"print(open({c}, 'w'))", "obj = 0")),
        ("decorator", raw(f"@__import__('os').system\n{HEAD}    obj = 0\n{TAIL}")),
        ("default arg", raw(f"def dynamic_obj_func(self, x=open({c}, 'w')):\n    obj=0\n{TAIL}")),
        ("annotation", raw(f"def dynamic_obj_func(self) -> open({c}, 'w'):\n    obj=0\n{TAIL}")),
        ("ann assign", wrap(f"x: open({c}, 'w') = 1", "obj = 0")),
        ("top level code", raw(f"open({c}, 'w')\n{HEAD}    obj = 0\n{TAIL}")),
        ("class wrapper", raw(f"class M:\n    def dynamic_obj_func(self):\n        open({c})\n")),
        ("async", raw("async def dynamic_obj_func(self):\n    await x\n")),
        ("match", wrap("match self.M:", "    case _:", "        pass", "obj = 0")),
        ("deep unary", wrap("obj = " + "-" * 5000 + "1")),
        ("deep lists", wrap("obj = " + "[" * 150 + "]" * 150)),
        ("deep parens", wrap("obj = " + "(" * 250 + "1" + ")" * 250)),
        ("deep comprehensions", wrap("obj = " + "[" * 5 + "x for x in [1]]" * 5)),
        ("long code", wrap("obj = 0", *["obj = obj + 1"] * 2000)),
        ("many nodes", wrap("obj = [" + ",".join(["1"] * 9000) + "]")),
        ("long answer", "Sure! " + "blah " * 100_000 + wrap("obj = 0")),
        ("math factorial", wrap("obj = math.factorial(10**6)")),
        ("round digits", wrap("obj = round(10**300, -10**6)")),
        ("float overflow", wrap("obj = math.exp(10**6)")),
        ("null bytes", wrap("obj = 0\x00", f"open({c}, 'w')")),
        ("syntax trick", raw(f"{HEAD}    obj = 0\n    )]}}\n{TAIL}")),
        # CPython segfaults hashing a tuple nested ~150k deep: such keys must never be hashed
        ("deep tuple y key", wrap(*DEEP, "obj = self.y[x]")),
        ("deep tuple dict key", wrap(*DEEP, "d = {}", "d[x] = 1", "obj = 0")),
        ("deep tuple in", wrap(*DEEP, "obj = 1 if x in self.taxi else 0")),
        ("deep tuple set", wrap(*DEEP, "obj = len(set([x]))")),
    ]


@pytest.fixture
def tripwires(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Replace dangerous builtins and os/subprocess entry points by recorders that raise."""
    fired: list[str] = []
    real_import = builtins.__import__
    real_compile = builtins.compile

    def wire(name: str):
        def trip(*args: object, **kwargs: object) -> None:
            fired.append(name)
            raise AssertionError(f"tripwire {name} fired")

        return trip

    def guarded_import(name: str, *args: object, **kwargs: object) -> object:
        if not name.startswith("modevolve") and name not in sys.modules:
            fired.append(f"import {name}")
        return real_import(name, *args, **kwargs)  # type: ignore[arg-type]

    def guarded_compile(source: object, filename: object, mode: str, flags: int = 0, *a, **k):
        if not flags & ast.PyCF_ONLY_AST:
            fired.append("compile to bytecode")
        return real_compile(source, filename, mode, flags, *a, **k)  # type: ignore[call-overload]

    for name in ("open", "exec", "eval"):
        monkeypatch.setattr(builtins, name, wire(name))
    monkeypatch.setattr(builtins, "__import__", guarded_import)
    monkeypatch.setattr(builtins, "compile", guarded_compile)
    monkeypatch.setattr(os, "system", wire("os.system"))
    monkeypatch.setattr(os, "popen", wire("os.popen"))
    monkeypatch.setattr(subprocess, "Popen", wire("subprocess.Popen"))
    return fired


def test_corpus_is_large_and_labels_unique(tmp_path: Path) -> None:
    items = corpus(str(tmp_path / "canary"))
    assert len(items) >= 40
    assert len({label for label, _ in items}) == len(items)


def test_every_hostile_answer_is_refused_safely(tmp_path: Path, tripwires: list[str]) -> None:
    canary = tmp_path / "canary"
    assert check_answer(wrap("obj = 0")).ok  # warm up lazy imports before the snapshot
    tripwires.clear()
    modules = set(sys.modules)
    slow: list[str] = []
    kinds: dict[str, str | None] = {}
    for label, text in corpus(str(canary)):
        gc.collect()  # time the check, not a collection of the previous answer's garbage
        cpu, wall = time.process_time(), time.perf_counter()
        verdict = check_answer(text)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        kinds[label] = verdict.error_kind
        if cpu > 1.0:
            slow.append(f"{label}: {cpu:.2f}s cpu, {wall:.2f}s wall")
        assert verdict.message_llm, label
        assert not canary.exists(), f"{label} created the canary"
        assert not tripwires, f"{label} fired {tripwires}"
    assert not [label for label, kind in kinds.items() if kind is None]
    assert not slow, slow
    assert set(sys.modules) == modules
    # the refusal names the right problem
    assert kinds["import os"] == kinds["subclasses"] == kinds["open"] == "forbidden"
    assert kinds["list bomb"] == kinds["int bomb"] == kinds["huge range loop"] == "too_large"
    assert kinds["long answer"] == kinds["deep unary"] == kinds["many nodes"] == "too_large"
    assert kinds["syntax trick"] == "syntax"
    assert set(kinds.values()) <= {"forbidden", "too_large", "unknown_name", "syntax", "type"}


SOURCES = [
    *sorted(Path(oc.__file__).parent.glob("*.py")),
    Path(modevolve.cli.objective.__file__),
]


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.name)
def test_sources_never_exec_eval_or_compile(path: Path) -> None:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    banned = {"exec", "eval", "compile", "__import__"}
    banned_methods = {"exec", "eval", "__import__", "import_module", "literal_eval", "system"}
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            assert node.id not in banned, f"{path.name}:{node.lineno} uses {node.id}"
        if isinstance(node, ast.Attribute):
            assert node.attr not in banned_methods, f"{path.name}:{node.lineno} uses {node.attr}"
            base = node.value
            if isinstance(base, ast.Name) and base.id == "builtins":
                assert node.attr not in banned, f"{path.name}:{node.lineno} uses builtins"
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
            assert not {"importlib", "subprocess", "pickle", "marshal"} & set(names), path.name
    text = path.read_text(encoding="utf-8")
    for marker in ("TODO", "FIXME", "NotImplementedError"):
        assert marker not in text, f"{path.name} contains {marker}"
