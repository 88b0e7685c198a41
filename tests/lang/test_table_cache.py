"""The parser's own tables (lang/lalr.py) are plain data cached in the user's private cache
folder: a warm check does not import Lark, and a missing, stale, corrupt or unreadable cache
file is rebuilt silently (never a traceback), the parse unchanged."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from lang import lalr, parser
from lang.source import SourceFile

ROOT = Path(__file__).resolve().parents[2]
GRAMMAR = parser._grammar()
TEXT = "POS a = XYZPR(300, 0, 200, -90, 0)\nREPEAT 2\n  MOVEJ a SPEED 20\nEND\nMOVEJ (\n"


def _parse_with(tables: lalr.Tables) -> str:
    builder = parser._ToAst(parser._Context("t.robot", False))
    compiled = lalr.Parser(tables, lambda name: getattr(builder, name), parser.Lexer(tables.lexer))
    return repr(parser._parse_text(SourceFile.from_text("t.robot", TEXT), compiled))


EXPECTED = repr(parser.parse(SourceFile.from_text("t.robot", TEXT)))


def _builds(folder: Path) -> tuple[lalr.Tables, int]:
    """load_tables from `folder`, and how many times it had to build with Lark."""
    count = [0]

    def build():
        count[0] += 1
        return parser._lark()
    return lalr.load_tables(GRAMMAR, str(folder), build), count[0]


def _cache_file(folder: Path) -> Path:
    return folder / f"tables-{lalr.tables_key(GRAMMAR)}.pickle"


def test_built_once_then_loaded(tmp_path):
    tables, builds = _builds(tmp_path)
    assert builds == 1 and _cache_file(tmp_path).is_file()
    again, builds = _builds(tmp_path)
    assert builds == 0 and again == tables
    assert _parse_with(again) == EXPECTED


@pytest.mark.parametrize("content", [
    b"", b"0123\n", b"\x80\x04garbage" * 100,  # not a pickle, or a broken one
    pickle.dumps({"key": "x"}),  # a pickle of something else
    pickle.dumps(("not", "tables")),
    b"\x80\x04\x95\x1a\x00\x00\x00\x00\x00\x00\x00\x8c\x0bno_such_mod\x94\x8c\x01X\x94\x93\x94.",
])
def test_a_corrupt_or_foreign_file_is_rebuilt_silently(tmp_path, content):
    _cache_file(tmp_path).write_bytes(content)
    tables, builds = _builds(tmp_path)
    assert builds == 1 and _cache_file(tmp_path).read_bytes() != content  # rewritten
    assert _parse_with(tables) == EXPECTED
    assert _builds(tmp_path)[1] == 0  # and loaded next time


def test_a_truncated_file_is_rebuilt(tmp_path):
    _builds(tmp_path)
    whole = _cache_file(tmp_path).read_bytes()
    _cache_file(tmp_path).write_bytes(whole[: len(whole) // 2])
    tables, builds = _builds(tmp_path)
    assert builds == 1 and _parse_with(tables) == EXPECTED


def _framed(payload: bytes) -> bytes:
    import hashlib
    return lalr._MAGIC + b"\n" + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload


def test_tables_of_another_key_or_shape_are_rebuilt(tmp_path):
    good, _ = _builds(tmp_path)
    for bad in (good._replace(key="0" * 16), good._replace(actions="x"),
                good._replace(start_state=-5), good._replace(rules=[("not", "a spec")]),
                good._replace(dropped=["_NL"])):
        _cache_file(tmp_path).write_bytes(_framed(pickle.dumps(bad)))
        tables, builds = _builds(tmp_path)
        assert builds == 1 and tables == good
    _cache_file(tmp_path).write_bytes(_framed(pickle.dumps(good)))
    assert _builds(tmp_path)[1] == 0  # (the frame itself is right)


def test_a_flipped_bit_is_caught_by_the_checksum(tmp_path):
    _builds(tmp_path)
    content = bytearray(_cache_file(tmp_path).read_bytes())
    content[len(content) // 2] ^= 0x01
    _cache_file(tmp_path).write_bytes(bytes(content))
    tables, builds = _builds(tmp_path)
    assert builds == 1 and _parse_with(tables) == EXPECTED


def test_a_stale_file_is_not_used(tmp_path):
    """Another grammar, Lark or format: another key, so another file."""
    assert lalr.tables_key(GRAMMAR + "\n// changed") != lalr.tables_key(GRAMMAR)
    _builds(tmp_path)
    (tmp_path / f"tables-{lalr.tables_key(GRAMMAR)}.pickle").rename(tmp_path / "tables-old.pickle")
    assert _builds(tmp_path)[1] == 1


def test_an_unreadable_or_unwritable_cache_costs_a_build_not_an_error(tmp_path):
    _cache_file(tmp_path).mkdir()  # neither readable as a file nor replaceable by one
    tables, builds = _builds(tmp_path)
    assert builds == 1 and _parse_with(tables) == EXPECTED
    assert not list(tmp_path.glob("*.tmp"))  # no half-written file left behind


def test_no_cache_folder_builds_every_time():
    tables = lalr.load_tables(GRAMMAR, None, parser._lark)
    assert _parse_with(tables) == EXPECTED


def test_the_key_does_not_need_lark_imported():
    import lark

    assert lalr.lark_version() == lark.__version__


def _run(code: str, cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, XDG_CACHE_HOME=str(cache), PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


CHECK = """
import sys
from lang.parser import parse
from lang.source import SourceFile
module, diagnostics = parse(SourceFile.from_text("t.robot", open("examples/pick_and_place.robot").read()))
module2, diagnostics2 = parse(SourceFile.from_text("u.robot", "MOVEJ (\\n"))
assert module is not None and not diagnostics and diagnostics2, (module, diagnostics)
print("lark" in sys.modules)
"""


def test_a_warm_parse_does_not_import_lark_and_a_broken_cache_is_rebuilt(tmp_path):
    cold = _run(CHECK, tmp_path)
    assert cold.returncode == 0, cold.stderr
    assert cold.stdout.split() == ["True"]  # built with Lark, then cached
    warm = _run(CHECK, tmp_path)
    assert warm.returncode == 0, warm.stderr
    assert warm.stdout.split() == ["False"]  # syntax errors included: no Lark
    for cache in (tmp_path / "robolang").glob("tables-*.pickle"):
        cache.write_bytes(b"\x80\x04broken")
    broken = _run(CHECK, tmp_path)
    assert broken.returncode == 0 and broken.stderr == "", broken.stderr
    assert broken.stdout.split() == ["True"]


def test_fast_constructors_make_real_instances_by_either_path():
    """lang.source.fast_constructor: through a twin class (the slots in the same order) or,
    for a class whose layout differs (a slotted base), through the slots' descriptors."""
    import dataclasses

    from lang import ast
    from lang.source import Span, fast_constructor

    @dataclasses.dataclass(frozen=True, slots=True)
    class Base:
        a: int

    @dataclasses.dataclass(frozen=True, slots=True)
    class Derived(Base):
        b: str

    for cls, values in ((Span, ("f", 1, 2, 3, 4, 5, 6)), (ast.Name, ("x", None)),
                        (Derived, (1, "two"))):
        made = fast_constructor(cls)(*values)
        normal = cls(*values)
        assert type(made) is cls and made == normal and hash(made) == hash(normal)
        assert repr(made) == repr(normal) and dataclasses.astuple(made) == values
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(made, dataclasses.fields(cls)[0].name, 0)


def test_without_readable_tables_lark_parses_the_same(monkeypatch):
    """A Lark whose internals lang/lalr.py cannot read: TablesUnavailable, no tables, and parse
    falls back on Lark's own lexer and loop, with the same results."""
    texts = (TEXT, (ROOT / "examples" / "palletize.robot").read_text(), "MOVEJ @\nREPEAT 2\n")
    expected = [repr(parser.parse(SourceFile.from_text("t.robot", t))) for t in texts]

    def unreadable(contextual_lexer):
        raise ValueError("not this Lark")

    monkeypatch.setattr(lalr, "lexer_spec", unreadable)
    with pytest.raises(lalr.TablesUnavailable):
        lalr.load_tables(GRAMMAR, None, parser._lark)
    monkeypatch.setattr(parser, "_cache_folder", lambda: None)
    assert parser._tables.__wrapped__() is None  # (the process's own stay cached)
    monkeypatch.setattr(parser, "_conf", lambda file, plus: None)  # as without tables
    assert [repr(parser.parse(SourceFile.from_text("t.robot", t))) for t in texts] == expected
