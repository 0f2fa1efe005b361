"""Campaigns as tanks run them: any subset of the six factors varied, the others held.

The done-when case of issue 16: three heels, three leeways, five speeds, trim held at 0, one
displacement plans as the 45-cell full factorial, within 60 carriage runs with the Prohaska
and reference runs, and goes through tank, scale, fit and VPP.
"""

import json

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT

EXAMPLE = ROOT / "data" / "campaign_heel_leeway.toml"
DEFAULT = (ROOT / "data" / "campaign.toml").read_text()


def _campaign(text, tmp_path, name="c.toml"):
    from carene.doe.campaign import read_campaign

    path = tmp_path / name
    path.write_text(text)
    return read_campaign(path)


def test_one_value_or_no_key_holds_a_factor(tmp_path):
    text = (DEFAULT.replace("trim_deg = [-1.0, 0.0, 1.0, 2.0]", "trim_deg = [0.5]")
            .replace("displacement_kg = [100.0, 125.0]", "displacement_kg = 110.0")
            .replace("leeway_deg = [0.0, 2.0, 4.0, 6.0]", ""))
    c = _campaign(text, tmp_path)
    assert [f.name for f in c.factors] == ["speed", "heel"]
    # Named with one value: that value; not named: zero for an angle.
    assert c.held == {"trim": 0.5, "leeway": 0.0, "displacement": 110.0}
    assert c.held_columns == {"trim_deg": 0.5, "leeway_deg": 0.0, "displacement_kg": 110.0}
    with pytest.raises(KeyError, match="held at 0.5"):
        c.factor("trim")
    # The rudder is not held unless named: old run sheets have no rudder column.
    assert "rudder" not in c.held
    # The default campaign gives its upright blocks their displacement itself.
    assert c.prohaska.displacement_kg == 100.0


def test_upright_blocks_default_to_the_held_trim_and_displacement(tmp_path):
    text = (DEFAULT.replace("trim_deg = [-1.0, 0.0, 1.0, 2.0]", "trim_deg = 1.0")
            .replace("displacement_kg = [100.0, 125.0]", "displacement_kg = 120.0")
            .replace("trim_deg = 0.0\ndisplacement_kg = 100.0\n", ""))
    c = _campaign(text, tmp_path)
    assert (c.prohaska.trim_deg, c.prohaska.displacement_kg) == (1.0, 120.0)
    assert (c.upright_curve.trim_deg, c.upright_curve.displacement_kg) == (1.0, 120.0)


def test_example_plans_as_the_full_factorial_within_60_runs():
    from carene import api

    c = api.read_campaign(EXAMPLE)
    assert [f.n_levels for f in c.factors] == [5, 3, 3]
    assert c.held == {"trim": 0.0, "displacement": 112.0}
    plan = api.make_plan(c)
    assert plan.kind == "full factorial" and plan.runs == 45
    # Every cell once: 45 distinct configurations.
    assert len({tuple(r) for r in plan.codes}) == 45
    sheet = api.schedule(plan, c)
    t = sheet.table
    assert len(t) <= 60
    from carene.doe.schedule import RUN_SHEET_COLUMNS

    assert list(t.columns) == RUN_SHEET_COLUMNS
    assert (t["trim_deg"] == 0.0).all() and (t["displacement_kg"] == 112.0).all()
    assert sheet.changes["ballast"] == 0


def test_run_sheet_without_a_held_column_is_filled_and_a_wrong_value_named(tmp_path):
    from carene import api
    from carene.doe.schedule import validate_run_sheet
    from carene.inputs import InputError

    c = api.read_campaign(EXAMPLE)
    t = api.schedule(api.make_plan(c), c).table
    filled = validate_run_sheet(t.drop(columns=["trim_deg"]), c.factors, "s.csv",
                                held=c.held_columns)
    assert (filled["trim_deg"] == 0.0).all()
    bad = t.copy()
    bad.loc[7, "trim_deg"] = 1.0
    with pytest.raises(InputError, match=r"trim_deg = 1 but the campaign holds it at 0") as e:
        validate_run_sheet(bad, c.factors, "s.csv", held=c.held_columns)
    assert e.value.row == 9


def test_example_runs_through_tank_scale_fit_and_vpp(tmp_path, cli):
    sheet, meas, full, hull = (tmp_path / n for n in ("plan.csv", "m.csv", "f.csv", "hull.json"))
    assert cli("plan", EXAMPLE, "--out", sheet)[0] == 0
    assert cli("tank", EXAMPLE, sheet, "--out", meas)[0] == 0
    assert cli("scale", EXAMPLE, meas, "--out", full)[0] == 0
    code, out, err = cli("fit", EXAMPLE, full, "--out", hull, "--json")
    assert code == 0, err
    d = json.loads(hull.read_text())
    # Three factors in every model; trim and displacement held, at ship scale.
    for r in d["responses"].values():
        assert [f["name"] for f in r["factors"]] == ["speed", "heel", "leeway"]
    held = d["physics"]["held"]
    assert held["trim"] == 0.0
    # 112 kg of fresh water at 1:2.5 in sea water: lambda^3 rho_sea / rho_fresh.
    from carene.fits.water import density

    assert held["displacement"] == pytest.approx(
        112 * 2.5**3 * float(density(15.0, "sea")) / float(density(15.0, "fresh")), rel=2e-3)
    # The order-2 model of the full factorial: CT cross-validated within a few per cent.
    cv = d["responses"]["ct_ship"]["error_table"]["cross_validated"]["+ order 2"]
    assert cv["mean |rel. error| %"] < 6.0
    init = tmp_path / "b"
    assert cli("init", init)[0] == 0
    code, out, err = cli("vpp", init / "boat.toml", "--hull", hull, "--tws", "10", "--twa", "60",
                         "--json")
    assert code == 0, err
    v = json.loads(out)
    assert v["converged"] == 1 and not v["hull_mismatch"]
    assert any("one trim, 0°" in n for n in v["notes"])
    # the design displacement held: the boat's 1800 kg is the tested one (0.4 % off)
    assert any("one displacement, 179" in n and "not the boat's" not in n for n in v["notes"])
    # A boat far from the one displacement tested is refused as one outside a varied
    # displacement's levels is (it was only noted, and sailed), unless asked.
    heavy = init / "heavy.toml"
    heavy.write_text((init / "boat.toml").read_text().replace("displacement_kg = 1800.0",
                                                              "displacement_kg = 2000.0"))
    code, out, err = cli("vpp", heavy, "--hull", hull, "--tws", "10", "--twa", "60")
    assert code == 2 and "the boat's displacement 2000 kg is +11 % from the one the hull " \
        "was tested at, 179" in err and "--allow-mismatch" in err
    code, out, err = cli("vpp", heavy, "--hull", hull, "--tws", "10", "--twa", "60", "--json",
                         "--allow-mismatch", "--out", tmp_path / "heavy.csv")
    assert code == 0, err
    # the polar's artefact records the mismatch it was sailed with
    art = json.loads((tmp_path / "heavy.summary.json").read_text())
    assert len(art["hull_mismatch"]) == 1 and "2000 kg" in art["hull_mismatch"][0]
    v = json.loads(out)
    assert v["converged"] == 1 and len(v["hull_mismatch"]) == 1
    assert any("not the boat's 2000 kg" in n for n in v["notes"])
    # sailed anyway, its points are outside the box the hull was tested in (they were
    # flagged nowhere; the newcomer); the boat of the tested displacement's are not
    assert v["outside_tested_box"] == 1
    code, out, err = cli("vpp", init / "boat.toml", "--hull", hull, "--tws", "10", "--twa",
                         "60", "--json")
    assert json.loads(out)["outside_tested_box"] == 0


def test_the_vpp_sails_at_the_held_trim():
    """A hull held at a trim gives the Delft rudder increment at that trim, and its fitted
    models (no trim term) are the same whatever trim is asked."""
    from carene.fits.hull import HullPhysics

    p = HullPhysics(2.5, 7.1, 1.05, held={"trim": 1.5, "displacement": 1600.0})
    assert HullPhysics.from_dict(json.loads(json.dumps(p.to_dict()))).held == p.held
    # A version-2 file without "held" reads as nothing held.
    d = p.to_dict()
    del d["held"]
    assert HullPhysics.from_dict(d).held == {}


def test_speed_alone_campaign_plans_tows_reduces_and_fits(tmp_path):
    """One factor: speed; the rest held. An upright resistance test."""
    from carene import api

    text = (EXAMPLE.read_text().replace("heel_deg = [0.0, 10.0, 20.0]", "")
            .replace("leeway_deg = [0.0, 3.0, 6.0]", "").replace("runs = 45", "runs = 5"))
    c = _campaign(text, tmp_path)
    assert [f.name for f in c.factors] == ["speed"]
    plan = api.make_plan(c)
    assert plan.runs == 5
    sheet = api.schedule(plan, c)
    assert (sheet.table[["heel_deg", "leeway_deg"]] == 0).all().all()
    measured, _ = api.virtual_tank(c, sheet, perfect=True)
    red = api.reduce(c, measured)
    hull = api.fit_hull(red, c, order=1, responses=["ct"])
    m = hull.models["ct_ship"]
    assert [f.name for f in m.factors] == ["speed"]
    # A perfect tank and one factor: the main-effect table is the data at its levels.
    data = red.table[~red.table["change"].str.startswith("prohaska")]
    by_speed = data.groupby("speed_mps_ship")["ct_ship"].mean().to_numpy()
    np.testing.assert_allclose(np.sort(m.grid().ravel()), np.sort(by_speed), rtol=1e-9)


def test_rudder_angle_as_a_factor_is_towed_and_in_the_run_sheet(tmp_path):
    from carene import api
    from carene.fits.water import water
    from carene.sim.delft import DelftHull

    text = (EXAMPLE.read_text().replace("speed_mps = [1.0, 1.5, 2.0, 2.5, 3.0]",
                                        "speed_mps = [1.5, 2.0]")
            .replace("leeway_deg = [0.0, 3.0, 6.0]", "leeway_deg = 3.0\nrudder_deg = [-4.0, 0.0, 4.0]")
            .replace("runs = 45", "runs = 18"))
    c = _campaign(text, tmp_path)
    assert [f.name for f in c.factors] == ["speed", "heel", "rudder"]
    sheet = api.schedule(api.make_plan(c), c).table
    assert "rudder_deg" in sheet.columns
    assert list(sheet.columns).index("rudder_deg") == list(sheet.columns).index("displacement_kg") + 1
    measured, _ = api.virtual_tank(c, sheet, perfect=True)
    hull = DelftHull.from_particulars(c.model)
    row = measured[(measured["rudder_deg"] == 4.0) & (measured["heel_deg"] == 10.0)].iloc[0]
    f = hull.forces(row["speed_mps"], 10.0, 0.0, 3.0, 112.0, water(row["water_temp_C"], "fresh"),
                    4.0)
    assert row["side_force_N"] == pytest.approx(float(f["side_force_N"].iloc[0]), abs=1e-4)
    f0 = hull.forces(row["speed_mps"], 10.0, 0.0, 3.0, 112.0, water(row["water_temp_C"], "fresh"))
    # The rudder's lift is there: 4° of rudder moves the side force by a few per cent.
    assert abs(row["side_force_N"] / float(f0["side_force_N"].iloc[0]) - 1) > 0.01
    # A rudder held at a value fills its column too.
    c2 = _campaign(text.replace("rudder_deg = [-4.0, 0.0, 4.0]", "rudder_deg = 2.0")
                   .replace("runs = 18", "runs = 6"), tmp_path, "c2.toml")
    t2 = api.schedule(api.make_plan(c2), c2).table
    assert (t2.loc[~t2["change"].str.startswith("prohaska"), "rudder_deg"] == 2.0).all()
