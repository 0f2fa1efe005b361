"""The fitted hull's table made fast (issue 20): each distinct clamped point of the grids
evaluated once, the Delft hull's wetted area alone where only it is needed. The table's
values are the same to the bit as the plain evaluation (the code before), and equal the
fitted model evaluated at single grid points."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
HULL_V2 = ROOT / "tests" / "data" / "hull_v2_ship.json"


@pytest.fixture(scope="module")
def boat():
    from carene.sim.boat import read_boat

    return read_boat(ROOT / "data" / "boat.toml")


@pytest.fixture(scope="module")
def hulls():
    """Two ship-scale hulls: the version-2 file (CT, no pitch moment) and an order-1 fit of
    the embedded measurements with the pitch moment."""
    import carene
    from carene.api import load_hull

    campaign = carene.read_campaign(ROOT / "data" / "campaign.toml")
    runs = carene.read_measurements(ROOT / "data" / "measured.csv", campaign)
    pitch = carene.fit_hull(carene.reduce(campaign, runs), campaign, order=1, folds=2,
                            responses=["ct", "side_force_N", "heel_moment_Nm",
                                       "yaw_moment_Nm", "pitch_moment_Nm"])
    return {"v2": load_hull(HULL_V2), "pitch": pitch}


class _PlainDelft:
    """A Delft hull without :meth:`wetted_area_m2`: the table takes its area from the whole
    of ``forces``, as before."""

    def __init__(self, hull):
        self._hull = hull
        self.geometry = hull.geometry

    def forces(self, *args, **kwargs):
        return self._hull.forces(*args, **kwargs)


def _table_values(monkeypatch, hull, delft, displacement_kg, plain: bool):
    """The values tabulate_fitted passes to its splines, by table and column."""
    import carene.sim.vpp as vpp

    seen = {}
    spline = vpp._spline_coefficients

    def spy(values, axes, shape):
        name = ("fitted_table", "fitted_trim_table")[len(seen) // len(vpp._HULL_COLUMNS)]
        seen.update({(name, c): np.array(values[c], float) for c in vpp._HULL_COLUMNS})
        return spline(values, axes, shape)

    with monkeypatch.context() as m:
        m.setattr(vpp, "_spline_coefficients", spy)
        if plain:
            m.setattr(vpp._Distinct, "predict",
                      lambda self, model, points, square_axes=(): model.predict(
                          points, square_axes=square_axes))
            delft = _PlainDelft(delft)
        table = vpp.tabulate_fitted(hull, delft, displacement_kg)
    return seen, table


@pytest.mark.parametrize("which", ["v2", "pitch"])
def test_the_fitted_table_is_the_plain_evaluation_to_the_bit(monkeypatch, boat, hulls, which):
    from carene.sim.boat import delft_hull

    delft = delft_hull(boat)
    fast, _ = _table_values(monkeypatch, hulls[which], delft, boat.mass.displacement_kg, False)
    plain, _ = _table_values(monkeypatch, hulls[which], delft, boat.mass.displacement_kg, True)
    assert set(fast) == set(plain) and len(fast) == 10      # two tables, five columns
    for key in plain:
        # the same bits (signed zeros included)
        np.testing.assert_array_equal(fast[key].view(np.int64), plain[key].view(np.int64),
                                      err_msg=str(key))


def test_the_table_holds_the_fit_at_single_grid_points(monkeypatch, boat, hulls):
    """At rudder zero, inside the tested speeds, the main table's side force is the fit's at
    that point alone; where heel and leeway have opposite signs, the fit's lines' sum
    f(heel, 0) + f(0, leeway) - f(0, 0)."""
    from carene.sim.boat import delft_hull
    from carene.sim.vpp import _grid

    hull = hulls["pitch"]
    delft, disp = delft_hull(boat), boat.mass.displacement_kg
    values, table = _table_values(monkeypatch, hull, delft, disp, False)
    axes, pts, _ = _grid(None, None, None, None, delft.geometry.lwl_m)
    model = hull.models["side_force_N_ship"]
    trim = table.box["trim_ref_deg"]
    side = values[("fitted_table", "side_force_N")]
    speeds = model.factors[0].levels

    def fit(v, h, b):
        return float(model.predict({"speed": [v], "heel": [h], "trim": [trim], "leeway": [b],
                                    "displacement": [disp]})[0])

    checked = mixed = 0
    for k in np.flatnonzero(pts["rudder_deg"] == 0.0)[::37]:
        v, h, b = pts["speed_mps"][k], pts["heel_deg"][k], pts["leeway_deg"][k]
        if not speeds[0] <= v <= speeds[-1]:
            continue
        want = fit(v, h, 0.0) + fit(v, 0.0, b) - fit(v, 0.0, 0.0) if (b < 0 < h) \
            else fit(v, h, b)
        mixed += b < 0 < h
        assert side[k] == pytest.approx(want, rel=1e-12, abs=1e-9), (v, h, b)
        checked += 1
    assert checked > 30 and mixed > 5


@pytest.mark.parametrize("which", ["v2", "delft"])
def test_the_tables_given_jacobian_is_casadis_own_to_the_bit(boat, hulls, which):
    """The table's Jacobian, given from the B-splines' derivatives built in numpy, equals
    CasADi's derivative of the same B-splines at random points of the box, to the bit."""
    import casadi as ca

    from carene.api import hull_table

    table = hull_table(boat, hulls["v2"] if which == "v2" else None)
    keys = ("speed_mps", "heel_deg", "leeway_deg", "rudder_deg", "trim_deg")
    rng = np.random.default_rng(11)
    pts = rng.uniform([table.box[k][0] for k in keys], [table.box[k][1] for k in keys],
                      (2000, 5)).T
    x = ca.MX.sym("x", 5)
    main, trim = table.parts
    plain = main(x[:4]) + trim(ca.vertcat(x[0], x[1], x[2], x[4]))
    given = ca.Function("given", [x], [ca.jacobian(table.function(x), x)]).map(2000)
    derived = ca.Function("derived", [x], [ca.jacobian(plain, x)]).map(2000)
    np.testing.assert_array_equal(np.array(given(pts)), np.array(derived(pts)))
    values = ca.Function("plain", [x], [plain]).map(2000)
    np.testing.assert_array_equal(np.array(table.function.map(2000)(pts)), np.array(values(pts)))
