"""What each command and built-in function takes, for hover, completion and signature help.

The words follow docs/language.md (the language reference); the argument names and slots of
the built-in functions come from the resolver, which decides what they accept.
"""

from __future__ import annotations

from dataclasses import dataclass

from lang.resolver import BUILTINS

#: keyword -> (syntax, what it does and in which units)
COMMANDS: dict[str, tuple[str, str]] = {
    "MOVEJ": ("MOVEJ target [SPEED n%]",
              "Joint move: every joint starts and stops together; the tool path is not straight. "
              "target: 5 joint angles (deg), a JPOS/POS name, XYZPR(...), JOINTS(...) or OFFS(...). "
              "SPEED: percent of the joints' speed limits."),
    "MOVES": ("MOVES target [SPEED n% | v mm/s | v m/s]",
              "Straight-line move of the tool. target: a Cartesian position (6 bare numbers are "
              "x, y, z mm, roll, pitch, yaw deg; or XYZPR/XYZRPY/OFFS/a POS name). SPEED: percent "
              "of the arm's top tool speed, or a tool speed in mm/s or m/s."),
    "MOVEC": ("MOVEC target VIA point [SPEED n% | v mm/s]",
              "Circular arc from where the arm is, through `point`, ending at `target` (both "
              "Cartesian)."),
    "VIA": ("MOVEC target VIA point", "The point a MOVEC arc passes through."),
    "HOME": ("HOME [SPEED n%]", "Joint move to the robot's home joints."),
    "SPEED": ("SPEED n   (or on a move: ... SPEED n% | v mm/s)",
              "On its own line: the speed for the following moves, percent in (0, 100]. After a "
              "move: that move only."),
    "DELAY": ("DELAY t", "Wait; t in s (default) or ms."),
    "OPEN": ("OPEN", "Open the gripper (waits for the fingers)."),
    "CLOSE": ("CLOSE", "Close the gripper (waits for the fingers)."),
    "REPEAT": ("REPEAT n\n  ...\nEND", "Run the block n times (a positive whole number)."),
    "PROC": ("PROC name(param, ...)\n  ...\nEND",
             "Define a procedure; parameters are positions or numbers; run it with CALL."),
    "END": ("END", "Closes a REPEAT or PROC block."),
    "CALL": ("CALL name(arg, ...)", "Run a procedure with these arguments."),
    "INCLUDE": ('INCLUDE "file.robot"',
                "Read the positions and procedures of another file (relative to this one)."),
    "POS": ("POS name = XYZPR(x, y, z, pitch, roll) | XYZRPY(...) | OFFS(...)",
            "Name a Cartesian position (x, y, z in mm, angles in deg)."),
    "JPOS": ("JPOS name = JOINTS(j1, ..., j5)", "Name a joint position (angles in deg)."),
}

_SLOT_UNITS = {"length": "mm", "angle": "deg", "position": "a position"}


@dataclass(frozen=True)
class Signature:
    label: str  # e.g. XYZPR(x, y, z, pitch, roll)
    params: tuple[str, ...]  # e.g. ("x mm", ...)
    doc: str


def function_signature(name: str, dof: int = 5) -> Signature | None:
    """The signature of a built-in function (case-insensitive), or None."""
    entry = BUILTINS.get(name.lower())
    if entry is None:
        return None
    slots, names = entry
    if slots is None:  # JOINTS: one angle per joint
        params = tuple(f"j{k + 1} (deg)" for k in range(dof))
    else:
        words = [w.strip() for w in names.split(",")]
        params = tuple(f"{w} ({_SLOT_UNITS.get(s, s)})" for w, s in zip(words, slots))
    label = f"{name.upper()}({', '.join(params)})"
    return Signature(label, params, f"{name.upper()}: {names}")


def function_names() -> list[str]:
    return [name.upper() for name in BUILTINS]
