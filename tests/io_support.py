"""Executed traces with I/O, built by hand (the language's SET and WAIT are compiled elsewhere):
a script's `SET OUT[n] ON|OFF` and `WAIT IN[n] ON|OFF [TIMEOUT t s]` lines are commented out for
the compiler (same length, so every other span is unchanged), then spliced back into the
program as ir.SetOutput / ir.WaitInput at their own spans, with the hold and outcome a run gave.
Imported by name (tests/ has no packages)."""

from __future__ import annotations

import re

from lang import ir
from lang.compiler import CompileResult, compile_source
from lang.source import SourceFile

_SET = re.compile(r"^(\s*)SET OUT\[(\d+)\] (ON|OFF)\s*$")
_WAIT = re.compile(r"^(\s*)WAIT IN\[(\d+)\] (ON|OFF)(?: TIMEOUT ([0-9.]+) s)?\s*$")


def io_compile(text: str, waits=(), name: str = "io.robot", names: dict | None = None) -> CompileResult:
    """The program of `text` with its SET/WAIT lines as I/O instructions. `waits`: one
    (seconds held, outcome) per WAIT line, in order (default: 0 s, "assumed")."""
    names = names or {}
    lines = text.split("\n")
    masked, found = [], []
    offset = 0
    source = SourceFile.from_text(name, text)
    for number, line in enumerate(lines, start=1):
        match = _SET.match(line) or _WAIT.match(line)
        if match:
            indent = len(match.group(1))
            start = offset + indent
            end = offset + len(line.rstrip())
            found.append((number, match, source.span(start, end)))
            line = line[:indent] + "#" + line[indent + 1:]
        masked.append(line)
        offset += len(lines[number - 1]) + 1
    result = compile_source("\n".join(masked), name)
    assert result.program is not None and not result.has_errors, result.diagnostics
    instructions = list(result.program.instructions)
    waits = list(waits)
    spliced = []
    for number, match, span in found:
        channel, on = int(match.group(2)), match.group(3) == "ON"
        origin = ir.Origin(span)
        if match.re is _SET:
            io: ir.Instruction = ir.SetOutput(channel, on, origin, names.get(("OUT", channel)))
        else:
            seconds, outcome = waits.pop(0) if waits else (0.0, "assumed")
            timeout = float(match.group(4)) if match.group(4) else None
            io = ir.WaitInput(channel, on, timeout, origin, names.get(("IN", channel)), seconds,
                              outcome)
        spliced.append((number, io))
    out: list[ir.Instruction] = []
    for instruction in instructions:
        while spliced and spliced[0][0] < instruction.origin.span.line:
            out.append(spliced.pop(0)[1])
        out.append(instruction)
    out += [io for _, io in spliced]
    program = ir.Program(tuple(out), result.program.files)
    return CompileResult(program, result.diagnostics, {name: source})


def io_checked(text: str, robot, waits=(), **kwargs):
    """`io_compile`, motion-checked and planned (runtime.motion.check.check_compiled)."""
    from runtime.motion.check import check_compiled

    checked = check_compiled(io_compile(text, waits, **kwargs), robot)
    assert checked.plan is not None, [d.message for d in checked.diagnostics]
    return checked


PICK = """\
SPEED 50
MOVEJ JOINTS(30, 90, -90, -60, 0)
SET OUT[1] ON
WAIT IN[3] ON TIMEOUT 5 s
CLOSE
MOVES XYZPR(300, 0, 200, -90, 0) SPEED 100 mm/s
SET OUT[1] OFF
SET OUT[2] ON
WAIT IN[4] OFF
OPEN
HOME
"""
