"""I/O scenario files: where a dry run's and a simulation's digital inputs come from.

A scenario (TOML, docs/io.md) gives input timelines (`[[input]]`: a channel, its initial value,
its changes at program times) and rules that answer the program's outputs (`[[rule]]`: "IN[3]
goes ON 0.4 s after OUT[1] goes ON"). `load_scenario` checks the file and returns a
`ScenarioInputs` (the interpreter's `Inputs` protocol) or diagnostics E090-E093 / W090-W091 at
the file:line:col of the bad key or value. Without a scenario the interpreter uses `NoInputs`:
inputs read OFF and every WAIT is satisfied at once, reported "assumed".
"""

from __future__ import annotations

import bisect
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lang.diagnostics import Diagnostic, Label, Severity
from lang.source import SourceFile, Span
from lang.suggest import closest, did_you_mean

from .interpreter.inputs import CHANNELS
from .io_toml import Locator, Place

#: This module's diagnostic codes: documented in docs/diagnostics.md and docs/io.md, their one-line
#: texts in lang/codes.py with every other code.
CODES = ("E090", "E091", "E092", "E093", "E094", "W090", "W091")
TOP_KEYS = ("description", "input", "rule")
INPUT_KEYS = ("channel", "initial", "changes")
RULE_KEYS = ("when", "then", "after")
MAX_FILE = 1 << 20  # bytes: a scenario is written by hand
_SIGNAL = re.compile(r"^\s*(OUT|IN)\s*\[\s*([0-9]+)\s*\]\s+(ON|OFF)\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class Timeline:
    """One input's values over program time: `initial` until the first change."""

    channel: int
    initial: bool
    changes: tuple[tuple[float, bool], ...]  # (s, value), times strictly increasing


@dataclass(frozen=True)
class Rule:
    """IN[input] becomes `input_on` `after` s after OUT[output] becomes `output_on`."""

    output: int
    output_on: bool
    input: int
    input_on: bool
    after: float
    span: Span | None = field(default=None, compare=False)

    def text(self) -> str:
        return (f"IN[{self.input}] {'ON' if self.input_on else 'OFF'} {self.after:g} s after "
                f"OUT[{self.output}] {'ON' if self.output_on else 'OFF'}")


@dataclass(frozen=True)
class Scenario:
    path: str
    description: str
    timelines: tuple[Timeline, ...]
    rules: tuple[Rule, ...]


class ScenarioInputs:
    """The `Inputs` of a scenario, for one run: timelines plus what the rules scheduled.

    Asked in program time order (the interpreter's contract), so a rule's event exists before
    any wait that could see it: while a WAIT holds, the program sets no outputs.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._outputs: dict[int, bool] = {}
        self._times: dict[int, list[tuple[float, int]]] = {}  # channel -> sorted (t, order)
        self._values: dict[int, list[bool]] = {}
        self._initial = {t.channel: t.initial for t in scenario.timelines}
        self._order = 0
        for timeline in scenario.timelines:
            for t, on in timeline.changes:
                self._add(timeline.channel, t, on)
        self._by_output: dict[tuple[int, bool], list[Rule]] = {}
        for rule in scenario.rules:
            self._by_output.setdefault((rule.output, rule.output_on), []).append(rule)

    def fresh(self) -> ScenarioInputs:
        """The same scenario from the start (no outputs seen): one per run."""
        return ScenarioInputs(self.scenario)

    @property
    def description(self) -> str:
        s = self.scenario
        return (f"I/O scenario {s.path}: {len(s.timelines)} input timeline(s), "
                f"{len(s.rules)} rule(s); other inputs read OFF")

    def _add(self, channel: int, t: float, on: bool) -> None:
        key = (t, self._order)
        self._order += 1
        times = self._times.setdefault(channel, [])
        values = self._values.setdefault(channel, [])
        k = bisect.bisect_right(times, key)
        times.insert(k, key)
        values.insert(k, on)

    def value(self, channel: int, t: float) -> bool:
        times = self._times.get(channel)
        if times:
            k = bisect.bisect_right(times, (t, math.inf)) - 1
            if k >= 0:
                return self._values[channel][k]
        return self._initial.get(channel, False)

    def met_at(self, channel: int, on: bool, t: float, timeout: float | None) -> float | None:
        if self.value(channel, t) == on:
            return t
        times = self._times.get(channel, [])
        values = self._values.get(channel, [])
        k = bisect.bisect_right(times, (t, math.inf))
        while k < len(times):
            when = times[k][0]
            while k + 1 < len(times) and times[k + 1][0] == when:  # the last at one time counts
                k += 1
            if values[k] == on:
                return when if timeout is None or when - t <= timeout else None
            k += 1
        return None

    def output_changed(self, channel: int, on: bool, t: float) -> None:
        if self._outputs.get(channel, False) == on:
            return  # not a change (SET OUT[1] ON twice): rules fire on edges only
        self._outputs[channel] = on
        for rule in self._by_output.get((channel, on), ()):
            self._add(rule.input, t + rule.after, rule.input_on)


# -- loading --------------------------------------------------------------------------------


class _Checker:
    """Collects diagnostics while the file's data is read, each at its key or value."""

    def __init__(self, source: SourceFile, locator: Locator) -> None:
        self.source, self.locator = source, locator
        self.diagnostics: list[Diagnostic] = []

    def span(self, place: Place) -> Span:
        return self.source.span(place.start, place.end)

    def at_value(self, path: tuple) -> Span:
        return self.span(self.locator.value(path))

    def at_key(self, path: tuple) -> Span:
        return self.span(self.locator.key(path))

    def report(self, code: str, message: str, span: Span, label: str = "", help: str | None = None,
               notes: tuple[str, ...] = (), secondary: tuple[Label, ...] = (),
               severity: Severity = Severity.ERROR) -> None:
        self.diagnostics.append(Diagnostic(code, severity, message, Label(span, label), secondary,
                                           notes, help))

    def unknown_keys(self, data: dict, allowed: tuple[str, ...], path: tuple, where: str) -> None:
        for key in data:
            if key not in allowed:
                suggestion = did_you_mean(closest(key, allowed))
                self.report("E091", f"unknown key `{key}` in {where}", self.at_key((*path, key)),
                            "not a scenario key",
                            suggestion or f"the keys of {where} are {', '.join(allowed)}")

    def wrong_type(self, path: tuple, what: str, value: Any, example: str) -> None:
        self.report("E091", f"`{_last_key(path)}` must be {what}, not {_toml_type(value)}",
                    self.at_value(path), f"expected {what}", f"write it like `{example}`")


def _last_key(path: tuple) -> str:
    """The name a user reads in the file: the innermost key (`changes`, not input[0].changes)."""
    keys = [p for p in path if isinstance(p, str)]
    return keys[-1] if keys else "the scenario"


def _toml_type(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _on_off(value: Any) -> bool | None:
    """true/false, or "ON"/"OFF" as the language writes it; None for anything else."""
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.strip().upper() in ("ON", "OFF"):
        return value.strip().upper() == "ON"
    return None


def _channel_ok(c: _Checker, channel: int, span: Span, kind: str) -> bool:
    if CHANNELS.start <= channel < CHANNELS.stop:
        return True
    c.report("E092", f"{kind}[{channel}] does not exist: the controller has {kind}[{CHANNELS.start}] "
             f"to {kind}[{CHANNELS.stop - 1}]", span, "no such channel",
             f"use a channel from {CHANNELS.start} to {CHANNELS.stop - 1}")
    return False


def _time_ok(c: _Checker, value: Any, path: tuple, what: str) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        c.wrong_type(path, "a number of seconds", value, "2.5")
        return None
    t = float(value)
    if not math.isfinite(t):
        c.report("E092", f"{what} is {value}: it must be a finite number of seconds",
                 c.at_value(path), "not finite", "write a time in seconds from the program start, like `2.5`")
        return None
    if t < 0:
        c.report("E092", f"{what} is negative ({t:g} s): program time starts at 0",
                 c.at_value(path), "before the program starts", "use 0 for \"from the start\"")
        return None
    return t


def _timeline(c: _Checker, data: Any, index: int) -> Timeline | None:
    path: tuple = ("input", index)
    if not isinstance(data, dict):
        c.wrong_type(path, "a table", data, "[[input]]")
        return None
    c.unknown_keys(data, INPUT_KEYS, path, "an [[input]]")
    channel = data.get("channel")
    if channel is None:
        c.report("E091", "an [[input]] needs a `channel`", c.at_key(path), "this input",
                 "add `channel = 3` for IN[3]")
        return None
    if isinstance(channel, bool) or not isinstance(channel, int):
        c.wrong_type((*path, "channel"), "an integer", channel, "channel = 3")
        return None
    if not _channel_ok(c, channel, c.at_value((*path, "channel")), "IN"):
        return None
    initial = _on_off(data.get("initial", False))
    if initial is None:
        c.wrong_type((*path, "initial"), "true/false (or \"ON\"/\"OFF\")", data["initial"],
                     "initial = false")
        return None
    raw = data.get("changes", [])
    if not isinstance(raw, list):
        c.wrong_type((*path, "changes"), "an array of [time_s, value] pairs", raw,
                     "changes = [[2.5, true], [6.0, false]]")
        return None
    changes: list[tuple[float, bool]] = []
    bad = False
    value = initial
    for k, change in enumerate(raw):
        where = (*path, "changes", k)
        if not isinstance(change, list) or len(change) != 2:
            c.wrong_type(where, "a pair [time_s, value]", change, "[2.5, true]")
            bad = True
            continue
        t = _time_ok(c, change[0], (*where, 0), f"the time of change {k + 1} of IN[{channel}]")
        on = _on_off(change[1])
        if on is None:
            c.wrong_type((*where, 1), "true/false (or \"ON\"/\"OFF\")", change[1], "[2.5, true]")
        if t is None or on is None:
            bad = True
            continue
        if changes and t <= changes[-1][0]:
            earlier = changes[-1][0]
            c.report("E092", f"the changes of IN[{channel}] are not in time order: {t:g} s comes "
                     f"after {earlier:g} s", c.at_value((*where, 0)),
                     "same time as the change before" if t == earlier else "earlier than the change before",
                     "list the changes in increasing time, one change per time",
                     notes=("sorted, they would be: " + ", ".join(
                         f"[{a:g}, {str(b).lower()}]" for a, b in sorted(changes + [(t, on)])),))
            bad = True
            continue
        if on == value:
            c.report("W091", f"IN[{channel}] is already {'ON' if on else 'OFF'} at {t:g} s: this "
                     "change changes nothing", c.at_value(where), "no change",
                     "remove it, or check the value (a change is [time_s, new value])",
                     severity=Severity.WARNING)
        changes.append((t, on))
        value = on
    return None if bad else Timeline(channel, initial, tuple(changes))


def _signal(c: _Checker, data: dict, path: tuple, key: str, kind: str) -> tuple[int, bool] | None:
    example = "OUT[1] ON" if kind == "OUT" else "IN[3] ON"
    value = data.get(key)
    if value is None:
        c.report("E091", f"a [[rule]] needs `{key}`", c.at_key(path), "this rule",
                 f"add `{key} = \"{example}\"`")
        return None
    if not isinstance(value, str):
        c.wrong_type((*path, key), f"a string like \"{example}\"", value, f'{key} = "{example}"')
        return None
    match = _SIGNAL.match(value)
    if match is None or match.group(1).upper() != kind:
        said = "an output" if kind == "OUT" else "an input"
        c.report("E092", f"`{key}` of a rule must name {said}: \"{kind}[n] ON\" or \"{kind}[n] OFF\", "
                 f"not \"{value[:40]}\"", c.at_value((*path, key)), f"expected {kind}[n] ON|OFF",
                 f'write `{key} = "{example}"`' + (
                     "; a rule's `when` is an output, its `then` an input" if match else ""))
        return None
    channel = int(match.group(2))
    if not _channel_ok(c, channel, c.at_value((*path, key)), kind):
        return None
    return channel, match.group(3).upper() == "ON"


def _rule(c: _Checker, data: Any, index: int) -> Rule | None:
    path: tuple = ("rule", index)
    if not isinstance(data, dict):
        c.wrong_type(path, "a table", data, "[[rule]]")
        return None
    c.unknown_keys(data, RULE_KEYS, path, "a [[rule]]")
    when = _signal(c, data, path, "when", "OUT")
    then = _signal(c, data, path, "then", "IN")
    after = _time_ok(c, data.get("after", 0.0), (*path, "after"), "a rule's `after`")
    if when is None or then is None or after is None:
        return None
    return Rule(when[0], when[1], then[0], then[1], after, c.at_key(path))


def _check_rules(c: _Checker, rules: list[Rule]) -> list[Rule]:
    """W090 for a rule given twice, E093 for two that set one input both ways at one moment."""
    kept: list[Rule] = []
    for rule in rules:
        same = next((r for r in kept if (r.output, r.output_on, r.input, r.after)
                     == (rule.output, rule.output_on, rule.input, rule.after)), None)
        assert rule.span is not None
        earlier = () if same is None or same.span is None else (Label(same.span, "first given here"),)
        if same is not None and same.input_on == rule.input_on:
            c.report("W090", f"the rule \"{rule.text()}\" is given twice", rule.span, "a repeat",
                     "remove one of them", secondary=earlier, severity=Severity.WARNING)
            continue
        if same is not None:
            c.report("E093", f"two rules set IN[{rule.input}] both ON and OFF {rule.after:g} s after "
                     f"OUT[{rule.output}] {'ON' if rule.output_on else 'OFF'}", rule.span,
                     "conflicts with the first", "remove one, or give them different `after` times "
                     "(a pulse: ON after 0.4, OFF after 0.9)", secondary=earlier)
            continue
        kept.append(rule)
    return kept


def parse_scenario(source: SourceFile) -> tuple[Scenario | None, list[Diagnostic]]:
    """A scenario from its text; None when any error was found (warnings still come back)."""
    try:
        data = tomllib.loads(source.text)
    except tomllib.TOMLDecodeError as exc:
        return None, [_syntax_error(source, exc)]
    c = _Checker(source, Locator(source.text))
    c.unknown_keys(data, TOP_KEYS, (), "an I/O scenario")
    description = data.get("description", "")
    if not isinstance(description, str):
        c.wrong_type(("description",), "a string", description, 'description = "part sensor"')
        description = ""
    raw_inputs = data.get("input", [])
    if not isinstance(raw_inputs, list):
        c.wrong_type(("input",), "an array of tables ([[input]])", raw_inputs, "[[input]]")
        raw_inputs = []
    raw_rules = data.get("rule", [])
    if not isinstance(raw_rules, list):
        c.wrong_type(("rule",), "an array of tables ([[rule]])", raw_rules, "[[rule]]")
        raw_rules = []
    timelines: dict[int, Timeline] = {}
    first_at: dict[int, Span] = {}
    for k, entry in enumerate(raw_inputs):
        timeline = _timeline(c, entry, k)
        if timeline is None:
            continue
        if timeline.channel in timelines:
            c.report("E093", f"IN[{timeline.channel}] has two [[input]] timelines",
                     c.at_value(("input", k, "channel")), "given again here",
                     "merge their changes into one [[input]]",
                     secondary=(Label(first_at[timeline.channel], "first given here"),))
            continue
        timelines[timeline.channel] = timeline
        first_at[timeline.channel] = c.at_value(("input", k, "channel"))
    rules = [r for r in (_rule(c, entry, k) for k, entry in enumerate(raw_rules)) if r is not None]
    rules = _check_rules(c, rules)
    if any(d.is_error for d in c.diagnostics):
        return None, c.diagnostics
    return Scenario(source.name, description, tuple(timelines.values()), tuple(rules)), c.diagnostics


_TOML_POSITION = re.compile(r"\(at line (\d+), column (\d+)\)")


def _syntax_error(source: SourceFile, exc: tomllib.TOMLDecodeError) -> Diagnostic:
    """E090 at the line and column tomllib names in its message."""
    message = str(exc)
    match = _TOML_POSITION.search(message)
    start = 0
    if match:
        line, column = int(match.group(1)), int(match.group(2))
        if 1 <= line <= len(source.line_starts):
            start = min(source.line_starts[line - 1] + column - 1, len(source.text))
        message = message[:match.start()].rstrip()
    elif "(at end of document)" in message:  # point at the last thing written
        start = max(len(source.text.rstrip()) - 1, 0)
        message = message.replace("(at end of document)", "at the end of the file").strip()
    span = source.span(start, min(start + 1, len(source.text)))
    return Diagnostic("E090", Severity.ERROR, f"the I/O scenario is not valid TOML: {message}",
                      Label(span, "here"), (), (),
                      "see docs/io.md for the format: [[input]] tables with `channel` and "
                      "`changes`, [[rule]] tables with `when`, `then` and `after`")


def _unreadable(path: str, why: str) -> Diagnostic:
    span = Span(path, 0, 0, 1, 1, 1, 1)
    return Diagnostic("E090", Severity.ERROR, f"cannot read the I/O scenario {path}: {why}",
                      Label(span, ""), (), (), "give the path of a TOML file (docs/io.md)")


def read_scenario(path: str | Path) -> tuple[ScenarioInputs | None, list[Diagnostic], SourceFile | None]:
    """`load_scenario`, plus the file's text (for rendering the diagnostics' code frames)."""
    name = str(path)
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_FILE + 1)
    except OSError as exc:
        return None, [_unreadable(name, exc.strerror or str(exc))], None
    if len(raw) > MAX_FILE:
        return None, [_unreadable(name, f"larger than {MAX_FILE // 1024} KB")], None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        return None, [_unreadable(name, f"not UTF-8 text (byte {exc.start})")], None
    source = SourceFile.from_text(name, text)
    scenario, diagnostics = parse_scenario(source)
    return (None if scenario is None else ScenarioInputs(scenario)), diagnostics, source


def load_scenario(path: str | Path) -> tuple[ScenarioInputs | None, list[Diagnostic]]:
    """The inputs of the scenario file at `path`, or None and the errors that stop it (every
    diagnostic points at the file:line:col of the bad key or value, with a help line)."""
    inputs, diagnostics, _ = read_scenario(path)
    return inputs, diagnostics
