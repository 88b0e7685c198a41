"""Opening an output file the way `-o` promises: a failure never leaves a half-written file in
place of a good one, and only files are ever replaced.

- `-` is standard output.
- A regular file (or a new path) is written to a temporary file beside it that replaces it only
  when complete; the replacement keeps the mode of the file it replaces (new files get the
  umask's default, as a plain open() would give them).
- Anything else (a character device such as /dev/null, a FIFO) is written through, never
  replaced. A symlink stays a symlink: its target is what gets written (atomically, if the
  target is a regular file).
- A temporary file is named `.NAME.robolang-XXXX.part` and held under an exclusive flock while
  it is written. A writer killed with SIGKILL cannot clean up, but the kernel drops its lock, so
  the next write into that folder removes every such file nobody holds (see `sweep_partials`).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import stat
import sys
import tempfile
import time
from pathlib import Path

STDOUT = "-"
PARTIAL_MARK = ".robolang-"
PARTIAL_SUFFIX = ".part"
FRESH_SECONDS = 2.0  # a temporary this young may be between its creation and its lock: not swept


@contextlib.contextmanager
def open_output(path: str, binary: bool):
    """Yield a handle for writing `path` (see the module docstring for what each kind gets)."""
    if path == STDOUT:
        yield sys.stdout.buffer if binary else sys.stdout
        if binary:
            sys.stdout.buffer.flush()
        else:
            sys.stdout.flush()
        return
    target = Path(os.path.realpath(path))  # a symlink's target, so the link stays a link
    try:
        info = target.stat()
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, path) from None
    if info is not None and stat.S_ISDIR(info.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a directory", path)
    if info is not None and not stat.S_ISREG(info.st_mode):
        with _written_through(target, path, binary) as handle:
            yield handle
        return
    with replaced_atomically(str(target), binary, mode=None if info is None else stat.S_IMODE(info.st_mode),
                             shown=path) as handle:
        yield handle


@contextlib.contextmanager
def _written_through(target: Path, shown: str, binary: bool):
    """A device or FIFO: open it for writing as it is (O_TRUNC means nothing to these)."""
    try:
        handle = open(target, "wb" if binary else "w", encoding=_encoding(binary), newline=_newline(binary))
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, shown) from None
    try:
        with handle:
            yield handle
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, shown) from None


def _encoding(binary: bool) -> str | None:
    return None if binary else "utf-8"


def _newline(binary: bool) -> str | None:
    return None if binary else "\n"  # text is written with \n line ends on every platform


@contextlib.contextmanager
def replaced_atomically(path: str, binary: bool, mode: int | None = None, shown: str | None = None):
    """Yield a handle to a temporary file beside `path`; move it over `path` only on success.

    `mode`: permission bits for the result (those of the file being replaced); None gives the
    umask's default. `shown`: the name to put in errors (the user's, not a resolved one).
    """
    target = Path(path)
    shown = shown or path
    if target.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a directory", shown)
    folder = target.parent or Path(".")
    sweep_partials(folder)
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=f".{target.name}{PARTIAL_MARK}",
                                                 suffix=PARTIAL_SUFFIX, dir=folder)
    except OSError as exc:  # name the user's file, not the temporary one
        raise OSError(exc.errno, exc.strerror, shown) from None
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX)  # held until we exit or die: marks it as in use
        if mode is None:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask  # as a plain open() would create it, not mkstemp's 0600
        os.fchmod(descriptor, mode)
        with os.fdopen(descriptor, "wb" if binary else "w", encoding=_encoding(binary),
                       newline=_newline(binary)) as handle:
            yield handle
            handle.flush()
            os.replace(temporary, target)  # still under the lock, so no sweep can take it
    except OSError as exc:
        Path(temporary).unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, shown) from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def sweep_partials(folder: Path) -> list[Path]:
    """Remove the temporaries of writers that died (nobody holds their lock); returns them."""
    removed: list[Path] = []
    try:
        candidates = [p for p in folder.iterdir()
                      if p.name.startswith(".") and PARTIAL_MARK in p.name and p.name.endswith(PARTIAL_SUFFIX)]
    except OSError:
        return removed
    now = time.time()
    for candidate in candidates:
        try:
            descriptor = os.open(candidate, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError:
            continue
        try:
            info = os.fstat(descriptor)
            if not stat.S_ISREG(info.st_mode) or now - info.st_mtime < FRESH_SECONDS:
                continue
            try:
                fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                continue  # a live writer holds it
            candidate.unlink(missing_ok=True)
            removed.append(candidate)
        except OSError:
            continue
        finally:
            os.close(descriptor)
    return removed
