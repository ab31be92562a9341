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
from dataclasses import dataclass, field

from modevolve.objective_code.allowlist import (
    BUILTINS,
    DANGEROUS,
    DEFAULT_LIMITS,
    DROPPABLE_MODULES,
    FUNCTION_NAME,
    GUROBI_ATTRS,
    GUROBI_MODULES,
    MATH_CONSTS,
    MATH_FUNCS,
    MODULE_NAMES,
    Limits,
)
from modevolve.objective_code.check_body import (
    BodyChecker,
    EntryPoint,
    refusal,
    simple_annotation,
    snippet,
)
from modevolve.objective_code.verdict import ObjectiveCodeError

__all__ = ["OBJECTIVE_ENTRY", "CheckedProgram", "EntryPoint", "check_code"]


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


def check_code(
    code: str, limits: Limits = DEFAULT_LIMITS, entry: EntryPoint = OBJECTIVE_ENTRY
) -> CheckedProgram:
    """Parse and check `code` as `entry` (default: the paper's objective); raise
    ObjectiveCodeError with a Verdict if anything is refused."""
    sig = f"`{entry.signature}`" if entry != OBJECTIVE_ENTRY else "`def dynamic_obj_func(self):`"
    if len(code) > limits.max_source_chars:
        raise refusal(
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
            raise refusal(
                "forbidden",
                "class definitions are not allowed: answer with only the function "
                f"{sig} (no class around it).",
                stmt,
            )
        else:
            raise refusal(
                "forbidden",
                f"statement `{snippet(stmt)}` is outside the function; put all code inside {sig}.",
                stmt,
            )
    if len(functions) != 1:
        what = "no function" if not functions else f"{len(functions)} functions"
        raise refusal(
            "forbidden",
            f"the code defines {what}; define exactly one {sig}.",
            functions[1] if len(functions) > 1 else None,
        )
    fn = functions[0]
    params = _check_signature(fn, entry)
    checker = BodyChecker(limits, globals_map, entry)
    body: list[ast.stmt] = []
    for stmt in fn.body:
        if isinstance(stmt, ast.Import | ast.ImportFrom):
            notes.append(_drop_import(stmt, globals_map))
            continue
        body.append(stmt)
    if not body:
        what = "build the objective and call" if not entry.returns else "compute and"
        raise refusal("forbidden", f"the function body is empty; {what} {entry.finish}.", fn)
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
        raise refusal("forbidden", f"the function never returns a value; {entry.finish}.", fn)
    if not entry.returns and not checker.calls_set_objective:
        raise refusal(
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
        raise refusal(
            "too_large", "the code is nested too deeply to parse; flatten the expressions."
        ) from None
    except ValueError as exc:
        raise refusal("syntax", f"the code cannot be parsed: {exc}") from None
    try:
        return ast.parse(code), notes
    except SyntaxError as exc:
        raise _syntax(exc, sig) from None
    except (RecursionError, MemoryError, ValueError):
        raise refusal("too_large", "the code is nested too deeply to parse.") from None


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
            raise refusal(
                "too_large",
                f"the code has more than {limits.max_ast_nodes} syntax nodes; write a shorter "
                "objective with 1-5 cost terms.",
                node,
            )
        if depth > limits.max_ast_depth:
            raise refusal(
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
    return refusal(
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
            raise refusal(
                "forbidden",
                f"the function is named `{fn.name}`; name it `{FUNCTION_NAME}(self)`.",
                fn,
            )
        raise refusal(
            "forbidden", f"the function is named `{fn.name}`; write `{entry.signature}`.", fn
        )
    bad = a.vararg or a.kwarg or a.kwonlyargs or a.defaults or a.kw_defaults
    annotations = [arg.annotation for arg in a.posonlyargs + a.args] + [fn.returns]
    if any(not simple_annotation(x) for x in annotations):
        raise refusal("forbidden", "annotations must be plain names (or be left out).", fn)
    if entry != OBJECTIVE_ENTRY:
        params = plain[1:]
        if (
            plain[:1] != ["self"]
            or len(params) != len(entry.params)
            or len(set(params)) != len(params)
            or bad
            or fn.decorator_list
        ):
            raise refusal(
                "forbidden",
                f"the signature must be exactly `{entry.signature}` ({len(entry.params)} "
                "parameter(s) after self, no defaults, *args, **kwargs or decorators).",
                fn,
            )
        return tuple(params)
    if plain != ["self"] or bad or fn.decorator_list:
        raise refusal(
            "forbidden",
            f"the signature must be exactly `def {FUNCTION_NAME}(self):` with no other "
            "parameters or decorators.",
            fn,
        )
    return ()


def _assigned_names(fn: ast.FunctionDef) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(fn):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
    return names
