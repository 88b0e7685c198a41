"""robolang from Python: check, plan, simulate and plot .robot scripts (docs/api.md).

Owns: nothing but this facade. Each function is a thin wrapper of the one the `robolang`
command calls (runtime.motion.check's check, runtime.sim's simulate, runtime.run_result's
RunResult), so a notebook gets the same data objects the command renders.
May import: kinematics, lang, runtime (the core), runtime.sim, runtime.cli. Nothing imports it.

`import robolang` stays cheap: the functions import what they need when called, so nothing
heavy (scipy, mujoco, matplotlib) loads until a script is checked, simulated or plotted.

    >>> import robolang
    >>> checked = robolang.check("examples/pick_and_place.robot")
    >>> result = robolang.simulate(checked)
    >>> result.report().passed, result.plot("plots"), result.save("run.npz")
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Callable

from runtime import __version__

if TYPE_CHECKING:
    from kinematics import RobotModel
    from runtime.motion.check import Checked
    from runtime.run_result import RunResult

__all__ = ["CheckFailed", "__version__", "check", "load_robot", "load_run", "plan", "planned",
           "simulate"]

TEXT_NAME = "<text>"  # the file name diagnostics give program text passed as a string


class CheckFailed(ValueError):
    """The script has errors, so there is nothing to plan or simulate; `str()` is the rendered
    diagnostics, `.checked` the whole check."""

    def __init__(self, checked: Checked):
        super().__init__(checked.render().rstrip("\n"))
        self.checked = checked


def load_robot(path: str | os.PathLike[str] | None = None) -> RobotModel:
    """The robot of a robot file (TOML), or the built-in SCORBOT-ER V plus when `path` is None;
    a bad file raises kinematics.RobotFileError (its `.render()` says where)."""
    from kinematics import load_robot as load

    return load(None if path is None else os.fspath(path))


def _is_path(script: str | os.PathLike[str]) -> bool:
    """A path-like, or a one-line string that ends in .robot or names a file; anything else is
    program text."""
    if isinstance(script, os.PathLike):
        return True
    return "\n" not in script and (script.endswith(".robot") or os.path.isfile(script))


def check(script: str | os.PathLike[str], robot: RobotModel | None = None, *,
          include_path: tuple[str, ...] = ()) -> Checked:
    """Check a script (a path, or program text) as `robolang check` does: language, motion and
    timing. Never raises for a bad script: the problems are in `.diagnostics`, `.render()`
    prints them, and `.plan` is the plan when there are no errors (else None)."""
    from runtime.motion.check import check_compiled, check_file

    robot = robot or load_robot()
    if _is_path(script):
        return check_file(os.fspath(script), robot, include_path=tuple(include_path))
    from lang.compiler import compile_source

    return check_compiled(compile_source(str(script), TEXT_NAME, dof=robot.dof,
                                         max_tool_speed=robot.max_cartesian_speed,
                                         include_path=tuple(include_path)), robot)


def _checked(script, robot: RobotModel | None) -> Checked:
    """A check with a plan, from a Checked or a script; CheckFailed when there is none."""
    from runtime.motion.check import Checked

    checked = script if isinstance(script, Checked) else check(script, robot)
    if checked.plan is None:
        raise CheckFailed(checked)
    return checked


def plan(script, robot: RobotModel | None = None):
    """The timed plan of a script (path, text or a Checked): `duration`, `period`, `segments`.
    Raises CheckFailed when the script has errors."""
    return _checked(script, robot).plan


def planned(script, robot: RobotModel | None = None) -> RunResult:
    """The planned motion alone as a RunResult (no simulation), as `robolang plot FILE.robot`
    draws it: `.plot(folder)` and `.save(path)` work, `.report()` needs a simulation."""
    from runtime.run_result import from_plan

    checked = _checked(script, robot)
    return from_plan(checked.plan, checked.result.program)


def simulate(script, robot: RobotModel | None = None, *, feedforward: bool = False,
             gravity: bool = True, quantize: bool = True, in_position: bool = False,
             progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Run a script (path, text, a Checked, or a plan from `plan()`) on the simulated arm, as
    `robolang run` does; `.report()` is its tracking report. The robot defaults to the plan's.
    `in_position=True` waits at FINE stops until the arm is in position, as `robolang run`
    does (`.waits` lists them; the result then has more rows than the plan has setpoints)."""
    from runtime.motion.check import Checked
    from runtime.sim import SimOptions
    from runtime.sim import simulate as run

    if isinstance(script, (str, os.PathLike, Checked)):
        checked = _checked(script, robot)
        timed, program = checked.plan, checked.result.program
    else:  # a plan: its files are numbered in the order the plan meets them
        timed, program = script, None
    options = SimOptions(gravity=gravity, feedforward=feedforward, quantize=quantize,
                         in_position=in_position)
    return run(timed, robot or timed.robot, options, progress=progress, program=program)


def load_run(path: str | os.PathLike[str]) -> RunResult:
    """A run saved by `robolang run --out` or `RunResult.save`, or a `robolang dryrun -o`
    export; raises runtime.run_result.NotARun (a ValueError) for any other file."""
    from runtime.run_result import load

    return load(os.fspath(path))
