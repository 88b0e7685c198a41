"""The whole pipeline as one call: compile, check every target and path, plan the timing.

`robolang check` and `robolang dryrun` share it, so the check reports exactly what the dry run
would meet (peer lesson: plans that pass, then trip a limit at run time). Returns data; the CLI
prints it.
"""

from __future__ import annotations

from dataclasses import dataclass

from lang.compiler import CompileResult, internal_error, in_source_order, compile_file, compile_source


@dataclass(frozen=True, eq=False)
class Checked:
    result: CompileResult  # program (None if errors), every diagnostic, the sources read
    plan: object | None  # runtime.motion.planner.Plan when there were no errors
    steps: tuple = ()  # runtime.motion.targets.Step per instruction, when the motion check ran (editors)

    @property
    def diagnostics(self):
        return self.result.diagnostics

    @property
    def sources(self):
        return self.result.sources

    @property
    def has_errors(self) -> bool:
        return self.result.has_errors


def check_compiled(result: CompileResult, robot) -> Checked:
    """Motion checks and timing for a compile result (nothing more if it already has errors)."""
    if result.program is None or result.has_errors:
        return Checked(result, None)
    try:
        from runtime.motion.targets import resolve_motion

        from .motion.planner import build_plan

        resolution = resolve_motion(result.program, robot)
        diagnostics = result.diagnostics + resolution.diagnostics
        plan = None
        if not any(d.is_error for d in resolution.diagnostics):
            plan = build_plan(result.program, resolution.steps, robot)
            diagnostics += plan.diagnostics
            if any(d.is_error for d in plan.diagnostics):  # e.g. E053, too long to run
                plan = None
    except Exception as exc:  # noqa: BLE001 - a bug of ours: reported, never a traceback
        name = result.program.files[0] if result.program.files else "<input>"
        return Checked(internal_error(exc, name, dict(result.sources), result.diagnostics), None)
    program = result.program if plan is not None else None
    return Checked(CompileResult(program, in_source_order(diagnostics, result.sources), result.sources), plan,
                   resolution.steps)


def check_file(path: str, robot, *, include_path: tuple[str, ...] = ()) -> Checked:
    """Check a script file; INCLUDEs are read inside its folder tree and `include_path` only."""
    return check_compiled(compile_file(path, dof=robot.dof, max_tool_speed=robot.max_cartesian_speed,
                                       include_path=include_path), robot)


def check_source(text: str, filename: str, robot, *, loader=None) -> Checked:
    """Check program text; `loader` reads INCLUDEs (default: the file system)."""
    return check_compiled(compile_source(text, filename, loader=loader, dof=robot.dof,
                                         max_tool_speed=robot.max_cartesian_speed), robot)
