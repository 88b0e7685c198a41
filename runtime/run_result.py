"""One run result: what was planned and, if simulated, what the arm did, as plain arrays.

`runtime.sim.simulate` returns it, `from_plan` makes one of the planned motion alone, and `load`
reads one back from any file robolang wrote: a run saved with `robolang run --out` (.npz with
every array, or .csv with one row per sample, SI units), or a dry-run export (`robolang dryrun
-o`: .csv, .json, ROS .json or .npz), which holds the planned motion only. Files are recognised
by their content, not their name. Like python-control's response objects, the result carries
its own `.report()`, `.plot(folder)` and `.save(path)`, so a notebook needs no other import.
"""

from __future__ import annotations

import csv
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np

from .atomic import open_output
from .npz import write_npz
from .provenance import provenance

if TYPE_CHECKING:
    from kinematics import RobotModel

    from .report import TrackingReport


@dataclass(frozen=True, eq=False)
class RunResult:
    joint_names: tuple[str, ...]
    time: np.ndarray  # (N,) s; row k is time k·period
    q_ref: np.ndarray  # (N, 5) rad, the setpoints
    qd_ref: np.ndarray  # (N, 5) rad/s
    line: np.ndarray  # (N,) source line of each sample's instruction (0: unknown)
    gripper_ref: np.ndarray | None  # (N,) m; None when the file did not carry it (ROS shape)
    q: np.ndarray | None = None  # (N, 5) measured joints; None for a planned-only result
    qd: np.ndarray | None = None
    torque: np.ndarray | None = None  # (N, 5) N·m, mean over the period that ends at row k
    gripper: np.ndarray | None = None  # (N,) m
    files: tuple[str, ...] = ()  # source files, the main script first
    file: np.ndarray | None = None  # (N,) index into `files` of each sample's source
    script: str = ""  # what the run is of, for titles: the main script (or the file read)
    instruction: np.ndarray | None = None  # (N,) index into the program's instructions (not saved)
    plan: object | None = field(default=None, repr=False)  # the runtime Plan it came from (not saved)
    robot: RobotModel | None = field(default=None, repr=False)  # the arm it ran on (not saved)
    #: In-position waits at FINE stops (runtime.sim.simulator.FineWait), in time order (not saved)
    waits: tuple = field(default=(), repr=False)

    def row_of(self, plan_tick: int, after_wait: bool = False) -> int:
        """The row of the plan's setpoint `plan_tick` in this run (waits insert rows); with
        `after_wait`, the row where the next instruction begins after a wait at that setpoint."""
        rows = sum(w.ticks for w in self.waits
                   if w.plan_tick < plan_tick or (after_wait and w.plan_tick == plan_tick))
        return plan_tick + rows

    @property
    def simulated(self) -> bool:
        return self.q is not None

    def __len__(self) -> int:
        return int(self.time.size)

    def source_of(self, k: int) -> str:
        """`file:line` of sample k (just `Lline` when the run has one file)."""
        if self.file is None or len(self.files) < 2:
            return f"L{int(self.line[k])}"
        return f"{Path(self.files[int(self.file[k])]).name}:{int(self.line[k])}"

    def report(self, tolerance: float | None = None) -> TrackingReport:
        """How well the arm tracked the plan (runtime.report); `tolerance` in m, by default the
        paper's 32.5 mm. Needs a simulated result that still knows its plan and robot."""
        from .report import DEFAULT_TOLERANCE, tracking_report

        if not self.simulated or self.plan is None or self.robot is None:
            raise ValueError("a tracking report needs a simulated run with its plan and robot "
                             "(a loaded or planned-only result has neither)")
        return tracking_report(self, self.plan, self.robot,
                               DEFAULT_TOLERANCE if tolerance is None else tolerance)

    def plot(self, folder: str | Path, robot: RobotModel | None = None,
             tolerance: float | None = None) -> list[Path]:
        """Write the figures (PNG and SVG) to `folder`; returns the files written. `robot`:
        the arm for forward kinematics, by default the one the run was on (else the built-in)."""
        from .plots import plot_run

        if robot is None:
            from kinematics import default_robot

            robot = self.robot or default_robot()
        return plot_run(self, robot, folder, tolerance)

    def save(self, path: str | Path) -> None:
        """Write atomically (.npz: every array; else CSV; `-`: CSV on stdout)."""
        path = str(path)
        binary = Path(path).suffix.lower() == ".npz"
        with open_output(path, binary=binary) as handle:
            (_write_npz if binary else _write_csv)(handle, self)


def _sources(plan, program, instruction: np.ndarray) -> dict:
    """Each sample's file and line; without the program, its instructions are the plan's."""
    if program is None:
        # one instruction per index (a blend is a second segment of its move's instruction)
        ordered = {s.index: s.instruction for s in plan.segments}
        program = SimpleNamespace(files=(), instructions=[ordered[k] for k in sorted(ordered)])
    where = provenance(program)
    file, line = where.of(instruction)
    return {"files": where.files, "file": file, "line": line, "script": where.files[0]}


def from_plan(plan, program=None) -> RunResult:
    """The planned motion only (no simulation), for plots straight from a script."""
    from .motion.setpoints import collect

    data = collect(plan)
    return RunResult(plan.robot.joint_names, data.time, data.q, data.qd, gripper_ref=data.gripper,
                     instruction=data.instruction, plan=plan, robot=plan.robot,
                     **_sources(plan, program, data.instruction))


def from_arrays(plan, robot: RobotModel, program, arrays: dict[str, np.ndarray],
                waits: tuple = ()) -> RunResult:
    """A simulated result from the simulator's arrays (time, q_ref, qd_ref, q, qd, torque,
    gripper_ref, gripper, instruction), with each sample's source and the in-position waits."""
    return RunResult(tuple(robot.joint_names), plan=plan, robot=robot, **arrays, waits=waits,
                     **_sources(plan, program, arrays["instruction"]))


_ARRAYS = ("time", "q_ref", "qd_ref", "line", "gripper_ref", "q", "qd", "torque", "gripper", "file")


def _write_npz(handle, record: RunResult) -> None:
    arrays = {name: getattr(record, name) for name in _ARRAYS if getattr(record, name) is not None}
    arrays["joint_names"] = np.array(record.joint_names)
    arrays["files"] = np.array(record.files or ("",))
    write_npz(handle, arrays)


def _columns(record: RunResult) -> list[tuple[str, np.ndarray]]:
    cols = [("time_s", record.time), ("line", record.line)]
    groups = [("ref_rad", record.q_ref), ("ref_rad_s", record.qd_ref), ("rad", record.q),
              ("rad_s", record.qd), ("torque_nm", record.torque)]
    for suffix, values in groups:
        if values is not None:
            cols += [(f"{n}_{suffix}", values[:, k]) for k, n in enumerate(record.joint_names)]
    if record.gripper_ref is not None:
        cols.append(("gripper_ref_m", record.gripper_ref))
    if record.gripper is not None:
        cols.append(("gripper_m", record.gripper))
    return cols


def _write_csv(handle, record: RunResult) -> None:
    """time_s, file, line, then the numbers; `file` is the source file's name, as in dryrun's CSV."""
    from .export import csv_text

    columns = _columns(record)
    names = [name for name, _ in columns]
    handle.write(",".join(names[:1] + ["file"] + names[1:]) + "\n")
    table = np.column_stack([values for _, values in columns])
    files = [csv_text(f) for f in record.files] or [""]
    index = record.file if record.file is not None else np.zeros(len(table), dtype=int)
    for k, row in enumerate(table):
        numbers = [format(float(v), ".12g") for v in row]
        handle.write(",".join([numbers[0], files[int(index[k])], str(int(row[1]))] + numbers[2:]) + "\n")


class NotARun(ValueError):
    """The file is not one robolang wrote (or not one it can plot)."""


def load(path: str) -> RunResult:
    """Read any file robolang writes with setpoints in it; NotARun (a ValueError) says why not."""
    target = Path(path)
    try:
        with open(target, "rb") as handle:
            start = handle.read(8)
    except OSError as exc:
        raise NotARun(f"{path}: cannot read ({exc.strerror or exc})") from None
    if start.startswith(b"PK"):
        return _load_npz(target, path)
    if start.lstrip()[:1] == b"{":
        return _load_json(target, path)
    return _load_csv(target, path)


def _not_a_run(path: str, why: str) -> NotARun:
    return NotARun(f"{path}: not a saved robolang run or setpoint export ({why})")


def _load_npz(target: Path, path: str) -> RunResult:
    try:
        with np.load(target, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, zipfile.BadZipFile, ValueError, EOFError) as exc:
        raise _not_a_run(path, "not a .npz archive" if "pickle" in str(exc) else str(exc)) from None
    if "q_ref" not in arrays and "q" in arrays and "instruction" in arrays:  # a dryrun export
        arrays = {"time": arrays.get("time"), "q_ref": arrays.pop("q"), "qd_ref": arrays.pop("qd", None),
                  "gripper_ref": arrays.pop("gripper", None), **{k: arrays.get(k) for k in
                                                                 ("line", "file", "files", "joint_names")}}
    missing = [k for k in ("time", "q_ref", "qd_ref", "line", "joint_names") if arrays.get(k) is None]
    if missing:
        raise _not_a_run(path, f"missing {', '.join(missing)}")
    names = tuple(str(n) for n in arrays.pop("joint_names"))
    files = tuple(str(f) for f in arrays.pop("files", ()))
    return _checked(path, RunResult(names, **{k: arrays.get(k) for k in _ARRAYS}, files=files,
                                    script=files[0] if files else target.name))


def _load_json(target: Path, path: str) -> RunResult:
    try:
        document = json.loads(target.read_text(encoding="utf-8"))
        names = tuple(str(n) for n in document["joint_names"])
        points = document["points"]
        seconds = np.array([p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in points])
        q = np.array([p["positions"] for p in points], dtype=float).reshape(len(points), len(names))
        qd = np.array([p["velocities"] for p in points], dtype=float).reshape(len(points), len(names))
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise _not_a_run(path, f"not a JointTrajectory JSON: {type(exc).__name__} {exc}") from None
    extras = document.get("robolang") if isinstance(document.get("robolang"), dict) else {}
    files = tuple(str(f) for f in extras.get("files", ()))
    line = np.array(extras.get("line", np.zeros(len(points))), dtype=np.int64)
    gripper = extras.get("gripper_m")
    file = extras.get("file")
    return _checked(path, RunResult(names, seconds, q, qd, line, None if gripper is None else np.array(gripper, float),
                                    files=files, file=None if file is None else np.array(file, dtype=np.int64),
                                    script=files[0] if files else target.name))


def _load_csv(target: Path, path: str) -> RunResult:
    try:
        with open(target, encoding="utf-8", newline="") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise NotARun(f"{path}: cannot read ({exc})") from None
    if len(rows) < 2 or rows[0][:1] != ["time_s"] or "line" not in rows[0]:
        raise _not_a_run(path, "expected columns time_s, file, line, ...")
    header = rows[0]
    text_columns = {header.index("file")} if "file" in header else set()
    numeric = [k for k in range(len(header)) if k not in text_columns]
    try:
        table = np.array([[float(r[k]) for k in numeric] for r in rows[1:]])
    except (ValueError, IndexError) as exc:
        raise _not_a_run(path, str(exc)) from None
    files: list[str] = []
    file = None
    if text_columns:
        column = header.index("file")
        names_seen = {}
        file = np.array([names_seen.setdefault(r[column], len(names_seen)) for r in rows[1:]])
        files = list(names_seen)
    header = [header[k] for k in numeric]

    def column(name):
        return table[:, header.index(name)] if name in header else None

    def group(names, suffix):
        idx = [header.index(f"{n}_{suffix}") for n in names if f"{n}_{suffix}" in header]
        return table[:, idx] if idx and len(idx) == len(names) else None

    script = files[0] if len(files) == 1 else ", ".join(files) or target.name
    common = dict(files=tuple(files), file=file, script=script)
    line = column("line").astype(np.int64)
    if "instruction" in header:  # a dryrun export: the setpoints are the plan
        names = tuple(h[:-len("_rad")] for h in header if h.endswith("_rad"))
        return _checked(path, RunResult(names, table[:, 0], group(names, "rad"), group(names, "rad_s"), line,
                                        column("gripper_m"), **common))
    names = tuple(h[:-len("_ref_rad")] for h in header if h.endswith("_ref_rad"))
    return _checked(path, RunResult(names, table[:, 0], group(names, "ref_rad"), group(names, "ref_rad_s"), line,
                                    column("gripper_ref_m"), group(names, "rad"), group(names, "rad_s"),
                                    group(names, "torque_nm"), column("gripper_m"), **common))


def _checked(path: str, record: RunResult) -> RunResult:
    """The arrays agree in length and joints, so plotting cannot fail half way."""
    n = record.time.shape[0] if record.time is not None and record.time.ndim == 1 else -1
    if n < 1 or not record.joint_names:
        raise _not_a_run(path, "no samples or no joints")
    for name in ("q_ref", "qd_ref", "q", "qd", "torque"):
        value = getattr(record, name)
        if value is not None and value.shape != (n, len(record.joint_names)):
            raise _not_a_run(path, f"{name} has shape {value.shape}, expected ({n}, {len(record.joint_names)})")
        if name in ("q_ref", "qd_ref") and value is None:
            raise _not_a_run(path, f"missing {name}")
    for name in ("line", "gripper_ref", "gripper", "file"):
        value = getattr(record, name)
        if value is not None and value.shape != (n,):
            raise _not_a_run(path, f"{name} has {value.shape[0] if value.ndim else 0} values, expected {n}")
    if record.file is not None and (record.file.min() < 0 or record.file.max() >= max(len(record.files), 1)):
        raise _not_a_run(path, "file indices outside the file table")
    return record
