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

from carene.fits.effects import fit_effects
from carene.fits.reduction import reduce_measurements
from carene.fits.scaling import ScaleSettings
from carene.sim.delft import DelftHull
from carene.sim.tank import compare_to_truth

from conftest import ROOT


@pytest.fixture(scope="module")
def chain(default_campaign):
    c = default_campaign
    settings = ScaleSettings(c.model.scale, c.model.lwl_m, c.model.wetted_area_m2,
                             model_water=c.tank.water)
    red = reduce_measurements(pd.read_csv(ROOT / "data" / "measured.csv"), settings, c.factors,
                              c.prohaska.trim_deg, c.prohaska.displacement_kg)
    t = red.table
    cmp = compare_to_truth(t, c.factors, DelftHull.from_particulars(c.model), settings, 15.0,
                           c.tank.water)
    cols = [f.column for f in c.factors]
    return c, t[cmp.fit_rows], cols, cmp


def rms(e):
    return float(np.sqrt(np.mean(np.square(e))))


def test_order_3_drag_is_within_the_tank_noise_at_untested_configurations(chain):
    c, data, cols, cmp = chain
    grid, held, tank_err = cmp.grid, cmp.held_out, cmp.tank_error.to_numpy()
    assert held.sum() >= 100                       # configurations no run touched
    errors = {}
    for order in (2, 3):
        m = fit_effects(c.factors, data[cols].to_numpy(float), data["ct_ship"].to_numpy(),
                        order, "even", order3_degree=c.plan.order3_degree)
        errors[order] = m.predict(grid[held]) / cmp.ct_ship[held] - 1
    # The tank's own error: about its stated noise (0.5 % of the reading plus 0.01 N).
    assert 0.003 < rms(tank_err) < 0.01
    # The order-3 model predicts the untested configurations about as closely as the tank
    # measures the tested ones: 1.07 times in RMS on these data; 1.06 to 1.19 times over ten
    # seeds of the tank's faults, median 1.09 (bench_truth.py)...
    assert rms(errors[3]) <= 1.1 * rms(tank_err)
    assert np.mean(np.abs(errors[3])) <= 1.1 * np.mean(np.abs(tank_err))
    # ...which the order-2 model, biased by the interactions it leaves out, does not.
    assert rms(errors[2]) > 2 * rms(tank_err)


def test_a_perfect_tank_measures_the_truth(default_campaign, default_plan):
    """compare_to_truth's yardstick is zero where nothing disturbs the runs, and its held-out
    set is exactly the combinations the plan left out."""
    from carene.doe.schedule import schedule
    from carene.sim.tank import TankFaults, tow_run_sheet

    c = default_campaign
    hull = DelftHull.from_particulars(c.model)
    sheet = schedule(default_plan, c.tank, reference_runs=c.plan.reference_runs,
                     prohaska=c.prohaska, upright_curve=c.upright_curve).table
    measured, _ = tow_run_sheet(sheet, hull, TankFaults.perfect(15.0, c.tank.water))
    settings = ScaleSettings(c.model.scale, c.model.lwl_m, c.model.wetted_area_m2,
                             model_water=c.tank.water)
    red = reduce_measurements(measured, settings, c.factors, c.prohaska.trim_deg,
                              c.prohaska.displacement_kg)
    cmp = compare_to_truth(red.table, c.factors, hull, settings, 15.0, c.tank.water)
    assert np.abs(cmp.tank_error.to_numpy()).max() < 1e-9
    levels = np.prod([len(f.levels) for f in c.factors])
    assert len(cmp.grid) == levels
    assert int((~cmp.held_out).sum()) == len(np.unique(default_plan.codes, axis=0))
