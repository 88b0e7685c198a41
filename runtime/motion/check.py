"""The one check: source text to diagnostics (language, then motion, then planner) and a plan.

`robolang check`, `dryrun`, `run`, `compile`, the controller's checker, the editor server, the
tests, the goldens and benchmarks/bench_check.py all call these, so each reports exactly what
the dry run would meet (peer lesson: plans that pass, then trip a limit at run time). This is
also the one boundary where a bug of ours becomes an E999 diagnostic instead of a traceback.
Returns data; the CLI prints it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from lang.compiler import (CompileResult, Loader, Parser, compile_file, compile_source,
                           in_source_order, internal_error)
from lang.diagnostics import Diagnostic
from lang.parser import parse
from lang.source import SourceFile

if TYPE_CHECKING:  # kinematics and the motion modules load on the first motion check
    from kinematics.robot import RobotModel

    from .planner import Plan
    from .targets import Step


@dataclass(frozen=True, eq=False)
class Checked:
    result: CompileResult  # program (None if errors), every diagnostic, the sources read
    plan: Plan | None  # when there were no errors
    steps: tuple[Step, ...] = ()  # one per instruction, when the motion check ran (editors)

    @property
    def diagnostics(self) -> tuple[Diagnostic, ...]:
        return self.result.diagnostics

    @property
    def sources(self) -> dict[str, SourceFile]:
        return self.result.sources

    @property
    def has_errors(self) -> bool:
        return self.result.has_errors

    def render(self, format: str = "human", color: bool = False) -> str:
        """The diagnostics as `robolang check` prints them (human, concise or json; one file)."""
        from lang.render import render

        return render(self.diagnostics, self.sources, format=format, color=color, files=1)


def check_compiled(result: CompileResult, robot: RobotModel) -> Checked:
    """Motion checks and timing for a compile result (nothing more if it already has errors)."""
    return _guarded(lambda: _motion(result, robot), _main_file(result), dict(result.sources),
                    result.diagnostics)


def check_file(path: str, robot: RobotModel, *, include_path: tuple[str, ...] = (),
               motion: bool = True) -> Checked:
    """Check a script file; INCLUDEs are read inside its folder tree and `include_path` only."""
    def run() -> Checked:
        result = compile_file(path, dof=robot.dof, max_tool_speed=robot.max_cartesian_speed,
                              include_path=include_path, sources=sources)
        return _motion(result, robot) if motion else Checked(result, None)
    sources: dict[str, SourceFile] = {}
    return _guarded(run, path, sources)


def check_source(text: str, filename: str, robot: RobotModel, *, loader: Loader | None = None,
                 parser: Parser = parse, motion: bool = True) -> Checked:
    """Check program text; `loader` reads INCLUDEs (default: the file system). `motion=False`
    stops after the language phase (the editor's first, immediate pass)."""
    def run() -> Checked:
        result = compile_source(text, filename, loader=loader, dof=robot.dof,
                                max_tool_speed=robot.max_cartesian_speed, parser=parser,
                                sources=sources)
        return _motion(result, robot) if motion else Checked(result, None)
    sources: dict[str, SourceFile] = {}
    return _guarded(run, filename, sources)


def _motion(result: CompileResult, robot: RobotModel) -> Checked:
    from .planner import build_plan
    from .targets import resolve_motion

    if result.program is None or result.has_errors:
        return Checked(result, None)
    if result.tool is not None:  # TOOL 160 mm: the program's tool centre point
        robot = robot.with_tool(result.tool)
    resolution = resolve_motion(result.program, robot)
    diagnostics = result.diagnostics + resolution.diagnostics
    other_errors = False
    if result.paths:  # the other input stories: every move they run is checked as well
        seen = {(d.code, d.primary.span, d.message) for d in diagnostics}
        for path in result.paths:
            for d in resolve_motion(path, robot).diagnostics:
                key = (d.code, d.primary.span, d.message)
                other_errors = other_errors or d.is_error
                if key not in seen:
                    seen.add(key)
                    diagnostics += (d,)
    plan = None
    if not any(d.is_error for d in resolution.diagnostics) and not other_errors:
        plan = build_plan(result.program, resolution.steps, robot)
        diagnostics += plan.diagnostics
        if any(d.is_error for d in plan.diagnostics):  # e.g. E053, too long to run
            plan = None
    program = result.program if plan is not None else None
    return Checked(CompileResult(program, in_source_order(diagnostics, result.sources),
                                 result.sources, result.paths if program is not None else (),
                                 result.tool, result.code, result.reads_inputs), plan,
                   resolution.steps)


def _main_file(result: CompileResult) -> str:
    if result.program is not None and result.program.files:
        return result.program.files[0]
    return next(iter(result.sources), "<input>")


def _guarded(run: Callable[[], Checked], filename: str, sources: dict[str, SourceFile],
             before: tuple[Diagnostic, ...] = ()) -> Checked:
    """The command boundary: a bug of ours becomes one E999 diagnostic (exit code 2)."""
    try:
        return run()
    except Exception as exc:  # noqa: BLE001 - a bug of ours: reported, never a traceback
        return Checked(internal_error(exc, filename, sources, before), None)
