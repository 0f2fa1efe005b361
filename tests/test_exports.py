"""The polar files routing tools read and the certificate table, read back by parsers written
here from the formats' descriptions (OpenCPN's weather_routing and qtVlm: a TWA\\TWS table;
Expedition: TWS then TWA/speed pairs, ``!`` comments), not by carene's writers."""

import io

import numpy as np
import pandas as pd
import pytest

from carene.reports.exports import (CERTIFICATE_TWA, certificate_table, expedition_text, pol_text,
                                    plain_csv, write_polar_file)


def _polar():
    """A polar on TWS 6, 10, 16 and TWA 30..180 by 5, one point not converged, the light
    wind's close-hauled points extrapolated."""
    tws, twa = np.meshgrid([6.0, 10.0, 16.0], np.arange(30.0, 181.0, 5.0), indexing="ij")
    speed = np.sqrt(tws) * 2.2 * np.sin(np.radians(twa) / 1.4) + 0.01 * twa
    p = pd.DataFrame({"tws_kn": tws.ravel(), "twa_deg": twa.ravel(), "speed_kn": speed.ravel(),
                      "vmg_kn": (speed * np.cos(np.radians(twa))).ravel(), "converged": True,
                      "heel_deg": 1.0, "leeway_deg": 2.0,
                      "outside_tested_box": ((tws < 8) & (twa < 40)).ravel()})
    bad = (p["tws_kn"] == 10) & (p["twa_deg"] == 95)
    p.loc[bad, "converged"] = False
    p.loc[bad, "speed_kn"] = 99.0          # a failed solve's speed, never to be written
    return p


def _read_pol(text):
    """OpenCPN / qtVlm ``.pol``: first cell TWA\\TWS, the wind speeds across, one row per
    TWA, tab-separated; returns (tws, twa, speeds[twa, tws])."""
    lines = [ln for ln in text.splitlines() if ln.strip()]
    head = lines[0].split("\t")
    assert head[0] == "TWA\\TWS"
    tws = [float(x) for x in head[1:]]
    twa, rows = [], []
    for ln in lines[1:]:
        cells = ln.split("\t")
        assert len(cells) == len(head), ln
        twa.append(float(cells[0]))
        rows.append([float(c) for c in cells[1:]])
    return np.array(tws), np.array(twa), np.array(rows)


def test_pol_round_trips_with_twa_0_and_tws_0():
    polar = _polar()
    text, filled = pol_text(polar)
    tws, twa, v = _read_pol(text)
    assert tws[0] == 0 and list(tws[1:]) == [6, 10, 16]
    assert twa[0] == 0 and list(twa[1:]) == list(np.arange(30.0, 181.0, 5.0))
    assert np.all(v[0] == 0) and np.all(v[:, 0] == 0)        # at rest, and in the no-go zone
    assert not text.startswith(("!", "#"))                     # qtVlm reads no comments
    ok = polar[polar["converged"]]
    for r in ok.itertuples():
        i, j = list(twa).index(r.twa_deg), list(tws).index(r.tws_kn)
        assert v[i, j] == pytest.approx(r.speed_kn, abs=0.005)
    # the point that did not converge: filled between its neighbours along TWA, said
    assert filled == 1
    i, j = list(twa).index(95.0), list(tws).index(10.0)
    assert v[i, j] == pytest.approx((v[i - 1, j] + v[i + 1, j]) / 2, abs=0.006)
    assert v[i, j] < 50


def test_expedition_text_reads_back():
    polar = _polar()
    text = expedition_text(polar, "test boat")
    lines = text.splitlines()
    assert lines[0].startswith("!Expedition polar")
    read = {}
    for ln in lines:
        if ln.startswith("!"):
            continue
        cells = [float(c) for c in ln.split("\t")]
        pairs = list(zip(cells[1::2], cells[2::2]))
        assert pairs[0] == (0.0, 0.0) and len(cells) % 2 == 1
        read[cells[0]] = dict(pairs[1:])
    assert sorted(read) == [6.0, 10.0, 16.0]
    assert 95.0 not in read[10.0] and 95.0 in read[6.0]       # no speed for the failed point
    for r in polar[polar["converged"]].itertuples():
        assert read[r.tws_kn][r.twa_deg] == pytest.approx(r.speed_kn, abs=0.005)


def test_plain_csv_keeps_flags_and_no_failed_speed():
    polar = _polar()
    back = pd.read_csv(io.StringIO(plain_csv(polar)))
    assert len(back) == len(polar)
    failed = back[~back["converged"]]
    assert len(failed) == 1 and failed["speed_kn"].isna().all()
    assert back["extrapolated"].sum() == polar["outside_tested_box"].sum()
    assert write_polar_file(polar, ".CSV")[0] == plain_csv(polar)
    with pytest.raises(ValueError, match=r"\.pol"):
        write_polar_file(polar, ".xls")


def test_certificate_table_by_hand():
    """The certificate's rows: 60° is a grid point, 52° the straight line between 50 and 55°,
    beat and run the best VMG of the converged points; values on extrapolated points
    marked."""
    polar = _polar()
    values, marks = certificate_table(polar)
    assert list(values.index) == (["beat angle (deg)", "beat VMG (kn)"]
                                  + [f"{a:g}°" for a in CERTIFICATE_TWA]
                                  + ["run VMG (kn)", "gybe angle (deg)"])
    ok = polar[polar["converged"]]
    for tws, g in ok.groupby("tws_kn"):
        at = dict(zip(g["twa_deg"], g["speed_kn"]))
        assert values.loc["60°", tws] == pytest.approx(at[60.0])
        assert values.loc["52°", tws] == pytest.approx(at[50.0] + 0.4 * (at[55.0] - at[50.0]))
        up = g.loc[g["vmg_kn"].idxmax()]
        assert values.loc["beat VMG (kn)", tws] == pytest.approx(up["vmg_kn"])
        assert values.loc["beat angle (deg)", tws] == up["twa_deg"]
        down = g.loc[g["vmg_kn"].idxmin()]
        assert values.loc["run VMG (kn)", tws] == pytest.approx(-down["vmg_kn"])
    # 10 kn at 95° did not converge: 90° is a grid point still, and 110° is unaffected
    assert values.loc["90°", 10.0] == pytest.approx(polar[(polar.tws_kn == 10) & (polar.twa_deg == 90)]["speed_kn"].iloc[0])
    beat6 = values.loc["beat angle (deg)", 6.0]
    assert (marks.loc["beat VMG (kn)", 6.0] == "*") == (beat6 < 40)
    assert marks.loc["150°", 16.0] == ""


def test_a_solved_best_vmg_keeps_its_own_flags():
    """A solved beat lies between the grid's angles, where no polar row is: its stars came
    from a lookup of the grid at its angle and were lost. The best VMG table now carries the
    point's own flags; an older table without them still takes the grid's row."""
    from carene.sim.vpp import best_vmg

    polar = _polar()
    grid = best_vmg(polar)
    # the grid's best: the flags are the polar row's own
    for r in grid.itertuples():
        row = polar[(polar.tws_kn == r.tws_kn) & (polar.twa_deg == r.upwind_twa_deg)]
        assert r.upwind_outside_tested_box == bool(row["outside_tested_box"].iloc[0])
    solved = grid.copy()
    solved["upwind_twa_deg"] = 37.3                  # between the grid's 35 and 40°
    solved["upwind_outside_tested_box"] = [True, False, False]
    solved["downwind_at_table_bound"] = [False, True, False]
    values, marks = certificate_table(polar, solved)
    assert marks.loc["beat angle (deg)", 6.0] == marks.loc["beat VMG (kn)", 6.0] == "*"
    assert marks.loc["beat VMG (kn)", 10.0] == ""
    assert marks.loc["run VMG (kn)", 10.0] == marks.loc["gybe angle (deg)", 10.0] == "†"
    # a table of an older carene, without the flags: no row at 37.3°, nothing to mark
    old = solved.drop(columns=[c for c in solved if c.endswith(("_outside_tested_box",
                                                                "_at_table_bound"))])
    assert certificate_table(polar, old)[1].loc["beat VMG (kn)", 6.0] == ""


def test_a_point_that_did_not_converge_keeps_its_status_not_its_iterate(tmp_path, cli):
    """The polar's CSV kept a failed solve's last iterate as if it were a boat state (-16.5
    kn, a flat of 1.98 at 40 kn; the newcomer): its solution is empty now, its status and
    residual kept."""
    from pathlib import Path

    boat = Path(__file__).resolve().parent.parent / "data" / "boat.toml"
    out = tmp_path / "p.csv"
    code, _, err = cli("vpp", boat, "--tws", "40", "--twa", "30,45", "--out", out)
    assert code == 0, err
    p = pd.read_csv(out)
    bad = p[~p["converged"]]
    assert len(bad) >= 1                  # TWS 40, TWA 30: no equilibrium found
    assert bad["speed_kn"].isna().all() and bad["flat"].isna().all()
    assert bad["status"].str.len().gt(0).all() and bad["balance_residual"].notna().all()
    assert p.loc[p["converged"], "speed_kn"].notna().all()
