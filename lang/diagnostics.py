"""Diagnostics as data: what every phase returns instead of printing or raising.

Shaped like rustc's and ruff's: a stable code, a severity, a message, a primary labelled span,
secondary labels, notes, and a help line carrying a concrete fix where one exists. Rendering to
text or JSON is `render.py`'s job.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from .source import Span


class Severity(str, Enum):
    ERROR = "error"
    WARNING = "warning"
    NOTE = "note"


@dataclass(frozen=True)
class Label:
    """A span with a short text, underlined in a code frame."""

    span: Span
    message: str = ""


@dataclass(frozen=True)
class Diagnostic:
    """One problem found: code, severity, message, where (labels) and how to fix it."""

    code: str
    severity: Severity
    message: str
    primary: Label
    secondary: tuple[Label, ...] = ()
    notes: tuple[str, ...] = ()
    help: str | None = None
    #: Machine-readable fix values (e.g. {"speed_percent": 63}) for editors and the JSON form.
    fix: tuple[tuple[str, object], ...] = field(default=())
    #: The calls and loop passes that led here (ir.Frame, outermost first); rendered as notes.
    chain: tuple = field(default=())

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    def to_json(self) -> dict:
        return {
            "code": self.code,
            "severity": self.severity.value,
            "message": self.message,
            "span": self.primary.span.to_json(),
            "label": self.primary.message,
            "secondary": [{"span": l.span.to_json(), "label": l.message} for l in self.secondary],
            "notes": list(self.notes),
            "help": self.help,
            "fix": dict(self.fix),
            "chain": [{"kind": f.kind, "name": f.name, "span": f.span.to_json(),
                       "iteration": f.iteration} for f in self.chain],
        }


def error(code: str, message: str, span: Span, label: str = "", **extra) -> Diagnostic:
    return Diagnostic(code, Severity.ERROR, message, Label(span, label), **extra)


def warning(code: str, message: str, span: Span, label: str = "", **extra) -> Diagnostic:
    return Diagnostic(code, Severity.WARNING, message, Label(span, label), **extra)

