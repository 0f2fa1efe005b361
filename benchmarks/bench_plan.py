"""Times the planner: the default campaign's D-optimal exchange against a plain Fedorov
exchange in the same run, the whole `carene plan` command, how the exchange's time grows with
the candidates and the budget, and the run sheet's pieces.

The goal (issue 20): `carene plan` on the default campaign (D-optimal 512 of 1152 candidates
for the smooth order-3 model, and the orthogonal candidates it is compared with) in 3 s or
less. The peer is the plain modified Fedorov exchange (Cook & Nachtsheim 1980),
:func:`carene.doe.optimal.d_optimal_plain` (the one ``tests/test_planner.py`` checks the
exchange against): one design point at a time, its gains over every candidate from one
matrix-vector product, Sherman–Morrison updates after a swap (what carene's exchange was
before it scored blocks of points in one matrix product). Both make the same plan, which is
checked.

Medians over repeats (the machines are noisy), the load average beside them and the ratio to
the peer measured in the same run (ratios survive a loaded machine better); one-off costs
(loading and checking pydoe's arrays) printed apart.

Run: python benchmarks/bench_plan.py [--quick]   (--quick: fewer repeats, no scaling sweep)
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from carene.doe import planner
from carene.doe.campaign import read_campaign
from carene.doe.factors import Factor
from carene.doe import known, optimal
from carene.doe.known import known_arrays
from carene.doe.optimal import d_optimal, d_optimal_plain, one_blas_thread
from carene.doe.planner import make_plan
from carene.doe.properties import n_parameters
from carene.doe.schedule import order_configurations, schedule
from timing import (against_goal, command_times, load_average, median_time,  # noqa: E501 benchmarks/timing.py
                    reference_loop_s, timed)

ROOT = Path(__file__).resolve().parent.parent
GOAL_PLAN_S = 3.0


def cold(fn):
    """Clear the fraction and plan caches so every repeat searches anew."""
    def run():
        planner._fraction.cache_clear()
        optimal._d_optimal.cache_clear()
        return fn()
    return run


def command_time(args, repeats: int) -> tuple[float, float]:
    """Median wall and CPU seconds of the `carene` command with ``args`` (a fresh process
    each)."""
    return command_times([str(Path(sys.executable).with_name("carene")), *args], repeats)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    quick = ap.parse_args().quick
    reps = 1 if quick else 5
    print(f"carene plan benchmark (median seconds of {reps}; {load_average()} at the start; "
          f"the reference loop {reference_loop_s():.2f} s)")

    t = time.perf_counter()
    known_arrays()  # loaded and checked once per process; timed apart
    t_known_first = time.perf_counter() - t
    c = read_campaign(ROOT / "data" / "campaign.toml")
    levels = tuple(f.n_levels for f in c.factors)
    args = (levels, c.plan.runs, c.plan.order)
    kw = dict(seed=c.plan.seed, order3_degree=c.plan.order3_degree)
    n_cand = int(np.prod(levels))
    p = n_parameters(levels, c.plan.order, c.plan.order3_degree)

    fast, t_fast = timed(cold(lambda: d_optimal(*args, **kw)), reps)
    with one_blas_thread():                      # the peer on the same footing
        plain, t_plain = timed(lambda: d_optimal_plain(*args, **kw), reps)
    plan, t_plan = timed(cold(lambda: make_plan(c.factors, c.plan.runs, c.plan.order,
                                                c.plan.seed, order3_degree=kw["order3_degree"])),
                         reps)
    with tempfile.TemporaryDirectory() as d:
        camp = Path(d) / "campaign.toml"
        camp.write_text((ROOT / "data" / "campaign.toml").read_text())
        t_cmd, cpu_cmd = command_time(["plan", str(camp), "--out", str(Path(d) / "plan.csv"),
                                       "--force"], reps)

    print(f"  one-off: pydoe's arrays loaded and checked by counting: {t_known_first:.3f} s "
          "(pydoe's tables module alone, not pydoe)")
    print(f"default campaign: D-optimal {c.plan.runs} of {n_cand} candidates, order "
          f"{c.plan.order} with order-3 tables of degree {kw['order3_degree']} ({p} parameters)")
    print(f"  carene's exchange (blocks of points)    {t_fast:7.3f} s")
    print(f"  plain Fedorov exchange (point by point) {t_plain:7.3f} s (the peer: "
          f"{t_plain / t_fast:.2f}x carene's), same plan: "
          f"{'yes' if np.array_equal(fast, plain) else 'NO'}")
    print(f"  make_plan (exchange, orthogonal candidates, diagnostics) {t_plan:6.3f} s")
    print(f"  `carene plan` end to end (fresh process, run sheet)      {t_cmd:6.3f} s wall, "
          f"{cpu_cmd:.3f} s CPU; {against_goal(t_cmd, GOAL_PLAN_S)} (wall), "
          f"{against_goal(cpu_cmd, GOAL_PLAN_S)} (CPU)")
    print(f"  `carene plan` / plain exchange in this run: {t_cmd / t_plain:.2f} (wall), "
          f"{cpu_cmd / t_plain:.2f} (CPU)   [{load_average()}; the reference loop "
          f"{reference_loop_s():.2f} s]")
    if plan.kind != "D-optimal":
        print(f"  (the planner kept the {plan.kind} plan)")

    if not quick:
        print("exchange time against the candidates (speed levels x 4 x 4 x 4 x 2, order 3 "
              "with quadratic order-3 tables, budget 2.7 x parameters; medians of 3):")
        for s in (3, 5, 9, 13):
            lv = (s, 4, 4, 4, 2)
            pp = n_parameters(lv, 3, 2)
            n = int(round(2.7 * pp))
            t = median_time(cold(lambda: d_optimal(lv, n, 3, seed=1, order3_degree=2)), 3)
            print(f"  {int(np.prod(lv)):5d} candidates, {pp:3d} parameters, {n:4d} runs: "
                  f"{t:7.3f} s")
        print(f"exchange time against the budget (the default {n_cand} candidates, {p} "
              "parameters; medians of 3):")
        print(f"  [{load_average()}; the reference loop {reference_loop_s():.2f} s]")
        for n in (256, 384, 512, 768):
            t = median_time(cold(lambda: d_optimal(levels, n, 3, **kw)), 3)
            print(f"  {n:4d} runs: {t:7.3f} s")

    import pandas as pd
    frame = pd.DataFrame(plan.values())
    def known_again():
        for cached in (known._tables, known._checked, known_arrays):
            cached.cache_clear()
        return known_arrays()
    t_known = median_time(known_again, 3)
    t_order = median_time(lambda: order_configurations(frame), 20)
    t_sheet = median_time(lambda: schedule(plan, c.tank, seed=1), 10)
    ten = [Factor(f"x{i}", (0.0, 1.0)) for i in range(6)] + \
          [Factor(f"y{i}", (0.0, 1.0, 2.0, 3.0)) for i in range(4)]
    p10, t_ten = timed(cold(lambda: make_plan(ten, 128, order=1, alternatives=False)), reps)
    print(f"run sheet and other plans: [{load_average()}]")
    print(f"  pydoe's 18 arrays read and checked again : {t_known:8.3f} s")
    print(f"  order {plan.runs} configurations              : {t_order * 1e3:8.3f} ms")
    print(f"  full run sheet with times and baseline    : {t_sheet * 1e3:8.3f} ms")
    print(f"  10 factors (2^6 x 4^4), 128 runs          : {t_ten:8.3f} s "
          f"-> {p10.kind}, strength {p10.diagnostics.strength}")


if __name__ == "__main__":
    main()
