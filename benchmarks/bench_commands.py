"""Issue 20's goals for the commands, end to end, in one table: each command of the demo run
as a user runs it (a fresh process, the demo's files), the median of repeated runs beside
its goal, wall and CPU time, and the load average. `simulate race` and `vpp --hull` are
timed warm (the hull's table from the cache of hull tables, as on every run after the first
on a hull file) and cold (an empty cache: the hull tabulated), apart.

The other goals (the race itself, the polar against python-vpp, the fit against
statsmodels, the plan against a plain exchange) are in bench_sim.py, bench_vpp.py,
bench_fit.py and bench_plan.py, which run their peers in the same process.

Run: python benchmarks/bench_commands.py [--repeats 5] [--demo build/demo]   (after `make
demo`, which writes the demo's files)
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from timing import against_goal, command_times, load_average, reference_loop_s  # benchmarks/timing.py

ROOT = Path(__file__).resolve().parent.parent

#: (label, arguments after `carene`, goal in s, whether the hull-table cache starts empty)
COMMANDS = (
    ("carene --help", ["--help"], 0.3, False),
    ("carene fit --order 3", ["fit", "campaign.toml", "fullscale.csv", "--order", "3",
                              "--out", "{tmp}/h3.json", "--force"], 3.0, False),
    ("carene fit --order 2", ["fit", "campaign.toml", "fullscale.csv", "--order", "2",
                              "--out", "{tmp}/h2.json", "--force"], 1.0, False),
    ("carene plan", ["plan", "campaign.toml", "--out", "{tmp}/plan.csv", "--force"], 3.0, False),
    ("carene simulate race, warm", ["simulate", "race", "boat.toml", "--hull", "hull.json",
                                    "--tws", "5", "--duration", "250", "--out",
                                    "{tmp}/race.csv", "--force"], 1.0, False),
    ("carene simulate race, cold", ["simulate", "race", "boat.toml", "--hull", "hull.json",
                                    "--tws", "5", "--duration", "250", "--out",
                                    "{tmp}/race.csv", "--force"], 1.0, True),
    ("carene vpp --hull, warm", ["vpp", "boat.toml", "--hull", "hull.json", "--tws", "4:20:2",
                                 "--twa", "30:180:5", "--out", "{tmp}/polar.csv", "--force"],
     None, False),
    ("carene vpp --hull, cold", ["vpp", "boat.toml", "--hull", "hull.json", "--tws", "4:20:2",
                                 "--twa", "30:180:5", "--out", "{tmp}/polar.csv", "--force"],
     None, True),
)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--demo", type=Path, default=ROOT / "build" / "demo")
    args = ap.parse_args()
    carene = Path(sys.executable).with_name("carene")
    args.demo = args.demo.resolve()
    if not (args.demo / "hull.json").exists():
        sys.exit(f"error: {args.demo}: no demo files; run `make demo` first")
    os.chdir(args.demo)       # the commands name the demo's files as a user in it does
    print(f"the demo's commands end to end, medians of {args.repeats} fresh processes  "
          f"[{load_average()}; the reference loop {reference_loop_s():.2f} s]")
    with tempfile.TemporaryDirectory() as tmp:
        warm_cache = Path(tmp) / "cache"
        for label, argv, goal, cold in COMMANDS:
            argv = [a.format(tmp=tmp) for a in argv]
            # cold: a cache folder of its own for every run (empty); warm: one filled first
            if cold:
                walls_cpus = []
                for _ in range(args.repeats):
                    os.environ["CARENE_CACHE_DIR"] = tempfile.mkdtemp(dir=tmp)
                    walls_cpus.append(command_times([str(carene), *argv], 1))
                walls_cpus.sort()
                wall, cpu = walls_cpus[len(walls_cpus) // 2]
            else:
                os.environ["CARENE_CACHE_DIR"] = str(warm_cache)
                command_times([str(carene), *argv], 1)      # fills the cache, warms the disk
                wall, cpu = command_times([str(carene), *argv], args.repeats)
            verdict = against_goal(wall, goal) if goal is not None else "no goal of its own"
            print(f"  {label:30s} {wall:6.2f} s wall, {cpu:6.2f} s CPU   {verdict}", flush=True)
    print(f"[{load_average()}; the reference loop {reference_loop_s():.2f} s]")


if __name__ == "__main__":
    main()
