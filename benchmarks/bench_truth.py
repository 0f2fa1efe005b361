"""How close a fitted effects model comes to the truth it was measured from.

The virtual tank's hull is known, so the fitted model can be compared with it at points the
fit never saw. For two plans of the default campaign's factors (4 speeds, heels, trims,
leeways; 2 displacements):

- the default 128-run strength-3 fraction: fitted on its runs (noisy, flagged runs out),
  judged on the 384 level combinations it did not test;
- the 512-run full factorial: fitted on 90 % of its configurations, judged on the held-out
  10 % (ten folds, every configuration held out once).

The response is the drag coefficient CT (at model scale, the paper's Cx); the error is
relative to the true drag at that point, next to the tank's noise (0.5 % + 0.01 N).

Run: python benchmarks/bench_truth.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from carene.doe.campaign import read_campaign
from carene.doe.planner import make_plan
from carene.doe.schedule import schedule
from carene.fits.effects import fit_effects
from carene.fits.water import water
from carene.sim.delft import DelftHull
from carene.sim.tank import TankFaults, tow_run_sheet

ROOT = Path(__file__).resolve().parent.parent


def ct_of(frame):
    rho = water(15.0).rho
    return frame["drag_N"] / (0.5 * rho * frame["speed_mps"] ** 2 * frame["wetted_area_m2"])


def main() -> None:
    c = read_campaign(ROOT / "data" / "campaign.toml")
    hull = DelftHull.from_particulars(c.model)
    cols = [f.column for f in c.factors]
    grid = np.stack(np.meshgrid(*[f.levels for f in c.factors], indexing="ij"), -1).reshape(-1, 5)
    truth = hull.forces(*grid.T, water(15.0))
    q = 0.5 * water(15.0).rho * grid[:, 0] ** 2 * truth["wetted_area_m2"].to_numpy()
    faults = TankFaults.from_campaign({**c.virtual_tank, "bad_run_probability": 0.0}, 1)
    faults_perfect = TankFaults.perfect()
    rows = []
    for label, budget in (("128-run fraction (default)", 128), ("512-run full factorial", 512)):
        plan = make_plan(c.factors, budget, 2, c.plan.seed, alternatives=False)
        sheet = schedule(plan, c.tank, seed=1, reference_runs=False).table
        for noise, f in (("noisy", faults), ("perfect", faults_perfect)):
            m, _ = tow_run_sheet(sheet, hull, f)
            x = m[cols].to_numpy(float)
            y = ct_of(m).to_numpy()
            tested = {tuple(r) for r in x}
            for order in (1, 2, 3):
                if budget == 128:
                    held = np.array([tuple(r) not in tested for r in grid])
                    model = fit_effects(c.factors, x, y, order, "even")
                    pred = model.predict(grid[held]) * q[held]
                    rel = pred / truth["drag_N"].to_numpy()[held] - 1
                else:
                    rng = np.random.default_rng(0)
                    fold = rng.permutation(len(grid)) % 10
                    rel = np.empty(len(grid))
                    key = {tuple(r): i for i, r in enumerate(grid)}
                    gi = np.array([key[tuple(r)] for r in x])
                    for k in range(10):
                        train = fold[gi] != k
                        model = fit_effects(c.factors, x[train], y[train], order, "even")
                        test = fold == k
                        rel[test] = model.predict(grid[test]) * q[test] / truth["drag_N"].to_numpy()[test] - 1
                rows.append({"plan": label, "data": noise, "order": order,
                             "held-out points": int(len(rel)),
                             "mean |rel. error| %": 100 * np.mean(np.abs(rel)),
                             "95th pct %": 100 * np.quantile(np.abs(rel), 0.95),
                             "max %": 100 * np.max(np.abs(rel))})
    pd.set_option("display.width", 160)
    print("fitted CT model against the true drag at held-out level combinations")
    print(pd.DataFrame(rows).round(3).to_string(index=False))
    print("tank noise: 0.5 % of the reading plus 0.01 N (1 to 2 % of the drag at 1 m/s)")


if __name__ == "__main__":
    main()
