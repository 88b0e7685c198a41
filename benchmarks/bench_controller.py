"""Controller figures: loop lateness (with and without 1,000 watchers), the tick rate it keeps
at 1-100 × real time, log throughput.

    python benchmarks/bench_controller.py [--quick] [--watchers N] [--pairs N] [--window S]
                                          [--no-realtime] [--no-affinity] [--clients-anywhere]
                                          [--wake-early MS] [--lateness-only] [--trace]

The loop runs in this process with the ideal arm (the arm's own cost is not measured), the
checker in its worker process, and the interpreter switch interval the CLI sets (1 ms). Each
case runs programs back to back for a fixed window of wall time (a fast run at 100 × ends in
a fraction of a second: one run alone is too short to measure). Watchers are raw subscribers
in a separate process (`--swarm`), each taking every sample and pinging every heartbeat, so
their own reading costs this process nothing. `--no-realtime` measures the fallback where
SCHED_FIFO is not permitted; `--no-affinity` leaves every thread free to run on any core.
With a core reserved for the loop, the watchers' process keeps to the other cores (where
the front is), as clients on other machines would; `--clients-anywhere` lets it run on the
loop's core too (the kernel may then run their system calls there: see runtime/controller/
sched.py). `--wake-early MS` sets how long before each deadline the loop wakes and spins
(sched.sleep_until; the controller's own is sched.WAKE_EARLY, 0.5 ms at 1 ×; 0 sleeps to the
deadline, as the loop did before). `--trace`
(Linux, perf, root) traces one run without watchers and one with and prints where each
tick's lateness went: timer, waiting for the core (and who had it), the interpreter.

The rule ("1,000 watchers with the loop's lateness where it is with none"), fixed before any
figure it judges was seen, not to be tuned after:

* Runs at 1 × come in interleaved pairs, none / N watchers, then N / none, ... (the order
  alternates, so a steady drift in the machine's load falls on both sides alike); at least
  MIN_PAIRS = 5 pairs. Each run is a fresh controller, `--window` s of programs.
* Per pair, the differences d99 = p99(N) - p99(none) and dmax = max(N) - max(none) of the
  loop's wake-up lateness. p99 and max, not p50: a loop that waits on clients shows in its
  tail; the median is set by the sleep's own wake-up cost (printed, not judged).
* Met when the median over pairs of d99 is at most max(0.05 ms, 25 % of the median p99
  without watchers) and the median of dmax at most max(0.10 ms, 25 % of the median max
  without watchers); else not met. Why these: 0.05 ms is 0.5 % of the 10 ms period, about one
  context switch and cache refill on this kind of virtual machine, far below what changes the
  setpoints the arm follows; the max is a single sample per run, set by the rarest event on a
  shared host, so its floor is doubled (0.10 ms, 1 % of the period). 25 % keeps the rule
  meaningful on a machine whose own figures are larger. The median over pairs (not the mean,
  not every pair) lets up to two of five pairs be disturbed by someone else's burst of work
  without deciding the verdict, and a paired difference cancels the load shared by a pair.
* Invalid (neither met nor not met) when there are fewer than 5 pairs, a run did not keep its
  100 Hz pace (fewer ticks, or a resync), or a run had watchers missing or lost.

The load average (1 min) is printed at the start and the end, and with each run: the
machine is shared, and figures mean little without it.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, ROOT)


def swarm(port: int, count: int, seconds: float) -> None:
    """A separate process: `count` watchers subscribed live to every sample, read and dropped.
    Prints one JSON line when all are subscribed, and one with what they received at the end."""
    import selectors
    import socket

    try:
        import resource
        soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
        resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, max(soft, count + 64)), hard))
    except (ImportError, ValueError, OSError):
        pass
    sel = selectors.DefaultSelector()
    socks = []
    for _ in range(count):
        s = socket.create_connection(("127.0.0.1", port), timeout=30)
        s.sendall(b'{"id":1,"cmd":"subscribe"}\n')
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ)
        socks.append(s)
    print(json.dumps({"subscribed": count}), flush=True)
    sel.register(sys.stdin, selectors.EVENT_READ, "parent")  # a line (or its end): report, stop
    received = lost = 0
    end = time.monotonic() + seconds
    next_ping = time.monotonic()
    while time.monotonic() < end:
        if time.monotonic() >= next_ping:
            for s in socks:
                try:
                    s.send(b'{"cmd":"ping"}\n')
                except OSError:
                    pass
            next_ping = time.monotonic() + 0.9  # the heartbeat is 1 s
        events = sel.select(0.05)
        if any(key.data == "parent" for key, _ in events):
            break
        for key, _ in events:
            try:
                data = key.fileobj.recv(1 << 20)
            except BlockingIOError:
                continue
            except OSError:
                data = b""
            if not data:
                sel.unregister(key.fileobj)
                lost += 1
            received += data.count(b"\n")
    print(json.dumps({"frames": received, "lost": lost, "open": count - lost}), flush=True)
    for s in socks:
        s.close()


def _status(ctl) -> dict:
    from runtime.controller.client import Client

    with Client(*ctl.address, timeout=30) as client:
        return client.request("status", timeout=30)


def _submit_until(ctl, client, source: str, window: float) -> None:
    """Programs back to back until `window` seconds of wall time have passed."""
    end = time.perf_counter() + window
    while time.perf_counter() < end:
        started = client.request("submit", source=source, bind=False, timeout=60)
        run_id = started["run_id"]
        while (ctl.runner.snapshot.get("last_run") or {}).get("run") != run_id and \
                time.perf_counter() < end:
            time.sleep(0.01)


def measure(scale: float, watchers: int, source: str, robot, window: float,
            realtime: bool = True, affinity: bool = True, clients_anywhere: bool = False,
            wake_early: float = 0.0, probe: "WakeTrace | None" = None) -> dict:
    from runtime.controller.app import Controller, Options
    from runtime.controller.client import Client

    load = round(os.getloadavg()[0], 2)
    with tempfile.TemporaryDirectory() as tmp:
        ctl = Controller(robot, Options(db=os.path.join(tmp, "b.db"), time_scale=scale,
                                        arm="ideal", max_connections=watchers + 64,
                                        realtime=realtime, affinity=affinity))
        ctl.runner.wake_early = wake_early if scale <= 1.0 else 0.0
        ctl.start()
        gc.freeze()  # as the CLI does: startup objects are never scanned again
        proc = None
        swarm_report: dict = {}
        try:
            if watchers:
                proc = subprocess.Popen([sys.executable, __file__, "--swarm",
                                         str(ctl.address[1]), str(watchers),
                                         str(window + 60)], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True)
                if ctl.scheduling.others and not clients_anywhere:
                    os.sched_setaffinity(proc.pid, ctl.scheduling.others)
                json.loads(proc.stdout.readline())
                deadline = time.monotonic() + 30
                while _status(ctl)["subscribers"] < watchers and time.monotonic() < deadline:
                    time.sleep(0.2)
            with Client(*ctl.address) as client:
                # this harness runs in the loop's process: its threads take the interpreter
                # lock too, so they are scheduled as the controller's own are (sched.py)
                for thread in (threading.main_thread(), client._reader, client._pinger):
                    if thread is not None:
                        ctl.scheduling.adopt(thread)
                stats = ctl.runner.stats
                stats.recent.clear()
                stats.max_late = stats.max_work = 0.0
                if probe is not None:
                    probe.start(ctl, proc.pid if proc is not None else None, window)
                ticks0, wall0 = stats.ticks, time.perf_counter()
                _submit_until(ctl, client, source, window)
                ticks, wall = stats.ticks - ticks0, time.perf_counter() - wall0
                if probe is not None:
                    probe.stop()
                summary = stats.summary()
                status = client.request("status")
            if proc is not None:
                proc.stdin.write("report\n")
                proc.stdin.flush()
                swarm_report = json.loads(proc.stdout.readline())
            out = {"scale": scale, "watchers": watchers, "subscribed": status["subscribers"],
                   "load_1min": load, "sched": status["loop"]["sched"],
                   "core": status["loop"]["core"], "wake_early_ms": wake_early * 1e3,
                   "target_hz": round(scale / ctl.runner.period),
                   "achieved_hz": round(ticks / wall), **summary,
                   "log_dropped": ctl.log.dropped, "buffered_kib": status["buffered_bytes"] // 1024}
            if swarm_report:  # frames each watcher took (samples and events, whole test)
                out["frames_per_watcher"] = swarm_report["frames"] // max(1, watchers)
                out["watchers_lost"] = swarm_report["lost"]
        finally:
            if proc is not None:
                proc.kill()
                proc.wait()
                proc.stdout.close()
                proc.stdin.close()
            ctl.close()
    return out


# The verdict rule (module docstring, "The rule"): fixed before any figure was seen.
MIN_PAIRS = 5
P99_TOL_MS, P99_TOL_SHARE = 0.05, 0.25  # p99: 0.05 ms or 25 % of the no-watcher p99
MAX_TOL_MS, MAX_TOL_SHARE = 0.10, 0.25  # max: 0.10 ms or 25 % of the no-watcher max


def median(values: list[float]) -> float:
    """The middle value (the mean of the two middle ones for an even count)."""
    values = sorted(values)
    n = len(values)
    return values[n // 2] if n % 2 else (values[n // 2 - 1] + values[n // 2]) / 2


def verdict(quiet: list[dict], busy: list[dict], watchers: int) -> dict:
    """The rule of the module docstring applied to paired runs (quiet[i] and busy[i] are
    pair i's runs without and with watchers). Pure: tests/controller/test_lat_bench.py."""
    pairs = len(quiet)
    d99 = [b["late_ms_p99"] - q["late_ms_p99"] for q, b in zip(quiet, busy)]
    dmax = [b["late_ms_max"] - q["late_ms_max"] for q, b in zip(quiet, busy)]
    base99 = median([q["late_ms_p99"] for q in quiet]) if quiet else 0.0
    basemax = median([q["late_ms_max"] for q in quiet]) if quiet else 0.0
    tol99 = max(P99_TOL_MS, P99_TOL_SHARE * base99)
    tolmax = max(MAX_TOL_MS, MAX_TOL_SHARE * basemax)
    problems = []
    if pairs < MIN_PAIRS:
        problems.append(f"{pairs} pairs, fewer than {MIN_PAIRS}")
    for r in quiet + busy:
        if r["achieved_hz"] != r["target_hz"] or r["resyncs"]:
            problems.append(f"a run with {r['watchers']} watchers did not keep its pace "
                            f"({r['achieved_hz']} of {r['target_hz']} Hz, "
                            f"{r['resyncs']} resyncs)")
    for r in busy:
        if r["subscribed"] < watchers or r.get("watchers_lost", 0):
            problems.append(f"a run had {r['subscribed']} of {watchers} watchers subscribed, "
                            f"{r.get('watchers_lost', 0)} lost")
    m99, mmax = (median(d99), median(dmax)) if pairs else (0.0, 0.0)
    met = m99 <= tol99 and mmax <= tolmax
    return {"pairs": pairs,
            "p99_diff_ms": [round(d, 3) for d in d99],
            "max_diff_ms": [round(d, 3) for d in dmax],
            "p99_diff_median_ms": round(m99, 3), "p99_tolerance_ms": round(tol99, 3),
            "max_diff_median_ms": round(mmax, 3), "max_tolerance_ms": round(tolmax, 3),
            "pairs_p99_within": sum(d <= tol99 for d in d99),
            "pairs_max_within": sum(d <= tolmax for d in dmax),
            "problems": problems,
            "verdict": "invalid" if problems else ("met" if met else "not met")}


def paired(robot, source: str, watchers: int, pairs: int, window: float,
           realtime: bool, affinity: bool = True, clients_anywhere: bool = False,
           wake_early: float = 0.0) -> dict:
    """Interleaved runs at 1 x: none then N watchers, then N then none, ... (the order
    alternates so a drift in the machine's load falls on both sides alike). Prints each run
    and each pair's differences; returns the verdict (`verdict`)."""
    quiet: list[dict] = []
    busy: list[dict] = []
    for pair in range(pairs):
        order = (0, watchers) if pair % 2 == 0 else (watchers, 0)
        for count in order:
            result = measure(1.0, count, source, robot, window, realtime, affinity,
                             clients_anywhere, wake_early)
            (busy if count else quiet).append(result)
            print({"pair": pair + 1, **result}, flush=True)
        q, b = quiet[-1], busy[-1]
        print({"pair": pair + 1, "p99_ms": [q["late_ms_p99"], b["late_ms_p99"]],
               "max_ms": [q["late_ms_max"], b["late_ms_max"]],
               "p99_diff_ms": round(b["late_ms_p99"] - q["late_ms_p99"], 3),
               "max_diff_ms": round(b["late_ms_max"] - q["late_ms_max"], 3)}, flush=True)
    loads = [r["load_1min"] for r in quiet + busy]
    return {"case": f"1 x, none vs {watchers} watchers, {pairs} interleaved pairs of "
                    f"{window:g} s", "sched": quiet[0]["sched"],
            "core": quiet[0].get("core"), "wake_early_ms": wake_early * 1e3,
            "p99_ms_median": [median([r["late_ms_p99"] for r in quiet]),
                              median([r["late_ms_p99"] for r in busy])],
            "max_ms_median": [median([r["late_ms_max"] for r in quiet]),
                              median([r["late_ms_max"] for r in busy])],
            "load_1min_runs": [min(loads), max(loads)], "cores": os.cpu_count() or 1,
            **verdict(quiet, busy, watchers)}


class _Recorded(deque):
    """The loop's lateness samples, each with the perf_counter time it was taken at."""

    def __init__(self) -> None:
        super().__init__(maxlen=4096)
        self.times: list[tuple[float, float]] = []

    def append(self, late: float) -> None:
        self.times.append((time.perf_counter(), late))
        super().append(late)


class WakeTrace:
    """`--trace`: where each tick's lateness went, from perf's scheduler tracepoints (Linux,
    perf, root): from the deadline to the kernel waking the loop's thread (the timer), from
    then to the thread being on its processor (what ran there meanwhile: the kernel lets a
    task finish its system call first, without kernel preemption), and from then to the loop
    reading the clock (the interpreter, its lock)."""

    EVENTS = ("sched:sched_switch", "sched:sched_waking")

    def __init__(self, path: str) -> None:
        self.path = path
        self.result: dict = {}

    def start(self, ctl, swarm_pid: int | None, window: float) -> None:
        self.ctl, self.swarm = ctl, swarm_pid
        self.loop, self.front = ctl.runner._thread.native_id, ctl.server.front_pid
        self.recorded = _Recorded()
        ctl.runner.stats.recent = self.recorded
        events = [arg for name in self.EVENTS for arg in ("-e", name)]
        self.perf = subprocess.Popen(["perf", "record", "-q", "-k", "CLOCK_MONOTONIC", "-a",
                                      "-o", self.path, *events, "--", "sleep", f"{window:g}"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def stop(self) -> None:
        _, err = self.perf.communicate()
        if self.perf.returncode:
            self.result = {"trace": f"perf failed: {err.decode(errors='replace').strip()[:200]}"}
            return
        script = subprocess.run(["perf", "script", "-i", self.path, "-F",
                                 "comm,tid,cpu,time,event,trace"], capture_output=True, text=True)
        self.result = self.analyse(script.stdout)

    def _who(self, pid: int, comm: str) -> str:
        if pid == 0:
            return "idle"
        if pid == self.front:
            return "front"
        if pid == self.swarm:
            return "watchers"
        if os.path.exists(f"/proc/{os.getpid()}/task/{pid}"):
            return "controller process"
        return f"other ({comm})"

    def analyse(self, text: str) -> dict:
        import bisect
        import re
        from collections import Counter

        line_re = re.compile(r"\s*(.+?)\s+(\d+)\s+\[(\d+)\]\s+([\d.]+):\s+(\S+):\s*(.*)")
        loop = f"pid={self.loop} "
        wakings: list[float] = []
        switches: list[tuple[float, str]] = []
        for line in text.splitlines():
            m = line_re.match(line)
            if m is None:
                continue
            at, name, fields = float(m[4]), m[5], m[6]
            if name == "sched:sched_waking" and loop in fields:
                wakings.append(at)
            elif name == "sched:sched_switch" and f"next_{loop}" in fields:
                prev = re.search(r"prev_comm=(.*?) prev_pid=(\d+)", fields)
                switches.append((at, self._who(int(prev[2]), prev[1]) if prev else "?"))
        wakings.sort()
        switches.sort()
        switch_times = [t for t, _ in switches]
        rows = []
        for now, late in self.recorded.times:
            deadline = now - late
            i = bisect.bisect_right(wakings, now) - 1
            j = bisect.bisect_right(switch_times, now) - 1
            if i < 0 or j < 0 or wakings[i] < deadline - 0.002:
                continue  # it did not sleep before this tick (or the trace missed it)
            rows.append((late, wakings[i] - deadline, switch_times[j] - wakings[i],
                         now - switch_times[j], switches[j][1]))
        if not rows:
            return {"trace": "no tick matched a wake-up in the trace"}

        def ms(values: list[float]) -> list[float]:
            values = sorted(values)
            return [round(values[min(len(values) - 1, int(f * len(values)))] * 1e3, 3)
                    for f in (0.5, 0.99, 1.0)]

        tail = sorted(rows)[-max(1, len(rows) // 20):]
        return {"ticks_traced": len(rows),
                "late_ms_p50_p99_max": ms([r[0] for r in rows]),
                "deadline_to_waking_ms": ms([r[1] for r in rows]),
                "waking_to_on_core_ms": ms([r[2] for r in rows]),
                "on_core_to_tick_ms": ms([r[3] for r in rows]),
                "ran_before_the_loop": dict(Counter(r[4] for r in rows).most_common(4)),
                "ran_before_the_latest_5pc": dict(Counter(r[4] for r in tail).most_common(4))}


def trace(robot, source: str, watchers: int, window: float, realtime: bool, affinity: bool,
          clients_anywhere: bool, wake_early: float) -> None:
    """One run without watchers and one with, each traced (WakeTrace); prints both."""
    with tempfile.TemporaryDirectory() as tmp:
        for count in (0, watchers):
            probe = WakeTrace(os.path.join(tmp, f"perf{count}.data"))
            result = measure(1.0, count, source, robot, window, realtime, affinity,
                             clients_anywhere, wake_early, probe)
            print({"watchers": count, "load_1min": result["load_1min"],
                   "sched": result["sched"], "core": result["core"], **probe.result},
                  flush=True)


def _log_throughput(rows: int) -> dict:
    from runtime.controller.log import LogWriter, recover

    body = ('{"event":"telemetry","seq":0,"t":1.0,"state":"running","run":1,"line":12,'
            '"tau":1.0,"rate":1.0,"q_ref":[0.1,2.099283,-1.658412,-1.550027,0.0],'
            '"q":[0.1,2.099283,-1.658412,-1.550027,0.0],"tip_mm":[169.075,0.0,504.222],'
            '"tip_error_mm":0.0,"gripper_ref_mm":60.0,"gripper_mm":60.0}')
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "t.db")
        recover(path)
        log = LogWriter(path)
        start = time.perf_counter()
        for seq in range(rows):
            log.record("telemetry", seq, 1, None, body)
        queued = time.perf_counter() - start
        log.barrier(120)
        total = time.perf_counter() - start
        log.close()
    return {"rows": rows, "enqueue_us_per_row": round(queued / rows * 1e6, 2),
            "rows_per_s": round(rows / total), "max_commit_ms": round(log.max_commit_s * 1e3, 1),
            "dropped": log.dropped}


def bare_sleep_loop(period: float = 0.01, ticks: int = 1500, realtime: bool = True,
                    affinity: bool = True, wake_early: float = 0.0) -> dict:
    """The machine's own jitter: a loop that only sleeps to absolute deadlines, like the
    controller's, with no work, on a thread scheduled as the controller's loop is. Its
    lateness is the floor the controller cannot beat here."""
    import threading

    from runtime.controller import sched

    late: list[float] = []
    got: dict = {"sched": "normal"}

    def loop() -> None:
        scheduling = sched.Scheduling()
        if realtime:
            got["sched"] = scheduling.promote(threading.get_native_id())
        if affinity and scheduling.reserve(threading.get_native_id()):
            got["core"] = scheduling.core
        deadline = time.perf_counter()
        for _ in range(ticks):
            late.append(max(0.0, time.perf_counter() - deadline))
            deadline += period
            sched.sleep_until(deadline, wake_early)

    load = round(os.getloadavg()[0], 2)
    thread = threading.Thread(target=loop)
    thread.start()
    thread.join()
    late.sort()
    return {"case": "bare sleep loop, 100 Hz", **got, "wake_early_ms": wake_early * 1e3,
            "load_1min": load,
            "late_ms_p50": round(late[len(late) // 2] * 1e3, 3),
            "late_ms_p99": round(late[int(0.99 * len(late))] * 1e3, 3),
            "late_ms_max": round(late[-1] * 1e3, 3)}


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true",
                        help="one short pair with 200 watchers (a smoke test: its verdict is "
                             "invalid, fewer than 5 pairs)")
    parser.add_argument("--watchers", type=int, default=1000,
                        help="watchers for the lateness comparison (default %(default)s)")
    parser.add_argument("--pairs", type=int, default=MIN_PAIRS,
                        help="interleaved no-watcher / watcher pairs (default %(default)s)")
    parser.add_argument("--window", type=float, default=6.0, help="s of wall time per run")
    parser.add_argument("--no-realtime", action="store_true",
                        help="leave the loop's thread in the normal scheduling class")
    parser.add_argument("--no-affinity", action="store_true",
                        help="do not give the loop's thread a core of its own")
    parser.add_argument("--clients-anywhere", action="store_true",
                        help="let the watchers' process run on the loop's core too (by default "
                             "it keeps to the front's cores, as clients on other machines do)")
    parser.add_argument("--wake-early", type=float, default=None, metavar="MS",
                        help="wake the loop MS ms before each deadline and spin to it "
                             "(sched.sleep_until; default: the controller's, sched.WAKE_EARLY "
                             "= 0.5 ms at 1 x; 0: sleep to the deadline)")
    parser.add_argument("--trace", action="store_true",
                        help="instead: one run without watchers and one with, each traced with "
                             "perf's scheduler events (Linux, root): where the lateness goes")
    parser.add_argument("--lateness-only", action="store_true",
                        help="only the paired lateness comparison")
    parser.add_argument("--swarm", nargs=3, metavar=("PORT", "N", "S"), help=argparse.SUPPRESS)
    return parser


def main() -> None:
    args = make_parser().parse_args()
    if args.swarm:
        swarm(int(args.swarm[0]), int(args.swarm[1]), float(args.swarm[2]))
        return
    sys.setswitchinterval(0.001)
    from kinematics import load_robot

    robot = load_robot(None)
    source = open(os.path.join(ROOT, "examples", "pick_and_place.robot")).read()  # 24.1 s
    window = 3.0 if args.quick else args.window
    realtime, affinity = not args.no_realtime, not args.no_affinity
    from runtime.controller import sched as controller_sched

    wake_early = controller_sched.WAKE_EARLY if args.wake_early is None else args.wake_early / 1e3
    started = time.perf_counter()
    print({"load_average_start": [round(v, 2) for v in os.getloadavg()],
           "cores": os.cpu_count()}, flush=True)
    if args.trace:
        trace(robot, source, args.watchers, window, realtime, affinity, args.clients_anywhere,
              wake_early)
        return
    ticks = 300 if args.quick else 500
    print(bare_sleep_loop(ticks=ticks, realtime=realtime, affinity=affinity,
                          wake_early=wake_early), flush=True)
    watchers = min(args.watchers, 200) if args.quick else args.watchers
    pairs = 1 if args.quick else args.pairs
    print(paired(robot, source, watchers, pairs, window, realtime, affinity,
                 args.clients_anywhere, wake_early), flush=True)
    print(bare_sleep_loop(ticks=ticks, realtime=realtime, affinity=affinity,
                          wake_early=wake_early), flush=True)
    if not args.lateness_only:  # faster than real time the loop never spins (measure())
        for scale in (20.0, 100.0):
            print(measure(scale, 0, source, robot, 4.0, realtime, affinity), flush=True)
        print(_log_throughput(50_000 if args.quick else 200_000), flush=True)
    print({"load_average_end": [round(v, 2) for v in os.getloadavg()],
           "wall_s": round(time.perf_counter() - started, 1)}, flush=True)


if __name__ == "__main__":
    main()
