"""Checking what depends on inputs: run the program once per input story the checker can
enumerate, so every branch an input can take is checked before anything moves.

Each input read (`IF IN[2]`, `WHILE NOT part`) and each WAIT with an `ON TIMEOUT` handler is a
fork. The first run answers every question with the default (inputs OFF, WAITs met: what a dry
run without a scenario does; an input polled by a loop comes ON at its 4th read, so the story
ends); each later run replays a recorded prefix of answers and then takes
the other value at one fork, depth first, until MAX_PATHS runs. A fork not followed because of
that bound gets an info diagnostic (I070) at its span, never a silent skip; a WAIT with a
TIMEOUT and no handler gets I072 (its timeout stops the program, E056, and is not run here).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

from . import ast, ir
from .diagnostics import Diagnostic, Label, Severity
from .interpret import MAX_INSTRUCTIONS, Execution, Offline, execute
from .source import Span

MAX_PATHS = 64
#: Instructions executed over all the stories after the first: past it, the stories left are
#: said (I070) instead of run, so a long loop that reads an input cannot cost 64 full runs.
MAX_EXPLORED_INSTRUCTIONS = 200_000
#: A read asked this often in one story (a WHILE polling an input) is answered ON after that:
#: the checked story is "the input comes at the 4th look", not "it never comes" (which only a
#: real input source can tell, E077 in a dry run with it).
POLLS_BEFORE_ON = 3


@dataclass(frozen=True)
class Exploration:
    """The runs of a program, one per input story checked, and the notes about the others."""

    default: Execution  # inputs OFF, waits met
    others: tuple[Execution, ...]  # the other input stories
    notes: tuple[Diagnostic, ...]  # I070 / I072
    asked: bool = False  # whether the program asked any input question

    @property
    def forks(self) -> bool:
        return bool(self.others)


@dataclass
class _Scripted(Offline):
    """Answers from `script`, then defaults; records every question asked (kind, span)."""

    script: list = field(default_factory=list)
    asked: list = field(default_factory=list)  # (kind, span, answer) in order
    waits_without_handler: list = field(default_factory=list)
    handled: frozenset = frozenset()
    reads: int = 0  # WAITs without a fork count too: they ask the input source
    polls: dict = field(default_factory=dict)  # span -> reads so far
    polled: set = field(default_factory=set)  # reads answered ON after POLLS_BEFORE_ON

    def output(self, channel: int, on: bool, emitted: Sequence[ir.Instruction]) -> None:
        self.reads += 1

    def _answer(self, kind: str, span: Span, default: object, fork: bool = True) -> object:
        k = len(self.asked)
        answer = self.script[k] if k < len(self.script) else default
        self.asked.append((kind, span, answer) if fork else ("polled", span, answer))
        return answer

    def read(self, channel: int, span: Span, emitted: Sequence[ir.Instruction]) -> bool | None:
        polls = self.polls.get(span, 0) + 1
        self.polls[span] = polls
        if polls > POLLS_BEFORE_ON:  # ON from now on; "still OFF" is the same loop again
            self.polled.add(span)
            return bool(self._answer("read", span, True, fork=False))
        return bool(self._answer("read", span, False))

    def wait(self, channel: int, on: bool, timeout: float | None, span: Span,
             emitted: Sequence[ir.Instruction]) -> tuple[ir.WaitOutcome, float]:
        self.reads += 1
        if timeout is None:
            return "assumed", 0.0
        if span not in self.handled:
            self.waits_without_handler.append(span)
            return "assumed", 0.0
        if self._answer("wait", span, "met") == "timeout":
            return "timeout", timeout
        return "assumed", 0.0


def _handled_waits(body: Sequence[ast.Statement]) -> frozenset[Span]:
    found = set()
    blocks = ast.BLOCK_TYPES  # (only blocks hold WAITs with a handler, or other statements)
    stack = [s for s in body if s.__class__ in blocks]
    while stack:
        s = stack.pop()
        if s.__class__ is ast.WaitInput and s.handler is not None:
            found.add(s.span)
        for inner in ast.bodies(s):
            stack.extend(t for t in inner if t.__class__ in blocks)
    return frozenset(found)


def explore(statements: Sequence[ast.Statement], files: tuple[str, ...], *, dof: int = 5,
            max_tool_speed: float | None = None, max_paths: int = MAX_PATHS) -> Exploration:
    handled = _handled_waits(statements)
    pending: list[list[tuple[str, Span, object]]] = [[]]  # answers to replay, depth first
    runs: list[Execution] = []
    not_followed: dict[Span, None] = {}
    no_handler: dict[Span, None] = {}
    polled: set[Span] = set()
    asked_any = False
    spent = 0  # instructions executed by the stories after the first
    while pending:
        script = pending.pop()
        if len(runs) >= max_paths or spent > MAX_EXPLORED_INSTRUCTIONS:
            not_followed.setdefault(script[-1][1])
            continue
        oracle = _Scripted(script=[answer for _, _, answer in script], handled=handled)
        budget = MAX_INSTRUCTIONS if not runs else max(1, MAX_EXPLORED_INSTRUCTIONS - spent)
        run = execute(statements, files, dof=dof, max_tool_speed=max_tool_speed, oracle=oracle,
                      max_instructions=min(budget, MAX_INSTRUCTIONS))
        if runs and budget < MAX_INSTRUCTIONS and any(d.code == "E016" for d in run.diagnostics):
            spent = MAX_EXPLORED_INSTRUCTIONS + 1  # cut by the checker's budget, not too long
            not_followed.setdefault(script[-1][1])
            continue
        runs.append(run)
        if len(runs) == 1 and run.program is None:
            break  # the program has errors as it is: its other stories would only repeat them
        if len(runs) > 1 and run.program is not None:
            spent += len(run.program.instructions)
        for span in oracle.waits_without_handler:
            no_handler.setdefault(span)
        asked = oracle.asked
        asked_any = asked_any or bool(asked) or bool(oracle.waits_without_handler) or \
            oracle.reads > 0
        polled.update(oracle.polled)
        for k in range(len(asked) - 1, len(script) - 1, -1):
            kind, span, answer = asked[k]
            if kind == "polled":
                continue
            other = (not answer) if kind == "read" else ("timeout" if answer == "met" else "met")
            pending.append(list(asked[:k]) + [(kind, span, other)])
    notes = [Diagnostic("I070", Severity.NOTE, "this input's other value is not checked: the "
                        f"checker follows at most {max_paths} input stories and "
                        f"{MAX_EXPLORED_INSTRUCTIONS:,} instructions of them per program",
                        Label(span, "not explored further")) for span in not_followed]
    notes += [Diagnostic("I072", Severity.NOTE, "if the input does not come within the "
                         "TIMEOUT, the program stops here (E056)", Label(span, "no ON TIMEOUT"),
                         help="add `ON TIMEOUT` ... `END` after this line to handle it")
              for span in no_handler]
    notes += [Diagnostic("I073", Severity.NOTE, f"checked for this input coming ON within "
                         f"{POLLS_BEFORE_ON + 1} reads; reading it OFF for longer repeats the "
                         "same loop", Label(span, "polled"),
                         help="to wait for an input, WAIT IN[n] ON [TIMEOUT t] says it directly")
              for span in sorted(polled, key=lambda s: (s.file, s.start))]
    return Exploration(runs[0], tuple(runs[1:]), tuple(notes), asked_any)
