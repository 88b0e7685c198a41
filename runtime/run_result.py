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

    from .io_trace import IoTrace
    from .motion.planner import Plan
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
    plan: Plan | None = field(default=None, repr=False)  # the plan it came from (not saved)
    robot: RobotModel | None = field(default=None, repr=False)  # the arm it ran on (not saved)
    #: The program's digital I/O (output changes, waits), None for a program without any
    io: IoTrace | None = field(default=None, repr=False)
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
        the arm for forward kinematics, by default the one the run was on (else the built-in),
        with the program's TOOL when the result still knows its plan."""
        from .plots import plot_run

        if robot is None:
            from kinematics import default_robot

            robot = self.robot or default_robot()
        if self.plan is not None:  # the tool tip is the program's TOOL, as in the report
            from .report import measured_tool

            robot = measured_tool(robot, self.plan)
        return plot_run(self, robot, folder, tolerance)

    def save(self, path: str | Path) -> None:
        """Write atomically (.npz: every array; else CSV; `-`: CSV on stdout)."""
        path = str(path)
        binary = Path(path).suffix.lower() == ".npz"
        with open_output(path, binary=binary) as handle:
            (_write_npz if binary else _write_csv)(handle, self)


@dataclass(frozen=True)
class _Sources:
    """Each sample's file (index into `files`) and line, and the main script."""

    files: tuple[str, ...]
    file: np.ndarray
    line: np.ndarray
    script: str


def _sources(plan: Plan, program, instruction: np.ndarray) -> _Sources:
    """Each sample's file and line; without the program, its instructions are the plan's."""
    if program is None:
        # one instruction per index (a blend is a second segment of its move's instruction)
        ordered = {s.index: s.instruction for s in plan.segments}
        program = SimpleNamespace(files=(), instructions=[ordered[k] for k in sorted(ordered)])
    where = provenance(program)
    file, line = where.of(instruction)
    return _Sources(where.files, file, line, where.files[0])


def from_plan(plan: Plan, program=None) -> RunResult:
    """The planned motion only (no simulation), for plots straight from a script."""
    from .io_trace import io_trace
    from .motion.setpoints import collect

    data = collect(plan)
    where = _sources(plan, program, data.instruction)
    return RunResult(plan.robot.joint_names, data.time, data.q, data.qd, where.line, gripper_ref=data.gripper,
                     files=where.files, file=where.file, script=where.script,
                     instruction=data.instruction, plan=plan, robot=plan.robot,
                     io=io_trace(plan))


def from_arrays(plan: Plan, robot: RobotModel, program, arrays: dict[str, np.ndarray],
                waits: tuple = ()) -> RunResult:
    """A simulated result from the simulator's arrays (time, q_ref, qd_ref, q, qd, torque,
    gripper_ref, gripper, instruction), with each sample's source and the in-position waits."""
    unknown = set(arrays) - {"time", "q_ref", "qd_ref", "q", "qd", "torque", "gripper_ref", "gripper",
                             "instruction"}
    if unknown:
        raise TypeError(f"from_arrays: unexpected arrays {sorted(unknown)}")
    from .io_trace import io_trace

    where = _sources(plan, program, arrays["instruction"])
    return RunResult(tuple(robot.joint_names), arrays["time"], arrays["q_ref"], arrays["qd_ref"], where.line,
                     arrays["gripper_ref"], arrays["q"], arrays["qd"], arrays["torque"], arrays["gripper"],
                     where.files, where.file, where.script, arrays["instruction"], plan=plan, robot=robot,
                     io=io_trace(plan), waits=waits)


_ARRAYS = ("time", "q_ref", "qd_ref", "line", "gripper_ref", "q", "qd", "torque", "gripper", "file")


def _write_npz(handle, record: RunResult) -> None:
    arrays = {name: getattr(record, name) for name in _ARRAYS if getattr(record, name) is not None}
    arrays["joint_names"] = np.array(record.joint_names)
    arrays["files"] = np.array(record.files or ("",))
    if record.io is not None:  # only a program with I/O: every other file keeps its bytes
        ticks = _ticks(record)
        arrays.update({"out_channels": np.array(record.io.output_channels, dtype=np.int64),
                       "out": record.io.output_states(ticks), "wait_in": record.io.waiting_at(ticks),
                       **record.io.event_arrays()})
    write_npz(handle, arrays)


def _ticks(record: RunResult) -> np.ndarray:
    """Each sample's tick on the I/O trace's grid."""
    assert record.io is not None
    return np.round(record.time / record.io.period).astype(np.int64)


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
    if record.io is not None:  # out_<n> and wait_in, as in a dry-run CSV
        ticks = _ticks(record)
        states = record.io.output_states(ticks)
        cols += [(f"out_{c}", states[:, k]) for k, c in enumerate(record.io.output_channels)]
        cols.append(("wait_in", record.io.waiting_at(ticks)))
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
    io = _npz_io(arrays)
    if "q_ref" not in arrays and "q" in arrays and "instruction" in arrays:  # a dryrun export
        arrays = {"time": arrays.get("time"), "q_ref": arrays.pop("q"), "qd_ref": arrays.pop("qd", None),
                  "gripper_ref": arrays.pop("gripper", None), **{k: arrays.get(k) for k in
                                                                 ("line", "file", "files", "joint_names")}}
    missing = [k for k in ("time", "q_ref", "qd_ref", "line", "joint_names") if arrays.get(k) is None]
    if missing:
        raise _not_a_run(path, f"missing {', '.join(missing)}")
    names = tuple(str(n) for n in arrays.pop("joint_names"))
    files = tuple(str(f) for f in arrays.pop("files", ()))
    get = arrays.get
    return _checked(path, _Loaded(names, get("time"), get("q_ref"), get("qd_ref"), get("line"), get("gripper_ref"),
                                  get("q"), get("qd"), get("torque"), get("gripper"), get("file"), files=files,
                                  script=files[0] if files else target.name, io=io))


def _npz_io(arrays: dict):
    """The I/O arrays of a dry-run .npz export, if it has them (and a clock to read them by)."""
    from .io_trace import from_npz

    time = arrays.get("time")
    if time is None or time.ndim != 1 or time.size < 2:
        return None
    try:
        return from_npz(arrays, float(time[1] - time[0]))
    except (KeyError, ValueError, TypeError):
        return None


def _json_io(extras: dict, seconds: np.ndarray):
    from .io_trace import from_json

    section = extras.get("io")
    if not isinstance(section, dict) or seconds.size < 2:
        return None
    try:
        return from_json(section, float(seconds[1] - seconds[0]))
    except (KeyError, ValueError, TypeError, AttributeError):
        return None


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
    return _checked(path, _Loaded(names, seconds, q, qd, line, None if gripper is None else np.array(gripper, float),
                                  files=files, file=None if file is None else np.array(file, dtype=np.int64),
                                  script=files[0] if files else target.name,
                                  io=_json_io(extras, seconds)))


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
        file_column = header.index("file")
        names_seen: dict[str, int] = {}
        file = np.array([names_seen.setdefault(r[file_column], len(names_seen)) for r in rows[1:]])
        files = list(names_seen)
    header = [header[k] for k in numeric]

    def column(name: str) -> np.ndarray | None:
        return table[:, header.index(name)] if name in header else None

    def group(names: tuple[str, ...], suffix: str) -> np.ndarray | None:
        idx = [header.index(f"{n}_{suffix}") for n in names if f"{n}_{suffix}" in header]
        return table[:, idx] if idx and len(idx) == len(names) else None

    script = files[0] if len(files) == 1 else ", ".join(files) or target.name
    line = table[:, header.index("line")].astype(np.int64)  # the header has `line` (checked above)
    if "instruction" in header:  # a dryrun export: the setpoints are the plan
        names = tuple(h[:-len("_rad")] for h in header if h.endswith("_rad"))
        return _checked(path, _Loaded(names, table[:, 0], group(names, "rad"), group(names, "rad_s"), line,
                                      column("gripper_m"), files=tuple(files), file=file, script=script,
                                      io=_csv_io(header, table)))
    names = tuple(h[:-len("_ref_rad")] for h in header if h.endswith("_ref_rad"))
    return _checked(path, _Loaded(names, table[:, 0], group(names, "ref_rad"), group(names, "ref_rad_s"), line,
                                  column("gripper_ref_m"), group(names, "rad"), group(names, "rad_s"),
                                  group(names, "torque_nm"), column("gripper_m"), files=tuple(files), file=file,
                                  script=script, io=_csv_io(header, table)))


def _csv_io(header: list[str], table: np.ndarray):
    """The I/O of a dry-run CSV export from its out_<n> and wait_in columns (None: none)."""
    from .io_trace import from_columns

    if "wait_in" not in header or table.shape[0] < 2:
        return None
    outputs = {int(h[4:]): table[:, k] for k, h in enumerate(header)
               if h.startswith("out_") and h[4:].isdigit()}
    return from_columns(outputs, table[:, header.index("wait_in")], float(table[1, 0] - table[0, 0]))


@dataclass(frozen=True)
class _Loaded:
    """What a file gave, before `_checked` makes sure it is a run: any array may be missing."""

    joint_names: tuple[str, ...]
    time: np.ndarray | None
    q_ref: np.ndarray | None
    qd_ref: np.ndarray | None
    line: np.ndarray | None
    gripper_ref: np.ndarray | None
    q: np.ndarray | None = None
    qd: np.ndarray | None = None
    torque: np.ndarray | None = None
    gripper: np.ndarray | None = None
    file: np.ndarray | None = None
    files: tuple[str, ...] = ()
    script: str = ""
    io: IoTrace | None = None


def _checked(path: str, record: _Loaded) -> RunResult:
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
    time, q_ref, qd_ref, line = record.time, record.q_ref, record.qd_ref, record.line
    if time is None or q_ref is None or qd_ref is None or line is None:  # the checks above rule it out
        raise _not_a_run(path, "missing time, q_ref, qd_ref or line")
    return RunResult(record.joint_names, time, q_ref, qd_ref, line, record.gripper_ref, record.q, record.qd,
                     record.torque, record.gripper, record.files, record.file, record.script,
                     io=record.io)
