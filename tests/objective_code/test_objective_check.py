"""The static allow-list: what passes, and what is refused with which kind, line and message."""

from __future__ import annotations

import pytest

from modevolve.objective_code import ObjectiveCodeError, allowed_names, check_code, parse_code

HEAD = "def dynamic_obj_func(self):\n"
TAIL = "    self.model.setObjective(obj, gb.GRB.MINIMIZE)\n"


def body(*lines: str) -> str:
    return HEAD + "".join(f"    {ln}\n" for ln in lines) + TAIL


def refused(code: str) -> ObjectiveCodeError:
    with pytest.raises(ObjectiveCodeError) as info:
        check_code(code)
    return info.value


ALLOWED = [
    body("obj = 0"),
    body("a, (b, c) = 1, (2, 3)", "obj = a + b * c"),
    body("obj = 0", "for v, t in self.taxi.items():", "    obj += self.y[v, 1] * t.arrival_time"),
    body("obj = gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger)"),
    body("obj = gp.quicksum([gb.max_(self.y[1, 2], 0), gb.min_(1, 2), gb.abs_(3)])"),
    body("obj = sum(x for x in range(3) if x > 1)", "obj = obj if obj > 0 else 1"),
    body("d = {'a': 1}", "d['b'] = 2", "xs = [1, 2]", "xs.append(3)", "xs[0] = 5", "obj = d['a']"),
    body("obj = math.sqrt(4) + math.pi + round(2.5) + len([1]) + float(1) + int(2.0)"),
    body("print('cost', 1)", "obj = sorted([3, 1])[0] + min(1, 2) + max([1, 2]) + abs(-1)"),
    body(
        "n = 3",
        "obj = 0",
        "for i in range(n):",
        "    if i == 1:",
        "        continue",
        "    elif i == 2:",
        "        break",
        "    obj += i",
        "else:",
        "    obj = -1",
    ),
    body('"""docstring"""', "x: float = 1.0", "obj = x", "pass"),
    body("label = f'{1:>8.2f}'", "obj = 0"),
    "import gurobipy as gb\nfrom gurobipy import GRB, quicksum\nimport math\n\n"
    + body("obj = quicksum([1])", "self.model.update()").replace("gb.GRB", "GRB"),
    body("obj = 0", "return obj"),
    body("obj = self.y.sum(1, '*')"),
]


@pytest.mark.parametrize("code", ALLOWED)
def test_allowed_constructs_pass(code: str) -> None:
    check_code(code)


def test_dropped_imports_are_noted() -> None:
    checked = check_code("import gurobipy as gp\n" + body("obj = 0"))
    assert any("dropped `import gurobipy`" in n for n in checked.notes)


REFUSED = [
    # (code, kind, line, substring of the message)
    ("import os\n" + body("obj = 0"), "forbidden", 1, "import of `os`"),
    (body("import subprocess", "obj = 0"), "forbidden", 2, "import of `subprocess`"),
    ("from os import path\n" + body("obj = 0"), "forbidden", 1, "import of `os`"),
    ("from gurobipy import Model\n" + body("obj = 0"), "forbidden", 1, "gurobipy.Model"),
    (body("obj = self.__class__"), "forbidden", 2, "`.__class__`"),
    (body("obj = self.y._y"), "forbidden", 2, "`._y`"),
    (body("obj = getattr(self, 'M')"), "forbidden", 2, "`getattr`"),
    (body("obj = open('x')"), "forbidden", 2, "`open`"),
    (body("obj = eval('1')"), "forbidden", 2, "`eval`"),
    (body("obj = '{}'.format(1)"), "forbidden", 2, ".format"),
    (body("obj = f'{self.M}'"), "forbidden", 2, "f-strings may only format plain variables"),
    (body("x = 1", "obj = f'{x!r}'"), "forbidden", 3, "conversions"),
    (body("x = 1", "obj = f'{x:>999}'"), "forbidden", 3, "format spec"),
    (body("while True:", "    pass", "obj = 0"), "forbidden", 2, "`while`"),
    (body("f = lambda: 0", "obj = 0"), "forbidden", 2, "`lambda`"),
    (body("class A:", "    pass", "obj = 0"), "forbidden", 2, "class"),
    (body("try:", "    obj = 0", "except Exception:", "    obj = 1"), "forbidden", 2, "`try`"),
    (body("with x:", "    pass", "obj = 0"), "forbidden", 2, "`with`"),
    (body("yield 1", "obj = 0"), "forbidden", 2, "`yield`"),
    (body("global g", "obj = 0"), "forbidden", 2, "`global`"),
    (body("obj = dynamic_obj_func(self)"), "forbidden", 2, "recursion"),
    (body("obj = self.dynamic_obj_func()"), "forbidden", 2, "recursion"),
    (body("xs = [1]", "obj = sum(*xs)"), "forbidden", 3, "starred"),
    (body("a, *b = [1, 2]", "obj = 0"), "forbidden", 2, "starred"),
    (body("obj = dict(**{})"), "forbidden", 2, "**kwargs"),
    (body("self.M = 3", "obj = 0"), "forbidden", 2, "attribute writes"),
    (body("self.y[1, 2] = 0", "obj = 0"), "forbidden", 2, "read-only"),
    (body("obj = 0", "self.model.addConstr(obj >= 0)"), "forbidden", 3, "setObjective"),
    (body("obj = sorted([1], key=abs)"), "forbidden", 2, "lambda"),
    (body("obj = 1 << 3"), "forbidden", 2, "LShift"),
    (body("obj = ~1"), "forbidden", 2, "Invert"),
    (body("obj = self"), "forbidden", 2, "`self` may only be used"),
    (body("obj = (x := 1)"), "forbidden", 2, "walrus"),
    (body("obj = b'x'"), "forbidden", 2, "bytes"),
    (body("obj = 2j"), "type", 2, "complex"),
    (body("obj = self.taxis"), "unknown_name", 2, "self.taxi"),
    (body("obj = np.sum([1])"), "unknown_name", 2, "Allowed names"),
    (body("obj = gb.Model()"), "unknown_name", 2, "gb.quicksum"),
    (body("obj = math.factorial(3)"), "unknown_name", 2, "math.factorial"),
    (body("obj = quicksum([1])"), "unknown_name", 2, "quicksum"),
    (HEAD + "    obj = 0\n", "forbidden", 1, "setObjective"),
    ("def objective(self):\n" + TAIL, "forbidden", 1, "dynamic_obj_func(self)"),
    ("def dynamic_obj_func(self, m):\n" + TAIL, "forbidden", 1, "exactly"),
    ("@decorator\n" + body("obj = 0"), "forbidden", 2, "decorators"),
    ("def dynamic_obj_func(self) -> __import__('os'):\n" + TAIL, "forbidden", 1, "annotations"),
    (body("x: __import__('os') = 1", "obj = 0"), "forbidden", 2, "annotations"),
    ("x = 1\n" + body("obj = 0"), "forbidden", 1, "outside the function"),
    (body("obj = 0") + "\n" + body("obj = 1"), "forbidden", 5, "2 functions"),
    ("class Model:\n    " + body("obj = 0").replace("\n", "\n    "), "forbidden", 1, "class"),
    (body("obj = 1 +"), "syntax", 2, "syntax error"),
    ("def dynamic_obj_func(self):\nobj = 0\n" + TAIL, "syntax", 2, "Indent"),
    (body("obj = 0", "'x'.upper()"), "forbidden", 3, "`.upper`"),
    (
        body(
            "obj = [x for a in [[1]] for b in a for c in [b] for x in [[c]] for y in [1] "
            "for z in [1]]"
        ),
        "too_large",
        2,
        "loops are nested",
    ),
    (
        body("obj = [[[[x for x in [1]] for y in [1]] for z in [1]] for w in [1]]"),
        "too_large",
        2,
        "comprehensions are nested",
    ),
]


@pytest.mark.parametrize(("code", "kind", "line", "text"), REFUSED)
def test_refused_constructs(code: str, kind: str, line: int, text: str) -> None:
    err = refused(code)
    v = err.verdict
    assert (v.ok, v.error_kind, v.line) == (False, kind, line), v.message
    assert text in v.message_llm, v.message_llm
    assert v.message.startswith(f"{kind}: line {line}: ")


def test_unknown_name_lists_the_allowed_names() -> None:
    msg = refused(body("obj = taxis")).verdict.message_llm
    for name in allowed_names():
        assert name in msg


def test_size_caps() -> None:
    assert refused("#" * 20_001).verdict.error_kind == "too_large"
    many = body("obj = [" + ",".join(["1"] * 9000) + "]")
    assert refused(many).verdict.error_kind == "too_large"
    deep = body("obj = " + "-(" * 80 + "1" + ")" * 80)
    assert refused(deep).verdict.error_kind == "too_large"
    very_deep = body("obj = " + "-" * 19_000 + "1")
    assert refused(very_deep).verdict.error_kind == "too_large"


def test_tab_indentation_is_repaired_with_a_note() -> None:
    code = HEAD + "    obj = 0\n\tobj = 1\n" + TAIL
    program = parse_code(code)
    assert "expanded tabs to 4 spaces" in program.notes
