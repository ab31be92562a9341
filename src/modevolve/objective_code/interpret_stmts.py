"""Translation of checked statements into closures: blocks, assignments, loops, ifs."""

from __future__ import annotations

import ast
from typing import Any

from modevolve.objective_code.algebra import OPS
from modevolve.objective_code.interpret_exprs import BINOP_SYMBOL, ExprTranslator, bind_each
from modevolve.objective_code.interpret_run import Frame, Stmt, convert_any_error, convert_error
from modevolve.objective_code.interpret_tables import get_item, set_item
from modevolve.objective_code.interpret_values import BREAK, CONTINUE, NUM_TYPES, RETURN, refuse
from modevolve.objective_code.verdict import ObjectiveCodeError


class Translator(ExprTranslator):
    """A checked function body as one closure (`block`)."""

    # statements -----------------------------------------------------------------------------
    def block(self, nodes: list[ast.stmt]) -> Stmt:
        stmts = tuple(self.stmt(n) for n in nodes)
        if len(stmts) == 1:
            return stmts[0]

        def block(f: Frame) -> Any:
            for s in stmts:
                sig = s(f)
                if sig is not None:
                    return sig
            return None

        return block

    def stmt(self, node: ast.stmt) -> Stmt:
        inner = self._stmt(node)
        if isinstance(node, ast.For | ast.If | ast.AugAssign) or (
            isinstance(node, ast.Assign)
            and len(node.targets) == 1
            and isinstance(node.targets[0], ast.Name)
        ):
            return inner  # these convert exceptions themselves
        line = node.lineno

        def guarded(f: Frame) -> Any:
            try:
                return inner(f)
            except ObjectiveCodeError:
                raise
            except (RecursionError, MemoryError):
                raise refuse("too_large", "the objective is too large to build.", line) from None
            except Exception as exc:
                raise convert_error(exc, f.run, line) from None

        return guarded

    def _stmt(self, node: ast.stmt) -> Stmt:
        line = node.lineno
        if isinstance(node, ast.Assign):
            value = self.expr(node.value)
            targets = tuple(self.target(t) for t in node.targets)
            if len(targets) == 1 and isinstance(node.targets[0], ast.Name):
                name = node.targets[0].id

                def assign_name(f: Frame) -> None:
                    try:
                        f.vars[name] = value(f)
                    except ObjectiveCodeError:
                        raise
                    except Exception as exc:
                        raise convert_any_error(exc, f.run, line) from None

                return assign_name
            if len(targets) == 1:
                target = targets[0]

                def assign1(f: Frame) -> None:
                    target(f, value(f))

                return assign1

            def assign(f: Frame) -> None:
                v = value(f)
                for t in targets:
                    t(f, v)

            return assign
        if isinstance(node, ast.AnnAssign):
            assert node.value is not None
            value = self.expr(node.value)
            target = self.target(node.target)
            return lambda f: target(f, value(f))
        if isinstance(node, ast.AugAssign):
            return self.augassign(node)
        if isinstance(node, ast.For):
            return self.for_(node)
        if isinstance(node, ast.If):
            test = self.expr(node.test)
            body = self.block(node.body)
            orelse = self.block(node.orelse) if node.orelse else None

            def if_(f: Frame) -> Any:
                try:
                    cond = f.run.truth(test(f), line, "if")
                except ObjectiveCodeError:
                    raise
                except Exception as exc:
                    raise convert_error(exc, f.run, line) from None
                if cond:
                    return body(f)
                return orelse(f) if orelse is not None else None

            return if_
        if isinstance(node, ast.Expr):
            value = self.expr(node.value)

            def expr_stmt(f: Frame) -> None:
                value(f)

            return expr_stmt
        if isinstance(node, ast.Return):
            result = self.expr(node.value) if node.value is not None else None

            def return_(f: Frame) -> Any:
                f.ret = result(f) if result is not None else None
                return RETURN

            return return_
        if isinstance(node, ast.Break):
            return lambda f: BREAK
        if isinstance(node, ast.Continue):
            return lambda f: CONTINUE
        if isinstance(node, ast.Pass):
            return lambda f: None
        raise refuse("forbidden", f"unsupported statement {type(node).__name__}.", line)

    def augassign(self, node: ast.AugAssign) -> Stmt:
        op = BINOP_SYMBOL[type(node.op)] + "="
        line = node.lineno
        value = self.expr(node.value)
        target = node.target
        if isinstance(target, ast.Name):
            load = self.name_load(target.id, line)
            name = target.id

            fn = OPS[op[:-1]]
            simple = op in ("+=", "-=", "*=")

            def aug_name(f: Frame) -> None:
                try:
                    cur = load(f)
                    v = value(f)
                    tc = type(cur)
                    tv = type(v)
                    if simple:
                        if (tc is float and (tv is float or tv is int)) or (
                            tv is float and tc is int
                        ):
                            f.vars[name] = fn(cur, v)
                            return
                        if tc is int and tv is int and op != "*=":
                            r = fn(cur, v)
                            if r.bit_length() <= f.run.limits.max_int_bits:
                                f.vars[name] = r
                                return
                        direct = f.run.direct
                        if op != "*=" and tc in direct and (tv in direct or tv in NUM_TYPES):
                            f.vars[name] = fn(cur, v)
                            return
                    f.vars[name] = f.run.arith(op, cur, v, line)
                except ObjectiveCodeError:
                    raise
                except Exception as exc:
                    raise convert_any_error(exc, f.run, line) from None

            return aug_name
        assert isinstance(target, ast.Subscript)
        base = self.expr(target.value)
        key = self.expr(target.slice)

        def aug_item(f: Frame) -> None:
            try:
                aug_item_(f)
            except ObjectiveCodeError:
                raise
            except Exception as exc:
                raise convert_any_error(exc, f.run, line) from None

        def aug_item_(f: Frame) -> None:
            run = f.run
            obj = base(f)
            k = key(f)
            current = get_item(run, obj, k, line)
            set_item(run, obj, k, run.arith(op, current, value(f), line), line)

        return aug_item

    def for_(self, node: ast.For) -> Stmt:
        line = node.lineno
        iterable = self.expr(node.iter)
        target = self.target(node.target)
        name = node.target.id if isinstance(node.target, ast.Name) else None
        body = self.block(node.body)
        orelse = self.block(node.orelse) if node.orelse else None

        def for_(f: Frame) -> Any:
            run = f.run
            try:
                it = run.iterator(iterable(f), line)
            except ObjectiveCodeError:
                raise
            except Exception as exc:
                raise convert_error(exc, run, line) from None
            for _ in bind_each(f, it, name, target, line):
                sig = body(f)
                if sig is not None:
                    if sig is BREAK:
                        return None
                    if sig is RETURN:
                        return RETURN
            if orelse is not None:
                return orelse(f)
            return None

        return for_
