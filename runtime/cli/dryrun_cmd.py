"""`robolang dryrun`: check, plan and sample a script without moving anything."""

from __future__ import annotations

import sys

from .common import (EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE, exit_code, include_option, io_option,
                     robot_or_report, with_inputs,
                     use_color)


def register(subparsers) -> None:
    dry = subparsers.add_parser(
        "dryrun", help="timed joint setpoints and cycle time, without moving anything",
        description="Check a script, plan every move within the arm's limits and print a row per "
                    "executed command (line, duration, peak joint speed, tool speed) and the cycle "
                    "time. With -o, write the setpoints at the controller rate.")
    dry.add_argument("file", metavar="FILE", help="robolang script (.robot)")
    dry.add_argument("-o", "--output", metavar="OUT",
                     help="write setpoints to OUT: .csv, .json (ROS JointTrajectory with robolang's "
                          "extras) or .npz; `-` for stdout (CSV unless --output-format; the summary "
                          "then goes to stderr)")
    dry.add_argument("--output-format", choices=("csv", "json", "ros", "npz"), default=None,
                     help="format of OUT (default: from its extension); ros: exactly a ROS 2 "
                          "trajectory_msgs/JointTrajectory message as JSON, no robolang extras")
    dry.add_argument("--format", choices=("human", "json"), default="human",
                     help="how to print the summary and diagnostics (default: human)")
    include_option(dry)
    io_option(dry)
    dry.set_defaults(func=dryrun_handler)


def dryrun_handler(args) -> int:
    import json

    from runtime.export import export, format_for
    from runtime.motion.check import check_file
    from runtime.summary import render_summary, summarize, summary_json

    robot = robot_or_report(args)
    if robot is None:
        return EXIT_USAGE
    to_stdout = args.output == "-"
    if args.output and not to_stdout and args.output_format is None and format_for(args.output) is None:
        print(f"error: cannot tell the format of `{args.output}`: use .csv, .json or .npz, "
              "or --output-format", file=sys.stderr)
        return EXIT_USAGE
    checked = check_file(args.file, robot, include_path=tuple(args.include_path))
    if checked.plan is not None:
        ran = with_inputs(args, checked, robot)
        if ran is None:
            return EXIT_USAGE
        checked = ran
    if checked.diagnostics and args.format == "human":
        sys.stderr.write(checked.render(color=use_color(sys.stderr)))
    if checked.plan is None:
        if args.format == "json":
            sys.stdout.write(checked.render(format="json"))
        return exit_code(checked.diagnostics, strict=False) or EXIT_PROBLEMS
    summary = summarize(checked.plan, checked.sources)
    if args.output:
        try:
            export(args.output, checked.plan, checked.result.program, args.output_format)
        except OSError as exc:
            print(f"error: cannot write {args.output}: {exc.strerror or exc}", file=sys.stderr)
            return EXIT_USAGE
    out = sys.stderr if to_stdout else sys.stdout  # stdout carries the setpoints then
    if args.format == "json":
        document = summary_json(summary)
        document["diagnostics"] = [d.to_json() for d in checked.diagnostics]
        document["output"] = args.output
        out.write(json.dumps(document, indent=1) + "\n")
    else:
        out.write(render_summary(summary))
        if args.output:
            out.write(f"wrote {summary.setpoints:,} setpoints to {'stdout' if to_stdout else args.output}\n")
    return EXIT_OK
