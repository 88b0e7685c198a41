"""The intermediate representation: a flat, typed, immutable program in SI units.

Names are resolved, loops and procedure calls expanded, offsets applied. Every instruction
carries an `Origin`: the span of the statement and the chain of calls and loop passes that led to
it, so a problem found later (IK failing mid-arc in the third loop pass) points at the right line.
Units: metres, radians, seconds; speeds as fractions of the arm's limits (0 < f <= 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Union

from .source import Span


@dataclass(frozen=True)
class Frame:
    """One step of the chain that led to an instruction: a procedure call or a loop pass."""

    kind: Literal["call", "loop"]
    name: str  # procedure name, or "REPEAT"
    span: Span  # the CALL statement, or the REPEAT header
    iteration: int | None = None  # 1-based pass, for loops


@dataclass(frozen=True)
class Origin:
    """Where an instruction comes from: its statement, and the calls and loop passes to it."""

    span: Span
    chain: tuple[Frame, ...] = ()  # outermost first


# --- targets -------------------------------------------------------------------------------


@dataclass(frozen=True)
class RPY:
    """The paper's six-value orientation: R = Rz(yaw) Ry(pitch) Rx(roll) of the tool frame.

    Same as `scipy.spatial.transform.Rotation.from_euler("xyz", [roll, pitch, yaw])`.
    """

    roll: float
    pitch: float
    yaw: float


@dataclass(frozen=True)
class PitchRoll:
    """ACL's five-value orientation: tool pitch above the horizontal (negative = down), roll."""

    pitch: float
    roll: float


@dataclass(frozen=True)
class PoseTarget:
    """A Cartesian target: position (m) and orientation (rad), where it was written."""

    position: tuple[float, float, float]
    orientation: Union[RPY, PitchRoll]
    span: Span  # where the target was written (a name or a literal)
    name: str | None = None
    #: For a named position, where its value was written (the POS line), for messages only.
    defined: Span | None = field(default=None, compare=False)


@dataclass(frozen=True)
class JointTarget:
    """A target in joint angles (rad), where it was written."""

    joints: tuple[float, ...]
    span: Span
    name: str | None = None
    defined: Span | None = field(default=None, compare=False)  # as for PoseTarget


Target = Union[PoseTarget, JointTarget]


@dataclass(frozen=True)
class Speed:
    """A speed for one move: a fraction of the arm's limits, or a tool speed in m/s."""

    fraction: float | None = None
    linear: float | None = None  # m/s, Cartesian moves only


# --- instructions ----------------------------------------------------------------------------


@dataclass(frozen=True)
class MoveJ:
    """A joint move to a target."""

    target: Target
    origin: Origin
    speed: Speed | None = None
    zone: float = 0.0  # m: fly-by radius around the target; 0 is FINE (stop at it)


@dataclass(frozen=True)
class MoveS:
    """A straight-line move of the tool to a target."""

    target: PoseTarget
    origin: Origin
    speed: Speed | None = None
    zone: float = 0.0  # m: fly-by radius around the target; 0 is FINE (stop at it)


@dataclass(frozen=True)
class MoveC:
    """An arc of the tool through `via` to a target."""

    target: PoseTarget
    via: PoseTarget
    origin: Origin
    speed: Speed | None = None
    zone: float = 0.0  # m: fly-by radius around the target; 0 is FINE (stop at it)


@dataclass(frozen=True)
class Home:
    """A joint move to the arm's home position."""

    origin: Origin
    speed: Speed | None = None
    zone: float = 0.0  # m: fly-by radius around the target; 0 is FINE (stop at it)


@dataclass(frozen=True)
class SetSpeed:
    """The fraction of the arm's speed for the moves that follow."""

    fraction: float  # SPEED n  ->  n / 100
    origin: Origin


@dataclass(frozen=True)
class Delay:
    """A pause of `seconds`."""

    seconds: float
    origin: Origin


@dataclass(frozen=True)
class Grip:
    """The gripper closes or opens."""

    close: bool  # True for CLOSE, False for OPEN
    origin: Origin


@dataclass(frozen=True)
class SetOutput:
    """SET OUT[n] ON|OFF: a digital output changes at this point of the program (takes no time)."""

    channel: int  # 1-based, as written in OUT[n]
    on: bool
    origin: Origin
    name: str | None = None  # the declared signal name (OUTPUT valve = OUT[1]), for messages


WaitOutcome = Literal["met", "timeout", "assumed"]


@dataclass(frozen=True)
class WaitInput:
    """WAIT IN[n] ON|OFF [TIMEOUT t], as one run met it.

    In the executed trace a wait carries how long it held the arm (`seconds`) and how it ended:
    "met" (the input reached the value), "timeout", or "assumed" (no input source: satisfied at
    once, and reported so).
    """

    channel: int
    on: bool
    timeout: float | None  # s; None waits for as long as it takes
    origin: Origin
    name: str | None = None
    seconds: float = 0.0
    outcome: WaitOutcome = "assumed"


Instruction = Union[MoveJ, MoveS, MoveC, Home, SetSpeed, Delay, Grip, SetOutput, WaitInput]
Move = Union[MoveJ, MoveS, MoveC, Home]


@dataclass(frozen=True)
class Program:
    """The executed trace: every instruction in order, and the files it was read from."""

    instructions: tuple[Instruction, ...]
    files: tuple[str, ...]  # every file read, the main one first
