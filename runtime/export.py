"""Writing setpoints to files other tools read: CSV, JSON, ROS JointTrajectory JSON, NumPy .npz.

Formats (documented in docs/dryrun.md):
- CSV: one row per setpoint, SI units: time_s, file, line, instruction, then per joint
  `<name>_rad`, `<name>_rad_s`, `<name>_rad_s2`, then gripper_m (finger opening).
- JSON: the shape of ROS `trajectory_msgs/JointTrajectory` plus a `robolang` object with the
  gripper opening and source (file, line) of every point.
- ROS: exactly a ROS 2 `trajectory_msgs/msg/JointTrajectory` as a message dictionary (header with
  stamp and frame_id, joint_names, points), no other key, so a message loader takes it as is.
- NPZ: arrays time, q, qd, qdd (N x 5), gripper, instruction, file, line; files; joint_names.
Every format names the file of each setpoint: a line number alone is ambiguous with INCLUDE.
Output is deterministic: the same script and robot give the same bytes (the zip entries of the
.npz carry a fixed date). CSV and JSON are streamed block by block; every format goes through
`open_output`, so a failed run never leaves a half-written file in place of a good one.
"""

from __future__ import annotations

import json
from itertools import chain
from pathlib import Path

import numpy as np

from .atomic import open_output
from .npz import write_npz as write_npz_arrays
from .provenance import provenance
from .row_cache import RowTexts
from .motion.setpoints import collect, iter_blocks

FORMATS = ("csv", "json", "ros", "npz")
ROS_FRAME = "base"  # header.frame_id; JointTrajectory points are joint space, the frame is nominal


def format_for(path: str) -> str | None:
    suffix = Path(path).suffix.lower().lstrip(".")
    return suffix if suffix in FORMATS and suffix != "ros" else None


def write_csv(handle, plan, program) -> None:
    """`%` formats per block (row templates repeated): the same text as `format(x, ".12g")` value
    by value (both are CPython's printf-style `g` conversion), at one call per block instead of
    one per value. The joint and gripper columns of a block that comes again (a REPEAT's next
    pass) are formatted once (`RowTexts`); time and source are formatted per row around them."""
    where = provenance(program)
    files = [csv_text(f) for f in where.files]
    names = plan.robot.joint_names
    header = (["time_s", "file", "line", "instruction"] + [f"{n}_rad" for n in names]
              + [f"{n}_rad_s" for n in names] + [f"{n}_rad_s2" for n in names] + ["gripper_m"])
    handle.write(",".join(header) + "\n")
    values = RowTexts(_csv_values(len(names)))
    for block in iter_blocks(plan):
        if not len(block):
            handle.write("\n")
            continue
        rest = values.rows(block.q, block.qd, block.qdd, block.gripper)
        index = block.instruction
        first = int(index[0])
        if (index == first).all():  # a block is one instruction: its source columns are constant
            source = f"{files[int(where.file[first])]},{int(where.line[first])},{first}".replace("%", "%%")
            row = "%.12g," + source + ",%s\n"
            handle.write(row * len(block) % tuple(chain.from_iterable(zip(block.time.tolist(), rest))))
            continue
        columns = [block.time.tolist(), [files[f] for f in where.file[index].tolist()],
                   where.line[index].tolist(), index.tolist(), rest]
        handle.write("%.12g,%s,%d,%d,%s\n" * len(block) % tuple(chain.from_iterable(zip(*columns))))


def _csv_values(dof: int):
    """The CSV text of the joint and gripper columns, one string per row."""
    row = ",".join(["%.12g"] * (3 * dof + 1))

    def render(arrays) -> list[str]:
        q, qd, qdd, gripper = arrays
        columns = np.concatenate((q, qd, qdd), axis=1).T.tolist() + [gripper.tolist()]
        return ("\n".join([row] * len(gripper)) % tuple(chain.from_iterable(zip(*columns)))).split("\n")
    return render


def csv_text(text: str) -> str:
    """A CSV field, quoted only when it must be."""
    if any(c in text for c in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text


def _point_template(dof: int) -> tuple[str, str]:
    """One JointTrajectoryPoint exactly as `json.dumps` writes its dictionary, with `%r` for the
    floats (json writes finite floats with float.__repr__) and `%d` for the stamp: the part
    up to the stamp's seconds, and the rest."""
    vector = "[" + ", ".join(["%r"] * dof) + "]"
    return ('{"positions": ' + vector + ', "velocities": ' + vector + ', "accelerations": ' + vector
            + ', "effort": [], "time_from_start": {"sec": ', '%d, "nanosec": %d}}')


def _point_values(template: str):
    """The text of each point up to its stamp, one string per row."""
    def render(arrays) -> list[str]:
        columns = np.concatenate(arrays, axis=1).T.tolist()
        return ("\n".join([template] * len(arrays[0])) % tuple(chain.from_iterable(zip(*columns)))).split("\n")
    return render


def _points_text(block, nanos_per_tick: int, stamp: str, values: RowTexts) -> str:
    """The block's points, comma-separated: `%` formats per block when every value is finite,
    the joint values of a block seen before formatted only once (`values`); otherwise
    `json.dumps` point by point (it spells NaN and Infinity its own way)."""
    seconds, nanos = np.divmod(block.tick.astype(np.int64) * nanos_per_tick, 1_000_000_000)
    if not all(np.isfinite(x).all() for x in (block.q, block.qd, block.qdd)):
        return ",".join(json.dumps({"positions": block.q[k].tolist(), "velocities": block.qd[k].tolist(),
                                    "accelerations": block.qdd[k].tolist(), "effort": [],
                                    "time_from_start": {"sec": int(seconds[k]), "nanosec": int(nanos[k])}})
                        for k in range(len(block)))
    heads = values.rows(block.q, block.qd, block.qdd)
    return ",".join(["%s" + stamp] * len(block)) % tuple(chain.from_iterable(
        zip(heads, seconds.tolist(), nanos.tolist())))


def _write_trajectory(handle, plan, on_block) -> None:
    """The JointTrajectory message, streamed; `on_block(block)` sees every block written."""
    head = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ROS_FRAME},
            "joint_names": list(plan.robot.joint_names)}
    handle.write(json.dumps(head)[:-1] + ', "points": [')
    nanos_per_tick = round(plan.period * 1e9)
    point, stamp = _point_template(plan.robot.dof)
    values = RowTexts(_point_values(point))
    first = True
    for block in iter_blocks(plan):
        on_block(block)
        if len(block):
            handle.write(("" if first else ",") + _points_text(block, nanos_per_tick, stamp, values))
            first = False
    handle.write("]")


def write_ros(handle, plan, program) -> None:
    """Exactly trajectory_msgs/msg/JointTrajectory; stamp 0 means "start when received" in ROS."""
    _write_trajectory(handle, plan, lambda block: None)
    handle.write("}\n")


def write_json(handle, plan, program) -> None:
    where = provenance(program)
    gripper, file, line = [], [], []

    def keep(block):
        files, lines = where.of(block.instruction)
        gripper.extend(block.gripper.tolist())
        file.extend(files.tolist())
        line.extend(lines.tolist())

    _write_trajectory(handle, plan, keep)
    handle.write(', "robolang": ')
    handle.write(json.dumps({"gripper_m": gripper, "files": list(where.files), "file": file, "line": line}))
    handle.write("}\n")


def write_npz(handle, plan, program) -> None:
    where = provenance(program)
    data = collect(plan)
    file, line = where.of(data.instruction)
    arrays = {"time": data.time, "q": data.q, "qd": data.qd, "qdd": data.qdd,
              "gripper": data.gripper, "instruction": data.instruction, "file": file, "line": line,
              "files": np.array(where.files),
              "joint_names": np.array(plan.robot.joint_names)}
    write_npz_arrays(handle, arrays)


WRITERS = {"npz": write_npz, "json": write_json, "ros": write_ros, "csv": write_csv}


def export(path: str, plan, program, fmt: str | None = None) -> str:
    """Write the plan's setpoints to `path` (see `open_output`); returns the format used."""
    fmt = fmt or format_for(path) or "csv"
    with open_output(path, binary=fmt == "npz") as handle:
        WRITERS[fmt](handle, plan, program)
    return fmt
