"""The walk over an objective function's body for `check.py`: every statement and expression
must be one `allowlist.py` declares; the first that is not is refused with its line."""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass

from modevolve.objective_code.allowlist import (
    BINOPS,
    DANGEROUS,
    FORBIDDEN_EXPRS,
    FORBIDDEN_STMTS,
    FUNCTION_NAME,
    GRB_ATTRS,
    GUROBI_ATTRS,
    KEYWORDS,
    MATH_CONSTS,
    MATH_FUNCS,
    METHODS,
    MODEL_METHODS,
    NAMESPACE_KINDS,
    PASSENGER_FIELDS,
    SELF_ATTRS,
    SIMPLE_STMTS,
    TAXI_FIELDS,
    Limits,
    allowed_names,
)
from modevolve.objective_code.verdict import ObjectiveCodeError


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


#: Namespace kind -> the prefix of its members, what it offers and the end of a refusal.
_OFFERS = {
    "gurobi": ("gb.", "gurobipy offers only", " (no new models or variables)."),
    "GRB": ("GRB.", "GRB offers only", " (no new variables: the variables are self.y)."),
}
_SPEC = re.compile(r"^[ <>=^+\-#0-9,_.%a-zA-Z]{0,16}$")


def refusal(kind: str, message: str, node: ast.AST | None = None) -> ObjectiveCodeError:
    return ObjectiveCodeError.of(kind, message, getattr(node, "lineno", None))


def simple_annotation(node: ast.expr | None) -> bool:
    """None, a name, a constant or a dotted name: annotations are never evaluated anyway."""
    while isinstance(node, ast.Attribute):
        node = node.value
    return node is None or isinstance(node, ast.Name | ast.Constant)


def snippet(node: ast.AST, limit: int = 60) -> str:
    try:
        text = ast.unparse(node)
    except (ValueError, RecursionError, AttributeError):  # pragma: no cover - defensive
        return type(node).__name__
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


class BodyChecker:
    """Walks the function body; raises on the first construct outside the allow-list."""

    def __init__(self, limits: Limits, globals_map: dict[str, str], entry: EntryPoint) -> None:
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
            raise refusal("forbidden", f"{reason} are not allowed in the objective.", node)
        if isinstance(node, ast.Import | ast.ImportFrom):
            raise refusal("forbidden", "imports must be at the top of the function.", node)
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
            if not simple_annotation(node.annotation):
                raise refusal(
                    "forbidden", "annotations must be plain names (or be left out).", node
                )
            self.target(node.target)
            if node.value is None:
                raise refusal("forbidden", "annotations without a value are not allowed.", node)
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
            raise refusal("forbidden", f"`{snippet(node)}` is not an allowed statement.", node)

    def expr_statement(self, node: ast.Expr, loops: int) -> None:
        value = node.value
        if isinstance(value, ast.Constant):
            return
        if type(value) in FORBIDDEN_EXPRS:
            self.expr(value, loops)
        if not isinstance(value, ast.Call):
            raise refusal(
                "forbidden",
                f"the expression statement `{snippet(value)}` has no effect; assign it to a "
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
                raise refusal(
                    "forbidden",
                    f"`{snippet(node)} = ...` writes into something that is not a local "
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
            raise refusal(
                "forbidden",
                f"attribute writes such as `{snippet(node)} = ...` are not allowed; use a "
                "local variable.",
                node,
            )
        elif isinstance(node, ast.Starred):
            raise refusal("forbidden", "starred assignment targets are not allowed.", node)
        else:
            raise refusal("forbidden", f"cannot assign to `{snippet(node)}`.", node)

    def check_target_name(self, name: str, node: ast.AST) -> None:
        if name == "self" or name in DANGEROUS or name.startswith("__"):
            raise refusal("forbidden", f"assigning to `{name}` is not allowed.", node)

    def _modules(self) -> tuple[str, ...]:
        return tuple(k for k, v in self.globals.items() if v in NAMESPACE_KINDS and v != "self")

    # expressions ----------------------------------------------------------------------------
    def expr(self, node: ast.expr, loops: int, comps: int = 0) -> None:
        reason = FORBIDDEN_EXPRS.get(type(node))
        if reason is not None:
            raise refusal("forbidden", f"{reason} is not allowed in the objective.", node)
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
                    raise refusal(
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
            for bound in (node.lower, node.upper, node.step):
                if bound is not None:
                    self.expr(bound, loops, comps)
        elif isinstance(node, ast.JoinedStr):
            self.fstring(node, loops, comps)
        else:
            raise refusal(
                "forbidden", f"`{snippet(node)}` ({type(node).__name__}) is not allowed.", node
            )

    def constant(self, node: ast.Constant) -> None:
        value = node.value
        if isinstance(value, bytes):
            raise refusal("forbidden", "bytes literals are not allowed.", node)
        if isinstance(value, complex):
            raise refusal("type", "complex numbers are not allowed in an objective.", node)
        if value is Ellipsis:
            raise refusal("forbidden", "`...` placeholders are not allowed; write real code.", node)

    def name(self, node: ast.Name) -> None:
        name = node.id
        if name in DANGEROUS or name.startswith("__"):
            raise refusal("forbidden", f"`{name}` is not available in the objective.", node)
        if name == FUNCTION_NAME or name in self.entry.names:
            raise refusal("forbidden", f"`{name}` must not call itself (no recursion).", node)
        if name in self.assigned:
            return
        kind = self.globals.get(name)
        if kind is None:
            raise refusal("unknown_name", _unknown_name_message(name), node)
        if kind in NAMESPACE_KINDS:
            raise refusal(
                "forbidden",
                f"`{name}` may only be used as `{name}.<attribute>` (for example "
                f"{_example(kind)}).",
                node,
            )

    def attribute(self, node: ast.Attribute, loops: int, comps: int) -> None:
        attr = node.attr
        if attr.startswith("_"):
            raise refusal(
                "forbidden", f"the private/dunder attribute `.{attr}` is not allowed.", node
            )
        if attr == "format":
            raise refusal("forbidden", "string formatting with `.format` is not allowed.", node)
        if attr == FUNCTION_NAME or attr in self.entry.names:
            raise refusal("forbidden", f"`{attr}` must not call itself (no recursion).", node)
        root = node.value
        kind = self._module_kind(root)
        if kind is not None:
            allowed = self._namespace_attrs(kind)
            if attr not in allowed:
                raise refusal("unknown_name", self._unknown_attr(kind, node, allowed), node)
            return
        if (
            isinstance(root, ast.Attribute)
            and self._module_kind(root.value) == "self"
            and root.attr == "model"
        ):
            if "model" not in self.entry.self_attrs:
                self.attribute(root, loops, comps)
            if attr not in MODEL_METHODS:
                raise refusal(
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
            raise refusal(
                "forbidden",
                f"the attribute `.{attr}` in `{snippet(node)}` is not available; allowed "
                "attributes: " + ", ".join(dict.fromkeys(allowed)) + ".",
                node,
            )
        self.expr(root, loops, comps)

    def _namespace_attrs(self, kind: str) -> tuple[str, ...]:
        """The attributes the namespace `kind` ("self", "gurobi", "GRB", "math") offers."""
        if kind == "self":
            return self.entry.self_attrs
        return {"gurobi": GUROBI_ATTRS, "GRB": GRB_ATTRS}.get(kind, MATH_FUNCS + MATH_CONSTS)

    def _unknown_attr(self, kind: str, node: ast.Attribute, allowed: tuple[str, ...]) -> str:
        """The refusal of `node`, an attribute the namespace `kind` does not offer."""
        if kind == "self":
            offered = ", ".join(f"self.{a}" for a in allowed)
            return f"`self.{node.attr}` does not exist; the model exposes {offered}."
        if kind == "math":
            return f"`math.{node.attr}` is not available; allowed: {', '.join(allowed)}."
        prefix, offers, tail = _OFFERS[kind]
        offered = ", ".join(prefix + a for a in allowed)
        return f"`{snippet(node)}` is not available; {offers} {offered}{tail}"

    def _is_self_model(self, node: ast.expr) -> bool:
        return (
            isinstance(node, ast.Attribute)
            and node.attr == "model"
            and self._module_kind(node.value) == "self"
        )

    def _module_kind(self, node: ast.expr) -> str | None:
        if isinstance(node, ast.Name) and node.id not in self.assigned:
            kind = self.globals.get(node.id)
            if kind in NAMESPACE_KINDS:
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
            raise refusal(
                "forbidden",
                f"only named functions may be called, not `{snippet(func)}`.",
                node,
            )
        callee = func.id if isinstance(func, ast.Name) else func.attr
        if isinstance(func, ast.Name) and func.id not in self.assigned:
            callee = self.globals.get(func.id, func.id).rsplit(".", 1)[-1]
        self.expr(func, loops, comps)  # a refused callee is named before its arguments
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise refusal("forbidden", "starred arguments (`*args`) are not allowed.", node)
        for kw in node.keywords:
            if kw.arg is None:
                raise refusal("forbidden", "`**kwargs` arguments are not allowed.", node)
            if kw.arg not in KEYWORDS.get(callee, frozenset()):
                raise refusal(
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
            raise refusal(
                "too_large",
                f"comprehensions are nested more than {self.limits.max_comprehension_nesting} "
                "deep; use for loops or intermediate lists.",
                node,
            )
        depth = loops
        for gen in node.generators:
            if gen.is_async:
                raise refusal("forbidden", "async comprehensions are not allowed.", node)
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
                raise refusal("forbidden", "unsupported f-string part.", node)
            if part.conversion != -1:
                raise refusal(
                    "forbidden", "f-string conversions (!r, !s, !a) are not allowed.", node
                )
            if any(isinstance(n, ast.Attribute | ast.Call) for n in ast.walk(part.value)):
                raise refusal(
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
                    raise refusal(
                        "forbidden", "nested f-string format specs are not allowed.", node
                    )
                text = "".join(str(v.value) for v in spec.values)  # type: ignore[attr-defined]
                widths = [int(d) for d in re.findall(r"\d+", text)]
                if not _SPEC.match(text) or any(w > 100 for w in widths):
                    raise refusal("forbidden", f"the format spec `{text}` is not allowed.", node)
            self.expr(part.value, loops, comps)

    def _bad_op(self, op: ast.AST, node: ast.AST) -> ObjectiveCodeError:
        return refusal(
            "forbidden",
            f"the operator {type(op).__name__} is not allowed; use + - * / // % ** only.",
            node,
        )

    def _too_deep(self, node: ast.AST) -> ObjectiveCodeError:
        return refusal(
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
