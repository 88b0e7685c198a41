"""Settings of the whole process for the batch commands (check, compile, dryrun, run), applied only
when the process is robolang's own: the console script, never a program that calls
`runtime.cli.main.main(argv)` (the tests, a user's script), whose process is not ours to tune.

- glibc's malloc hands a block over its mmap threshold back to the kernel when it is freed, and
  trims the top of its heap past a trim threshold; both thresholds start small (128 kB) and grow
  with what is freed. A check allocates and frees numpy arrays of 100 kB to a few MB thousands
  of times (path batches, path time scaling chunks, setpoint windows), so many of them came
  back as fresh pages, zeroed by the kernel: half of a 10,000-line check's 78,000 page faults
  (`peers.py --only scaling` prints them). Fixed thresholds of
  32 MB (mmap) and 64 MB (trim) keep freed memory for the next array; what a batch process
  keeps is at most the trim threshold beyond what it uses, and larger arrays are mapped as before.
- OpenBLAS starts a thread per core when numpy is imported, which spin waiting for work; no
  batch command does linear algebra large enough to share out, so one thread is asked for
  (unless the user set OPENBLAS_NUM_THREADS), before numpy is imported.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

BATCH_COMMANDS = frozenset({"check", "compile", "dryrun", "run"})  # not the long-lived servers
MMAP_THRESHOLD = 32 << 20  # bytes: blocks at least this large are still mapped and unmapped
TRIM_THRESHOLD = 64 << 20  # bytes of free heap top kept before it is given back

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)


@dataclass(frozen=True)
class ProcessSettings:
    """What `tune_for` applied (for the tests: neither setting can be read back)."""

    allocator: bool  # glibc's malloc thresholds were set
    blas_threads: bool  # OPENBLAS_NUM_THREADS was set to 1


def tune_for(command: str | None) -> ProcessSettings:
    """Apply this module's settings when `command` is a batch command; nothing otherwise."""
    if command not in BATCH_COMMANDS:
        return ProcessSettings(False, False)
    blas = "numpy" not in sys.modules and "OPENBLAS_NUM_THREADS" not in os.environ
    if blas:
        os.environ["OPENBLAS_NUM_THREADS"] = "1"
    return ProcessSettings(_keep_freed_memory(), blas)


def _keep_freed_memory() -> bool:
    """Fix glibc's thresholds (see the module docstring); False where malloc is not glibc's."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        if not hasattr(libc, "gnu_get_libc_version"):  # not glibc: its parameter numbers may differ
            return False
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
