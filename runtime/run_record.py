"""A run as plain arrays: what was planned and, if simulated, what the arm did.

The one shape the tracking report, the plots and `robolang plot` read, whether it comes from a
simulation, from a plan alone (planned motion only), or from a file saved with `robolang run
--out`. Saved runs are .npz (every array) or .csv (one row per sample, SI units).
"""

from __future__ import annotations

import csv
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import replaced_atomically
from .npz import write_npz


@dataclass(frozen=True, eq=False)
class RunRecord:
    joint_names: tuple[str, ...]
    time: np.ndarray  # (N,) s
    q_ref: np.ndarray  # (N, 5) rad, the setpoints
    qd_ref: np.ndarray  # (N, 5) rad/s
    line: np.ndarray  # (N,) source line of each sample's instruction
    gripper_ref: np.ndarray  # (N,) m
    q: np.ndarray | None = None  # (N, 5) measured joints; None for a planned-only record
    qd: np.ndarray | None = None
    torque: np.ndarray | None = None  # (N, 5) N·m
    gripper: np.ndarray | None = None  # (N,) m

    @property
    def simulated(self) -> bool:
        return self.q is not None


def from_plan(plan, program) -> RunRecord:
    """The planned motion only (no simulation), for plots straight from a script."""
    from .setpoints import collect

    data = collect(plan)
    lines = np.array([i.origin.span.line for i in program.instructions] or [0])
    return RunRecord(plan.robot.joint_names, data.time, data.q, data.qd,
                     lines[np.maximum(data.instruction, 0)], data.gripper)


def from_simulation(run, program, joint_names) -> RunRecord:
    lines = np.array([i.origin.span.line for i in program.instructions] or [0])
    return RunRecord(tuple(joint_names), run.time, run.q_ref, run.qd_ref,
                     lines[np.maximum(run.instruction, 0)], run.gripper_ref,
                     run.q, run.qd, run.torque, run.gripper)


_ARRAYS = ("time", "q_ref", "qd_ref", "line", "gripper_ref", "q", "qd", "torque", "gripper")


def save(record: RunRecord, path: str) -> None:
    """Write atomically (a temporary file replaces `path` only when complete)."""
    binary = Path(path).suffix.lower() == ".npz"
    with replaced_atomically(path, binary=binary) as handle:
        (_write_npz if binary else _write_csv)(handle, record)


def _write_npz(handle, record: RunRecord) -> None:
    arrays = {name: getattr(record, name) for name in _ARRAYS if getattr(record, name) is not None}
    arrays["joint_names"] = np.array(record.joint_names)
    write_npz(handle, arrays)


def _columns(record: RunRecord) -> list[tuple[str, np.ndarray]]:
    cols = [("time_s", record.time), ("line", record.line)]
    groups = [("ref_rad", record.q_ref), ("ref_rad_s", record.qd_ref), ("rad", record.q),
              ("rad_s", record.qd), ("torque_nm", record.torque)]
    for suffix, values in groups:
        if values is not None:
            cols += [(f"{n}_{suffix}", values[:, k]) for k, n in enumerate(record.joint_names)]
    cols.append(("gripper_ref_m", record.gripper_ref))
    if record.gripper is not None:
        cols.append(("gripper_m", record.gripper))
    return cols


def _write_csv(handle, record: RunRecord) -> None:
    columns = _columns(record)
    handle.write(",".join(name for name, _ in columns) + "\n")
    table = np.column_stack([values for _, values in columns])
    for row in table:
        handle.write(",".join(format(float(v), ".12g") for v in row) + "\n")


def load(path: str) -> RunRecord:
    """Read a run saved by `save`; raises ValueError with what is wrong for any other file."""
    target = Path(path)
    if target.suffix.lower() == ".npz":
        try:
            with np.load(target, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, zipfile.BadZipFile, ValueError, EOFError) as exc:
            reason = "not a .npz archive" if "pickle" in str(exc) else exc
            raise ValueError(f"{path}: not a saved robolang run ({reason})") from None
        missing = [k for k in ("time", "q_ref", "qd_ref", "line", "gripper_ref", "joint_names") if k not in arrays]
        if missing:
            raise ValueError(f"{path}: not a saved robolang run (missing {', '.join(missing)})")
        names = tuple(str(n) for n in arrays.pop("joint_names"))
        return RunRecord(names, **{k: arrays.get(k) for k in _ARRAYS})
    try:
        with open(target, encoding="utf-8", newline="") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read ({exc})") from None
    if len(rows) < 2 or rows[0][:2] != ["time_s", "line"]:
        raise ValueError(f"{path}: not a saved robolang run (expected columns time_s, line, ...)")
    header = rows[0]
    try:
        table = np.array([[float(v) for v in r] for r in rows[1:]])
    except ValueError as exc:
        raise ValueError(f"{path}: not a saved robolang run ({exc})") from None
    names = tuple(h[:-len("_ref_rad")] for h in header if h.endswith("_ref_rad"))

    def group(suffix):
        idx = [header.index(f"{n}_{suffix}") for n in names if f"{n}_{suffix}" in header]
        return table[:, idx] if len(idx) == len(names) and idx else None

    def column(name):
        return table[:, header.index(name)] if name in header else None

    return RunRecord(names, table[:, 0], group("ref_rad"), group("ref_rad_s"),
                     table[:, 1].astype(int), column("gripper_ref_m"), group("rad"), group("rad_s"),
                     group("torque_nm"), column("gripper_m"))
