"""The analysed grammar is cached between processes in a private folder, and a bad cache file
costs a rebuild, never a wrong parse."""

from __future__ import annotations

import os
import stat
from importlib import resources

from lark import Lark

from lang import parser
from lang.source import SourceFile

GRAMMAR = resources.files("lang").joinpath("grammar.lark").read_text(encoding="utf-8")


def test_the_cache_is_a_file_in_a_private_folder_of_the_users_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    where = parser._table_cache(GRAMMAR)
    assert isinstance(where, str) and os.path.dirname(where) == str(tmp_path / "robolang")
    assert stat.S_IMODE(os.stat(tmp_path / "robolang").st_mode) == 0o700
    assert parser._table_cache(GRAMMAR + "\n// changed") != where  # one file per grammar


def test_no_cache_in_a_folder_others_may_write(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    (tmp_path / "robolang").mkdir(mode=0o700)
    os.chmod(tmp_path / "robolang", 0o777)
    assert parser._table_cache(GRAMMAR) is False


def test_no_cache_where_the_folder_cannot_be_made(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    assert parser._table_cache(GRAMMAR) is False


def _build(cache: str) -> Lark:
    return Lark(GRAMMAR, parser="lalr", maybe_placeholders=True,
                transformer=parser._ToAst(parser._Context("", True)), cache=cache)


def test_a_corrupt_or_foreign_cache_file_is_rebuilt_and_parses_the_same(tmp_path):
    text = "POS a = XYZPR(300, 0, 200, -90, 0)\nREPEAT 2\n  MOVEJ a SPEED 20\nEND\nMOVEJ (\n"
    expected = repr(parser.parse(SourceFile.from_text("t.robot", text)))
    for garbage in (b"", b"0123\n", b"\x80\x04garbage" * 100):
        cache = tmp_path / "grammar.lark"
        cache.write_bytes(garbage)
        lark = _build(str(cache))
        assert cache.read_bytes() != garbage  # rewritten by the rebuild
        conf = parser.Conf(lark.parser.parser.parser.parse_table, parser.list_callbacks(
            lark.parser.parser.parser.callbacks,
            lambda m, b=parser._ToAst(parser._Context("t.robot", False)): getattr(b, m.__name__)), "start")
        assert repr(parser._parse(lark, SourceFile.from_text("t.robot", text), conf)) == expected
        reloaded = _build(str(cache))  # from the file just written
        assert reloaded.parser.parser.parser.parse_table.states.keys() == \
            lark.parser.parser.parser.parse_table.states.keys()
