"""Times the default polar (First Class 8, Delft hull, 9 TWS x 31 TWA) with the warm starts'
verified Newton-KKT path and with SQP alone, alternated (wall and CPU medians, what each
solver did, the two polars compared point by point), and, in the same run, python-vpp 1.0.0
(PyPI, the `bench` extra) on its own YD-41 example, and prints the time per point of both and
their ratio, beside the goals of issue 20 (the 279 points in 0.1 s or less, 300 times
python-vpp a point or more), and how the polar's time grows with its points.

Run: python benchmarks/bench_vpp.py [--pvpp-tws N] [--before REV]   (python-vpp on the first N
wind speeds of its example grid, default 3, to keep the run short; its time per point is what
is compared. With --before, the polar of git revision REV's sim/vpp.py (and its sim/kkt.py)
alternates with today's in the same process, seven times each, on the same hull table: their
medians, and their speeds compared point by point)
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from carene.sim.boat import delft_hull, read_boat
from carene.sim.vpp import VPP, tabulate_delft
from timing import load_average, median_time, timed  # benchmarks/timing.py

ROOT = Path(__file__).resolve().parent.parent
GOAL_POLAR_S, GOAL_RATIO = 0.1, 300.0


def _count_sqp(vpp):
    """Wrap ``vpp``'s and its spinnaker's SQP solve to count solves and SQP iterations (this
    benchmark's instances only)."""
    counts = {"solves": 0, "iterations": 0}
    for v in (vpp, vpp.for_sails("main+spinnaker")):
        solve = v._solve

        def counted(tws, twa, x0, method="ipopt", v=v, solve=solve):
            out = solve(tws, twa, x0, method)
            if method == "sqp":
                counts["solves"] += 1
                counts["iterations"] += v._sqp_buffer[0].stats()["iter_count"]
            return out

        v._solve = counted
    return counts


def _newton_counts(vpp):
    c = [v.newton_counts for v in (vpp, vpp.for_sails("main+spinnaker"))]
    return {k: c[0][k] + c[1][k] for k in c[0]}


def carene_polar(repeats: int = 7):
    """The default polar with the warm starts' Newton-KKT path and with SQP alone (``VPP(...,
    newton=False)``), alternated ``repeats`` times: wall and CPU medians, what each solver
    did in one polar, and the two polars compared point by point."""
    t0 = time.perf_counter()
    boat = read_boat(ROOT / "data" / "boat.toml")
    table = tabulate_delft(delft_hull(boat), boat.mass.displacement_kg)
    t1 = time.perf_counter()
    vpp = VPP(boat, table)             # the first on this table: CasADi derives its splines
    t2 = time.perf_counter()
    t_rebuild = median_time(lambda: VPP(boat, table), 5)
    tws, twa = list(np.arange(4.0, 22.0, 2.0)), list(np.linspace(30.0, 180.0, 31))
    t3 = time.perf_counter()
    vpp.polar(tws, twa)                # the first solve also builds the derivative functions
    t_first = time.perf_counter() - t3
    sqp = VPP(boat, table, newton=False)
    sqp.polar(tws, twa)
    vpps = {"fast": vpp, "sqp": sqp}
    counts = {k: _count_sqp(v) for k, v in vpps.items()}
    newton0 = _newton_counts(vpp)
    polars = {k: v.polar(tws, twa) for k, v in vpps.items()}    # one polar counted
    did = {k: dict(counts[k]) for k in vpps}
    did["fast"].update({k: v - newton0[k] for k, v in _newton_counts(vpp).items()})
    wall, cpu = {k: [] for k in vpps}, {k: [] for k in vpps}
    for _ in range(repeats):
        for k, v in vpps.items():
            w, c = time.perf_counter(), time.process_time()
            v.polar(tws, twa)
            cpu[k].append(time.process_time() - c)
            wall[k].append(time.perf_counter() - w)
    grow = []
    for n_tws, n_twa in ((3, 11), (5, 16), (9, 31), (17, 61)):
        grid = (list(np.linspace(4.0, 20.0, n_tws)), list(np.linspace(30.0, 180.0, n_twa)))
        vpp.polar(*grid)
        grow.append((n_tws * n_twa, median_time(lambda g=grid: vpp.polar(*g), 3)))
    return polars, did, {"tabulate": t1 - t0, "build": t2 - t1, "rebuild": t_rebuild,
                         "first": t_first, "grow": grow,
                         "wall": {k: float(np.median(v)) for k, v in wall.items()},
                         "cpu": {k: float(np.median(v)) for k, v in cpu.items()}}


def before_and_after(rev: str, repeats: int = 7):
    """The default polar by ``rev``'s sim/vpp.py and by today's, alternated: (medians in s,
    speed differences in kn, whether the sails per point are the same)."""
    import carene.sim.vpp as today

    def load(name):
        """``rev``'s sim/NAME.py as a module of its own (None where it has none), its
        Newton-KKT module ``rev``'s too."""
        shown = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:sim/{name}.py"],
                               capture_output=True, text=True)
        if shown.returncode != 0:
            return None
        source = shown.stdout.replace("from .kkt import", "from carene.sim._kkt_before import")
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / f"{name}_before.py"
            path.write_text(source)
            spec = importlib.util.spec_from_file_location(f"carene.sim._{name}_before", path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = module
            spec.loader.exec_module(module)
        return module

    load("kkt")
    before = load("vpp")
    boat = read_boat(ROOT / "data" / "boat.toml")
    table = tabulate_delft(delft_hull(boat), boat.mass.displacement_kg)
    tws, twa = list(np.arange(4.0, 22.0, 2.0)), list(np.linspace(30.0, 180.0, 31))
    vpps = [before.VPP(boat, table), today.VPP(boat, table)]
    polars = [v.polar(tws, twa) for v in vpps]
    times, cpu = [[], []], [[], []]
    for _ in range(repeats):
        for v, t, c in zip(vpps, times, cpu):
            c0 = time.process_time()
            t.append(timed(lambda v=v: v.polar(tws, twa), 1)[1])
            c.append(time.process_time() - c0)
    diff = polars[1]["speed_kn"].to_numpy() - polars[0]["speed_kn"].to_numpy()
    same_sails = bool((polars[0]["sails"] == polars[1]["sails"]).all())
    return ([float(np.median(t)) for t in times], [float(np.median(c)) for c in cpu], diff,
            same_sails)


def python_vpp_points(n_tws: int):
    try:
        from python_vpp import VPP as PVPP, Jib, Keel, Kite, Main, Rudder, Yacht
    except ImportError:
        return None
    yacht = Yacht(Name="YD41", Lwl=11.90, Vol=6.05, Bwl=3.18, Tc=0.4, WSA=28.20, Tmax=2.30,
                  Amax=1.051, Mass=6500, Ff=1.5, Fa=1.5, Boa=4.2, Loa=12.5,
                  App=[Keel(Cu=1.00, Cl=0.78, Span=1.90), Rudder(Cu=0.48, Cl=0.22, Span=1.15)],
                  Sails=[Main("MN1", P=16.60, E=5.60, Roach=0.1, BAD=1.0),
                         Jib("J1", I=16.20, J=5.10, LPG=5.40, HBI=1.8),
                         Kite("A2", area=150.0, vce=9.55)])
    vpp = PVPP(Yacht=yacht)
    tws = np.arange(4.0, 22.0, 2.0)[:n_tws]
    twa = np.linspace(30.0, 180.0, 31)
    vpp.set_analysis(tws_range=tws, twa_range=twa)
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as d:
        os.chdir(d)          # python-vpp writes results files into the working directory
        try:
            t = time.perf_counter()
            vpp.run()
            dt = time.perf_counter() - t
        finally:
            os.chdir(cwd)
    # python-vpp solves each point for each sail set (main + jib, main + kite).
    return dt, len(tws) * len(twa)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pvpp-tws", type=int, default=3)
    ap.add_argument("--before", metavar="REV", help="compare with git revision REV's VPP")
    args = ap.parse_args()
    print(f"carene VPP, First Class 8 on the Delft hull, 9 TWS x 31 TWA  [{load_average()}]")
    polars, did, t = carene_polar()
    polar, sqp = polars["fast"], polars["sqp"]
    n = len(polar)
    solve = t["wall"]["fast"]
    print(f"  tabulate the hull      {t['tabulate']:8.2f} s")
    print(f"  build the NLP          {t['build']:8.2f} s (the first on this hull table, which "
          f"CasADi differentiates; {1e3 * t['rebuild']:.0f} ms for each boat after it)")
    print(f"  first polar            {t['first']:8.2f} s (builds the derivative functions)")
    print(f"  solve {n} points, the Newton-KKT path and SQP alone alternated, medians of seven "
          f" [{load_average()}]:")
    for k, name in (("fast", "Newton-KKT + SQP"), ("sqp", "SQP alone       ")):
        print(f"    {name} {t['wall'][k]:6.3f} s wall, {t['cpu'][k]:6.3f} s CPU, "
              f"{1e3 * t['wall'][k] / n:.2f} ms a point, "
              f"{int(polars[k]['converged'].sum())}/{n} converged")
    print(f"    the fast path {t['wall']['sqp'] / t['wall']['fast']:.2f}x wall, "
          f"{t['cpu']['sqp'] / t['cpu']['fast']:.2f}x CPU; goal {GOAL_POLAR_S:g} s: "
          f"{'met' if solve <= GOAL_POLAR_S else 'NOT met'}")
    f, q = did["fast"], did["sqp"]
    print(f"    in one polar: Newton-KKT tried {f['tried']} times, accepted {f['accepted']} "
          f"({100 * f['accepted'] / max(f['tried'], 1):.0f} %), {f['steps']} Newton steps "
          f"({f['steps'] / max(f['tried'], 1):.1f} a try); then {f['solves']} SQP solves, "
          f"{f['iterations']} SQP iterations; SQP alone: {q['solves']} solves, "
          f"{q['iterations']} iterations ({q['iterations'] / max(q['solves'], 1):.1f} a solve)")
    diff = np.abs(polar["speed_kn"].to_numpy() - sqp["speed_kn"].to_numpy())
    angles = max(float(np.abs(polar[c] - sqp[c]).max()) for c in ("heel_deg", "leeway_deg", "trim_deg"))
    print(f"    the same answers: speeds within {diff.max():.1g} kn, heel, leeway and trim "
          f"within {angles:.1g} deg, sails per point "
          f"{'the same' if (polar['sails'] == sqp['sails']).all() else 'NOT the same'}")
    print("  polar time against its points (TWS x TWA grids, median of three, the fast path):")
    for m, dt in t["grow"]:
        print(f"    {m:5d} points: {dt:7.3f} s, {1e3 * dt / m:.2f} ms a point")
    compared = None
    if args.before:
        (t_before, t_after), (c_before, c_after), diff, same_sails = before_and_after(args.before)
        big = np.abs(diff) > 1e-6
        print(f"the default polar by {args.before}'s VPP against today's, alternated, medians of "
              f"seven: {t_before:.3f} s and {t_after:.3f} s wall ({t_before / t_after:.2f}x), "
              f"{c_before:.3f} s and {c_after:.3f} s CPU ({c_before / c_after:.2f}x); "
              f"speeds: {int(big.sum())} of {len(diff)} points more than 1e-6 kn apart "
              f"(at most {np.abs(diff).max():.2g} kn, today faster by up to {max(diff.max(), 0):.2g} kn), "
              f"the rest within {np.abs(diff[~big]).max() if (~big).any() else 0.0:.1g} kn; "
              f"sails per point "
              f"{'the same' if same_sails else 'NOT the same'}  [{load_average()}]")
        compared = t_before, t_after
    res = python_vpp_points(args.pvpp_tws)
    if res is None:
        print("python-vpp is not installed (pip install -e '.[bench]'): no comparison")
        return
    dt, m = res
    print(f"python-vpp 1.0.0, YD-41 example, {m} points: {dt:.2f} s, {1e3 * dt / m:.1f} ms a "
          f"point  [{load_average()}]")
    per = dt / m
    ratio = per / (solve / n)
    print(f"time per point, python-vpp / carene: {ratio:.0f}x with the Newton-KKT path, "
          f"{per / (t['wall']['sqp'] / n):.0f}x with SQP alone (goal {GOAL_RATIO:.0f}x: "
          f"{'met' if ratio >= GOAL_RATIO else 'NOT met'}); counting "
          f"the first build on the table and the first polar: "
          f"{per / ((t['build'] + t['first']) / n):.0f}x")
    if compared is not None:
        print(f"  in the before/after runs: {per / (compared[0] / n):.0f}x before, "
              f"{per / (compared[1] / n):.0f}x after")


if __name__ == "__main__":
    main()
