"""Processes for the panel tests and benchmark: a controller and panels on loopback.

Both are real `robolang` subprocesses (what an operator runs), so stopping one is a real
process ending. Imported by name from tests/panel and benchmarks (tests/ has no packages).
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CHROMIUM = os.environ.get("ROBOLANG_CHROMIUM", "/usr/bin/chromium")  # the system browser


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _spawn(args: list[str], ready: str, timeout: float = 60.0,
           env: dict | None = None) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "runtime.cli.main", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=None if env is None else {**os.environ, **env})
    deadline = time.monotonic() + timeout
    lines = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if ready in line:
            return proc, line
    proc.kill()
    raise AssertionError(f"`robolang {' '.join(args)}` did not start:\n{''.join(lines)}")


class ControllerProcess:
    """`robolang controller --arm ideal` on a fixed port, restartable on the same log."""

    def __init__(self, db: str, time_scale: float = 5.0, link_loss: str = "continue",
                 heartbeat: float = 0.5, token_file: str | None = None) -> None:
        self.db, self.port = db, free_port()
        self.args = ["controller", "--arm", "ideal", "--time-scale", str(time_scale),
                     "--port", str(self.port), "--db", db, "--link-loss", link_loss,
                     "--heartbeat", str(heartbeat)]
        if token_file is not None:  # on loopback too: then commands need `auth`
            self.args += ["--token-file", token_file]
        self.proc: subprocess.Popen | None = None

    @property
    def address(self) -> str:
        return f"127.0.0.1:{self.port}"

    def start(self) -> "ControllerProcess":
        self.proc, _ = _spawn(self.args, "listening on")
        return self

    def kill(self) -> None:
        """An unclean end (SIGKILL), as a crash or a power cut."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.kill()


class PanelProcess:
    def __init__(self, controller: str, *args: str, env: dict | None = None) -> None:
        self.proc, line = _spawn(["panel", "--controller", controller, "--http", "0", *args],
                                 "robolang panel on ", env=env)
        self.output = line
        self.url = re.search(r"(http://\S+/)", line).group(1)
        self.pid = self.proc.pid

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        return self.proc.returncode


def launch_browser(playwright):
    return playwright.chromium.launch(executable_path=CHROMIUM,
                                      args=["--enable-unsafe-swiftshader", "--no-sandbox"])
