"""The tank's own file ([measurements]), the DSYHS friction convention, short-block outlier
checks, and the embedded Sysser 1 example (issue 16, parts 2 to 5).

Published figures checked against: the Sysser 1 cross-checks of /work/shared/data/README.txt
section 9 (Rr/(rho g Vc) x 1000 with ITTC-57 on 0.7 LWL and k = 0, fresh water rho 999.1,
nu 1.1386e-6: 0.302, 2.613, 5.546, 17.24, 41.15, 74.81, 119.5 at Fn 0.20, 0.30, ... 0.60;
Prohaska on Fn 0.10-0.20 with CF on LWL: 1 + k = 0.990, c = 0.652).
"""

import json

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT

SYSSER = ROOT / "data" / "campaign_sysser1.toml"
SYSSER_CSV = ROOT / "data" / "dsyhs_sysser01_upright_towing_resistance.csv"


@pytest.fixture
def sysser(tmp_path, cli):
    code, _, err = cli("init", tmp_path, "--example", "sysser1")
    assert code == 0, err
    return tmp_path


def test_init_example_writes_the_published_columns(sysser):
    # The data file as published, byte for byte: no hand-made column.
    assert (sysser / "sysser1.csv").read_text() == SYSSER_CSV.read_text()
    assert (sysser / "sysser1.csv").read_text().splitlines()[0] == "V_m_per_s,Rt_N"


def test_sysser1_dsyhs_convention_gives_the_published_rr(sysser, cli):
    code, out, err = cli("scale", sysser / "campaign.toml", sysser / "sysser1.csv", "--out",
                         sysser / "fullscale.csv", "--convention", "dsyhs", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["form_factor_used"] == 1.0 and d["flagged"] == []
    rows = {round(r["froude"], 2): r for r in d["rr_per_weight_vs_kk2008"]}
    published = {0.20: 0.302, 0.30: 2.613, 0.35: 5.546, 0.40: 17.24, 0.45: 41.15, 0.50: 74.81,
                 0.60: 119.5}
    for fn, value in published.items():
        assert rows[fn]["measured_x1000"] == pytest.approx(value, rel=2e-3, abs=2e-3), fn
    # The KK 2008 regression beside it, as README section 9 gives it (a0 outside): within 1 %.
    kk = {0.20: 0.405, 0.30: 2.981, 0.35: 6.279, 0.40: 17.27, 0.45: 41.44, 0.50: 76.74,
          0.60: 126.6}
    for fn, value in kk.items():
        assert rows[fn]["kk2008_x1000"] == pytest.approx(value, rel=0.01), fn
    # Below the regression's table (Fn 0.15) no comparison is made: null in strict JSON
    # (it was NaN, which no strict parser reads)
    assert rows[0.10]["kk2008_x1000"] is None
    code, _, err = cli("report", sysser, "--out", sysser / "report.html")
    assert code == 0, err
    page = (sysser / "report.html").read_text()
    assert "0.7 LWL (the DSYHS convention, k = 0)" in page
    assert "Keuning &amp; Katgert (2008)" in page and "41.14" in page


def test_sysser1_ittc_convention_prohaska_below_one_warns_and_nothing_flagged(sysser, cli):
    code, out, err = cli("scale", sysser / "campaign.toml", sysser / "sysser1.csv", "--out",
                         sysser / "fullscale.csv", "--json")
    assert code == 0, err
    d = json.loads(out)
    # Prohaska over Fn 0.10-0.20: 1 + k = 0.990, c = 0.652 (README section 9).
    assert d["form_factor"] == pytest.approx(0.990, abs=1e-3)
    assert d["prohaska_slope"] == pytest.approx(0.652, abs=2e-3)
    assert any("below 1" in w for w in d["prohaska_warnings"])
    assert any("below 1" in n for n in d["notes"])
    # The 11 genuine runs are too few to judge: a note, no flag.
    assert d["flagged"] == []
    assert any("too few to judge" in n for n in d["notes"])
    full = pd.read_csv(sysser / "fullscale.csv")
    # Full scale: resistance and effective power at lambda 6.25.
    assert {"ct_model", "cr_model", "ct_ship", "drag_N_ship"} <= set(full.columns)
    # P_E = R_T V at full scale, V = V_m sqrt(lambda) (lambda 6.25).
    pe = {round(r["speed_mps"], 3): r["effective_power_kW_ship_mean"] for r in d["drag_by_speed"]}
    for r in full.itertuples():
        assert pe[round(r.speed_mps, 3)] == pytest.approx(
            r.drag_N_ship * r.speed_mps * 2.5 / 1000, rel=1e-5)   # the CSV keeps 6 digits
    # A resistance test has drag only: no side force or moments invented.
    assert "side_force_N_ship" not in full.columns
    code, out, err = cli("fit", sysser / "campaign.toml", sysser / "fullscale.csv", "--out",
                         sysser / "hull.json", "--json")
    assert code == 0, err
    assert list(json.loads(out)["responses"]) == ["ct_ship", "drag_N_ship"]
    code, out, err = cli("report", sysser, "--out", sysser / "report.html")
    assert code == 0, err
    page = (sysser / "report.html").read_text()
    assert "1 + k = 0.9896" in page and "below 1" in page
    assert "effective_power_kW_ship_mean" in page and "cr_model_mean" in page


def test_a_form_factor_below_one_is_a_warning_both_ways(sysser, cli):
    code, out, err = cli("scale", sysser / "campaign.toml", sysser / "sysser1.csv", "--out",
                         sysser / "full.csv", "--form-factor", "0.99", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["form_factor_used"] == 0.99
    assert any("below 1" in n for n in d["notes"])


def _tank_campaign(tmp_path, mapping):
    text = SYSSER.read_text()
    head, _ = text.split("[measurements]")
    path = tmp_path / "c.toml"
    path.write_text(head + "[measurements]\n" + mapping)
    return path


def test_units_convert_to_si(tmp_path):
    from carene import api

    mapping = ('speed_mps = { column = "V", unit = "kn" }\n'
               'drag_N = { column = "R", unit = "kgf" }\n'
               'sinkage_mm = { column = "z", unit = "m" }\n'
               'water_temp_C = { column = "T", unit = "°C" }\nspeed_tolerance = 0.01\n')
    c = api.read_campaign(_tank_campaign(tmp_path, mapping))
    src = pd.read_csv(SYSSER_CSV)
    kn = src["V_m_per_s"] / (1852 / 3600)
    f = tmp_path / "m.csv"
    pd.DataFrame({"V": kn, "R": src["Rt_N"] / 9.80665, "z": 0.001, "T": 14.0}).to_csv(f, index=False)
    m = api.read_measurements(f, c)
    np.testing.assert_allclose(m["speed_measured_mps"], src["V_m_per_s"], rtol=1e-12)
    np.testing.assert_allclose(m["drag_N"], src["Rt_N"], rtol=1e-12)
    np.testing.assert_allclose(m["sinkage_mm"], 1.0)
    assert (m["water_temp_C"] == 14.0).all()
    # lbf: 1 lbf = 4.4482216152605 N exactly.
    from carene.fits.tankfile import UNITS

    assert UNITS["force"]["lbf"] == 4.4482216152605
    assert UNITS["speed"]["km/h"] * 3.6 == pytest.approx(1.0)


def test_measured_speed_apart_from_the_nominal_within_the_tolerance(tmp_path):
    from carene import api
    from carene.inputs import InputError

    c = api.read_campaign(SYSSER)
    src = pd.read_csv(SYSSER_CSV)
    off = src.copy()
    off.loc[0, "V_m_per_s"] = 0.3965        # 0.13 % off the level 0.396: the same cell
    f = tmp_path / "m.csv"
    off.to_csv(f, index=False)
    m = api.read_measurements(f, c)
    assert m.loc[0, "speed_mps"] == 0.396 and m.loc[0, "speed_measured_mps"] == 0.3965
    red = api.reduce(c, m, form_factor=1.0)
    # CT and Fn at the measured speed, not the nominal one.
    fn = 0.3965 / np.sqrt(9.80665 * 1.6)
    assert red.table.loc[0, "froude"] == pytest.approx(fn, rel=1e-9)
    off.loc[3, "V_m_per_s"] = 1.02          # 3 % off 0.99: outside 0.5 %
    off.to_csv(f, index=False)
    with pytest.raises(InputError, match=r"V_m_per_s = 1.02 is 3.03 % from the nearest speed "
                                         r"level 0.99") as e:
        api.read_measurements(f, c)
    assert e.value.row == 5


def test_errors_name_the_users_column(tmp_path):
    from carene import api
    from carene.inputs import InputError

    c = api.read_campaign(SYSSER)
    src = pd.read_csv(SYSSER_CSV).astype(object)
    src.loc[2, "Rt_N"] = "two"
    f = tmp_path / "m.csv"
    src.to_csv(f, index=False)
    with pytest.raises(InputError, match=r"^Rt_N is missing or not a number") as e:
        api.read_measurements(f, c)
    assert e.value.row == 4
    pd.DataFrame({"speed": [0.396]}).to_csv(f, index=False)
    with pytest.raises(InputError, match=r"no column 'V_m_per_s'"):
        api.read_measurements(f, c)


def test_bad_measurements_section(tmp_path, cli):
    bad = _tank_campaign(tmp_path, 'speed_mps = { column = "V", unit = "mph" }\n'
                                   'drag_N = "R"\nwater_temp_C = 15.0\n')
    code, _, err = cli("plan", bad)
    assert code == 2 and "unit 'mph' is not one of m/s, kn, km/h" in err
    assert err.startswith(f"error: {bad}:")


def test_short_blocks_are_noted_not_flagged_and_gross_errors_still_caught(default_campaign):
    """Sysser 1's 11 runs, one per speed, leave no degrees of freedom to judge: a note. A
    long block (the default campaign's 42-run upright curve) still catches a gross error."""
    from carene.fits.checks import MIN_RESIDUAL_DOF, check_runs

    c = default_campaign
    speeds = np.r_[c.upright_curve.speeds_mps, c.upright_curve.speeds_mps[::-1]]
    # The virtual tank's 0.5 % dynamometer noise (seeded).
    drag = 10.0 * speeds**2 * (1 + 0.005 * np.random.default_rng(3).standard_normal(len(speeds)))
    frame = pd.DataFrame({"run": np.arange(len(speeds)) + 1, "config": 1, "speed_mps": speeds,
                          "heel_deg": 0.0, "trim_deg": 0.0, "leeway_deg": 0.0,
                          "displacement_kg": 100.0, "change": "upright curve (speed)",
                          "day": 1, "drag_N": drag})
    frame.loc[5, "drag_N"] *= 1.3
    rep = check_runs(frame, c.factors)
    assert list(np.flatnonzero(rep.flags == "outlier")) == [5]
    short = frame.iloc[:9].copy()           # 9 speeds: 5 knots, 4 degrees of freedom
    rep = check_runs(short, c.factors)
    assert (rep.flags == "").all()
    assert any("too few to judge" in n for n in rep.notes) and MIN_RESIDUAL_DOF == 10


def test_a_file_of_upright_block_runs_only_reduces(default_campaign):
    """No run of the plan (every run a Prohaska one): the checks had crashed reshaping an
    empty array; the reduction now goes through on the Prohaska line."""
    from carene.fits.reduction import reduce_measurements
    from carene.fits.scaling import ScaleSettings

    c = default_campaign
    v = np.asarray(c.prohaska.speeds_mps)
    n = len(v)
    frame = pd.DataFrame({"run": np.arange(1, n + 1), "config": np.arange(1, n + 1),
                          "speed_mps": v, "heel_deg": 0.0, "trim_deg": 0.0, "leeway_deg": 0.0,
                          "displacement_kg": 100.0, "change": "prohaska (speed)", "start_h": 0.0,
                          "day": 1, "drag_N": 5.0 * v**2, "water_temp_C": 15.0})
    s = ScaleSettings(c.model.scale, c.model.lwl_m, c.model.wetted_area_m2)
    red = reduce_measurements(frame, s, c.factors)
    assert (red.table["flag"] == "").all() and red.prohaska.n_points == n
