"""The IR as JSON (lossless, for `robolang compile --emit ir`) and as robolang text.

JSON floats are written with repr precision by the json module, so a round trip gives back
exactly the same Program. `program_to_source` prints a flat script in m, rad and s (whose
conversion factors are 1), so compiling it again gives the same motions; it is the readable
form of an expanded program and the check that the front end and the IR agree.
"""

from __future__ import annotations

from typing import Any

from . import ir
from .source import Span

FORMAT = "robolang-ir"
VERSION = 1


# --- to JSON -------------------------------------------------------------------------------------


def program_to_json(program: ir.Program) -> dict:
    return {"format": FORMAT, "version": VERSION, "files": list(program.files),
            "instructions": [_instruction(i) for i in program.instructions]}


def _instruction(i: ir.Instruction) -> dict:
    data: dict[str, Any]
    if isinstance(i, ir.MoveJ):
        data = {"op": "movej", "target": _target(i.target), "speed": _speed(i.speed)}
    elif isinstance(i, ir.MoveS):
        data = {"op": "moves", "target": _target(i.target), "speed": _speed(i.speed)}
    elif isinstance(i, ir.MoveC):
        data = {"op": "movec", "target": _target(i.target), "via": _target(i.via),
                "speed": _speed(i.speed)}
    elif isinstance(i, ir.Home):
        data = {"op": "home", "speed": _speed(i.speed)}
    elif isinstance(i, ir.SetSpeed):
        data = {"op": "speed", "fraction": i.fraction}
    elif isinstance(i, ir.Delay):
        data = {"op": "delay", "seconds": i.seconds}
    elif isinstance(i, ir.Grip):
        data = {"op": "grip", "close": i.close}
    elif isinstance(i, ir.SetOutput):
        data = {"op": "set_output", "channel": i.channel, "on": i.on, "name": i.name}
    elif isinstance(i, ir.WaitInput):
        data = {"op": "wait_input", "channel": i.channel, "on": i.on, "timeout": i.timeout,
                "name": i.name, "seconds": i.seconds, "outcome": i.outcome}
    else:
        raise TypeError(f"not an IR instruction: {i!r}")
    zone = getattr(i, "zone", 0.0)
    if zone:  # FINE (0) is left out: the IR of programs without ZONE is as before
        data["zone"] = zone
    data["origin"] = {"span": i.origin.span.to_json(),
                      "chain": [{"kind": f.kind, "name": f.name, "span": f.span.to_json(),
                                 "iteration": f.iteration} for f in i.origin.chain]}
    return data


def _target(t: ir.Target) -> dict:
    if isinstance(t, ir.JointTarget):
        return {"kind": "joints", "joints": list(t.joints), "span": t.span.to_json(),
                "name": t.name}
    o = t.orientation
    orientation = {"rpy": [o.roll, o.pitch, o.yaw]} if isinstance(o, ir.RPY) \
        else {"pitch_roll": [o.pitch, o.roll]}
    return {"kind": "pose", "position": list(t.position), "orientation": orientation,
            "span": t.span.to_json(), "name": t.name}


def _speed(s: ir.Speed | None) -> dict | None:
    return None if s is None else {"fraction": s.fraction, "linear": s.linear}


# --- from JSON ------------------------------------------------------------------------------------


def program_from_json(data: dict) -> ir.Program:
    """Inverse of program_to_json; raises ValueError (with the path) on a malformed document."""
    try:
        if data.get("format") != FORMAT or data.get("version") != VERSION:
            raise ValueError(f"not a {FORMAT} version {VERSION} document")
        instructions = tuple(_read_instruction(i) for i in data["instructions"])
        return ir.Program(instructions, tuple(str(f) for f in data["files"]))
    except (KeyError, TypeError, AttributeError, IndexError) as exc:
        raise ValueError(f"malformed IR document: {type(exc).__name__}: {exc}") from exc


def _read_instruction(d: dict) -> ir.Instruction:
    origin = ir.Origin(_span(d["origin"]["span"]),
                       tuple(ir.Frame(f["kind"], f["name"], _span(f["span"]), f["iteration"])
                             for f in d["origin"]["chain"]))
    op = d["op"]
    zone = float(d.get("zone", 0.0))
    if op == "movej":
        return ir.MoveJ(_read_target(d["target"]), origin, _read_speed(d["speed"]), zone)
    if op == "moves":
        return ir.MoveS(_read_pose(d["target"]), origin, _read_speed(d["speed"]), zone)
    if op == "movec":
        return ir.MoveC(_read_pose(d["target"]), _read_pose(d["via"]), origin,
                        _read_speed(d["speed"]), zone)
    if op == "home":
        return ir.Home(origin, _read_speed(d["speed"]), zone)
    if op == "set_output":
        return ir.SetOutput(int(d["channel"]), bool(d["on"]), origin, d.get("name"))
    if op == "wait_input":
        timeout = d.get("timeout")
        return ir.WaitInput(int(d["channel"]), bool(d["on"]),
                            None if timeout is None else float(timeout), origin, d.get("name"),
                            float(d.get("seconds", 0.0)), d.get("outcome", "assumed"))
    if op == "speed":
        return ir.SetSpeed(float(d["fraction"]), origin)
    if op == "delay":
        return ir.Delay(float(d["seconds"]), origin)
    if op == "grip":
        return ir.Grip(bool(d["close"]), origin)
    raise ValueError(f"unknown IR op {op!r}")


def _read_target(d: dict) -> ir.Target:
    if d["kind"] == "joints":
        return ir.JointTarget(tuple(float(v) for v in d["joints"]), _span(d["span"]), d["name"])
    o = d["orientation"]
    orientation = ir.RPY(*map(float, o["rpy"])) if "rpy" in o \
        else ir.PitchRoll(*map(float, o["pitch_roll"]))
    x, y, z = (float(v) for v in d["position"])
    return ir.PoseTarget((x, y, z), orientation, _span(d["span"]), d["name"])


def _read_pose(d: dict) -> ir.PoseTarget:
    target = _read_target(d)
    if not isinstance(target, ir.PoseTarget):
        raise ValueError("MOVES and MOVEC need a Cartesian target")
    return target


def _read_speed(d: dict | None) -> ir.Speed | None:
    if d is None:
        return None
    return ir.Speed(fraction=None if d["fraction"] is None else float(d["fraction"]),
                    linear=None if d["linear"] is None else float(d["linear"]))


def _span(d: dict) -> Span:
    return Span(str(d["file"]), int(d["start"]), int(d["end"]), int(d["line"]), int(d["column"]),
                int(d["end_line"]), int(d["end_column"]))


# --- as robolang text ------------------------------------------------------------------------------


def program_to_source(program: ir.Program) -> str:
    """A flat script (no names, loops or calls) in m, rad, s that compiles to the same motions."""
    return "".join(_line(i) + "\n" for i in program.instructions)


def _line(i: ir.Instruction) -> str:
    zone_m: float = getattr(i, "zone", 0.0)
    zone = f" ZONE {_num(zone_m)} m" if zone_m else ""
    if isinstance(i, ir.MoveJ):
        return f"MOVEJ {_source_target(i.target)}{_source_speed(i.speed)}{zone}"
    if isinstance(i, ir.MoveS):
        return f"MOVES {_source_target(i.target)}{_source_speed(i.speed)}{zone}"
    if isinstance(i, ir.MoveC):
        return (f"MOVEC {_source_target(i.target)} VIA {_source_target(i.via)}"
                f"{_source_speed(i.speed)}{zone}")
    if isinstance(i, ir.Home):
        return f"HOME{_source_speed(i.speed)}{zone}"
    if isinstance(i, ir.SetOutput):
        return f"SET OUT[{i.channel}] {'ON' if i.on else 'OFF'}"
    if isinstance(i, ir.WaitInput):
        timeout = f" TIMEOUT {_num(i.timeout)} s" if i.timeout is not None else ""
        return f"WAIT IN[{i.channel}] {'ON' if i.on else 'OFF'}{timeout}"
    if isinstance(i, ir.SetSpeed):
        return f"SPEED {_num(i.fraction * 100)}%"
    if isinstance(i, ir.Delay):
        return f"DELAY {_num(i.seconds)} s"
    if isinstance(i, ir.Grip):
        return "CLOSE" if i.close else "OPEN"
    raise TypeError(f"not an IR instruction: {i!r}")


def _source_target(t: ir.Target) -> str:
    if isinstance(t, ir.JointTarget):
        return f"JOINTS({', '.join(_num(v) + ' rad' for v in t.joints)})"
    xyz = [_num(v) + " m" for v in t.position]
    o = t.orientation
    if isinstance(o, ir.RPY):
        return f"XYZRPY({', '.join(xyz + [_num(a) + ' rad' for a in (o.roll, o.pitch, o.yaw)])})"
    return f"XYZPR({', '.join(xyz + [_num(a) + ' rad' for a in (o.pitch, o.roll)])})"


def _source_speed(s: ir.Speed | None) -> str:
    if s is None:
        return ""
    if s.linear is not None:
        return f" SPEED {_num(s.linear)} m/s"
    return f" SPEED {_num((s.fraction or 0.0) * 100)}%"


def _num(value: float) -> str:
    return repr(float(value))
