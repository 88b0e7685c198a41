"""Where a running program's digital inputs come from, behind one protocol.

The interpreter asks only these three questions, in program time order, so a source may be a
scenario file (inputs that change on a timeline or in answer to outputs), the controller's
clients, or nothing at all (`NoInputs`, the stated default of a dry run).
"""

from __future__ import annotations

from typing import Protocol

from lang.interpret import MAX_CHANNEL

#: The digital channels a program, a scenario and the controller may use: IN[1]..IN[16] and
#: OUT[1]..OUT[16], as the SCORBOT's Controller-B has them. One range, checked at every boundary.
CHANNELS = range(1, MAX_CHANNEL + 1)  # the language's channels (lang.interpret)


class Inputs(Protocol):
    @property
    def description(self) -> str:
        """Words for reports: where the inputs came from ("no I/O scenario: ...")."""
        ...

    def value(self, channel: int, t: float) -> bool:
        """IN[channel] at program time t (s)."""
        ...

    def met_at(self, channel: int, on: bool, t: float, timeout: float | None) -> float | None:
        """The first time >= t at which IN[channel] is `on`; None if not within `timeout` s
        (timeout None: if never)."""
        ...

    def output_changed(self, channel: int, on: bool, t: float) -> None:
        """OUT[channel] became `on` at time t: sources with rules ("IN[3] ON 2 s after OUT[1]
        ON") react to it."""
        ...


class NoInputs:
    """No input source: every input reads OFF and every WAIT is met at once (reported as
    "assumed" by the interpreter, never silently)."""

    @property
    def description(self) -> str:
        return "no I/O scenario: inputs read OFF, every WAIT is satisfied at once"

    def value(self, channel: int, t: float) -> bool:
        return False

    def met_at(self, channel: int, on: bool, t: float, timeout: float | None) -> float | None:
        return t

    def output_changed(self, channel: int, on: bool, t: float) -> None:
        return None
