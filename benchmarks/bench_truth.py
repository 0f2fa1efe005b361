"""How close a fitted effects model comes to the truth it was measured from.

The virtual tank's hull is known, so the whole chain can be judged where no test was made.
For each plan, and several seeds of the tank's faults (noise, drift, day-to-day water
temperature, gross errors), the chain runs as ``make demo`` runs it: plan -> run sheet (with
reference and Prohaska runs) -> virtual tank -> reduction (checks, Prohaska, ITTC scaling) ->
fit of the full-scale drag coefficient CT on the unflagged runs. The fitted model is then
compared with the true CT at the level combinations the plan did not test, scaled with the
reduction's own form factor (so that the fit, not the form factor, is judged); next to it, the
tank's own error: the measured CT against the truth at the configurations it tested.

Plans:

- the default campaign's: nine speeds, 512 configurations, order 3 with smooth (quadratic)
  order-3 tables;
- the paper's: four speeds and 128 configurations planned for order 2 (the order-3 model
  cannot be estimated there: 242 or 136 parameters for 128 configurations).

Run: python benchmarks/bench_truth.py [--seeds N]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from carene.doe.campaign import read_campaign
from carene.doe.planner import make_plan
from carene.doe.schedule import schedule
from carene.fits.effects import fit_effects
from carene.fits.reduction import reduce_measurements
from carene.fits.scaling import ScaleSettings
from carene.sim.delft import DelftHull
from carene.sim.tank import TankFaults, compare_to_truth, tow_run_sheet

ROOT = Path(__file__).resolve().parent.parent


def chain(c, plan, seed: int, order: int, degree):
    """Held-out and tank errors (relative, per configuration) of one campaign run."""
    hull = DelftHull.from_particulars(c.model)
    sheet = schedule(plan, c.tank, seed=seed, reference_runs=c.plan.reference_runs,
                     prohaska=c.prohaska, upright_curve=c.upright_curve).table
    measured, _ = tow_run_sheet(sheet, hull, TankFaults.from_campaign(c.virtual_tank, seed))
    settings = ScaleSettings(c.model.scale, c.model.lwl_m, c.model.wetted_area_m2,
                             model_water=c.tank.water)
    red = reduce_measurements(measured, settings, c.factors,
                              prohaska_trim_deg=c.prohaska.trim_deg,
                              prohaska_displacement_kg=c.prohaska.displacement_kg)
    t = red.table
    cmp = compare_to_truth(t, c.factors, hull, settings, 15.0, c.tank.water)
    cols = [f.column for f in c.factors]
    model = fit_effects(c.factors, t.loc[cmp.fit_rows, cols].to_numpy(float),
                        t.loc[cmp.fit_rows, "ct_ship"].to_numpy(), order, "even",
                        order3_degree=degree)
    model_err = model.predict(cmp.grid[cmp.held_out]) / cmp.ct_ship[cmp.held_out] - 1
    tank_err = cmp.tank_error.to_numpy()
    return model, model_err, tank_err


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()
    c = read_campaign(ROOT / "data" / "campaign.toml")
    # The paper's campaign: four speeds, 128 configurations planned for order 2.
    paper = replace(c, factors=(replace(c.factors[0], levels=(1.0, 1.5, 2.0, 2.5)),)
                    + tuple(c.factors[1:]))
    plans = [(f"default: {c.plan.runs} runs", c, c.plan.runs, c.plan.order, c.plan.order3_degree),
             ("paper's: 4 speeds, 128 runs", paper, 128, 2, None)]
    rows = []
    for label, c, runs, plan_order, degree in plans:
        plan = make_plan(c.factors, runs, plan_order, c.plan.seed, alternatives=False,
                         order3_degree=degree)
        for order in range(1, plan_order + 1):
            stats = []
            for seed in range(1, args.seeds + 1):
                model, e_model, e_tank = chain(c, plan, seed, order, degree)
                stats.append((np.mean(np.abs(e_model)), np.sqrt(np.mean(e_model**2)),
                              np.mean(np.abs(e_tank)), np.sqrt(np.mean(e_tank**2))))
            a = np.array(stats)
            s = 100 * np.median(a, axis=0)
            ratio = a[:, 1] / a[:, 3]
            rows.append({"plan": label, "order": order, "parameters": model.n_parameters,
                         "held-out configurations": int(len(e_model)),
                         "model mean |err| %": s[0], "model rms %": s[1],
                         "tank mean |err| %": s[2], "tank rms %": s[3],
                         "model / tank (rms)": float(np.median(ratio)),
                         "ratio min": float(ratio.min()), "ratio max": float(ratio.max())})
    pd.set_option("display.width", 200)
    print(f"fitted ct_ship against the truth at untested configurations; medians over "
          f"{args.seeds} seeds of the tank's faults")
    print(pd.DataFrame(rows).round(3).to_string(index=False))
    print("tank: each tested configuration's measured CT (reduced, unflagged runs) against the "
          "truth; the dynamometer's noise is 0.5 % of the reading plus 0.01 N")


if __name__ == "__main__":
    main()
