"""Writing setpoints to files other tools read: CSV, JSON, ROS JointTrajectory JSON, NumPy .npz.

Formats (documented in docs/dryrun.md):
- CSV: one row per setpoint, SI units: time_s, file, line, instruction, then per joint
  `<name>_rad`, `<name>_rad_s`, `<name>_rad_s2`, then gripper_m (finger opening).
- JSON: the shape of ROS `trajectory_msgs/JointTrajectory` plus a `robolang` object with the
  gripper opening and source (file, line) of every point.
- ROS: exactly a ROS 2 `trajectory_msgs/msg/JointTrajectory` as a message dictionary (header with
  stamp and frame_id, joint_names, points), no other key, so a message loader takes it as is.
- NPZ: arrays time, q, qd, qdd (N x 5), gripper, instruction, file, line; files; joint_names;
  with fly-by zones also `blend` (1 at the setpoints inside a blend), and the JSON's `robolang`
  object a `blends` list (ticks, lines, zone). Setpoints through a blend carry the line of the
  move whose zone it is, in every format.
- Programs with digital I/O (SET, WAIT) also get, and only they (so every other export keeps
  its bytes): CSV columns `out_<n>` (0/1 per output used) and `wait_in` (the input a sample
  waits on, 0 if none); a JSON `robolang.io` section (each output change and each wait with
  its start, hold, outcome and source); NPZ arrays out_channels, out, wait_in, set_*, wait_*.
  The ROS message has no place for I/O: it stays exactly a JointTrajectory.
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
from .io_trace import IoTrace, io_trace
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
    io = io_trace(plan)
    header = (["time_s", "file", "line", "instruction"] + [f"{n}_rad" for n in names]
              + [f"{n}_rad_s" for n in names] + [f"{n}_rad_s2" for n in names] + ["gripper_m"]
              + _io_header(io))
    handle.write(",".join(header) + "\n")
    values = RowTexts(_csv_values(len(names)))
    for block in iter_blocks(plan):
        if not len(block):
            handle.write("\n")
            continue
        rest = values.rows(block.q, block.qd, block.qdd, block.gripper)
        index = block.instruction
        if io is not None:  # the I/O columns after the cached joint text (programs with I/O only)
            rest = [r + t for r, t in zip(rest, _io_texts(io, block))]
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


def _io_header(io: IoTrace | None) -> list[str]:
    return [] if io is None else [f"out_{c}" for c in io.output_channels] + ["wait_in"]


def _io_texts(io: IoTrace, block) -> list[str]:
    """Each row's I/O columns as CSV text (",0,1,3"), after the joint and gripper columns."""
    return ["".join(",%d" % v for v in row) for row in zip(*_io_columns(io, block))]


def _io_columns(io: IoTrace | None, block) -> list[list[int]]:
    if io is None:
        return []
    return io.output_states(block.tick).T.tolist() + [io.waiting_on(block.instruction).tolist()]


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
    extras: dict[str, object] = {"gripper_m": gripper, "files": list(where.files), "file": file, "line": line}
    io = io_trace(plan)
    if io is not None:
        extras["io"] = io.to_json(where)
    if plan.blends:  # only with zones, so a program without stays byte for byte as it was
        extras["blends"] = blend_table(plan, where)
    handle.write(json.dumps(extras))
    handle.write("}\n")


def blend_table(plan, where) -> list[dict]:
    """Each blend: the setpoints it spans (ticks, both ends included) and the lines it joins."""
    out = []
    for blend in plan.blends:
        files, lines = where.of(np.array([blend.index, blend.next_index]))
        out.append({"first_tick": blend.start_tick, "last_tick": blend.end_tick,
                    "file": int(files[0]), "line": int(lines[0]), "next_line": int(lines[1]),
                    "moves": " -> ".join(blend.kinds), "zone_m": blend.used})
    return out


def blend_mask(plan, n: int) -> np.ndarray:
    """(n,) 1 at every setpoint inside a blend (after its first tick, up to its last), else 0."""
    mask = np.zeros(n, dtype=np.int8)
    for blend in plan.blends:
        mask[blend.start_tick + 1:blend.end_tick + 1] = 1
    return mask


def write_npz(handle, plan, program) -> None:
    where = provenance(program)
    data = collect(plan)
    file, line = where.of(data.instruction)
    arrays = {"time": data.time, "q": data.q, "qd": data.qd, "qdd": data.qdd,
              "gripper": data.gripper, "instruction": data.instruction, "file": file, "line": line,
              "files": np.array(where.files),
              "joint_names": np.array(plan.robot.joint_names)}
    io = io_trace(plan)
    if io is not None:
        arrays.update(_io_arrays(io, data))
    if plan.blends:  # only with zones (see write_json)
        arrays["blend"] = blend_mask(plan, data.time.size)
    write_npz_arrays(handle, arrays)


def _io_arrays(io: IoTrace, data) -> dict[str, np.ndarray]:
    """The I/O of a program in arrays: per sample, and one row per output change and wait."""
    return {"out_channels": np.array(io.output_channels, dtype=np.int64),
            "out": io.output_states(data.tick), "wait_in": io.waiting_on(data.instruction),
            **io.event_arrays()}


WRITERS = {"npz": write_npz, "json": write_json, "ros": write_ros, "csv": write_csv}


def export(path: str, plan, program, fmt: str | None = None) -> str:
    """Write the plan's setpoints to `path` (see `open_output`); returns the format used."""
    fmt = fmt or format_for(path) or "csv"
    with open_output(path, binary=fmt == "npz") as handle:
        WRITERS[fmt](handle, plan, program)
    return fmt
