"""Children die with the controller, even when it is killed with SIGKILL.

A killed process runs no code, so the cleanup has to live elsewhere: a tiny watchdog process
(this file run as a script, standard library only) holds the read end of a pipe whose only
writer is the controller. While the controller lives, the watchdog notes its descendants (the
checker's worker and anything it starts; from /proc, with their start times so a
reused pid is never hit). When the pipe reaches end-of-file without a goodbye, the controller
is gone: the watchdog kills every descendant it noted and exits. On a clean shutdown the
controller says `bye` and the watchdog exits without touching anything. Linux only (/proc);
elsewhere the watchdog just waits for the pipe to close.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

SCAN_EVERY = 0.5  # s between looks at the controller's descendants


class Lifeline:
    """The controller's side: start the watchdog, ask it to look now, say goodbye."""

    def __init__(self, proc: subprocess.Popen) -> None:
        assert proc.stdin is not None
        self.proc = proc
        self._pipe = proc.stdin
        self._lock = threading.Lock()

    @classmethod
    def start(cls) -> "Lifeline":
        proc = subprocess.Popen([sys.executable, "-I", os.path.abspath(__file__), str(os.getpid())],
                                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, close_fds=True)
        return cls(proc)

    def _say(self, word: bytes) -> None:
        with self._lock:
            try:
                self._pipe.write(word + b"\n")
                self._pipe.flush()
            except (OSError, ValueError):
                pass

    def watch(self) -> None:
        """Look at the descendants now (a child was just started)."""
        self._say(b"scan")

    def close(self) -> None:
        self._say(b"bye")
        try:
            self._pipe.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=5.0)


# -- the watchdog process ---------------------------------------------------------------------


def _stat(pid: int) -> tuple[int, int] | None:
    """(parent pid, start time) of a process, from /proc/PID/stat."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            data = handle.read()
    except OSError:
        return None
    fields = data[data.rindex(b")") + 2:].split()  # the name may hold spaces and parentheses
    return int(fields[1]), int(fields[19])


def descendants(root: int) -> dict[int, int]:
    """pid -> start time of every process below `root`."""
    children: dict[int, list[int]] = {}
    starts: dict[int, int] = {}
    try:
        pids = [int(name) for name in os.listdir("/proc") if name.isdigit()]
    except OSError:
        return {}
    for pid in pids:
        info = _stat(pid)
        if info is not None:
            children.setdefault(info[0], []).append(pid)
            starts[pid] = info[1]
    found, todo = {}, list(children.get(root, ()))
    while todo:
        pid = todo.pop()
        if pid not in found and pid != os.getpid():
            found[pid] = starts[pid]
            todo.extend(children.get(pid, ()))
    return found


def _watchdog(parent: int) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the controller's to handle
    seen: dict[int, int] = {}
    lock = threading.Lock()
    done = threading.Event()

    def scan() -> None:
        found = descendants(parent)
        with lock:
            seen.update(found)

    def scanner() -> None:
        while not done.wait(SCAN_EVERY):
            scan()

    threading.Thread(target=scanner, daemon=True).start()
    scan()
    for line in sys.stdin.buffer:
        word = line.strip()
        if word == b"bye":
            return 0
        if word == b"scan":
            scan()
    done.set()  # end of file without a goodbye: the controller was killed
    with lock:
        noted = dict(seen)
    for pid, start in noted.items():
        info = _stat(pid)
        if info is not None and info[1] == start:  # the same process, not a reused pid
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
    return 0


if __name__ == "__main__":
    sys.exit(_watchdog(int(sys.argv[1])))
