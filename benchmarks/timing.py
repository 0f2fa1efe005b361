"""The timing helpers of the benchmarks: medians of repeated runs (machines are noisy), the
load they ran under, and each figure beside its goal."""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import time


def timed(fn, repeats: int):
    """``(last result, median seconds)`` of ``repeats`` calls of ``fn``."""
    out, times = None, []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times)


def median_time(fn, repeats: int) -> float:
    return timed(fn, repeats)[1]


def load_average() -> str:
    """The machine's load average (1, 5, 15 minutes) and its cores, to print beside figures
    measured on a shared machine."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} / {five:.2f} / {fifteen:.2f} on {os.cpu_count()} cores"


def command_times(argv, repeats: int) -> tuple[float, float]:
    """Median wall seconds and median CPU seconds (user + system) of a command run
    ``repeats`` times, each in a fresh process. The CPU time survives a loaded machine
    better than the wall time."""
    walls, cpus = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
        walls.append(time.perf_counter() - t)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def against_goal(seconds: float, goal_s: float) -> str:
    """``goal 3 s: met`` or ``goal 3 s: NOT met``."""
    return f"goal {goal_s:g} s: {'met' if seconds <= goal_s else 'NOT met'}"


def reference_loop_s(repeats: int = 3) -> float:
    """Median seconds of a fixed pure-Python loop (``sum(range(3e7))``): this machine's speed
    moves by a third from one minute to the next, load average or not, and a figure is only
    comparable with another taken at a like speed (0.41-0.44 s when the README's quiet
    figures of round 16 were taken, 0.47-0.55 s in its slow minutes)."""
    def loop():
        return sum(range(30_000_000))

    return median_time(loop, repeats)
