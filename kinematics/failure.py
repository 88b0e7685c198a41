"""Why an inverse-kinematics solve failed, as data the checker turns into diagnostics."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from .robot import RobotModel


def excess_degrees(amount: float) -> str:
    """How far (rad) something is past a limit, in degrees, never rounded to "0.0": one decimal
    from 0.05 deg up, two significant digits below (the limit tests reject from 1e-9 rad)."""
    deg = math.degrees(abs(amount))
    return f"{deg:.1f}" if deg >= 0.05 else f"{deg:.2g}"


class FailureKind(IntEnum):
    NONE = 0
    OUT_OF_REACH = 1  # amount: metres beyond the reachable shell (outside or inside)
    JOINT_LIMIT = 2  # amount: radians beyond `limit` of `joint`
    ORIENTATION = 3  # amount: residual angle (radians) to the nearest reachable orientation
    NON_FINITE = 4  # an input was NaN or infinite


@dataclass(frozen=True)
class IKFailure:
    kind: FailureKind
    amount: float = 0.0
    joint: int | None = None
    limit: float | None = None  # the joint limit crossed, radians
    too_close: bool = False  # OUT_OF_REACH only: inside the inner shell rather than beyond reach

    def describe(self, model: RobotModel) -> str:
        """One human sentence with the numbers, in the language's units (mm, degrees)."""
        if self.kind is FailureKind.OUT_OF_REACH:
            where = "too close to the shoulder" if self.too_close else "out of reach"
            return f"{where} by {self.amount * 1000:.1f} mm"
        if self.kind is FailureKind.JOINT_LIMIT and self.joint is not None:
            joint = model.joints[self.joint]
            side = "upper" if self.limit == joint.upper else "lower"
            return (f"joint {self.joint + 1} ({joint.name}) would pass its {side} limit "
                    f"{math.degrees(self.limit or 0.0):.1f} deg by {excess_degrees(self.amount)} deg")
        if self.kind is FailureKind.ORIENTATION:
            return (f"orientation not reachable with 5 DOF: {math.degrees(self.amount):.2f} deg "
                    f"from the nearest reachable one")
        if self.kind is FailureKind.NON_FINITE:
            return "a coordinate is not a finite number"
        return "solved"
