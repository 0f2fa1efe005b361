"""Real-time factor of the simulator: one boat, and the reference paper's two-boat race.

The goals (issue 20): the 250 s two-boat race (``Simulator.run``, integrators built) in 0.1 s
or less, and `carene simulate race boat.toml --hull hull.json --tws 5 --duration 250 --out
race.csv --force` on the demo's files end to end in 1 s or less, on this 2-core machine.
Timed: the whole ``Simulator.run`` (with the tracks' table); the one-off costs — tabulating
the hull (and reading it from the cache of hull tables), the VPP and its best-VMG target,
the helm's stability check, building the ODE and its integrators — are printed apart, then
the command in a fresh process, cold (an empty cache of hull tables: the hull tabulated)
and warm (the table read from the cache), alternated, and how the run's time grows with
the duration. Medians of 7 runs (5 for the command), the load average beside them, the CPU
time beside the wall time. The race is also run as it was integrated before issue 20's
speed-up (the fleet's exact Jacobian in the Newton matrix, absolute tolerance 1e-8) in the
same run, with how far its tracks are from the fast run's.

The demo's files are ``build/demo`` (``make demo``) where they exist, else made in a
temporary folder with the commands ``make demo`` runs (init, plan, tank, scale, fit).

Run: python benchmarks/bench_sim.py
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from carene.sim.boat import delft_hull, read_boat
from carene.sim.control import ApparentWindHold
from carene.sim.interaction import Interaction
from carene.sim.race import check_helm, paper_race, race_simulator, upwind_target
from carene.sim.simulator import BoatSetup, Simulator, Wind
from carene.sim.vpp import KNOT, VPP, tabulate_delft
from timing import median_time  # benchmarks/timing.py

ROOT = Path(__file__).resolve().parent.parent
GOAL_RACE_S, GOAL_COMMAND_S = 0.1, 1.0


def cpu_time(fn, repeats: int) -> float:
    """Median CPU time of this process over ``repeats`` calls of ``fn`` (s): on a machine
    loaded by other jobs the wall time also counts the time spent waiting for a core."""
    times = []
    for _ in range(repeats):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return float(np.median(times))


def demo_files(folder: Path) -> tuple[Path, Path]:
    """The demo's boat and fitted hull: ``build/demo``'s, else made in ``folder``."""
    demo = ROOT / "build" / "demo"
    if (demo / "hull.json").exists() and (demo / "boat.toml").exists():
        return demo / "boat.toml", demo / "hull.json"
    exe = str(Path(sys.executable).with_name("carene"))
    d = str(folder)
    for args in (["init", d, "--force"],
                 ["plan", f"{d}/campaign.toml", "--out", f"{d}/plan.csv", "--force"],
                 ["tank", f"{d}/campaign.toml", f"{d}/plan.csv", "--out", f"{d}/measured.csv",
                  "--truth", f"{d}/truth.csv", "--force"],
                 ["scale", f"{d}/campaign.toml", f"{d}/measured.csv", "--out",
                  f"{d}/fullscale.csv", "--force"],
                 ["fit", f"{d}/campaign.toml", f"{d}/fullscale.csv", "--order", "3", "--out",
                  f"{d}/hull.json", "--force"]):
        subprocess.run([exe] + args, check=True, stdout=subprocess.DEVNULL)
    return folder / "boat.toml", folder / "hull.json"


def command_times(boat: Path, hull: Path, folder: Path, repeats: int) -> dict:
    """Median wall and CPU seconds of `carene simulate race` on the demo's files, a fresh
    process each: cold (an empty cache of hull tables each time) and warm (the cache holding
    the table), alternated."""
    exe = Path(sys.executable).with_name("carene")
    args = [str(exe), "simulate", "race", str(boat), "--hull", str(hull), "--tws", "5",
            "--duration", "250", "--out", str(folder / "race.csv"), "--force"]
    warm_cache = folder / "warm-cache"
    times = {"cold": ([], []), "warm": ([], [])}

    def once(cache_dir: Path):
        env = {**os.environ, "CARENE_CACHE_DIR": str(cache_dir)}
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL, env=env)
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime

    once(warm_cache)                      # fills the warm cache
    for k in range(repeats):
        for which in ("cold", "warm"):
            cache = folder / f"cold-cache-{k}" if which == "cold" else warm_cache
            wall, cpu = once(cache)
            times[which][0].append(wall)
            times[which][1].append(cpu)
    return {k: (float(np.median(w)), float(np.median(c))) for k, (w, c) in times.items()}


def fitted_one_offs(boat_path: Path, hull_path: Path, cache: Path) -> str:
    """The one-off costs of the command on the demo's fitted hull, in this process: reading
    the hull file, tabulating it, the table from the cache, the VPP, its target, the helm's
    check, the race's ODE and its integrators (the first run less a run)."""
    from carene.api import cached_hull_table, load_hull
    from carene.api import hull_table as table_of

    os.environ["CARENE_CACHE_DIR"] = str(cache)
    boat = read_boat(boat_path)
    t = time.perf_counter()
    hull = load_hull(hull_path, scale="ship")
    t_load = time.perf_counter() - t
    t_tab = median_time(lambda: table_of(boat, hull), 3)
    cached_hull_table(boat, hull_path)                  # stores it
    t = time.perf_counter()
    table = cached_hull_table(boat, hull_path)
    t_cached = time.perf_counter() - t
    target, t_vpp, t_target, t_helm = _race_set_up(boat, table)
    t = time.perf_counter()
    sim = race_simulator(boat, table, target)
    t_ode = time.perf_counter() - t
    t = time.perf_counter()
    res = sim.run(250.0)
    t_first = time.perf_counter() - t
    t_run = median_time(lambda: sim.run(250.0), 5)
    lead = paper_race(boat, table, target).final_lead_m
    return (f"the demo's fitted hull, one-off: the hull file read {t_load:.3f} s, tabulated "
            f"{t_tab:.3f} s (median of 3), from the cache {t_cached:.3f} s; the VPP "
            f"{t_vpp:.3f} s, its best-VMG target {t_target:.3f} s, the helm's check "
            f"{t_helm:.3f} s, the race's ODE {t_ode:.3f} s, its integrators "
            f"{max(t_first - t_run, 0.0):.3f} s; the race {t_run:.3f} s "
            f"({'completed' if res.completed else res.message}), lead {lead:.2f} m")


def _race_set_up(boat, table):
    """The race's set-up on a hull table, timed: ``(target, s to build the VPP, s to find
    its best-VMG target, s to check the helm about it)``."""
    t = time.perf_counter()
    vpp = VPP(boat, table, spinnaker=False)
    t_vpp = time.perf_counter() - t
    t = time.perf_counter()
    target = upwind_target(vpp, 5.0)
    t_target = time.perf_counter() - t
    t = time.perf_counter()
    check_helm(boat, table, target, 5.0, 2.0)
    return target, t_vpp, t_target, time.perf_counter() - t


def main() -> None:
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg())
          + f" on {os.cpu_count()} cores")
    work = tempfile.TemporaryDirectory()
    folder = Path(work.name)
    demo_boat, demo_hull = demo_files(folder / "demo")
    boat = read_boat(ROOT / "data" / "boat.toml")
    t = time.perf_counter()
    table = tabulate_delft(delft_hull(boat), boat.mass.displacement_kg)
    t_tab = time.perf_counter() - t
    target, t_vpp, t_target, t_helm = _race_set_up(boat, table)
    t_tab_again = median_time(lambda: tabulate_delft(delft_hull(boat),
                                                     boat.mass.displacement_kg), 3)
    print(f"the embedded boat's Delft hull, one-off: hull table {t_tab:.3f} s "
          f"({t_tab_again:.3f} s again), VPP built "
          f"{t_vpp:.3f} s, best-VMG target {t_target:.3f} s, helm's stability {t_helm:.3f} s")

    duration = 250.0
    helm = ((0.0, ApparentWindHold(-target["instrument_awa_deg"], 2.0)),)

    def setup(name, x0=0.0, y0=0.0):
        return BoatSetup(name, boat, table, helm,
                         initial={"x0_m": x0, "y0_m": y0, "psi": np.radians(target["twa_deg"])})

    rows = []
    for label, boats, inter in (
        ("one boat, from rest", [setup("one")], None),
        ("two boats, no interaction", [setup("left", 4.0, 14.2), setup("right")], None),
        ("two boats, lifting line", [setup("left", 4.0, 14.2), setup("right")], Interaction()),
    ):
        t = time.perf_counter()
        sim = Simulator(boats, Wind(5 * KNOT), inter)
        sim.run(duration)                      # the first call builds the integrator
        first = time.perf_counter() - t
        rows.append((label, first, median_time(lambda s=sim: s.run(duration), 7)))
    # the paper's race as `carene simulate race` sails it: vortex on, one tack each
    t = time.perf_counter()
    sim = race_simulator(boat, table, target)
    sim.run(duration)
    first = time.perf_counter() - t
    fast = median_time(lambda: sim.run(duration), 7)
    # the same race integrated as before the speed-up, in the same run
    old = Simulator(sim.boats, sim.wind, sim.interaction, dt_s=sim.dt, abstol=1e-8,
                    exact_newton=True)
    a, b = sim.run(duration), old.run(duration)
    t_old = median_time(lambda: old.run(duration), 7)
    apart = float(np.max(np.abs(a.states[[0, 1, 14, 15]] - b.states[[0, 1, 14, 15]])))
    cpu_fast, cpu_old = cpu_time(lambda: sim.run(duration), 7), cpu_time(lambda: old.run(duration), 7)
    rows.append(("the race as before (exact Newton matrix, abstol 1e-8)", float("nan"), t_old))
    rows.append(("the paper's race (lifting line, a tack each)", first, fast))
    t_build = median_time(lambda: race_simulator(boat, table, target), 3)
    t_whole = median_time(lambda: paper_race(boat, table, target), 3)
    race = paper_race(boat, table, target)
    wake = paper_race(boat, table, target, interaction=Interaction(vortex=True, wake=True))
    point = paper_race(boat, table, target, interaction=Interaction(model="point"))
    print(f"{'scenario':54s} {'first call s':>12s} {'run s':>8s} {'x real time':>12s}")
    for label, first, run in rows:
        print(f"{label:54s} {first:12.3f} {run:8.3f} {duration / run:12.0f}")
    print(f"race: final lead {race.final_lead_m:.1f} m (lifting line), {wake.final_lead_m:.1f} m "
          f"(lifting line and wake), {point.final_lead_m:.1f} m (the paper's point vortex); "
          f"4.0 m at the start; the tracks as before the speed-up within {apart * 1e3:.1f} mm")
    print(f"the race as `carene simulate race` builds and runs it: {t_whole:.3f} s (the ODE "
          f"built: {t_build:.3f} s; then its integrators and the run)")
    goal = rows[-1][2]
    print(f"goal {GOAL_RACE_S:g} s for the race: {'met' if goal <= GOAL_RACE_S else 'NOT met'} "
          f"({goal:.3f} s, {duration / goal:.0f} x real time); CPU time of the run "
          f"{cpu_fast:.3f} s ({'within' if cpu_fast <= GOAL_RACE_S else 'above'} the goal), "
          f"{cpu_old:.3f} s as integrated before")
    print(fitted_one_offs(demo_boat, demo_hull, folder / "one-off-cache"))
    cmd = command_times(demo_boat, demo_hull, folder, 5)
    for which, label in (("cold", "cold (an empty cache of hull tables: the hull tabulated)"),
                         ("warm", "warm (the hull table from the cache)")):
        wall, cpu = cmd[which]
        print(f"`carene simulate race boat.toml --hull hull.json --tws 5 --duration 250 --out "
              f"race.csv --force` (the demo's files) end to end, {label}: {wall:.3f} s wall, "
              f"{cpu:.3f} s CPU (median of 5); goal {GOAL_COMMAND_S:g} s: "
              f"{'met' if wall <= GOAL_COMMAND_S else 'NOT met'}"
              f"{'' if wall <= GOAL_COMMAND_S else (' (met in CPU time)' if cpu <= GOAL_COMMAND_S else '')}")
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    print("run time against the duration (the paper's race, tack at half time, built once "
          "per duration):")
    for d in (50.0, 100.0, 250.0, 500.0, 1000.0):
        sim = race_simulator(boat, table, target, duration_s=d, tacks_s=(d / 2,))
        sim.run(d)
        t_run = median_time(lambda s=sim, d=d: s.run(d), 3)
        print(f"  {d:6.0f} s sailed: {t_run:7.3f} s ({d / t_run:5.0f} x real time)")
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    work.cleanup()


if __name__ == "__main__":
    main()
