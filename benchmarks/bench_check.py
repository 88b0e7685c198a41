"""Checker speed on a generated 10,000-line script, and `robolang check` from a cold start.

Run: python benchmarks/bench_check.py [--lines N] [--phases]
Goals (issue 3): parsing at no less than 0.9 times bare Lark LALR on the same text; the full
check including reachability of every target under 1 s; `robolang check` on a small script
under 0.5 s wall from a cold start. Best of several repeats (the machine is shared and noisy).
Then issue 11's hostile cases, one fresh process each (`--case NAME` runs one): time of one full
check (parser built on first use included) and the process's peak resident memory.
`--phases` instead prints where one `robolang check` of the generated program spends its CPU time
(issue 17: what stands between it and 1.5 s), phase by phase.
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from timing import CALIBRATION_LOOP, add_cpu_time, best_of, machine_speed  # noqa: E402  (benchmarks/timing.py)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def generate(lines: int, seed: int = 0) -> str:
    """A realistic program: named positions, moves of every kind, loops and procedures."""
    rng = random.Random(seed)
    out = ["# generated benchmark program", "SPEED 50", "JPOS park = JOINTS(0, 90, -90, -90, 0)",
           "PROC pick(p)", "  MOVEJ OFFS(p, 0, 0, 60)", "  MOVES p SPEED 30%", "  CLOSE",
           "  MOVES OFFS(p, 0, 0, 60)", "END"]
    names = []
    while len(out) < lines:
        k = len(names)
        x, y, z = rng.uniform(250, 420), rng.uniform(-150, 150), rng.uniform(80, 300)
        if k < 200:
            names.append(f"p{k}")
            out.append(f"POS p{k} = XYZPR({x:.1f}, {y:.1f}, {z:.1f}, -90, 0)")
            continue
        choice = rng.random()
        a, b = rng.choice(names), rng.choice(names)
        if choice < 0.3:
            out.append(f"MOVEJ {a}")
        elif choice < 0.5:
            out.append(f"MOVES XYZPR({x:.1f}, {y:.1f}, {z:.1f}, -90, 0) SPEED 40%")
        elif choice < 0.6:
            out.append(f"MOVEJ {rng.uniform(-40, 40):.1f}, {rng.uniform(60, 100):.1f}, "
                       f"{rng.uniform(-100, -70):.1f}, -80, 0")
        elif choice < 0.7:
            out.append(f"CALL pick({a})")
        elif choice < 0.8:
            out += ["REPEAT 2", f"  MOVEJ {a}", f"  MOVEJ {b}", "  DELAY 0.1 s", "END"]
        elif choice < 0.9:
            out += [f"MOVEJ {a}", "OPEN", f"DELAY {rng.uniform(0, 1):.2f}"]
        else:
            out.append(f"MOVEJ OFFS({a}, 0, 0, 50)")
    out.append("MOVEJ park")
    return "\n".join(out[:lines]) + "\n"


def generate_structured(lines: int, seed: int = 0) -> str:
    """The same kind of program written with issue 13's language: variables, nested FOR loops
    with an index, IF/ELSEIF/ELSE on variables, WHILE with a counter, expressions in targets."""
    rng = random.Random(seed)
    out = ["# generated benchmark program (loops and conditions)", "SPEED 50",
           "JPOS park = JOINTS(0, 90, -90, -90, 0)", "VAR lift = 20 mm",
           "PROC pick(p)", "  MOVEJ OFFS(p, 0, 0, 60)", "  MOVES p SPEED 30%", "  CLOSE",
           "  MOVES OFFS(p, 0, 0, 60)", "END"]
    names = []
    k = 0
    while len(out) < lines:
        x, y, z = rng.uniform(260, 400), rng.uniform(-140, 140), rng.uniform(90, 280)
        if len(names) < 200:
            names.append(f"p{len(names)}")
            out.append(f"POS {names[-1]} = XYZPR({x:.1f}, {y:.1f}, {z:.1f}, -90, 0)")
            continue
        k += 1
        a, b = rng.choice(names), rng.choice(names)
        choice = rng.random()
        if choice < 0.3:
            out += ["FOR i = 0 TO 2", f"  MOVEJ OFFS({a}, i * 5, 0, 0)", "  IF i == 1 THEN",
                    f"    MOVES OFFS({b}, 0, i * 5 mm, 0) SPEED 40%", "  ELSEIF i > 1 THEN",
                    f"    MOVEJ OFFS({b}, 0, 0, lift)", "  ELSE", f"    MOVEJ {b}", "  END", "END"]
        elif choice < 0.5:
            out += [f"VAR n{k} = 0", f"WHILE n{k} < 2", f"  MOVEJ OFFS({a}, 0, 0, n{k} * 10)",
                    f"  n{k} = n{k} + 1", "END"]
        elif choice < 0.65:
            out += ["FOR row = 0 TO 1", "  FOR col = 0 TO 1",
                    f"    MOVEJ OFFS({a}, col * 10, row * 10, 0)", "  END", "END"]
        elif choice < 0.75:
            out += ["FOR j = 1 TO 2", f"  CALL pick(OFFS({a}, j * 5, 0, 0))", "END"]
        elif choice < 0.9:
            out += [f"MOVEJ {a}", "OPEN", f"DELAY {rng.uniform(0, 1):.2f}"]
        else:
            out.append(f"MOVES XYZPR({x:.1f}, {y:.1f}, {z:.1f}, -90, 0) SPEED 40%")
    out.append("MOVEJ park")
    return "\n".join(out) + "\n"  # whole blocks: a few lines over `lines`


def _per_move(text: str, robot, repeats: int) -> tuple[float, int, int]:
    """(full check seconds, executed moves, diagnostics) of one program."""
    from runtime.motion.check import check_source as full_check

    result = full_check(text, "bench.robot", robot)
    assert result.result.program is not None, result.render()[:2000]
    moves = sum(1 for i in result.result.program.instructions
                if type(i).__name__.startswith(("Move", "Home")))
    seconds = best_of(max(1, repeats), lambda: full_check(text, "bench.robot", robot))
    return seconds, moves, len(result.diagnostics)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lines", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--case", choices=sorted(HOSTILE), help="run one hostile case only")
    parser.add_argument("--phases", action="store_true", help="CPU time per phase of one check")
    args = parser.parse_args()
    if args.case:
        hostile_case(args.case)
        return
    if args.phases:  # before anything else is imported: the imports are a phase
        phase_times(args.lines)
        return

    from importlib import resources

    from lark import Lark

    from kinematics import default_robot
    from lang.compiler import compile_source
    from lang.parser import parse
    from lang.source import SourceFile

    text = generate(args.lines)
    grammar = resources.files("lang").joinpath("grammar.lark").read_text(encoding="utf-8")
    bare = Lark(grammar, parser="lalr")
    source = SourceFile.from_text("bench.robot", text)
    parse(source)  # build the parser once, as a process would
    robot = default_robot()

    t_bare = best_of(args.repeats, lambda: bare.parse(text + "\n"))
    t_ours = best_of(args.repeats, lambda: parse(source))
    t_compile = best_of(args.repeats, lambda: compile_source(text, "bench.robot"))
    from runtime.motion.targets import CheckOptions, resolve_motion
    from runtime.motion.check import check_source as full_check

    result = full_check(text, "bench.robot", robot).result
    program = compile_source(text, "bench.robot").program
    targets_only = CheckOptions(paths=False)
    t_targets = best_of(args.repeats, lambda: (compile_source(text, "bench.robot"),
                                               resolve_motion(program, robot, targets_only)))
    t_check = best_of(max(1, args.repeats // 2), lambda: full_check(text, "bench.robot", robot))
    moves = sum(1 for i in result.program.instructions if type(i).__name__.startswith("Move"))

    small = ROOT / "examples" / "pick_and_place.robot"
    with tempfile.TemporaryDirectory() as bytecode:  # byte-compiled, as an installed robolang runs
        compiled = dict(os.environ, PYTHONPYCACHEPREFIX=bytecode)
        compiled.pop("PYTHONDONTWRITEBYTECODE", None)
        cold = best_of(args.repeats, lambda: subprocess.run(
            [sys.executable, "-m", "runtime.cli.main", "check", str(small)], cwd=ROOT, env=compiled,
            capture_output=True, check=True))

    print(f"script: {args.lines:,} lines, {len(text):,} characters; {len(result.program.instructions):,} "
          f"instructions after expansion ({moves:,} moves); {len(result.diagnostics)} diagnostics")
    print(f"bare Lark LALR parse (tree only):          {t_bare * 1000:7.1f} ms")
    print(f"robolang parse (tree + AST with spans):    {t_ours * 1000:7.1f} ms   "
          f"speed ratio to bare Lark {t_bare / t_ours:.2f} (goal >= 0.9)")
    print(f"compile (parse + resolve to IR):           {t_compile * 1000:7.1f} ms")
    print(f"check, targets (compile + every target's IK): {t_targets * 1000:7.1f} ms   (goal < 1000 ms)")
    print(f"full check (+ every MOVES/MOVEC path's IK and time scaling): {t_check * 1000:7.1f} ms")
    print(f"robolang check {small.name}, cold process: {cold * 1000:7.1f} ms   (goal < 500 ms)")
    # Issue 13: the same size of program with loops and conditions, checked per executed move
    # no slower than the flat one (the interpreter runs it; every move it executes is checked).
    structured = generate_structured(args.lines)
    flat_s, flat_moves, _ = _per_move(text, robot, args.repeats // 2)
    loop_s, loop_moves, loop_d = _per_move(structured, robot, args.repeats // 2)
    t_loop_compile = best_of(args.repeats, lambda: compile_source(structured, "bench.robot"))
    print(f"script with loops and conditions: {args.lines:,} lines; {loop_moves:,} moves executed; "
          f"{loop_d} diagnostics; compile {t_loop_compile * 1000:.1f} ms")
    print(f"full check per executed move: flat {flat_s / flat_moves * 1e6:7.1f} us "
          f"({flat_moves:,} moves, {flat_s * 1000:.0f} ms), loops and conditions "
          f"{loop_s / loop_moves * 1e6:7.1f} us ({loop_moves:,} moves, {loop_s * 1000:.0f} ms); "
          f"ratio {loop_s / loop_moves / (flat_s / flat_moves):.2f} (goal <= 1)")
    for case in HOSTILE:  # each in a fresh process, so its peak memory is its own
        subprocess.run([sys.executable, __file__, "--case", case], cwd=ROOT, check=True)


def _hostile_text(case: str) -> str:
    if case == "chain":
        return "".join(f"PROC p{i}\n  CALL p{i + 1}\nEND\n" for i in range(17_999)) + \
            "PROC p17999\n  OPEN\nEND\nCALL p0\n"
    if case == "ring":
        return "".join(f"PROC p{i}\n  CALL p{(i + 1) % 18_000}\nEND\n" for i in range(18_000)) + \
            "CALL p0\n"
    if case == "repeat":
        return ("POS a = XYZPR(300, 0, 300, -90, 0)\nPOS b = XYZPR(400, 50, 250, -90, 0)\n"
                "REPEAT 20000\n  MOVES a\n  MOVES b\nEND\n")
    if case == "vars":
        return "".join(f"VAR v{i} = {i}\n" for i in range(10_000))
    return "\n" * (4 * 1024 * 1024 - 5) + "HOME\n"


#: Issue 11's worst cases (each was minutes and gigabytes): what they measure.
HOSTILE = {"chain": "18,000-procedure call chain, full check (recursion check, E016)",
           "ring": "18,000-procedure call ring, full check (recursion check, E014)",
           "repeat": "REPEAT 20000 around two MOVES, full check (E053)",
           "blank": "4 MiB of blank lines, full check",
           "vars": "10,000 VARs, full check (E073's scan for a redefinition was once a scan per VAR)"}


#: (module, function, phase): the functions `phases` times, inclusive CPU time; indented
#: phases are parts of the phase above them.
PHASES = (("runtime.motion.check", "compile_file", "language (read, parse, resolve, run, types)"),
          ("lang.parser", "_tables", "  parser tables (built, or loaded from the cache)"),
          ("lang.parser", "_parse_text", "  parse (lexer + LALR + AST)"),
          ("lang.compiler", "explore", "  interpreter + input stories (lang.explore)"),
          ("runtime.motion.targets", "resolve_motion", "motion walk (runtime.motion.targets)"),
          ("runtime.motion.targets", "_Walker.solve", "  target IK (kinematics Arm.solve)"),
          ("runtime.motion.targets", "follow_many", "  paths in batches (runtime.motion.follow.follow_many)"),
          ("runtime.motion.targets", "follow", "  paths one by one (runtime.motion.follow.follow)"),
          ("runtime.motion.planner", "build_plan", "plan (runtime.motion.planner)"),
          ("runtime.motion.planner", "plan_path_timings", "  path time scaling (path_timing)"),
          ("runtime.motion.planner", "path_derivatives", "  path derivatives (gradients)"),
          ("runtime.motion.planner", "plan_joint_moves", "  MOVEJ profiles (profiles.plan_joint_moves)"))


def _compile_project() -> None:
    """Byte-compile the project first (its __pycache__, as an install does), so that the imports
    phase measures importing, not compiling, whatever PYTHONDONTWRITEBYTECODE says."""
    import compileall

    for package in ("kinematics", "lang", "runtime"):
        compileall.compile_dir(str(ROOT / package), quiet=1)


def phase_times(lines: int) -> None:
    """One `robolang check` of generate(lines) in this process, as the CLI runs it (its collector
    settings), with each function of PHASES wrapped to add up its CPU time."""
    import importlib

    _compile_project()
    try:  # the console script's process settings (runtime/cli/process.py), before numpy loads
        from runtime.cli.process import tune_for
        tune_for("check")
    except ImportError:  # (a checkout from before them)
        pass
    start = time.process_time()
    from kinematics import default_robot
    from lang.render import render, summary_line
    from runtime.motion import check, planner, targets  # noqa: F401  (imported as the CLI would)

    imports = time.process_time() - start
    try:  # (this also runs in a checkout from before issue 17's collector setting, copied there)
        from runtime.cli.check_cmd import collect_young_only
        collector = collect_young_only()  # a context manager: entered around the check below
    except ImportError:
        import contextlib
        collector = contextlib.nullcontext()
        print("(this tree's CLI keeps Python's default garbage collector)")
    spent = {label: 0.0 for _, _, label in PHASES}
    for module_name, name, label in PHASES:
        owner: object = importlib.import_module(module_name)
        *path, attr = name.split(".")
        for part in path:
            owner = getattr(owner, part)
        add_cpu_time(owner, attr, label, spent)
    with tempfile.TemporaryDirectory() as tmp, collector:
        path = Path(tmp) / "gen.robot"
        path.write_text(generate(lines), encoding="utf-8")
        t = time.process_time()
        result = check.check_file(str(path), default_robot())
        checked = time.process_time() - t
        t = time.process_time()
        render(result.diagnostics, result.sources, format="human") + summary_line(result.diagnostics, 1)
        rendered = time.process_time() - t
    total = imports + checked + rendered
    print(f"`robolang check` of generate({lines:,}), CPU time per phase (inclusive; this process, "
          f"load {os.getloadavg()[0]:.2f}; machine speed: sum(range({CALIBRATION_LOOP:,})) in "
          f"{machine_speed():.3f} s CPU):")
    print(f"  {'imports':52s} {imports * 1000:7.0f} ms {imports / total:5.0%}")
    for _, _, label in PHASES:
        print(f"  {label:52s} {spent[label] * 1000:7.0f} ms {spent[label] / total:5.0%}")
    print(f"  {'render diagnostics':52s} {rendered * 1000:7.0f} ms {rendered / total:5.0%}")
    print(f"  {'total (without interpreter start)':52s} {total * 1000:7.0f} ms")


def hostile_case(case: str) -> None:
    import resource


    from kinematics import default_robot
    from runtime.motion.check import check_source as full_check

    robot = default_robot()
    text = _hostile_text(case)
    start = time.perf_counter()
    result = full_check(text, "h.robot", robot)
    seconds = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    codes = sorted({d.code for d in result.diagnostics})
    print(f"{HOSTILE[case]} ({len(text):,} chars): {seconds * 1000:8.1f} ms, "
          f"peak RSS {peak:.0f} MiB, diagnostics {codes}")


if __name__ == "__main__":
    main()
