"""`robolang run` (simulate and report how well the arm tracks) and `robolang plot`."""

from __future__ import annotations

import sys

from .common import (EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE, exit_code, include_option, io_option,
                     robot_or_report, with_inputs,
                     use_color)


def register(subparsers) -> None:
    run = subparsers.add_parser(
        "run", help="simulate a script on the PID-controlled arm and report the tracking",
        description="Check and plan a script, run it on the simulated arm (MuJoCo rigid-body "
                    "dynamics, motors through their gears, one PID per joint) and report per joint "
                    "the max and RMS error, the tool tip's max deviation and its source line, the "
                    "settling at every stop point, and pass/fail against --tolerance. Exit code 1 "
                    "on fail, so it serves in CI.")
    run.add_argument("file", metavar="FILE", help="robolang script (.robot)")
    run.add_argument("--tolerance", type=float, default=32.5, metavar="MM",
                     help="largest allowed tool-tip deviation (default 32.5, the paper's gripper radius)")
    run.add_argument("--feedforward", action="store_true",
                     help="add gravity compensation and velocity/acceleration feedforward to the PID")
    run.add_argument("--no-gravity", action="store_true", help="simulate without gravity")
    run.add_argument("--no-quantize", action="store_true", help="ideal encoders (no count quantization)")
    run.add_argument("--no-in-position", action="store_true",
                     help="do not wait at FINE stops for the tool tip to be in position (the robot "
                          "file's [in_position] band) before the next instruction")
    run.add_argument("--plots", metavar="DIR", help="write PNG and SVG figures to DIR")
    run.add_argument("--out", metavar="FILE",
                     help="save the run (setpoints, actual joints, torques): .csv or .npz; `-`: CSV on "
                          "stdout (the report then goes to stderr)")
    run.add_argument("--format", choices=("human", "json"), default="human",
                     help="how to print the report and diagnostics (default: human)")
    include_option(run)
    io_option(run)
    run.set_defaults(func=run_handler)

    plot = subparsers.add_parser(
        "plot", help="plots from a saved run, or from a script's planned motion",
        description="Draw the figures of a run saved with `robolang run --out` (.npz or .csv), of "
                    "a setpoint export from `robolang dryrun -o` (.csv, .json, ROS .json, .npz), or, "
                    "for a .robot script, of its planned motion only (positions, velocities, tool "
                    "path) without simulating. Files are recognised by their content.")
    plot.add_argument("file", metavar="FILE",
                      help="saved run or dryrun export (.npz, .csv, .json) or script (.robot)")
    plot.add_argument("-o", "--output", metavar="DIR", default="plots", help="folder for the figures (default: plots)")
    include_option(plot)
    plot.set_defaults(func=plot_handler)


def _checked(args, robot):
    from runtime.motion.check import check_file

    checked = check_file(args.file, robot, include_path=tuple(args.include_path))
    if checked.diagnostics:
        sys.stderr.write(checked.render(color=use_color(sys.stderr)))
    return checked


def run_handler(args) -> int:
    import json

    robot = robot_or_report(args)
    if robot is None:
        return EXIT_USAGE
    to_stdout = args.out == "-"
    if args.out and not to_stdout and not args.out.lower().endswith((".csv", ".npz")):
        print(f"error: --out `{args.out}`: use a .csv or .npz file", file=sys.stderr)
        return EXIT_USAGE
    if not (args.tolerance > 0 and args.tolerance < float("inf")):
        print("error: --tolerance must be a positive number of mm", file=sys.stderr)
        return EXIT_USAGE
    problem = _unwritable(args.out, args.plots)
    if problem:  # say so before a long simulation, not after
        print(f"error: {problem}", file=sys.stderr)
        return EXIT_USAGE
    checked = _checked(args, robot)
    if checked.plan is not None and hasattr(args, "io"):
        ran = with_inputs(args, checked, robot)
        if ran is None:
            return EXIT_USAGE
        if ran is not checked:  # what the run with inputs found beyond the check (printed)
            from lang.render import render

            shown = {(d.code, d.primary.span, d.message) for d in checked.diagnostics}
            new = [d for d in ran.diagnostics if (d.code, d.primary.span, d.message) not in shown]
            if new:
                sys.stderr.write(render(new, ran.sources, color=use_color(sys.stderr), files=1))
        checked = ran
    if checked.plan is None:
        return exit_code(checked.diagnostics, strict=False) or EXIT_PROBLEMS
    try:
        from runtime.sim.simulator import SimOptions, simulate
    except ImportError as exc:
        print(f"error: the simulator is not available ({exc}); install robolang with its "
              "dependencies (pip install .)", file=sys.stderr)
        return EXIT_USAGE
    from runtime.report import RunSetup, report_json
    from runtime.summary import summarize

    from .progress import ProgressBar

    options = SimOptions(gravity=not args.no_gravity, feedforward=args.feedforward,
                         quantize=not args.no_quantize, in_position=not args.no_in_position)
    bar = ProgressBar(sys.stderr)
    try:
        record = simulate(checked.plan, robot, options, progress=bar, program=checked.result.program)
    except ValueError as exc:  # e.g. a robot file without the dynamics a simulation needs
        bar.close()
        print(f"error: cannot simulate: {exc}", file=sys.stderr)
        return EXIT_USAGE
    bar.close()
    report = record.report(args.tolerance / 1000)
    setup = RunSetup(record.script, robot.name, args.feedforward, not args.no_gravity,
                     not args.no_quantize, checked.plan.duration, checked.plan.period,
                     sum(w.seconds for w in record.waits))
    written = []
    try:
        if args.out:
            record.save(args.out)
        if args.plots:
            written = record.plot(args.plots, robot, report.tolerance)
    except OSError as exc:
        print(f"error: cannot write: {exc.strerror or exc} ({exc.filename})", file=sys.stderr)
        return EXIT_USAGE
    out = sys.stderr if to_stdout else sys.stdout  # stdout carries the run then
    if args.format == "json":
        document = {"simulated": setup.to_json(), **report_json(report)}
        document["cycle_time_s"] = summarize(checked.plan, checked.sources).cycle_time
        document["diagnostics"] = [d.to_json() for d in checked.diagnostics]
        document["plots"] = [str(p) for p in written]
        document["out"] = args.out
        out.write(json.dumps(document, indent=1) + "\n")
    else:
        out.write(report.render(setup))
        if args.out:
            out.write(f"saved the run to {'stdout' if to_stdout else args.out}\n")
        if written:
            out.write(f"wrote {len(written) // 2} figures (PNG and SVG) to {args.plots}\n")
    return EXIT_OK if report.passed else EXIT_PROBLEMS


def _unwritable(out: str | None, plots: str | None) -> str | None:
    """Why an output path cannot be written, checked up front."""
    from pathlib import Path

    if out and out != "-":
        target = Path(out)
        if target.is_dir():
            return f"--out {out} is a directory"
        if not (target.parent if str(target.parent) else Path(".")).is_dir():
            return f"--out {out}: the folder {target.parent} does not exist"
    if plots and Path(plots).exists() and not Path(plots).is_dir():
        return f"--plots {plots} is a file, not a folder"
    return None


DATA_SUFFIXES = (".npz", ".csv", ".json")


def _written_by_robolang(path: str) -> bool:
    """A data file to load rather than a script to check: by its name, or its first bytes
    (a zip archive, a JSON object, a CSV header) when the name says nothing."""
    from pathlib import Path

    target = Path(path)
    if not target.is_file():
        return False
    if target.suffix.lower() in DATA_SUFFIXES:
        return True
    if target.suffix.lower() == ".robot":
        return False
    try:
        with open(target, "rb") as handle:
            start = handle.read(8)
    except OSError:
        return False
    return start.startswith((b"PK\x03\x04", b"{", b"time_s,"))


def plot_handler(args) -> int:
    if args.output == "-":
        print("error: plot -o names a folder for the figures; `-` (stdout) cannot hold them", file=sys.stderr)
        return EXIT_USAGE
    robot = robot_or_report(args)
    if robot is None:
        return EXIT_USAGE
    from runtime.run_result import from_plan, load

    if _written_by_robolang(args.file):
        try:
            record = load(args.file)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_USAGE
    else:  # a script; a missing file of any name ends here too: E002, exit 1, as for check
        checked = _checked(args, robot)
        if checked.plan is None:
            return exit_code(checked.diagnostics, strict=False) or EXIT_PROBLEMS
        record = from_plan(checked.plan, checked.result.program)
    try:
        written = record.plot(args.output, robot)
    except OSError as exc:
        print(f"error: cannot write: {exc.strerror or exc} ({exc.filename})", file=sys.stderr)
        return EXIT_USAGE
    what = "the run" if record.simulated else "the planned motion"
    sys.stdout.write(f"wrote {len(written) // 2} figures (PNG and SVG) of {what} to {args.output}\n")
    return EXIT_OK
