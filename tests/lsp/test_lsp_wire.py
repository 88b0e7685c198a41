"""The server on the wire: bytes that are not JSON or not UTF-8 never stop it, and the other
commands never load it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _frame(body: bytes) -> bytes:
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


def _message(payload: dict) -> bytes:
    return _frame(json.dumps(payload).encode())


def _read_messages(stream, out: list, done: threading.Event) -> None:
    while True:
        header = b""
        while not header.endswith(b"\r\n\r\n"):
            byte = stream.read(1)
            if not byte:
                done.set()
                return
            header += byte
        length = int(header.split(b"Content-Length:")[1].split(b"\r\n")[0])
        out.append(json.loads(stream.read(length)))


def test_invalid_utf8_and_broken_json_messages_are_dropped_and_the_server_keeps_serving(tmp_path):
    server = subprocess.Popen([sys.executable, "-m", "runtime.cli.main", "lsp"], cwd=ROOT,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, env={**os.environ, "PYTHONPATH": str(ROOT)})
    messages: list = []
    done = threading.Event()
    reader = threading.Thread(target=_read_messages, args=(server.stdout, messages, done), daemon=True)
    reader.start()
    uri = (tmp_path / "a.robot").as_uri()
    try:
        server.stdin.write(_message({"jsonrpc": "2.0", "id": 1, "method": "initialize",
                                     "params": {"capabilities": {}, "processId": None,
                                                "rootUri": None}}))
        server.stdin.write(_message({"jsonrpc": "2.0", "method": "initialized", "params": {}}))
        opened = json.dumps({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {
            "textDocument": {"uri": uri, "languageId": "robolang", "version": 1,
                             "text": "HOME XX\n"}}}).encode().replace(b"XX", b"\xff\xfe")
        server.stdin.write(_frame(opened))  # not UTF-8
        server.stdin.write(_frame(b"{this is not json"))
        server.stdin.write(_message({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {
            "textDocument": {"uri": uri, "languageId": "robolang", "version": 2, "text": "HOME\n"}}}))
        server.stdin.write(_message({"jsonrpc": "2.0", "id": 2, "method": "textDocument/hover",
                                     "params": {"textDocument": {"uri": uri},
                                                "position": {"line": 0, "character": 1}}}))
        server.stdin.flush()
        for _ in range(600):
            if any(m.get("id") == 2 for m in messages) or done.is_set():
                break
            threading.Event().wait(0.1)
        (answer,) = [m for m in messages if m.get("id") == 2]
        assert "HOME" in answer["result"]["contents"]["value"]
        server.stdin.write(_message({"jsonrpc": "2.0", "id": 3, "method": "shutdown"}))
        server.stdin.write(_message({"jsonrpc": "2.0", "method": "exit"}))
        server.stdin.flush()
        assert server.wait(timeout=60) == 0
    finally:
        if server.poll() is None:
            server.kill()


def test_other_commands_do_not_import_the_language_server():
    code = ("import sys, runtime.cli.main as m; m.build_parser(); "
            "assert not [n for n in sys.modules if n.startswith(('pygls', 'lsprotocol', 'runtime.lsp'))]")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0, run.stderr


def test_lsp_with_a_bad_robot_file_says_so_and_exits_2(tmp_path):
    bad = tmp_path / "arm.toml"
    bad.write_text("this is not toml [")
    run = subprocess.run([sys.executable, "-m", "runtime.cli.main", "--robot", str(bad), "lsp"],
                         cwd=ROOT, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert run.returncode == 2 and "Traceback" not in run.stderr and run.stderr
