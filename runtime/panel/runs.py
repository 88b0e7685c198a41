"""Things the panel works out from a run's source or the log, away from the event loop.

`plan_path`: the planned tool path, from the same checker and trajectory the controller runs.
`check_script`: the checker's diagnostics for the editor. `run_figures`: a past run's samples,
replayed from the controller's log over a connection of its own (subscribe from its first
sequence number, decimated with `every`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import asyncio
import json

import numpy as np

from runtime.controller.protocol import encode

from .geometry import tips_mm
from .link import Address, Unreachable, open_link
from .model import DRAW_POINTS, point

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

FIGURE_TIMEOUT_S = 20.0


def check_script(robot: RobotModel, source: str, filename: str) -> dict:
    """What the controller would say of the script (the same checker, includes refused)."""
    from runtime.controller.checker import check

    outcome = check(source, filename, robot)
    return {"errors": outcome.errors, "diagnostics": list(outcome.diagnostics),
            "text": outcome.text}


def plan_path(robot: RobotModel, source: str, filename: str, points: int = DRAW_POINTS) -> list | None:
    """The tool tip (mm) along the planned trajectory, or None if the script does not check."""
    from runtime.controller.checker import check

    trajectory = check(source, filename, robot).trajectory
    if trajectory is None:
        return None
    taus = np.linspace(0.0, trajectory.duration, max(2, points))
    q = np.array([trajectory.at(float(tau)).q for tau in taus])
    return tips_mm(robot, q)


async def run_figures(robot: RobotModel, address: Address, run: dict, name: str,
                      token: str | None = None) -> list:
    """The plotted points of a logged run: its telemetry from `first_seq` to `last_seq`
    (with `token`, sent first if the controller wants one even to watch)."""
    first, last = run.get("first_seq"), run.get("last_seq")
    if first is None:
        return []
    every = max(1, int(run.get("samples") or 0) // DRAW_POINTS)
    reader, writer, hello = await open_link(address, name)
    points: list = []
    try:
        if token is not None and hello.get("auth", "none") != "none":
            writer.write(encode({"id": 0, "cmd": "auth", "token": token}))
        writer.write(encode({"id": 1, "cmd": "subscribe", "from_seq": first, "telemetry": True,
                             "every": every}))
        async with asyncio.timeout(FIGURE_TIMEOUT_S):
            while True:
                line = await reader.readline()
                if not line:
                    raise Unreachable("the controller closed the connection")
                frame = json.loads(line)
                if "ok" in frame:
                    if not frame["ok"]:
                        raise Unreachable(frame.get("error", {}).get("message", "refused"))
                    continue
                seq = frame.get("seq", 0)
                if frame.get("event") == "telemetry" and frame.get("run") == run["id"]:
                    points.append(point(robot, frame))
                ended = frame.get("run") == run["id"] and frame.get("event") in (
                    "run_completed", "run_stopped", "run_faulted", "run_interrupted")
                if ended or (last is not None and seq >= last):
                    break
                if frame.get("event") == "telemetry" and frame.get("run") is None and points:
                    break  # idle again: the run ended without an end event in the log
    except TimeoutError:
        pass
    finally:
        writer.close()
    return points
