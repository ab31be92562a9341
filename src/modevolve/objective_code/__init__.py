"""LLM objective code: extract, check and build untrusted `dynamic_obj_func` answers, safely.

The answer is text: it is parsed with `ast`, checked against an allow-list and run by our own
interpreter over an `Algebra` (numbers, or the solver expression IR). Nothing is `exec`uted.

    program = parse_answer(raw_llm_text)                  # raises ObjectiveCodeError(verdict)
    built = program.build(context, SolverAlgebra())       # BuiltObjective(expr, sense, ...)
    verdict = check_answer(raw_llm_text)                  # never raises
"""

from typing import TYPE_CHECKING

from modevolve.lazy import lazy_exports

#: Public name -> the module that defines it (imported on first access: `modevolve.lazy`).
_EXPORTS = {
    "Algebra": "algebra",
    "NumericAlgebra": "algebra",
    "SolverAlgebra": "algebra",
    "DEFAULT_LIMITS": "allowlist",
    "Limits": "allowlist",
    "allowed_names": "allowlist",
    "OBJECTIVE_ENTRY": "check",
    "EntryPoint": "check",
    "check_code": "check",
    "DEFAULT_M": "context",
    "ObjectiveContext": "context",
    "PassengerInfo": "context",
    "TaxiInfo": "context",
    "ZoneMatrix": "context",
    "probe_context": "context",
    "Extracted": "extract",
    "extract_answer": "extract",
    "BoundProgram": "interpret",
    "CompiledProgram": "interpret",
    "BuiltObjective": "program",
    "Component": "program",
    "ObjectiveProgram": "program",
    "check_answer": "program",
    "parse_answer": "program",
    "parse_code": "program",
    "probe_assignment": "program",
    "solver_variables": "program",
    "ERROR_KINDS": "verdict",
    "ErrorTally": "verdict",
    "ObjectiveCodeError": "verdict",
    "Verdict": "verdict",
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

if TYPE_CHECKING:
    from modevolve.objective_code.algebra import Algebra, NumericAlgebra, SolverAlgebra
    from modevolve.objective_code.allowlist import DEFAULT_LIMITS, Limits, allowed_names
    from modevolve.objective_code.check import OBJECTIVE_ENTRY, EntryPoint, check_code
    from modevolve.objective_code.context import (
        DEFAULT_M,
        ObjectiveContext,
        PassengerInfo,
        TaxiInfo,
        ZoneMatrix,
        probe_context,
    )
    from modevolve.objective_code.extract import Extracted, extract_answer
    from modevolve.objective_code.interpret import BoundProgram, CompiledProgram
    from modevolve.objective_code.program import (
        BuiltObjective,
        Component,
        ObjectiveProgram,
        check_answer,
        parse_answer,
        parse_code,
        probe_assignment,
        solver_variables,
    )
    from modevolve.objective_code.verdict import (
        ERROR_KINDS,
        ErrorTally,
        ObjectiveCodeError,
        Verdict,
    )

__all__ = [
    "DEFAULT_LIMITS",
    "DEFAULT_M",
    "ERROR_KINDS",
    "OBJECTIVE_ENTRY",
    "Algebra",
    "BoundProgram",
    "BuiltObjective",
    "CompiledProgram",
    "Component",
    "EntryPoint",
    "ErrorTally",
    "Extracted",
    "Limits",
    "NumericAlgebra",
    "ObjectiveCodeError",
    "ObjectiveContext",
    "ObjectiveProgram",
    "PassengerInfo",
    "SolverAlgebra",
    "TaxiInfo",
    "Verdict",
    "ZoneMatrix",
    "allowed_names",
    "check_answer",
    "check_code",
    "extract_answer",
    "parse_answer",
    "parse_code",
    "probe_assignment",
    "probe_context",
    "solver_variables",
]
