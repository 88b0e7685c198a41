"""robolang's language front end: text -> AST -> checked program -> executed trace (lang.ir),
with the language's diagnostics. The program runs in lang.interpret (variables, loops,
conditions, I/O) with inputs from an oracle; lang.explore runs it once per input story for the
check; runtime.interpreter runs it against a real input source with program time.

It imports nothing of the motion: the motion checks and the planner are runtime.motion.

The pipeline entry points are re-exported lazily, so importing `lang.ir` or `lang.diagnostics`
(as the kinematics and runtime packages do) does not load the parser.
"""

from __future__ import annotations

__all__ = ["CompileResult", "compile_source", "compile_file", "render", "program_to_json",
           "program_from_json"]

_EXPORTS = {
    "CompileResult": "compiler", "compile_source": "compiler", "compile_file": "compiler",
    "render": "render", "program_to_json": "ir_json", "program_from_json": "ir_json",
}


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'lang' has no attribute {name!r}")
    import importlib
    return getattr(importlib.import_module(f".{module}", __name__), name)
