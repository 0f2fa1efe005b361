"""The virtual tank: schema, determinism, the configured imperfections, bad input."""

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from carene.doe.schedule import RUN_SHEET_COLUMNS
from carene.sim.delft import DelftHull, FORCE_COLUMNS
from carene.sim.tank import MEASURED_COLUMNS, TankFaults, tow_run_sheet as run_tank

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGN = ROOT / "data" / "campaign.toml"
PLAN = ROOT / "data" / "plan.csv"



@pytest.fixture(scope="module")
def hull(default_campaign):
    return DelftHull.from_particulars(default_campaign.model)


@pytest.fixture(scope="module")
def sheet():
    return pd.read_csv(PLAN)


def test_cli_writes_schema_and_same_seed_same_file(tmp_path, cli):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for out in (a, b):
        code, _, err = cli("tank", CAMPAIGN, PLAN, "--out", out, "--truth", tmp_path / f"t{out.name}")
        assert code == 0, err
    assert a.read_bytes() == b.read_bytes()
    m = pd.read_csv(a)
    assert list(m.columns) == RUN_SHEET_COLUMNS + MEASURED_COLUMNS
    code, out, _ = cli("tank", CAMPAIGN, PLAN, "--out", tmp_path / "c.csv", "--seed", "99", "--json")
    assert code == 0 and json.loads(out)["seed"] == 99
    assert (tmp_path / "c.csv").read_bytes() != a.read_bytes()


def test_embedded_measurements_regenerate(tmp_path, cli):
    """data/measured.csv is what scripts/make_default_data.py makes from data/campaign.toml."""
    code, _, err = cli("plan", CAMPAIGN, "--out", tmp_path / "plan.csv", "--json")
    assert code == 0, err
    assert (tmp_path / "plan.csv").read_bytes() == PLAN.read_bytes()
    code, _, err = cli("tank", CAMPAIGN, PLAN, "--out", tmp_path / "m.csv", "--truth",
                        tmp_path / "t.csv")
    assert code == 0, err
    assert (tmp_path / "m.csv").read_bytes() == (ROOT / "data" / "measured.csv").read_bytes()
    assert (tmp_path / "t.csv").read_bytes() == (ROOT / "data" / "truth.csv").read_bytes()


def test_perfect_tank_measures_the_truth(sheet, hull):
    m, t = run_tank(sheet, hull, TankFaults.perfect())
    for c in FORCE_COLUMNS:
        np.testing.assert_allclose(m[c], t[c], rtol=1e-6, atol=1e-5)
    assert not t["bad_run"].any() and (m["water_temp_C"] == 15.0).all()


def test_noise_has_the_configured_statistics(hull):
    # Many repeats of one configuration, one day, no drift: noise sd = hypot(abs, rel * value).
    n = 4000
    sheet = pd.DataFrame({"run": np.arange(1, n + 1), "config": 1, "speed_mps": 2.0,
                          "heel_deg": 20.0, "trim_deg": 0.0, "leeway_deg": 4.0,
                          "displacement_kg": 112.0, "change": "repeat", "start_h": 0.0, "day": 1})
    faults = TankFaults(seed=5, temp_day_sd_C=0.0, drift_per_h=0.0, bad_run_probability=0.0,
                        noise_rel=0.01)
    m, t = run_tank(sheet, hull, faults)
    for c in FORCE_COLUMNS:
        err = m[c] - t[c]
        expect = np.hypot(faults.noise_abs[c], 0.01 * abs(t[c].iloc[0]))
        assert abs(err.mean()) < 4 * expect / np.sqrt(n)
        assert err.std() == pytest.approx(expect, rel=0.06)


def test_bad_runs_and_drift(hull, sheet):
    faults = TankFaults(seed=2, bad_run_probability=0.25, bad_run_size=0.15,
                        noise_abs={c: 0.0 for c in FORCE_COLUMNS}, noise_rel=0.0,
                        drift_per_h=0.0, temp_day_sd_C=0.0)
    m, t = run_tank(sheet, hull, faults)
    frac = t["bad_run"].mean()
    assert 0.15 < frac < 0.35
    bad = t["bad_run"].to_numpy()
    rel = np.abs(m["drag_N"] - t["drag_N"]) / t["drag_N"]
    np.testing.assert_allclose(rel[bad], 0.15, rtol=1e-4)
    assert np.all(rel[~bad] < 1e-5)
    # Drift: zero at the day's first run, linear in time within a day.
    f2 = TankFaults(seed=2, bad_run_probability=0.0, noise_abs={c: 0.05 for c in FORCE_COLUMNS},
                    noise_rel=0.0, drift_per_h=1.0)
    _, t2 = run_tank(sheet, hull, f2)
    for _, g in t2.groupby("day"):
        d = g["drift_drag_N"].to_numpy()
        assert d[0] == 0.0
        h = g["start_h"].to_numpy() - g["start_h"].iloc[0]
        if h[-1] > 0:
            np.testing.assert_allclose(d, d[-1] / h[-1] * h, atol=1e-12)


def test_temperature_changes_between_days_only(hull, sheet):
    m, _ = run_tank(sheet, hull, TankFaults(seed=4, temp_day_sd_C=0.5))
    per_day = m.groupby("day")["water_temp_C"].nunique()
    assert (per_day == 1).all()
    assert m["water_temp_C"].nunique() > 1


BAD_PLANS = [
    ("missing column", lambda t: t.drop(columns=["heel_deg"]), "missing columns heel_deg", None),
    ("NaN", lambda t: t.assign(trim_deg=t["trim_deg"].where(t.index != 7)), "trim_deg is missing", 9),
    ("level outside", lambda t: t.assign(leeway_deg=t["leeway_deg"].where(t.index != 100, 7.5)),
     "leeway_deg = 7.5 is not a level", 102),
]


@pytest.mark.parametrize("name,change,message,row", BAD_PLANS, ids=[b[0] for b in BAD_PLANS])
def test_bad_plans(tmp_path, cli, sheet, name, change, message, row):
    path = tmp_path / "plan.csv"
    change(sheet).to_csv(path, index=False)
    code, _, err = cli("tank", CAMPAIGN, path, "--out", tmp_path / "m.csv")
    assert code == 2 and err.count("\n") == 1
    where = re.escape(str(path)) + (f":{row}" if row else "")
    assert re.match(rf"error: {where}: ", err), err
    assert message in err
    assert not (tmp_path / "m.csv").exists()


def test_campaign_without_tank_section(tmp_path, cli):
    text = CAMPAIGN.read_text()
    cut = text[:text.index("[tank]")] + text[text.index("[virtual_tank]"):]
    path = tmp_path / "campaign.toml"
    path.write_text(cut)
    code, _, err = cli("tank", path, PLAN, "--out", tmp_path / "m.csv")
    assert code == 2 and "no [tank] section" in err and err.startswith(f"error: {path}")
