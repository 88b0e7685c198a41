"""`-o` as the user meets it (issues 10 and 11): only regular files are replaced, and atomically;
devices, FIFOs and symlinks' targets are written through; `-` is stdout; a replaced file keeps
its mode; a writer killed with SIGKILL leaves no temporary behind for long."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from runtime.atomic import FRESH_SECONDS, open_output, sweep_partials

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = str(ROOT / "examples" / "pick_and_place.robot")


def robolang(*argv, cwd=ROOT, **kwargs) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "runtime.cli.main", *argv], cwd=cwd, env=env,
                          capture_output=True, timeout=300, **kwargs)


def _can_mknod(tmp_path) -> bool:
    try:
        os.mknod(tmp_path / "probe", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except (PermissionError, OSError):
        return False
    (tmp_path / "probe").unlink()
    return True


def test_dryrun_into_a_character_device_writes_through_it(tmp_path):
    if not _can_mknod(tmp_path):
        pytest.skip("creating a device node needs CAP_MKNOD")
    device = tmp_path / "mynull"
    os.mknod(device, 0o666 | stat.S_IFCHR, os.makedev(1, 3))  # /dev/null's numbers
    done = robolang("dryrun", EXAMPLE, "-o", str(device), "--output-format", "csv")
    assert done.returncode == 0, done.stderr
    assert stat.S_ISCHR(device.stat().st_mode)  # still the device, not a 424 kB file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mynull"]


@pytest.mark.parametrize("command", ["dryrun", "compile"])
def test_output_through_a_symlink_to_a_device_keeps_both(tmp_path, command):
    link = tmp_path / "null.csv"
    link.symlink_to("/dev/null")
    extra = ["--output-format", "csv"] if command == "dryrun" else []
    done = robolang(command, EXAMPLE, "-o", str(link), *extra)
    assert done.returncode == 0, done.stderr
    assert link.is_symlink() and os.readlink(link) == "/dev/null"
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


@pytest.mark.parametrize("command,name", [("dryrun", "link.csv"), ("compile", "link.json")])
def test_symlink_stays_a_symlink_and_its_target_is_written(tmp_path, command, name):
    target = tmp_path / "data" / ("real.csv" if command == "dryrun" else "real.json")
    target.parent.mkdir()
    target.write_text("old\n")
    link = tmp_path / name
    link.symlink_to(target)
    done = robolang(command, EXAMPLE, "-o", str(link))
    assert done.returncode == 0, done.stderr
    assert link.is_symlink() and link.resolve() == target
    text = target.read_text()
    assert text != "old\n" and (text.startswith("time_s,") if command == "dryrun" else text.startswith("{"))
    assert sorted(p.name for p in target.parent.iterdir()) == [target.name]  # no temporary left


def test_dryrun_into_a_fifo_writes_through_it(tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()))
    reader.start()
    done = robolang("dryrun", EXAMPLE, "-o", str(fifo))
    reader.join(timeout=60)
    assert done.returncode == 0, done.stderr
    assert stat.S_ISFIFO(fifo.stat().st_mode)
    assert received and received[0].startswith(b"time_s,file,line,")


def test_dash_is_stdout_for_dryrun(tmp_path):
    done = robolang("dryrun", EXAMPLE, "-o", "-", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.decode().splitlines()
    assert lines[0].startswith("time_s,file,line,instruction,")
    assert len(lines) > 1000 and all(line[0].isdigit() for line in lines[1:])  # only setpoints
    assert b"cycle time" in done.stderr  # the summary moved to stderr
    assert list(tmp_path.iterdir()) == []  # no file named "-"


def test_dash_is_stdout_for_dryrun_npz(tmp_path):
    done = robolang("dryrun", EXAMPLE, "-o", "-", "--output-format", "npz", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (tmp_path / "got.npz").write_bytes(done.stdout)
    with np.load(tmp_path / "got.npz") as data:
        assert data["q"].shape[1] == 5


def test_dash_is_stdout_for_compile(tmp_path):
    done = robolang("compile", EXAMPLE, "-o", "-", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(b"{") and list(tmp_path.iterdir()) == []


def test_dash_is_stdout_for_run_out(tmp_path):
    script = tmp_path / "short.robot"
    script.write_text("MOVEJ XYZPR(300, 0, 200, -90, 0)\n")
    done = robolang("run", str(script), "--out", "-", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(b"time_s,file,line,")
    assert b"PASS" in done.stderr and sorted(p.name for p in tmp_path.iterdir()) == ["short.robot"]


@pytest.mark.parametrize("command,name", [("dryrun", "out.csv"), ("compile", "ir.json")])
def test_replacing_a_file_keeps_its_mode(tmp_path, command, name):
    out = tmp_path / name
    out.write_text("secret\n")
    out.chmod(0o600)
    done = robolang(command, EXAMPLE, "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert out.read_text() != "secret\n"
    assert stat.S_IMODE(out.stat().st_mode) == 0o600


def test_a_new_file_gets_the_umask_default(tmp_path):
    out = tmp_path / "new.csv"
    done = robolang("dryrun", EXAMPLE, "-o", str(out), preexec_fn=lambda: os.umask(0o027))
    assert done.returncode == 0, done.stderr
    assert stat.S_IMODE(out.stat().st_mode) == 0o640


KILLED_WRITER = """
import sys, time
from runtime.atomic import open_output
with open_output(sys.argv[1], binary=False) as handle:
    handle.write("partial " * 1000)
    handle.flush()
    print("writing", flush=True)
    time.sleep(600)
"""


def test_an_export_killed_with_sigkill_leaves_no_temporary_on_the_next_run(tmp_path):
    out = tmp_path / "setpoints.csv"
    out.write_text("good\n")
    writer = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(out)], cwd=ROOT,
                              env=dict(os.environ, PYTHONPATH=str(ROOT)), stdout=subprocess.PIPE)
    assert writer.stdout.readline() == b"writing\n"
    partials = [p for p in tmp_path.iterdir() if p.name != "setpoints.csv"]
    assert len(partials) == 1 and partials[0].name.endswith(".part")
    assert sweep_partials(tmp_path) == []  # alive and locked: never swept, however old
    os.utime(partials[0], (time.time() - 10 * FRESH_SECONDS,) * 2)
    assert sweep_partials(tmp_path) == []
    writer.send_signal(signal.SIGKILL)
    writer.wait(timeout=30)
    assert partials[0].exists() and out.read_text() == "good\n"  # the good file was never touched
    os.utime(partials[0], (time.time() - 10 * FRESH_SECONDS,) * 2)
    done = robolang("dryrun", EXAMPLE, "-o", str(out))  # the next export sweeps it
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["setpoints.csv"]


def test_a_young_unlocked_temporary_is_not_swept(tmp_path):
    """Between mkstemp and flock a writer's file is unlocked: its age protects it."""
    young = tmp_path / ".x.csv.robolang-abc.part"
    young.write_text("")
    assert sweep_partials(tmp_path) == [] and young.exists()


def test_a_failed_write_keeps_the_old_file_and_leaves_nothing(tmp_path):
    out = tmp_path / "keep.csv"
    out.write_text("previous\n")
    with pytest.raises(RuntimeError):
        with open_output(str(out), binary=False) as handle:
            handle.write("half")
            raise RuntimeError("failed half way")
    assert out.read_text() == "previous\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.csv"]


def test_a_real_dryrun_killed_mid_export_is_cleaned_up_by_the_next(tmp_path):
    """`robolang dryrun -o` itself, SIGKILLed while its temporary file grows."""
    script = tmp_path / "long.robot"
    script.write_text("MOVEJ 0, 90, -90, -90, 0\nDELAY 3000\n")  # 300,000 setpoints: seconds of writing
    out = tmp_path / "out" / "setpoints.csv"
    out.parent.mkdir()
    out.write_text("good\n")
    writer = subprocess.Popen([sys.executable, "-m", "runtime.cli.main", "dryrun", str(script), "-o", str(out)],
                              cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = None
    deadline = time.monotonic() + 240
    while partial is None and writer.poll() is None and time.monotonic() < deadline:
        found = [p for p in out.parent.iterdir() if p.name.endswith(".part")]
        partial = found[0] if found and found[0].stat().st_size > 0 else None
        time.sleep(0.01)
    writer.send_signal(signal.SIGKILL)
    writer.wait(timeout=30)
    assert partial is not None, "the export finished before it could be killed"
    assert partial.exists() and out.read_text() == "good\n"  # killed: its temporary is left, the file kept
    os.utime(partial, (time.time() - 10 * FRESH_SECONDS,) * 2)
    (tmp_path / "short.robot").write_text("MOVEJ 0, 90, -90, -90, 0\n")
    done = robolang("dryrun", str(tmp_path / "short.robot"), "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.parent.iterdir()) == ["setpoints.csv"]
    assert out.read_text().startswith("time_s,")


def test_a_full_device_is_reported_and_kept(tmp_path):
    """`-o /dev/full` (here through a symlink, so a regression could only replace the link)."""
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    link = tmp_path / "full.csv"
    link.symlink_to("/dev/full")
    done = robolang("dryrun", EXAMPLE, "-o", str(link))
    assert done.returncode == 2
    assert b"cannot write" in done.stderr and b"No space left" in done.stderr
    assert b"Traceback" not in done.stderr
    assert link.is_symlink() and stat.S_ISCHR(os.stat("/dev/full").st_mode)
