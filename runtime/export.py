"""Writing setpoints to files other tools read: CSV, ROS JointTrajectory JSON, NumPy .npz.

Formats (documented in docs/dryrun.md):
- CSV: one row per setpoint, SI units: time_s, file, line, instruction, then per joint
  `<name>_rad`, `<name>_rad_s`, `<name>_rad_s2`, then gripper_m (finger opening).
- JSON: the shape of ROS `trajectory_msgs/JointTrajectory` (joint_names; points with positions,
  velocities, accelerations, time_from_start {sec, nanosec}), plus a `robolang` object with the
  gripper opening and source line of every point.
- NPZ: arrays time, q, qd, qdd (N x 5), gripper, instruction, line; joint_names.
Output is deterministic: the same script and robot give the same bytes (the zip entries of the
.npz carry a fixed date). CSV and JSON are streamed block by block; every format is written to
a temporary file that replaces the target only when complete, so a failed run never leaves a
half-written file in place of a good one.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .atomic import replaced_atomically
from .npz import write_npz as write_npz_arrays
from .setpoints import collect, iter_blocks

FORMATS = ("csv", "json", "npz")


def format_for(path: str) -> str | None:
    suffix = Path(path).suffix.lower().lstrip(".")
    return suffix if suffix in FORMATS else None


def _lines(plan, program) -> tuple[np.ndarray, list[str]]:
    """Source line and file of every instruction, for the setpoints' provenance columns."""
    lines = np.array([i.origin.span.line for i in program.instructions] or [0], dtype=np.int64)
    files = [i.origin.span.file for i in program.instructions] or [""]
    return lines, files


def _number(x: float) -> str:
    return format(float(x), ".12g")


def write_csv(handle, plan, program) -> None:
    lines, files = _lines(plan, program)
    names = plan.robot.joint_names
    header = (["time_s", "file", "line", "instruction"] + [f"{n}_rad" for n in names]
              + [f"{n}_rad_s" for n in names] + [f"{n}_rad_s2" for n in names] + ["gripper_m"])
    handle.write(",".join(header) + "\n")
    for block in iter_blocks(plan):
        rows = []
        for k in range(len(block)):
            index = int(block.instruction[k])
            values = np.concatenate((block.q[k], block.qd[k], block.qdd[k]))
            rows.append(",".join([_number(block.time[k]), _csv_text(files[index]), str(lines[index]),
                                  str(index)] + [_number(v) for v in values]
                                 + [_number(block.gripper[k])]))
        handle.write("\n".join(rows) + "\n")


def _csv_text(text: str) -> str:
    if any(c in text for c in ',"\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def write_json(handle, plan, program) -> None:
    lines, files = _lines(plan, program)
    head = {"header": {"frame_id": "base"}, "joint_names": list(plan.robot.joint_names)}
    handle.write(json.dumps(head)[:-1] + ', "points": [')
    extras = []
    first = True
    for block in iter_blocks(plan):
        parts = []
        for k in range(len(block)):
            seconds, nanos = divmod(int(block.tick[k]) * round(plan.period * 1e9), 1_000_000_000)
            point = {"positions": block.q[k].tolist(), "velocities": block.qd[k].tolist(),
                     "accelerations": block.qdd[k].tolist(), "effort": [],
                     "time_from_start": {"sec": seconds, "nanosec": nanos}}
            parts.append(json.dumps(point))
            index = int(block.instruction[k])
            extras.append((float(block.gripper[k]), int(lines[index])))
        if parts:
            handle.write(("" if first else ",") + ",".join(parts))
            first = False
    handle.write('], "robolang": ')
    handle.write(json.dumps({"gripper_m": [g for g, _ in extras], "line": [n for _, n in extras],
                             "files": sorted(set(files))}))
    handle.write("}\n")


def write_npz(handle, plan, program) -> None:
    lines, _ = _lines(plan, program)
    data = collect(plan)
    arrays = {"time": data.time, "q": data.q, "qd": data.qd, "qdd": data.qdd,
              "gripper": data.gripper, "instruction": data.instruction,
              "line": lines[np.maximum(data.instruction, 0)],
              "joint_names": np.array(plan.robot.joint_names)}
    write_npz_arrays(handle, arrays)


def export(path: str, plan, program, fmt: str | None = None) -> str:
    """Write the plan's setpoints to `path` atomically; returns the format used."""
    fmt = fmt or format_for(path) or "csv"
    writer = {"npz": write_npz, "json": write_json, "csv": write_csv}[fmt]
    with replaced_atomically(path, binary=fmt == "npz") as handle:
        writer(handle, plan, program)
    return fmt
