"""The effects fit against statsmodels OLS, and the UCI DSYHS set fitted by least squares.

1. The default campaign (model-scale drag, order 2) and a 100 000-run synthetic campaign on
   the same five factors (order 3): carene's fit and statsmodels' OLS with the formula
   ``y ~ (C(speed, Sum) + ... )**order`` give the same fitted values; the time of each (median
   of repeats) and their ratio are printed.
2. The 308 UCI runs (22 DSYHS hulls x 14 Fn; six factors, unbalanced): the error table by
   order, in sample and 10-fold cross-validated, by least squares.

3. ``fit_hull`` on the default campaign (548 runs, 7 responses, the paper's error tables with
   10-fold cross-validation, the symmetric two-stage fit) at orders 3 and 2, against the
   goals of issue 20 (3 s and 1 s), and how the fit's time grows with the runs (1e3, 1e4, 1e5)
   and the parameters (orders 1 to 3).
4. The commands end to end, each a fresh process (median of 5, wall and CPU, the load
   average beside): ``carene fit`` of the demo's files at orders 2 and 3 against the goals
   (1 s and 3 s) and ``carene --help`` against its 0.3 s, beside the peer in the same run: a
   fresh process that reads the same CSV with pandas and fits one response (drag) by
   statsmodels OLS, order 2, in sample only.

One BLAS thread, as the command line runs (``reports/cli.py``: the campaign's matrices are
small and OpenBLAS's threads spin against other work on a loaded machine).

Run: python benchmarks/bench_fit.py
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import io  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np
import pandas as pd

from carene.data import read_text
from carene.doe.campaign import read_campaign
from carene.doe.factors import Factor
from carene.doe.schedule import outside_plan
from carene.fits.effects import fit_effects
from carene.fits.hull import error_table
from timing import against_goal, load_average, timed  # benchmarks/timing.py

ROOT = Path(__file__).resolve().parent.parent


def statsmodels_fit(frame: pd.DataFrame, names, order: int):
    import warnings

    import statsmodels.formula.api as smf

    warnings.filterwarnings("ignore", message="The design matrix is rank-deficient")
    rhs = " + ".join(f"C({n}, Sum)" for n in names)
    formula = f"y ~ ({rhs})**{order}" if order > 1 else f"y ~ {rhs}"
    return smf.ols(formula, data=frame).fit()


def compare(label, factors, x, y, order, repeats):
    names = [f.name for f in factors]
    frame = pd.DataFrame(x, columns=names)
    frame["y"] = y
    ours, t_ours = timed(lambda: fit_effects(factors, x, y, order), repeats)
    theirs, t_sm = timed(lambda: statsmodels_fit(frame, names, order), max(1, repeats // 3))
    diff = float(np.max(np.abs(ours.fitted - theirs.fittedvalues.to_numpy())))
    print(f"{label}: {len(y)} runs, order {order}, {ours.method}")
    print(f"  carene      {t_ours * 1e3:10.2f} ms")
    print(f"  statsmodels {t_sm * 1e3:10.2f} ms   ratio {t_sm / t_ours:7.1f}x")
    print(f"  largest difference of fitted values {diff:.2e} (response scale {np.ptp(y):.3g})")


def uci_table():
    d = pd.read_csv(io.StringIO(read_text("dsyhs_uci_yacht_hydrodynamics.csv")))
    cols = ["lcb", "cp", "lwl_over_disp13", "bwl_over_tc", "lwl_over_bwl", "froude"]
    factors = [Factor(c, tuple(sorted(d[c].unique()))) for c in cols]
    x = d[cols].to_numpy(float)
    y = d["rr_per_weight_x1000"].to_numpy(float)
    et = error_table(factors, x, y, 3, "none", folds=10, seed=0)
    return et


def fit_hull_figures(c) -> None:
    """The whole fit of the default campaign, as `carene fit` does it."""
    from carene.fits.fitting import fit_hull
    from carene.fits.reduction import reduce_measurements
    from carene.fits.scaling import ScaleSettings

    m = pd.read_csv(ROOT / "data" / "measured.csv")
    red = reduce_measurements(m, ScaleSettings(c.model.scale, c.model.lwl_m,
                                               c.model.wetted_area_m2), c.factors,
                              c.prohaska.trim_deg, c.prohaska.displacement_kg)
    runs = m[~outside_plan(m["change"])]
    names = [f.name for f in c.factors]
    frame = pd.DataFrame(runs[[f.column for f in c.factors]].to_numpy(float), columns=names)
    frame["y"] = runs["drag_N"].to_numpy(float)
    for order, goal in ((3, 3.0), (2, 1.0)):
        # The first fit factorises the symmetric stage for these levels (kept for the
        # process): timed apart from the later ones.
        from carene.fits import effects

        effects._symmetric_stage.cache_clear()
        effects._grid_design.cache_clear()
        _, first = timed(lambda: fit_hull(red, c, order=order), 1)
        _, later = timed(lambda: fit_hull(red, c, order=order), 3)
        _, t_sm = timed(lambda: statsmodels_fit(frame, names, order), 3)
        print(f"fit_hull, default campaign, order {order} (7 responses, 10-fold CV): first "
              f"{first:.2f} s, later {later:.2f} s (median of 3); {against_goal(first, goal)}")
        print(f"  peer in this run: statsmodels OLS of one response (drag_N, {len(runs)} runs, "
              f"order {order}, in sample) {t_sm:.3f} s (median of 3), against fit_hull's "
              f"{first / 77:.3f} s a fit (7 responses x 11 fits, the first time): "
              f"{t_sm / (first / 77):.1f}x  [{load_average()}]")


def _compiled() -> str:
    """Whether carene's modules have bytecode as fresh as their sources (`make` compiles
    them; without it every command compiles carene again, about 0.2 s)."""
    import importlib.util

    sources = [p for d in ("carene", "doe", "fits", "sim", "reports") for p in (ROOT / d).glob("*.py")]
    stale = [p for p in sources if not Path(importlib.util.cache_from_source(str(p))).exists()
             or Path(importlib.util.cache_from_source(str(p))).stat().st_mtime
             < p.stat().st_mtime]
    return "carene's bytecode compiled" if not stale else \
        f"{len(stale)} of carene's modules without fresh bytecode (run `make .venv/.compiled`)"


STATSMODELS_PEER = """
import sys
import pandas as pd
import statsmodels.formula.api as smf
f = pd.read_csv(sys.argv[1])
f = f[f["block"].isin(["plan", "reference"]) & f["flag"].isna()]   # the runs carene fits
names = ["speed_mps", "heel_deg", "trim_deg", "leeway_deg", "displacement_kg"]
rhs = " + ".join(f"C({n}, Sum)" for n in names)
fit = smf.ols(f"drag_N_ship ~ ({rhs})**2", data=f).fit()
assert len(fit.fittedvalues) == 548, len(fit.fittedvalues)
"""


def command_figures(repeats: int = 5) -> None:
    """`carene fit` and `carene --help` end to end against their goals, and the peer."""
    import subprocess
    import sys
    import tempfile

    from timing import command_times

    carene = str(Path(sys.executable).with_name("carene"))
    with tempfile.TemporaryDirectory() as d:
        full = Path(d) / "fullscale.csv"
        subprocess.run([carene, "scale", str(ROOT / "data" / "campaign.toml"),
                        str(ROOT / "data" / "measured.csv"), "--out", str(full)], check=True,
                       stdout=subprocess.DEVNULL)   # the demo's fullscale.csv (one-off)
        print(f"the commands end to end, fresh processes, median of {repeats} "
              f"({_compiled()}; {load_average()} at the start):")
        for order, goal in ((2, 1.0), (3, 3.0)):
            wall, cpu = command_times([carene, "fit", str(ROOT / "data" / "campaign.toml"),
                                       str(full), "--order", str(order), "--out",
                                       str(Path(d) / "hull.json"), "--force"], repeats)
            print(f"  `carene fit … --order {order}` {wall:6.3f} s wall, {cpu:.3f} s CPU; "
                  f"{against_goal(wall, goal)} (wall), {against_goal(cpu, goal)} (CPU)  "
                  f"[{load_average()}]")
        wall, cpu = command_times([carene, "--help"], repeats)
        print(f"  `carene --help`            {wall:6.3f} s wall, {cpu:.3f} s CPU; "
              f"{against_goal(wall, 0.3)} (wall)  [{load_average()}]")
        wall, cpu = command_times([sys.executable, "-c", STATSMODELS_PEER, str(full)], repeats)
        print(f"  peer in this run: pandas + statsmodels OLS of one response (drag, order 2, "
              f"in sample), a fresh process: {wall:.3f} s wall, {cpu:.3f} s CPU  "
              f"[{load_average()}]")


def growth(c) -> None:
    """The fit's time against runs and parameters (one response, no symmetry)."""
    from carene.fits.effects import fit_effects
    from carene.doe.properties import n_parameters

    rng = np.random.default_rng(1)
    for n in (1_000, 10_000, 100_000):
        xs = np.column_stack([rng.choice(f.levels, n) for f in c.factors])
        ys = 5 + xs[:, 0] ** 2 + rng.normal(0, 0.05, n)
        for order in (1, 2, 3):
            _, t = timed(lambda: fit_effects(c.factors, xs, ys, order), 3)
            p = n_parameters([f.n_levels for f in c.factors], order)
            print(f"  growth: {n:>7} runs, order {order} ({p:4d} parameters): {t * 1e3:8.1f} ms")


def main() -> None:
    print(f"carene fit benchmark (medians; {load_average()} at the start)")
    c = read_campaign(ROOT / "data" / "campaign.toml")
    m = pd.read_csv(ROOT / "data" / "measured.csv")
    m = m[~outside_plan(m["change"])]
    x = m[[f.column for f in c.factors]].to_numpy(float)
    names = [f.name for f in c.factors]
    compare("default campaign (model-scale drag)", c.factors, x, m["drag_N"].to_numpy(), 2, 15)

    rng = np.random.default_rng(0)
    n = 100_000
    xs = np.column_stack([rng.choice(f.levels, n) for f in c.factors])
    codes = np.stack([f.codes(xs[:, i]) for i, f in enumerate(c.factors)], 1)
    tab = rng.normal(size=tuple(f.n_levels for f in c.factors[:3]))
    ys = 5 + xs[:, 0] ** 2 + 0.01 * xs[:, 1] * xs[:, 3] + tab[codes[:, 0], codes[:, 1], codes[:, 2]] \
        + rng.normal(0, 0.05, n)
    compare("synthetic campaign", c.factors, xs, ys, 3, 3)
    del names

    print()
    command_figures()
    print()
    fit_hull_figures(c)
    growth(c)

    print()
    et = uci_table()
    pd.set_option("display.width", 160)
    print("UCI DSYHS (308 runs, 6 factors), Rr/(rho g Vc) x 1000, least squares: in sample")
    print(et.in_sample.round(3).to_string())
    print(f"{et.folds}-fold cross-validated")
    print(et.cross_validated.round(3).to_string())
    print("saturated (as many parameters as runs):", et.saturated)


if __name__ == "__main__":
    main()
