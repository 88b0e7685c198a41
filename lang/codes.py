"""The stable diagnostic codes and their one-line meaning (documented in docs/diagnostics.md).

Codes never change meaning once released; retired codes are not reused.
E0xx errors stop the program from running; W0xx warnings do not (unless --strict).
"""

from __future__ import annotations

CODES: dict[str, str] = {
    # reading and syntax
    "E001": "syntax error",
    "E002": "file cannot be read or is not UTF-8 text",
    "E003": "number is not finite or not a plain decimal",
    # names and structure
    "E010": "undefined name",
    "E011": "name defined twice",
    "E012": "wrong number of arguments",
    "E013": "wrong kind of argument",
    "E014": "recursive procedure call",
    "E015": "included file not found or included twice in a cycle",
    "E016": "program too large or nested too deeply",
    "E017": "unit not allowed here",
    # values
    "E050": "SPEED outside 0.1-100 percent, or a tool speed under 0.1 mm/s or over the arm's",
    "E051": "DELAY negative or not finite",
    "E052": "loop count not a positive whole number",
    "E053": "program runs longer than the 8-hour limit",
    "E057": "fly-by zones overlap: a zone is larger than half of a move next to it",
    # run time (found by the interpreter; `check` runs every input story first)
    "E054": "division by zero",
    "E055": "SQRT of a negative number",
    "E056": "WAIT timed out and has no ON TIMEOUT handler",
    "E058": "ZONE negative or not a length",
    # variables, control flow, I/O, frames (issue 13)
    "E070": "units do not fit in an expression",
    "E071": "a truth value where a number is needed, or the reverse",
    "E072": "variable not declared, or used before it has a value",
    "E073": "variable name already taken by a position, frame or signal",
    "E074": "move option given twice, or not allowed on this move",
    "E075": "BREAK or CONTINUE outside a loop",
    "E076": "FOR bounds not numbers, or STEP 0",
    "E077": "WHILE ran more passes than the guard allows",
    "E078": "FOR variable assigned inside its loop",
    "E079": "signal of the wrong kind, channel not 1-16, or declared twice",
    "E080": "ON TIMEOUT not right after a WAIT ... TIMEOUT",
    "E081": "TOOL given twice, after a move, or out of range",
    "E082": "FRAME does not have 4 values",
    # targets (kinematics)
    "E020": "target out of reach",
    "E021": "point along a path is unreachable",
    "E022": "inverse-kinematics branch jump along a path",
    "E023": "target outside joint limits",
    "E024": "orientation not reachable with 5 DOF",
    "E030": "joint speed limit exceeded (reserved: the planner slows instead, W033)",
    "E031": "joint acceleration limit exceeded (reserved)",
    # arcs
    "E040": "MOVEC points are colinear",
    "E041": "MOVEC arc radius beyond reach",
    "E043": "MOVEC points coincide",
    # warnings
    "W010": "position defined but never used",
    "W011": "procedure defined but never called",
    "W032": "target near a singularity",
    "W033": "path slowed below the requested speed",
    "W034": "SLERP orientation along a path projected by more than 5 deg",
    "W042": "MOVEC arc angle large",
    "W057": "tool speed dips through a blend below half the requested speed",
    "W058": "zone ignored before a forced stop (DELAY, OPEN/CLOSE, SET OUT, WAIT, end of program)",
    "W059": "blend shortened or prevented by the arm's limits",
    "W060": "zero-length move",
    "W061": "number without a unit where the unit is ambiguous (reserved)",
    "W070": "FOR runs zero times",
    "W071": "a sign glued to a number after a space (`90 -90`): a missing comma?",
    # notes: what the checker could not follow, said instead of skipped
    "I070": "an input story not checked (more than the checker follows)",
    "I071": "an IF branch that runs for none of the values checked",
    "I072": "a WAIT whose timeout would stop the program",
    "I073": "an input polled by a loop, checked for coming ON within a few reads",
    # I/O scenarios (runtime/io_scenario.py) and waits that never end
    "E090": "I/O scenario cannot be read or is not valid TOML",
    "E091": "I/O scenario: unknown key, missing key or wrong type",
    "E092": "I/O scenario: value out of range (channel, time, order, signal)",
    "E093": "I/O scenario: conflicting timelines or rules",
    "E094": "a WAIT without TIMEOUT that the input source never satisfies",
    "W090": "I/O scenario: a rule given twice",
    "W091": "I/O scenario: a change that changes nothing",
    # the tool itself
    "E999": "internal error (a bug in robolang, not in the script)",
}
