"""Static allow-list check of untrusted objective code, on its `ast` syntax tree.

The code must be one `def dynamic_obj_func(self):` (or another `EntryPoint`, such as the
`def priority(self, v, p):` of the LLM-only baselines, which returns a number) built from
assignments, `for` loops, `if`s, comprehensions, arithmetic and comparisons over the blueprint
names, a few builtins and `math` functions: exactly what `allowlist.py` declares (the prompt's
"what you may write" section is generated from the same declarations). Everything else is
refused with a message naming the first forbidden thing and its line.
`import gurobipy as gb` / `import math` lines are dropped with a note.
Nothing is executed here; the interpreter runs only what passes.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field

from modevolve.objective_code.allowlist import (
    BINOPS,
    BUILTINS,
    DANGEROUS,
    DEFAULT_LIMITS,
    DROPPABLE_MODULES,
    FORBIDDEN_EXPRS,
    FORBIDDEN_STMTS,
    GRB_ATTRS,
    GUROBI_ATTRS,
    GUROBI_MODULES,
    KEYWORDS,
    MATH_CONSTS,
    MATH_FUNCS,
    METHODS,
    MODEL_METHODS,
    MODULE_NAMES,
    PASSENGER_FIELDS,
    SELF_ATTRS,
    SIMPLE_STMTS,
    TAXI_FIELDS,
    Limits,
    allowed_names,
)
from modevolve.objective_code.verdict import ObjectiveCodeError

FUNCTION_NAME = "dynamic_obj_func"

__all__ = [
    "BUILTINS",
    "DANGEROUS",
    "DEFAULT_LIMITS",
    "FUNCTION_NAME",
    "GRB_ATTRS",
    "GUROBI_ATTRS",
    "KEYWORDS",
    "MATH_CONSTS",
    "MATH_FUNCS",
    "METHODS",
    "MODEL_METHODS",
    "OBJECTIVE_ENTRY",
    "PASSENGER_FIELDS",
    "SELF_ATTRS",
    "TAXI_FIELDS",
    "CheckedProgram",
    "EntryPoint",
    "Limits",
    "allowed_names",
    "check_code",
]

_SPEC = re.compile(r"^[ <>=^+\-#0-9,_.%a-zA-Z]{0,16}$")


@dataclass(frozen=True, slots=True)
class EntryPoint:
    """The function an answer must define.

    `name` (or one of `aliases`) with `self` and as many further positional parameters as
    `params` names (the code may call them anything; the interpreter binds them by position).
    `returns`: the result is the value of a `return <expr>` (a number) instead of a
    `self.model.setObjective(...)` call. `self_attrs` are the attributes of `self` the code may
    read. The default is the paper's objective.
    """

    name: str = FUNCTION_NAME
    params: tuple[str, ...] = ()
    aliases: tuple[str, ...] = ()
    returns: bool = False
    self_attrs: tuple[str, ...] = SELF_ATTRS
    #: How the answer must end, in the checker's messages.
    finish: str = "call self.model.setObjective(objective, gb.GRB.MINIMIZE)"

    @property
    def names(self) -> tuple[str, ...]:
        return (self.name, *self.aliases)

    @property
    def signature(self) -> str:
        args = ", ".join(("self", *self.params))
        return f"def {self.name}({args}):"


#: The paper's `def dynamic_obj_func(self):` ending in `self.model.setObjective(...)`.
OBJECTIVE_ENTRY = EntryPoint()


@dataclass(frozen=True, slots=True)
class CheckedProgram:
    """A syntax tree that passed the allow-list, with the meaning of each free name."""

    source: str
    function: ast.FunctionDef
    #: Free name -> what it denotes: "self", "gurobi", "GRB", "math", "gurobi.<f>", "builtin.<f>".
    globals: dict[str, str]
    #: Names assigned somewhere in the function (loop and comprehension targets included).
    assigned: frozenset[str]
    notes: tuple[str, ...] = field(default=())
    #: The entry point checked against, and the names of its parameters after `self`.
    entry: EntryPoint = OBJECTIVE_ENTRY
    params: tuple[str, ...] = ()


def _fail(kind: str, message: str, node: ast.AST | None = None) -> ObjectiveCodeError:
    return ObjectiveCodeError.of(kind, message, getattr(node, "lineno", None))


def check_code(
    code: str, limits: Limits = DEFAULT_LIMITS, entry: EntryPoint = OBJECTIVE_ENTRY
) -> CheckedProgram:
    """Parse and check `code` as `entry` (default: the paper's objective); raise
    ObjectiveCodeError with a Verdict if anything is refused."""
    sig = f"`{entry.signature}`" if entry != OBJECTIVE_ENTRY else "`def dynamic_obj_func(self):`"
    if len(code) > limits.max_source_chars:
        raise _fail(
            "too_large",
            f"the code has {len(code)} characters (limit {limits.max_source_chars}); "
            "write a shorter objective with 1-5 cost terms.",
        )
    tree, notes = _parse(code, sig)
    _check_size(tree, limits)
    globals_map: dict[str, str] = dict(MODULE_NAMES)
    globals_map.update({b: f"builtin.{b}" for b in BUILTINS})
    functions: list[ast.FunctionDef] = []
    for stmt in tree.body:
        if isinstance(stmt, ast.Import | ast.ImportFrom):
            notes.append(_drop_import(stmt, globals_map))
        elif isinstance(stmt, ast.FunctionDef):
            functions.append(stmt)
        elif _is_docstring(stmt) or isinstance(stmt, ast.Pass):
            continue
        elif isinstance(stmt, ast.ClassDef):
            raise _fail(
                "forbidden",
                "class definitions are not allowed: answer with only the function "
                f"{sig} (no class around it).",
                stmt,
            )
        else:
            raise _fail(
                "forbidden",
                f"statement `{_snippet(stmt)}` is outside the function; put all code inside {sig}.",
                stmt,
            )
    if len(functions) != 1:
        what = "no function" if not functions else f"{len(functions)} functions"
        raise _fail(
            "forbidden",
            f"the code defines {what}; define exactly one {sig}.",
            functions[1] if len(functions) > 1 else None,
        )
    fn = functions[0]
    params = _check_signature(fn, entry)
    checker = _Checker(limits, globals_map, entry)
    body: list[ast.stmt] = []
    for stmt in fn.body:
        if isinstance(stmt, ast.Import | ast.ImportFrom):
            notes.append(_drop_import(stmt, globals_map))
            continue
        body.append(stmt)
    if not body:
        what = "build the objective and call" if not entry.returns else "compute and"
        raise _fail("forbidden", f"the function body is empty; {what} {entry.finish}.", fn)
    fn = ast.FunctionDef(
        name=fn.name,
        args=fn.args,
        body=body,
        decorator_list=[],
        returns=None,
        type_comment=None,
        lineno=fn.lineno,
        col_offset=fn.col_offset,
    )
    checker.assigned = _assigned_names(fn) | set(params)
    for name in checker.assigned:
        checker.check_target_name(name, fn)
    checker.block(fn.body, loops=0)
    if entry.returns and not checker.returns_value:
        raise _fail("forbidden", f"the function never returns a value; {entry.finish}.", fn)
    if not entry.returns and not checker.calls_set_objective:
        raise _fail(
            "forbidden",
            f"the function never calls {entry.finish.removeprefix('call ')}; "
            "end it with that call.",
            fn,
        )
    return CheckedProgram(
        code, fn, globals_map, frozenset(checker.assigned), tuple(notes), entry, params
    )


def _parse(code: str, sig: str) -> tuple[ast.Module, list[str]]:
    notes: list[str] = []
    try:
        return ast.parse(code), notes
    except TabError:
        code = code.expandtabs(4)
        notes.append("expanded tabs to 4 spaces")
    except SyntaxError as exc:
        raise _syntax(exc, sig) from None
    except (RecursionError, MemoryError):
        raise _fail(
            "too_large", "the code is nested too deeply to parse; flatten the expressions."
        ) from None
    except ValueError as exc:
        raise _fail("syntax", f"the code cannot be parsed: {exc}") from None
    try:
        return ast.parse(code), notes
    except SyntaxError as exc:
        raise _syntax(exc, sig) from None
    except (RecursionError, MemoryError, ValueError):
        raise _fail("too_large", "the code is nested too deeply to parse.") from None


def _syntax(exc: SyntaxError, sig: str) -> ObjectiveCodeError:
    text = (exc.text or "").strip()
    near = f" near `{text[:80]}`" if text else ""
    hint = ""
    if isinstance(exc, IndentationError):
        hint = " Indent the function body consistently with 4 spaces, the def at column 0."
    return ObjectiveCodeError.of(
        "syntax",
        f"Python syntax error: {exc.msg}{near}.{hint} Return valid Python for {sig}.",
        exc.lineno,
    )


def _check_size(tree: ast.AST, limits: Limits) -> None:
    """Count nodes and measure depth iteratively (no recursion on hostile trees)."""
    count = 0
    stack: list[tuple[ast.AST, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > limits.max_ast_nodes:
            raise _fail(
                "too_large",
                f"the code has more than {limits.max_ast_nodes} syntax nodes; write a shorter "
                "objective with 1-5 cost terms.",
                node,
            )
        if depth > limits.max_ast_depth:
            raise _fail(
                "too_large",
                f"expressions are nested more than {limits.max_ast_depth} levels deep; "
                "split them into named intermediate costs.",
                node,
            )
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node))


def _is_docstring(stmt: ast.stmt) -> bool:
    return isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant)


def _drop_import(stmt: ast.Import | ast.ImportFrom, globals_map: dict[str, str]) -> str:
    """Accept-and-drop `import gurobipy as gb`, `from gurobipy import GRB`, `import math`."""
    if isinstance(stmt, ast.Import):
        for alias in stmt.names:
            if alias.name not in DROPPABLE_MODULES:
                raise _import_refused(alias.name, stmt)
            bound = alias.asname or alias.name
            if bound in DANGEROUS or bound.startswith("_") or bound == "self":
                raise _import_refused(alias.name, stmt)
            globals_map[bound] = "gurobi" if alias.name in GUROBI_MODULES else "math"
        names = ", ".join(a.name for a in stmt.names)
        return f"dropped `import {names}` (line {stmt.lineno}); gb, gp, GRB and math are provided"
    module = stmt.module or ""
    if module not in DROPPABLE_MODULES or stmt.level:
        raise _import_refused(module or ".", stmt)
    allowed = GUROBI_ATTRS if module in GUROBI_MODULES else MATH_FUNCS + MATH_CONSTS
    for alias in stmt.names:
        if alias.name not in allowed:
            raise _import_refused(f"{module}.{alias.name}", stmt)
        bound = alias.asname or alias.name
        if bound in DANGEROUS or bound.startswith("_") or bound == "self":
            raise _import_refused(f"{module}.{alias.name}", stmt)
        kind = "gurobi" if module in GUROBI_MODULES else "math"
        globals_map[bound] = "GRB" if alias.name == "GRB" else f"{kind}.{alias.name}"
    return f"dropped `from {module} import ...` (line {stmt.lineno}); the names are provided"


def _import_refused(name: str, node: ast.AST) -> ObjectiveCodeError:
    return _fail(
        "forbidden",
        f"import of `{name}` is not allowed; only gurobipy (as gb) and math are available, "
        "without importing anything.",
        node,
    )


def _check_signature(fn: ast.FunctionDef, entry: EntryPoint = OBJECTIVE_ENTRY) -> tuple[str, ...]:
    """Check name, parameters and decorators; return the parameter names after `self`."""
    a = fn.args
    plain = [arg.arg for arg in a.posonlyargs + a.args]
    if fn.name not in entry.names:
        if entry == OBJECTIVE_ENTRY:
            raise _fail(
                "forbidden",
                f"the function is named `{fn.name}`; name it `{FUNCTION_NAME}(self)`.",
                fn,
            )
        raise _fail(
            "forbidden", f"the function is named `{fn.name}`; write `{entry.signature}`.", fn
        )
    bad = a.vararg or a.kwarg or a.kwonlyargs or a.defaults or a.kw_defaults
    annotations = [arg.annotation for arg in a.posonlyargs + a.args] + [fn.returns]
    if any(not _simple_annotation(x) for x in annotations):
        raise _fail("forbidden", "annotations must be plain names (or be left out).", fn)
    if entry != OBJECTIVE_ENTRY:
        params = plain[1:]
        if (
            plain[:1] != ["self"]
            or len(params) != len(entry.params)
            or len(set(params)) != len(params)
            or bad
            or fn.decorator_list
        ):
            raise _fail(
                "forbidden",
                f"the signature must be exactly `{entry.signature}` ({len(entry.params)} "
                "parameter(s) after self, no defaults, *args, **kwargs or decorators).",
                fn,
            )
        return tuple(params)
    if plain != ["self"] or bad or fn.decorator_list:
        raise _fail(
            "forbidden",
            f"the signature must be exactly `def {FUNCTION_NAME}(self):` with no other "
            "parameters or decorators.",
            fn,
        )
    return ()


def _simple_annotation(node: ast.expr | None) -> bool:
    """None, a name, a constant or a dotted name: annotations are never evaluated anyway."""
    while isinstance(node, ast.Attribute):
        node = node.value
    return node is None or isinstance(node, ast.Name | ast.Constant)


def _assigned_names(fn: ast.FunctionDef) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(fn):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
    return names


def _snippet(node: ast.AST, limit: int = 60) -> str:
    try:
        text = ast.unparse(node)
    except (ValueError, RecursionError, AttributeError):  # pragma: no cover - defensive
        return type(node).__name__
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


class _Checker:
    """Walks the function body; raises on the first construct outside the allow-list."""

    def __init__(
        self, limits: Limits, globals_map: dict[str, str], entry: EntryPoint = OBJECTIVE_ENTRY
    ) -> None:
        self.limits = limits
        self.globals = globals_map
        self.entry = entry
        self.assigned: set[str] = set()
        self.calls_set_objective = False
        self.returns_value = False

    # statements -----------------------------------------------------------------------------
    def block(self, stmts: list[ast.stmt], loops: int) -> None:
        for stmt in stmts:
            self.stmt(stmt, loops)

    def stmt(self, node: ast.stmt, loops: int) -> None:
        reason = FORBIDDEN_STMTS.get(type(node))
        if reason is not None:
            raise _fail("forbidden", f"{reason} are not allowed in the objective.", node)
        if isinstance(node, ast.Import | ast.ImportFrom):
            raise _fail("forbidden", "imports must be at the top of the function.", node)
        if isinstance(node, ast.Assign):
            for target in node.targets:
                self.target(target)
            self.expr(node.value, loops)
        elif isinstance(node, ast.AugAssign):
            if not isinstance(node.op, BINOPS):
                raise self._bad_op(node.op, node)
            self.target(node.target)
            self.expr(node.value, loops)
        elif isinstance(node, ast.AnnAssign):
            if not _simple_annotation(node.annotation):
                raise _fail("forbidden", "annotations must be plain names (or be left out).", node)
            self.target(node.target)
            if node.value is None:
                raise _fail("forbidden", "annotations without a value are not allowed.", node)
            self.expr(node.value, loops)
        elif isinstance(node, ast.For):
            if loops + 1 > self.limits.max_loop_nesting:
                raise self._too_deep(node)
            self.target(node.target)
            self.expr(node.iter, loops)
            self.block(node.body, loops + 1)
            self.block(node.orelse, loops + 1)
        elif isinstance(node, ast.If):
            self.expr(node.test, loops)
            self.block(node.body, loops)
            self.block(node.orelse, loops)
        elif isinstance(node, ast.Expr):
            self.expr_statement(node, loops)
        elif isinstance(node, ast.Return):
            if node.value is not None:
                self.returns_value = True
                self.expr(node.value, loops)
        elif not isinstance(node, SIMPLE_STMTS):
            raise _fail("forbidden", f"`{_snippet(node)}` is not an allowed statement.", node)

    def expr_statement(self, node: ast.Expr, loops: int) -> None:
        value = node.value
        if isinstance(value, ast.Constant):
            return
        if type(value) in FORBIDDEN_EXPRS:
            self.expr(value, loops)
        if not isinstance(value, ast.Call):
            raise _fail(
                "forbidden",
                f"the expression statement `{_snippet(value)}` has no effect; assign it to a "
                "variable or remove it.",
                node,
            )
        self.expr(value, loops)

    def target(self, node: ast.expr) -> None:
        if isinstance(node, ast.Name):
            self.check_target_name(node.id, node)
        elif isinstance(node, ast.Tuple | ast.List):
            for elt in node.elts:
                self.target(elt)
        elif isinstance(node, ast.Subscript):
            base = node.value
            while isinstance(base, ast.Subscript):
                self.expr(base.slice, 0)
                base = base.value
            if not isinstance(base, ast.Name) or base.id in ("self", *self._modules()):
                raise _fail(
                    "forbidden",
                    f"`{_snippet(node)} = ...` writes into something that is not a local "
                    "list or dict; self.* data is read-only.",
                    node,
                )
            self.expr(node.slice, 0)
        elif isinstance(node, ast.Attribute):
            base = node.value
            while isinstance(base, ast.Attribute | ast.Subscript):
                if isinstance(base, ast.Attribute) and self._is_self_model(base.value):
                    self.attribute(base, 0, 0)  # `self.model.Params.X = ...`: name Params
                base = base.value
            raise _fail(
                "forbidden",
                f"attribute writes such as `{_snippet(node)} = ...` are not allowed; use a "
                "local variable.",
                node,
            )
        elif isinstance(node, ast.Starred):
            raise _fail("forbidden", "starred assignment targets are not allowed.", node)
        else:
            raise _fail("forbidden", f"cannot assign to `{_snippet(node)}`.", node)

    def check_target_name(self, name: str, node: ast.AST) -> None:
        if name == "self" or name in DANGEROUS or name.startswith("__"):
            raise _fail("forbidden", f"assigning to `{name}` is not allowed.", node)

    def _modules(self) -> tuple[str, ...]:
        return tuple(k for k, v in self.globals.items() if v in ("gurobi", "GRB", "math"))

    # expressions ----------------------------------------------------------------------------
    def expr(self, node: ast.expr, loops: int, comps: int = 0) -> None:
        reason = FORBIDDEN_EXPRS.get(type(node))
        if reason is not None:
            raise _fail("forbidden", f"{reason} is not allowed in the objective.", node)
        if isinstance(node, ast.Constant):
            self.constant(node)
        elif isinstance(node, ast.Name):
            self.name(node)
        elif isinstance(node, ast.Attribute):
            self.attribute(node, loops, comps)
        elif isinstance(node, ast.Call):
            self.call(node, loops, comps)
        elif isinstance(node, ast.BinOp):
            if not isinstance(node.op, BINOPS):
                raise self._bad_op(node.op, node)
            self.expr(node.left, loops, comps)
            self.expr(node.right, loops, comps)
        elif isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.Invert):
                raise self._bad_op(node.op, node)
            self.expr(node.operand, loops, comps)
        elif isinstance(node, ast.BoolOp):
            for v in node.values:
                self.expr(v, loops, comps)
        elif isinstance(node, ast.Compare):
            self.expr(node.left, loops, comps)
            for v in node.comparators:
                self.expr(v, loops, comps)
        elif isinstance(node, ast.IfExp):
            for v in (node.test, node.body, node.orelse):
                self.expr(v, loops, comps)
        elif isinstance(node, ast.List | ast.Tuple | ast.Set):
            for v in node.elts:
                self.expr(v, loops, comps)
        elif isinstance(node, ast.Dict):
            for k in node.keys:
                if k is None:
                    raise _fail(
                        "forbidden", "`**` unpacking in dict literals is not allowed.", node
                    )
                self.expr(k, loops, comps)
            for v in node.values:
                self.expr(v, loops, comps)
        elif isinstance(node, ast.ListComp | ast.SetComp | ast.GeneratorExp | ast.DictComp):
            self.comprehension(node, loops, comps)
        elif isinstance(node, ast.Subscript):
            self.expr(node.value, loops, comps)
            self.expr(node.slice, loops, comps)
        elif isinstance(node, ast.Slice):
            for v in (node.lower, node.upper, node.step):
                if v is not None:
                    self.expr(v, loops, comps)
        elif isinstance(node, ast.JoinedStr):
            self.fstring(node, loops, comps)
        else:
            raise _fail(
                "forbidden", f"`{_snippet(node)}` ({type(node).__name__}) is not allowed.", node
            )

    def constant(self, node: ast.Constant) -> None:
        value = node.value
        if isinstance(value, bytes):
            raise _fail("forbidden", "bytes literals are not allowed.", node)
        if isinstance(value, complex):
            raise _fail("type", "complex numbers are not allowed in an objective.", node)
        if value is Ellipsis:
            raise _fail("forbidden", "`...` placeholders are not allowed; write real code.", node)

    def name(self, node: ast.Name) -> None:
        name = node.id
        if name in DANGEROUS or name.startswith("__"):
            raise _fail("forbidden", f"`{name}` is not available in the objective.", node)
        if name == FUNCTION_NAME or name in self.entry.names:
            raise _fail("forbidden", f"`{name}` must not call itself (no recursion).", node)
        if name in self.assigned:
            return
        kind = self.globals.get(name)
        if kind is None:
            raise _fail("unknown_name", _unknown_name_message(name), node)
        if kind in ("self", "gurobi", "GRB", "math"):
            raise _fail(
                "forbidden",
                f"`{name}` may only be used as `{name}.<attribute>` (for example "
                f"{_example(kind)}).",
                node,
            )

    def attribute(self, node: ast.Attribute, loops: int, comps: int) -> None:
        attr = node.attr
        if attr.startswith("_"):
            raise _fail(
                "forbidden", f"the private/dunder attribute `.{attr}` is not allowed.", node
            )
        if attr == "format":
            raise _fail("forbidden", "string formatting with `.format` is not allowed.", node)
        if attr == FUNCTION_NAME or attr in self.entry.names:
            raise _fail("forbidden", f"`{attr}` must not call itself (no recursion).", node)
        root = node.value
        kind = self._module_kind(root)
        if kind == "self":
            if attr not in self.entry.self_attrs:
                raise _fail(
                    "unknown_name",
                    f"`self.{attr}` does not exist; the model exposes "
                    + ", ".join(f"self.{a}" for a in self.entry.self_attrs)
                    + ".",
                    node,
                )
            return
        if kind == "gurobi":
            if attr not in GUROBI_ATTRS:
                raise _fail(
                    "unknown_name",
                    f"`{_snippet(node)}` is not available; gurobipy offers only "
                    + ", ".join(f"gb.{a}" for a in GUROBI_ATTRS)
                    + " (no new models or variables).",
                    node,
                )
            return
        if kind == "GRB":
            if attr not in GRB_ATTRS:
                raise _fail(
                    "unknown_name",
                    f"`{_snippet(node)}` is not available; GRB offers only "
                    + ", ".join(f"GRB.{a}" for a in GRB_ATTRS)
                    + " (no new variables: the variables are self.y).",
                    node,
                )
            return
        if kind == "math":
            if attr not in MATH_FUNCS + MATH_CONSTS:
                raise _fail(
                    "unknown_name",
                    f"`math.{attr}` is not available; allowed: "
                    + ", ".join(MATH_FUNCS + MATH_CONSTS)
                    + ".",
                    node,
                )
            return
        if (
            isinstance(root, ast.Attribute)
            and self._module_kind(root.value) == "self"
            and root.attr == "model"
        ):
            if "model" not in self.entry.self_attrs:
                self.attribute(root, loops, comps)
            if attr not in MODEL_METHODS:
                raise _fail(
                    "forbidden",
                    f"`self.model.{attr}` is not allowed; the only model call is "
                    "self.model.setObjective(objective, gb.GRB.MINIMIZE): no new variables, "
                    "constraints or solver settings (the variables are self.y, the constraints "
                    "are fixed).",
                    node,
                )
            return
        allowed = TAXI_FIELDS + PASSENGER_FIELDS + METHODS
        if attr not in allowed:
            raise _fail(
                "forbidden",
                f"the attribute `.{attr}` in `{_snippet(node)}` is not available; allowed "
                "attributes: " + ", ".join(dict.fromkeys(allowed)) + ".",
                node,
            )
        self.expr(root, loops, comps)

    def _is_self_model(self, node: ast.expr) -> bool:
        return (
            isinstance(node, ast.Attribute)
            and node.attr == "model"
            and self._module_kind(node.value) == "self"
        )

    def _module_kind(self, node: ast.expr) -> str | None:
        if isinstance(node, ast.Name) and node.id not in self.assigned:
            kind = self.globals.get(node.id)
            if kind in ("self", "gurobi", "GRB", "math"):
                return kind
        if (
            isinstance(node, ast.Attribute)
            and node.attr == "GRB"
            and self._module_kind(node.value) == "gurobi"
        ):
            return "GRB"
        return None

    def call(self, node: ast.Call, loops: int, comps: int) -> None:
        func = node.func
        if not isinstance(func, ast.Name | ast.Attribute):
            raise _fail(
                "forbidden",
                f"only named functions may be called, not `{_snippet(func)}`.",
                node,
            )
        callee = func.id if isinstance(func, ast.Name) else func.attr
        if isinstance(func, ast.Name) and func.id not in self.assigned:
            callee = self.globals.get(func.id, func.id).rsplit(".", 1)[-1]
        self.expr(func, loops, comps)  # a refused callee is named before its arguments
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise _fail("forbidden", "starred arguments (`*args`) are not allowed.", node)
        for kw in node.keywords:
            if kw.arg is None:
                raise _fail("forbidden", "`**kwargs` arguments are not allowed.", node)
            if kw.arg not in KEYWORDS.get(callee, frozenset()):
                raise _fail(
                    "forbidden",
                    f"the keyword argument `{kw.arg}=` of `{callee}` is not allowed"
                    + (" (`key=` would need a lambda)" if kw.arg == "key" else "")
                    + ".",
                    node,
                )
        if (
            isinstance(func, ast.Attribute)
            and func.attr == "setObjective"
            and isinstance(func.value, ast.Attribute)
            and self._module_kind(func.value.value) == "self"
        ):
            self.calls_set_objective = True
        for arg in node.args:
            self.expr(arg, loops, comps)
        for kw in node.keywords:
            self.expr(kw.value, loops, comps)

    def comprehension(
        self,
        node: ast.ListComp | ast.SetComp | ast.GeneratorExp | ast.DictComp,
        loops: int,
        comps: int,
    ) -> None:
        if comps + 1 > self.limits.max_comprehension_nesting:
            raise _fail(
                "too_large",
                f"comprehensions are nested more than {self.limits.max_comprehension_nesting} "
                "deep; use for loops or intermediate lists.",
                node,
            )
        depth = loops
        for gen in node.generators:
            if gen.is_async:
                raise _fail("forbidden", "async comprehensions are not allowed.", node)
            depth += 1
            if depth > self.limits.max_loop_nesting:
                raise self._too_deep(node)
            self.target(gen.target)
            self.expr(gen.iter, depth - 1, comps + 1)
            for cond in gen.ifs:
                self.expr(cond, depth, comps + 1)
        if isinstance(node, ast.DictComp):
            self.expr(node.key, depth, comps + 1)
            self.expr(node.value, depth, comps + 1)
        else:
            self.expr(node.elt, depth, comps + 1)

    def fstring(self, node: ast.JoinedStr, loops: int, comps: int) -> None:
        for part in node.values:
            if isinstance(part, ast.Constant):
                continue
            if not isinstance(part, ast.FormattedValue):
                raise _fail("forbidden", "unsupported f-string part.", node)
            if part.conversion != -1:
                raise _fail("forbidden", "f-string conversions (!r, !s, !a) are not allowed.", node)
            if any(isinstance(n, ast.Attribute | ast.Call) for n in ast.walk(part.value)):
                raise _fail(
                    "forbidden",
                    "f-strings may only format plain variables (no attributes or calls).",
                    node,
                )
            spec = part.format_spec
            if spec is not None:
                if not (
                    isinstance(spec, ast.JoinedStr)
                    and all(isinstance(v, ast.Constant) for v in spec.values)
                ):
                    raise _fail("forbidden", "nested f-string format specs are not allowed.", node)
                text = "".join(str(v.value) for v in spec.values)  # type: ignore[attr-defined]
                widths = [int(d) for d in re.findall(r"\d+", text)]
                if not _SPEC.match(text) or any(w > 100 for w in widths):
                    raise _fail("forbidden", f"the format spec `{text}` is not allowed.", node)
            self.expr(part.value, loops, comps)

    def _bad_op(self, op: ast.AST, node: ast.AST) -> ObjectiveCodeError:
        return _fail(
            "forbidden",
            f"the operator {type(op).__name__} is not allowed; use + - * / // % ** only.",
            node,
        )

    def _too_deep(self, node: ast.AST) -> ObjectiveCodeError:
        return _fail(
            "too_large",
            f"loops are nested more than {self.limits.max_loop_nesting} deep.",
            node,
        )


def _example(kind: str) -> str:
    return {
        "self": "self.y[v, p]",
        "gurobi": "gb.quicksum(...)",
        "GRB": "GRB.MINIMIZE",
        "math": "math.sqrt(x)",
    }[kind]


def _unknown_name_message(name: str) -> str:
    return (
        f"the name `{name}` is not defined. Allowed names: {', '.join(allowed_names())} and the "
        "function's own local variables (loop over self.taxi.keys() / self.passenger.keys() for "
        "taxi and passenger ids)."
    )
