"""The lateness benchmark's verdict rule (benchmarks/bench_controller.py, its docstring): the
median over at least 5 interleaved pairs of the p99 and max differences, each within its
stated tolerance; invalid when a run did not keep its pace or lost watchers. Pure data: no
controller runs here."""

from __future__ import annotations

import importlib.util
import os

import pytest

from ctl_helpers import ROOT

_spec = importlib.util.spec_from_file_location(
    "bench_controller", os.path.join(ROOT, "benchmarks", "bench_controller.py"))
assert _spec is not None and _spec.loader is not None
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def run(watchers: int, p99: float, worst: float, **changes) -> dict:
    result = {"watchers": watchers, "subscribed": watchers, "achieved_hz": 100,
              "target_hz": 100, "resyncs": 0, "late_ms_p99": p99, "late_ms_max": worst,
              "watchers_lost": 0}
    result.update(changes)
    return result


def pairs(quiet_busy: list[tuple[tuple[float, float], tuple[float, float]]], **changes):
    quiet = [run(0, *q) for q, _ in quiet_busy]
    busy = [run(1000, *b, **changes) for _, b in quiet_busy]
    return quiet, busy


def test_the_same_figures_meet_the_goal():
    quiet, busy = pairs([((0.08, 0.2), (0.08, 0.2))] * 5)
    got = bench.verdict(quiet, busy, 1000)
    assert got["verdict"] == "met" and got["problems"] == []
    assert got["p99_diff_ms"] == [0.0] * 5 and got["pairs_p99_within"] == 5


def test_the_median_pair_decides_so_two_disturbed_pairs_do_not():
    calm = ((0.08, 0.2), (0.09, 0.22))
    stormy = ((0.08, 0.2), (3.0, 9.0))
    got = bench.verdict(*pairs([calm, stormy, calm, stormy, calm]), 1000)
    assert got["verdict"] == "met"
    assert got["pairs_p99_within"] == 3 and got["p99_diff_median_ms"] == pytest.approx(0.01)
    got = bench.verdict(*pairs([calm, stormy, stormy, stormy, calm]), 1000)
    assert got["verdict"] == "not met"


def test_p99_beyond_its_tolerance_is_not_met():
    # 0.06 ms more: above max(0.05 ms, 25 % of 0.08 ms = 0.02 ms)
    got = bench.verdict(*pairs([((0.08, 0.2), (0.14, 0.2))] * 5), 1000)
    assert got["p99_tolerance_ms"] == 0.05 and got["verdict"] == "not met"


def test_the_max_has_its_own_wider_tolerance():
    within = bench.verdict(*pairs([((0.08, 0.2), (0.08, 0.29))] * 5), 1000)
    beyond = bench.verdict(*pairs([((0.08, 0.2), (0.08, 0.31))] * 5), 1000)
    assert within["max_tolerance_ms"] == 0.1 and within["verdict"] == "met"
    assert beyond["verdict"] == "not met"


def test_on_a_slower_machine_the_tolerance_is_a_quarter_of_the_figure_without_watchers():
    got = bench.verdict(*pairs([((1.0, 4.0), (1.2, 4.9))] * 5), 1000)
    assert got["p99_tolerance_ms"] == 0.25 and got["max_tolerance_ms"] == 1.0
    assert got["verdict"] == "met"
    got = bench.verdict(*pairs([((1.0, 4.0), (1.3, 4.0))] * 5), 1000)
    assert got["verdict"] == "not met"


def test_too_few_pairs_a_lost_pace_or_lost_watchers_make_it_invalid():
    same = ((0.08, 0.2), (0.08, 0.2))
    assert bench.verdict(*pairs([same] * 4), 1000)["verdict"] == "invalid"
    for changes in ({"achieved_hz": 97}, {"resyncs": 1}, {"subscribed": 990},
                    {"watchers_lost": 3}):
        got = bench.verdict(*pairs([same] * 5, **changes), 1000)
        assert got["verdict"] == "invalid" and got["problems"], changes


def test_median_of_an_even_count_is_the_mean_of_the_middle_two():
    assert bench.median([4.0, 1.0, 3.0, 2.0]) == 2.5
    assert bench.median([5.0, 1.0, 3.0]) == 3.0


def test_the_options_that_choose_what_is_measured():
    args = bench.make_parser().parse_args([])
    assert (args.pairs, args.watchers, args.no_realtime, args.no_affinity,
            args.clients_anywhere, args.wake_early) == (bench.MIN_PAIRS, 1000, False, False,
                                                        False, None)
    args = bench.make_parser().parse_args(["--no-realtime", "--no-affinity", "--clients-anywhere",
                                           "--wake-early", "0.5", "--pairs", "7"])
    assert (args.no_realtime, args.no_affinity, args.clients_anywhere, args.wake_early,
            args.pairs) == (True, True, True, 0.5, 7)
