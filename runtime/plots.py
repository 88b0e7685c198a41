"""Plots of a run, like the paper's Figures 4 and 5: expected in red, actual in blue.

matplotlib's object API on the Agg canvas (no pyplot, so no global figure state), imported only
when plotting. Every figure is written as PNG and SVG; axes in mm, degrees and seconds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

EXPECTED = dict(color="tab:red", linewidth=1.4, label="expected")
ACTUAL = dict(color="tab:blue", linewidth=1.0, label="actual")
FORMATS = ("png", "svg")


def _figure(rows: int = 1, height: float = 3.2, projection=None):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(9, height * rows), layout="constrained")
    FigureCanvasAgg(figure)
    if projection:
        return figure, [figure.add_subplot(1, 1, 1, projection=projection)]
    return figure, [figure.add_subplot(rows, 1, i + 1) for i in range(rows)]


def _save(figure, folder: Path, name: str) -> list[Path]:
    written = []
    for fmt in FORMATS:
        path = folder / f"{name}.{fmt}"
        figure.savefig(path, format=fmt, dpi=110)
        written.append(path)
    return written


def _line_spans(record):
    """(start time, end time, line) of each run of samples from one source line."""
    lines = record.line
    if lines.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(lines)) + 1
    starts = np.concatenate(([0], cuts))
    ends = np.concatenate((cuts, [lines.size])) - 1
    return [(record.time[a], record.time[b], int(lines[a])) for a, b in zip(starts, ends)]


def _mark_lines(axes, record) -> None:
    for k, (start, end, line) in enumerate(_line_spans(record)):
        if k % 2:
            axes.axvspan(start, end, color="0.93", zorder=0)
        if end - start > 0.02 * max(record.time[-1], 1e-9):
            axes.text(0.5 * (start + end), 1.0, f"L{line}", transform=axes.get_xaxis_transform(),
                      ha="center", va="bottom", fontsize=7, color="0.35")


def joint_figures(record) -> list:
    """A figure per joint, like the paper's Figure 4: angle and speed over time."""
    figures = []
    for k, name in enumerate(record.joint_names):
        figure, (position, velocity) = _figure(2, 2.6)
        position.plot(record.time, np.degrees(record.q_ref[:, k]), **EXPECTED)
        if record.simulated:
            position.plot(record.time, np.degrees(record.q[:, k]), **ACTUAL)
        position.set_ylabel("angle (deg)")
        position.set_title(f"joint {k + 1}: {name}")
        position.legend(loc="best", fontsize=8)
        velocity.plot(record.time, np.degrees(record.qd_ref[:, k]), **EXPECTED)
        if record.simulated and record.qd is not None:
            velocity.plot(record.time, np.degrees(record.qd[:, k]), **ACTUAL)
        velocity.set_ylabel("speed (deg/s)")
        velocity.set_xlabel("time (s)")
        for axes in (position, velocity):
            axes.grid(alpha=0.3)
        figures.append((f"joint_{k + 1}_{name}", figure))
    return figures


def _tips(record, geometry):
    from kinematics import tip_positions

    expected = tip_positions(geometry, record.q_ref) * 1000
    actual = tip_positions(geometry, record.q) * 1000 if record.simulated else None
    return expected, actual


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
    axes[0].set_title("tool tip")
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    figures = [("tool_xyz", figure)]

    figure, (space,) = _figure(1, 6.5, projection="3d")
    space.plot(expected[:, 0], expected[:, 1], expected[:, 2], **EXPECTED)
    if actual is not None:
        space.plot(actual[:, 0], actual[:, 1], actual[:, 2], **ACTUAL)
    space.set_xlabel("X (mm)")
    space.set_ylabel("Y (mm)")
    space.set_zlabel("Z (mm)")
    space.set_title("tool path")
    space.legend(loc="best", fontsize=8)
    figures.append(("tool_path_3d", figure))
    return figures


def error_figure(record, geometry, tolerance: float | None):
    """Tool-tip deviation over time, the moves marked by source line."""
    expected, actual = _tips(record, geometry)
    figure, (axes,) = _figure(1, 3.4)
    _mark_lines(axes, record)
    axes.plot(record.time, np.linalg.norm(actual - expected, axis=1), color="tab:blue", linewidth=1.0,
              label="tool-tip deviation")
    if tolerance is not None:
        axes.axhline(tolerance * 1000, color="tab:red", linestyle="--", linewidth=1.0,
                     label=f"tolerance {tolerance * 1000:.1f} mm")
    axes.set_xlabel("time (s)")
    axes.set_ylabel("deviation (mm)")
    axes.set_yscale("symlog", linthresh=0.01)
    axes.grid(alpha=0.3)
    axes.legend(loc="upper right", fontsize=8)
    return "tracking_error", figure


def gripper_figure(record):
    figure, (axes,) = _figure(1, 2.6)
    axes.plot(record.time, record.gripper_ref * 1000, **EXPECTED)
    if record.gripper is not None:
        axes.plot(record.time, record.gripper * 1000, **ACTUAL)
    axes.set_xlabel("time (s)")
    axes.set_ylabel("opening (mm)")
    axes.set_title("gripper")
    axes.grid(alpha=0.3)
    axes.legend(loc="best", fontsize=8)
    return "gripper", figure


def figures(record, robot, tolerance: float | None = None) -> list:
    """Every figure for a run as (name, Figure); planned-only records get no tracking error."""
    out = joint_figures(record) + tool_figures(record, robot.geometry)
    if record.simulated:
        out.append(error_figure(record, robot.geometry, tolerance))
    out.append(gripper_figure(record))
    return out


def plot_run(record, robot, folder, tolerance: float | None = None) -> list[Path]:
    """Write every figure of a run to `folder` as PNG and SVG; returns the files written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, figure in figures(record, robot, tolerance):
        written += _save(figure, folder, name)
    return written
