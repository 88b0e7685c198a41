"""Plots of a run, like the paper's Figures 4 and 5: expected in red, actual in blue.

matplotlib's object API on the Agg canvas (no pyplot, so no global figure state), imported only
when plotting. Every figure is written as PNG and SVG; axes in mm, degrees and seconds; every
title names the script. With good tracking the actual line hides the expected one, so simulated
runs also get the error itself (actual - expected) per joint.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pathlib import Path

import numpy as np

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

EXPECTED = dict(color="tab:red", linewidth=1.4, label="expected")
ACTUAL = dict(color="tab:blue", linewidth=1.0, label="actual")
ERROR = dict(color="tab:purple", linewidth=1.0, label="actual - expected")
FORMATS = ("png", "svg")
WIDTH_IN = 9.0
LABEL_POINTS = 7  # font size of the source-line labels
LABEL_ROWS = 2  # rows the labels may stagger into before one is left out
MIN_HALF_SPAN_MM = 5.0  # the 3D path's cube is at least this big: a still tip is not magnified


def _figure(rows: int = 1, height: float = 3.2, projection=None):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(WIDTH_IN, height * rows), layout="constrained")
    FigureCanvasAgg(figure)
    if projection:
        return figure, [figure.add_subplot(1, 1, 1, projection=projection)]
    axes = [figure.add_subplot(rows, 1, 1)]
    axes += [figure.add_subplot(rows, 1, i + 1, sharex=axes[0]) for i in range(1, rows)]
    return figure, axes


def _save(figure, folder: Path, name: str) -> list[Path]:
    written = []
    for fmt in FORMATS:
        path = folder / f"{name}.{fmt}"
        figure.savefig(path, format=fmt, dpi=110)
        written.append(path)
    return written


def _title(record, what: str) -> str:
    kind = "simulated run" if record.simulated else "planned motion"
    return f"{record.script or 'robolang'} ({kind}): {what}"


def _line_spans(record):
    """(start time, end time, first sample) of each run of samples from one source line."""
    lines = record.line
    if lines.size == 0:
        return []
    key = lines if record.file is None else lines * (len(record.files) + 1) + record.file
    cuts = np.flatnonzero(np.diff(key)) + 1
    starts = np.concatenate(([0], cuts))
    ends = np.concatenate((cuts, [lines.size])) - 1
    return [(record.time[a], record.time[b], int(a)) for a, b in zip(starts, ends)]


def _label_width(text: str, axes) -> float:
    """A label's width as a fraction of the axes' width: 0.62 em per character (DejaVu Sans'
    widest digits and letters are about that), plus a little room between labels."""
    width_points = axes.get_position().width * axes.figure.get_figwidth() * 72
    return (0.62 * LABEL_POINTS * len(text) + 4) / max(width_points, 1.0)


def _mark_lines(axes, record) -> None:
    """Grey every other move; label each with its source, in up to LABEL_ROWS staggered rows so
    that no two labels overlap (a label with no room is left out; the bands still show)."""
    spans = _line_spans(record)
    known = bool(record.line.size) and bool(np.any(record.line > 0))
    duration = max(float(record.time[-1] - record.time[0]), 1e-9) if record.time.size else 1.0
    occupied: list[list[tuple[float, float]]] = [[] for _ in range(LABEL_ROWS)]  # per row, (left, right) in axes fraction
    axes.figure.canvas.draw()  # the layout decides the axes' width, which the labels depend on
    for k, (start, end, sample) in enumerate(spans):
        if k % 2:
            axes.axvspan(start, end, color="0.93", zorder=0)
        if not known:
            continue
        text = record.source_of(sample)
        centre = (0.5 * (start + end) - record.time[0]) / duration
        half = 0.5 * _label_width(text, axes)
        # a label at either end of the axis is moved inside it, as long as it stays over its move
        centre = min(max(centre, half), 1.0 - half)
        if not (start - record.time[0]) / duration <= centre <= (end - record.time[0]) / duration:
            centre = (0.5 * (start + end) - record.time[0]) / duration  # cannot: leave it out below
        left, right = centre - half, centre + half
        for row, taken in enumerate(occupied):
            if left >= 0 and right <= 1 and all(right <= a or left >= b for a, b in taken):
                taken.append((left, right))
                axes.text(record.time[0] + centre * duration, 1.0 + 0.07 * row, text,
                          transform=axes.get_xaxis_transform(), ha="center", va="bottom",
                          fontsize=LABEL_POINTS, color="0.35", gid="source-label")
                break


BLEND = dict(color="tab:orange", alpha=0.18, zorder=0, linewidth=0)


def _blend_rows(record) -> list[tuple[int, int]]:
    """(first, last) row of each blend of the run's plan (fly-by zones), [] without a plan."""
    plan = getattr(record, "plan", None)
    out = []
    for blend in getattr(plan, "blends", ()):
        first, last = record.row_of(blend.start_tick), record.row_of(blend.end_tick)
        if 0 <= first < last < len(record):
            out.append((first, last))
    return out


def _shade_blends(axes, record) -> None:
    """Orange bands where the plan flies by a zone (a blend between two moves)."""
    for k, (first, last) in enumerate(_blend_rows(record)):
        axes.axvspan(record.time[first], record.time[last], label="blend (zone)" if k == 0 else None,
                     **BLEND)


def joint_figures(record) -> list:
    """A figure per joint, like the paper's Figure 4: angle and speed over time, and for a
    simulated run the tracking error, which the two lines above cannot show when it is small."""
    figures = []
    rows = 3 if record.simulated else 2
    for k, name in enumerate(record.joint_names):
        figure, axes = _figure(rows, 2.6)
        position, velocity = axes[0], axes[1]
        position.plot(record.time, np.degrees(record.q_ref[:, k]), **EXPECTED)
        if record.simulated:
            position.plot(record.time, np.degrees(record.q[:, k]), **ACTUAL)
        position.set_ylabel("angle (deg)")
        position.set_title(_title(record, f"joint {k + 1}, {name}"))
        position.legend(loc="best", fontsize=8)
        velocity.plot(record.time, np.degrees(record.qd_ref[:, k]), **EXPECTED)
        if record.simulated and record.qd is not None:
            velocity.plot(record.time, np.degrees(record.qd[:, k]), **ACTUAL)
        velocity.set_ylabel("speed (deg/s)")
        if record.simulated:
            error = axes[2]
            error.plot(record.time, np.degrees(record.q[:, k] - record.q_ref[:, k]), **ERROR)
            error.axhline(0, color="0.5", linewidth=0.6)
            error.set_ylabel("error (deg)")
            error.legend(loc="best", fontsize=8)
        axes[-1].set_xlabel("time (s)")
        for axis in axes:
            axis.grid(alpha=0.3)
            _shade_blends(axis, record)
        if _blend_rows(record):
            position.legend(loc="best", fontsize=8)
        figures.append((f"joint_{k + 1}_{name}", figure))
    return figures


def _tips(record, geometry):
    from kinematics import tip_positions

    expected = tip_positions(geometry, record.q_ref) * 1000
    actual = tip_positions(geometry, record.q) * 1000 if record.simulated else None
    return expected, actual


def equal_cube(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and half side of a cube around `points` (mm): one scale on all three axes, so a
    circle stays round and a flat path stays flat (never blown up to fill an axis)."""
    finite = points[np.all(np.isfinite(points), axis=1)]
    if finite.size == 0:
        return np.zeros(3), MIN_HALF_SPAN_MM
    low, high = finite.min(axis=0), finite.max(axis=0)
    return 0.5 * (low + high), max(0.5 * float(np.max(high - low)) * 1.05, MIN_HALF_SPAN_MM)


def tool_figures(record, geometry) -> list:
    """X, Y, Z of the tool tip over time (the paper's Figure 5), and the 3D tool path."""
    expected, actual = _tips(record, geometry)
    figure, axes = _figure(3, 2.4)
    for k, (axis, name) in enumerate(zip(axes, "XYZ")):
        axis.plot(record.time, expected[:, k], **EXPECTED)
        if actual is not None:
            axis.plot(record.time, actual[:, k], **ACTUAL)
        axis.set_ylabel(f"{name} (mm)")
        axis.grid(alpha=0.3)
        _shade_blends(axis, record)
    axes[0].set_title(_title(record, "tool tip"))
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    figures = [("tool_xyz", figure)]

    figure, (space,) = _figure(1, 6.5, projection="3d")
    space.plot(expected[:, 0], expected[:, 1], expected[:, 2], **EXPECTED)
    if actual is not None:
        space.plot(actual[:, 0], actual[:, 1], actual[:, 2], **ACTUAL)
    for k, (first, last) in enumerate(_blend_rows(record)):
        part = expected[first:last + 1]
        space.plot(part[:, 0], part[:, 1], part[:, 2], color="tab:orange", linewidth=3.0,
                   label="blend (zone)" if k == 0 else None)
    centre, half = equal_cube(expected if actual is None else np.vstack((expected, actual)))
    space.set_xlim(centre[0] - half, centre[0] + half)
    space.set_ylim(centre[1] - half, centre[1] + half)
    space.set_zlim(centre[2] - half, centre[2] + half)
    space.set_box_aspect((1, 1, 1))
    space.set_xlabel("X (mm)")
    space.set_ylabel("Y (mm)")
    space.set_zlabel("Z (mm)")
    space.set_title(_title(record, "tool path (equal scales)"))
    space.legend(loc="best", fontsize=8)
    figures.append(("tool_path_3d", figure))
    return figures


def error_figure(record, geometry, tolerance: float | None):
    """Tool-tip deviation over time, the moves marked by source line; below, each joint's error."""
    expected, actual = _tips(record, geometry)
    figure, (axes, joints) = _figure(2, 3.2)
    axes.plot(record.time, np.linalg.norm(actual - expected, axis=1), color="tab:blue", linewidth=1.0,
              label="tool-tip deviation")
    if tolerance is not None:
        axes.axhline(tolerance * 1000, color="tab:red", linestyle="--", linewidth=1.0,
                     label=f"tolerance {tolerance * 1000:.1f} mm")
    axes.set_ylabel("deviation (mm)")
    axes.set_yscale("symlog", linthresh=0.01)
    axes.grid(alpha=0.3)
    axes.legend(loc="upper right", fontsize=8)
    axes.set_title(_title(record, "tracking error"), pad=26)
    for k, name in enumerate(record.joint_names):
        joints.plot(record.time, np.degrees(record.q[:, k] - record.q_ref[:, k]), linewidth=0.9, label=name)
    joints.axhline(0, color="0.5", linewidth=0.6)
    joints.set_ylabel("joint error (deg)")
    joints.set_xlabel("time (s)")
    joints.grid(alpha=0.3)
    joints.legend(loc="upper right", fontsize=8, ncols=len(record.joint_names))
    _mark_lines(axes, record)
    return "tracking_error", figure


def gripper_figure(record):
    figure, (axes,) = _figure(1, 2.6)
    axes.plot(record.time, record.gripper_ref * 1000, **EXPECTED)
    if record.gripper is not None:
        axes.plot(record.time, record.gripper * 1000, **ACTUAL)
    axes.set_xlabel("time (s)")
    axes.set_ylabel("opening (mm)")
    axes.set_title(_title(record, "gripper"))
    axes.grid(alpha=0.3)
    axes.legend(loc="best", fontsize=8)
    return "gripper", figure


WAIT_COLORS = {"met": "tab:green", "timeout": "tab:red", "assumed": "0.55", "": "tab:blue"}


def _io_lanes(io) -> list[tuple[str, int, str | None]]:
    """(kind, channel, name) per lane: outputs first, then the inputs waited on."""
    lanes: list[tuple[str, int, str | None]] = []
    for channel in io.output_channels:
        name = next((e.name for e in io.outputs if e.channel == channel and e.name), None)
        lanes.append(("OUT", channel, name))
    for channel in io.input_channels:
        name = next((w.name for w in io.waits if w.channel == channel and w.name), None)
        lanes.append(("IN", channel, name))
    return lanes


def io_figure(record):
    """The gripper plot of a program with I/O: the opening on top, then one lane per signal,
    outputs as steps and each wait as a span shaded by how it ended (met, timeout, or assumed
    by a dry run without inputs: a mark, since it held no time)."""
    from matplotlib.patches import Patch

    from .io_trace import signal

    io = record.io
    lanes = _io_lanes(io)
    end = float(record.time[-1]) if record.time.size else 0.0
    figure, (grip, axes) = _figure(2, 1.0)
    figure.set_figheight(2.4 + 0.42 * len(lanes))
    grip.plot(record.time, record.gripper_ref * 1000 if record.gripper_ref is not None
              else np.zeros_like(record.time), **EXPECTED)
    if record.gripper is not None:
        grip.plot(record.time, record.gripper * 1000, **ACTUAL)
    grip.set_ylabel("gripper (mm)")
    grip.set_title(_title(record, "gripper and digital I/O"), pad=26)
    grip.grid(alpha=0.3)
    grip.legend(loc="best", fontsize=8)
    lane_of = {(kind, channel): k for k, (kind, channel, _) in enumerate(lanes)}
    for (kind, channel), k in lane_of.items():
        axes.axhline(k + 0.3, color="0.85", linewidth=0.6, zorder=0)  # the lane's OFF level
        if kind != "OUT":
            continue
        events = [e for e in io.outputs if e.channel == channel]
        times = [0.0] + [e.tick * io.period for e in events] + [end]
        values = [0] + [int(e.on) for e in events]
        axes.step(times, [k + 0.3 - 0.6 * v for v in values + values[-1:]], where="post",
                  color="tab:orange", linewidth=1.4)
    seen = set()
    for w in io.waits:
        k = lane_of[("IN", w.channel)]
        start, seconds = w.start_tick * io.period, w.ticks * io.period
        color = WAIT_COLORS.get(w.outcome, "tab:blue")
        seen.add(w.outcome)
        if seconds > 0:
            axes.axvspan(start, start + seconds, ymin=0, ymax=1, color=color, alpha=0.12, zorder=0)
            axes.broken_barh([(start, seconds)], (k - 0.3, 0.6), color=color, alpha=0.75)
            axes.text(start + seconds / 2, k, f"{seconds:.2f} s {w.outcome}".strip(),
                      fontsize=7, ha="center", va="center", color="white")
        else:
            axes.plot([start], [k], marker="|", markersize=14, color=color, linestyle="")
            axes.text(start, k, f" {w.outcome or 'held'}", fontsize=7, color="0.35",
                      va="center", ha="left")
    axes.set_yticks(range(len(lanes)))
    axes.set_yticklabels([signal(kind, channel, None, name) for kind, channel, name in lanes],
                         fontsize=8)
    axes.set_ylim(len(lanes) - 0.5, -0.5)  # the first lane on top
    axes.set_xlim(grip.get_xlim())
    axes.set_xlabel("time (s)")
    axes.grid(alpha=0.3, axis="x")
    handles = [Patch(color="tab:orange", label="output (up: ON)")]
    handles += [Patch(color=WAIT_COLORS[o], alpha=0.75, label=f"wait {o or 'held'}"
                      + (" (no input source: 0 s)" if o == "assumed" else ""))
                for o in ("met", "timeout", "assumed", "") if o in seen]
    axes.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7,
                frameon=False)
    _mark_lines(grip, record)
    return "io_timeline", figure


def figures(record, robot: RobotModel, tolerance: float | None = None) -> list:
    """Every figure for a run as (name, Figure); planned-only records get no tracking error, and
    a file without the gripper (the ROS message shape) no gripper figure. A program with digital
    I/O gets the I/O timeline in place of the gripper figure (the gripper is its top panel)."""
    out = joint_figures(record) + tool_figures(record, robot.geometry)
    if record.simulated:
        out.append(error_figure(record, robot.geometry, tolerance))
    if getattr(record, "io", None) is not None:
        out.append(io_figure(record))
    elif record.gripper_ref is not None:
        out.append(gripper_figure(record))
    return out


def plot_run(record, robot: RobotModel, folder, tolerance: float | None = None) -> list[Path]:
    """Write every figure of a run to `folder` as PNG and SVG; returns the files written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, figure in figures(record, robot, tolerance):
        written += _save(figure, folder, name)
    return written
