"""The chain against its truth: the default campaign's order-3 drag model where no test was made.

The embedded measurements (`data/measured.csv`, the virtual tank on the default plan with its
noise, drift, day-to-day water temperature and gross errors) are reduced and fitted as
`make demo` does; the fitted full-scale drag coefficient is then compared with what a perfect
tank would have measured at the level combinations the plan did not test, carried to full
scale with the reduction's own form factor. The yardstick is the tank itself: the measured CT
of each tested configuration against the same truth.
"""

import numpy as np
import pandas as pd
import pytest

from carene.doe.schedule import outside_plan
from carene.fits.effects import fit_effects
from carene.fits.reduction import reduce_measurements
from carene.fits.scaling import ScaleSettings, to_full_scale
from carene.sim.delft import DelftHull
from carene.sim.tank import truth_on_grid

from conftest import ROOT


@pytest.fixture(scope="module")
def chain(default_campaign):
    c = default_campaign
    settings = ScaleSettings(c.model.scale, c.model.lwl_m, c.model.wetted_area_m2,
                             model_water=c.tank.water)
    red = reduce_measurements(pd.read_csv(ROOT / "data" / "measured.csv"), settings, c.factors,
                              c.prohaska.trim_deg, c.prohaska.displacement_kg)
    t = red.table
    in_plan = ~outside_plan(t["change"])
    use = in_plan & (t["flag"] == "")
    cols = [f.column for f in c.factors]
    truth = truth_on_grid(DelftHull.from_particulars(c.model), c.factors, 15.0, c.tank.water)
    truth_ct = to_full_scale(truth, settings, float(t["form_factor"].iloc[0]))["ct_ship"]
    truth_ct = pd.Series(truth_ct.to_numpy(), index=pd.MultiIndex.from_frame(truth[cols]))
    tested = set(map(tuple, t.loc[in_plan, cols].to_numpy(float)))
    held = np.array([k not in tested for k in truth_ct.index])
    measured = t[use].groupby(cols)["ct_ship"].mean()
    tank_err = measured.to_numpy() / truth_ct.loc[measured.index].to_numpy() - 1
    return c, t[use], cols, truth_ct, held, tank_err


def rms(e):
    return float(np.sqrt(np.mean(np.square(e))))


def test_order_3_drag_is_within_the_tank_noise_at_untested_configurations(chain):
    c, data, cols, truth_ct, held, tank_err = chain
    grid = np.array(truth_ct.index.to_list())
    assert held.sum() >= 100                       # configurations no run touched
    errors = {}
    for order in (2, 3):
        m = fit_effects(c.factors, data[cols].to_numpy(float), data["ct_ship"].to_numpy(),
                        order, "even", order3_degree=c.plan.order3_degree)
        errors[order] = m.predict(grid[held]) / truth_ct.to_numpy()[held] - 1
    # The tank's own error: about its stated noise (0.5 % of the reading plus 0.01 N).
    assert 0.003 < rms(tank_err) < 0.01
    # The order-3 model predicts the untested configurations as closely as the tank measures
    # the tested ones: 1.01 times in RMS on these data; 0.84 to 1.07 times over ten seeds of
    # the tank's faults, median 0.94 (bench_truth.py)...
    assert rms(errors[3]) <= 1.1 * rms(tank_err)
    assert np.mean(np.abs(errors[3])) <= 1.1 * np.mean(np.abs(tank_err))
    # ...which the order-2 model, biased by the interactions it leaves out, does not.
    assert rms(errors[2]) > 2 * rms(tank_err)
