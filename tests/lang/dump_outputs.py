"""Every output of the language on a fixed set of programs, to compare two trees byte for byte.

Run from a tree with PYTHONPATH set to it (the code that runs is that tree's):
    PYTHONPATH=/work/main python tests/lang/dump_outputs.py > main.txt
    PYTHONPATH=$PWD python tests/lang/dump_outputs.py > this.txt && cmp main.txt this.txt
(`--digest` prints one SHA-256 per program instead). The programs: every examples/*.robot, every
.robot file under tests/, benchmarks/bench_check.generate(10000) and generate_structured(6000).
Per program: the AST's repr (every node and span), the language diagnostics and the full
check's (motion included), each rendered human, concise and JSON, the IR as JSON (the default
story, the other input stories, the code with its control flow), the IR as flat source and the
formatter's output. Not a test (it needs a second tree to compare with): a tool for a change
that must leave every output as it was (issue 17's speed work on lang/).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))


def programs() -> list[tuple[str, str]]:
    """(name, text) of every program dumped, in a fixed order."""
    saved = list(sys.path)
    from bench_check import generate, generate_structured  # (it puts its own tree first)
    sys.path[:] = saved  # the code compared stays the PYTHONPATH tree's

    files = sorted(ROOT.glob("examples/*.robot")) + sorted(ROOT.glob("tests/**/*.robot"))
    out = [(str(p.relative_to(ROOT)), p.read_bytes().decode("utf-8", "replace")) for p in files]
    out.append(("generate(10000)", generate(10_000)))
    out.append(("generate_structured(6000)", generate_structured(6_000)))
    return out


def dump(name: str, text: str, robot) -> str:
    """Every output for one program, as one text."""
    from lang.code import code_to_json
    from lang.compiler import compile_source
    from lang.format import format_source
    from lang.ir_json import program_to_json, program_to_source
    from lang.parser import parse
    from lang.render import render
    from lang.source import SourceFile
    from runtime.motion.check import check_source

    parts = [f"=== {name}"]
    module, syntax = parse(SourceFile.from_text(name, text))
    parts += ["--- ast", repr(module), repr(syntax)]
    result = compile_source(text, name, dof=robot.dof, max_tool_speed=robot.max_cartesian_speed)
    for title, diagnostics, sources in (
            ("language", result.diagnostics, result.sources),
            ("check", *_checked(check_source(text, name, robot)))):
        for form in ("human", "concise", "json"):
            parts += [f"--- {title} {form}", render(diagnostics, sources, format=form, files=1)]
    parts += ["--- repr of diagnostics", repr(result.diagnostics)]
    if result.program is not None:
        parts += ["--- ir", json.dumps(program_to_json(result.program), indent=1),
                  "--- code", json.dumps(code_to_json(result.code), indent=1),
                  "--- source", program_to_source(result.program)]
    for k, path in enumerate(result.paths):
        parts += [f"--- story {k + 1}", json.dumps(program_to_json(path), indent=1)]
    parts += [f"--- tool {result.tool!r} reads_inputs {result.reads_inputs!r}"]
    try:
        formatted = format_source(text, name)
        parts += ["--- format", repr(formatted)]
    except Exception as exc:  # noqa: BLE001 - what fails is an output too
        parts += ["--- format failed", repr(exc)]
    return "\n".join(parts) + "\n"


def _checked(checked) -> tuple:
    return checked.diagnostics, checked.sources


def main() -> None:
    from kinematics import default_robot

    import lang
    import runtime

    print(f"(lang from {Path(lang.__file__).parent}, runtime from "
          f"{Path(runtime.__file__).parent})", file=sys.stderr)
    robot = default_robot()
    digest = "--digest" in sys.argv
    for name, text in programs():
        out = dump(name, text, robot)
        if digest:
            print(hashlib.sha256(out.encode()).hexdigest(), name)
        else:
            sys.stdout.write(out)


if __name__ == "__main__":
    main()
