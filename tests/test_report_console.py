"""What `carene vpp`, `sweep` and the others print: the flags of the numbers said on the
terminal as the report says them, in English (one point, two points)."""

from pathlib import Path

import pandas as pd
import pytest

from carene.sim.boat import read_boat

ROOT = Path(__file__).resolve().parent.parent
KNOT = 1852 / 3600

#: A hull table's bounds as carene.sim.vpp's tables keep them (m/s, degrees).
BOX = {"speed_mps": (0.2, 8.0), "leeway_deg": (-12.0, 12.0), "rudder_deg": (-15.0, 15.0),
       "trim_deg": (-4.0, 5.0)}


def _polar():
    """Five points by hand: two held at leeway 12° at TWA 30°, one at the rudder's -15°,
    one at the top speed 8 m/s (15.55 kn), one inside every bound."""
    rows = [(8.0, 30.0, 4.0, 12.0, -2.0), (10.0, 30.0, 4.5, 12.0, -2.0),
            (20.0, 115.0, 9.0, 0.1, -15.0), (20.0, 150.0, 8.0 / KNOT, 0.1, 1.0),
            (10.0, 90.0, 6.0, 3.0, 2.0)]
    p = pd.DataFrame(rows, columns=["tws_kn", "twa_deg", "speed_kn", "leeway_deg", "rudder_deg"])
    p["trim_deg"] = 0.5
    p["at_table_bound"] = [True, True, True, True, False]
    p["outside_tested_box"] = [True, False, False, False, False]
    p["converged"], p["status"], p["balance_residual"] = True, "converged", 1e-12
    p["vmg_kn"] = p["speed_kn"] * 0.5
    return p


def test_table_bound_points_say_which_bound_and_where():
    from carene.sim.summaries import table_bound_points

    got = table_bound_points(_polar(), BOX)
    assert got == [{"tws_kn": 8.0, "twa_deg": 30.0, "bound": "leeway 12°"},
                   {"tws_kn": 10.0, "twa_deg": 30.0, "bound": "leeway 12°"},
                   {"tws_kn": 20.0, "twa_deg": 115.0, "bound": "rudder -15°"},
                   {"tws_kn": 20.0, "twa_deg": 150.0, "bound": "speed 15.55 kn"}]
    # no box: the point still said to be at a bound
    assert {p["bound"] for p in table_bound_points(_polar())} == {"a bound of the hull table"}
    # a point that did not converge is no result: listed as not converged, not at a bound
    failed = _polar()
    failed.loc[2, "converged"] = False
    assert [p["twa_deg"] for p in table_bound_points(failed, BOX)] == [30.0, 30.0, 150.0]


def test_vpp_prints_the_points_at_a_bound_of_the_hull_table(capsys):
    """`carene vpp` says on the terminal, as the report does, that points sit at the hull
    table's bound (the demo's fitted polar: 6, leeway 12° at TWA 30°), their count and where
    (was: the report only); one point outside the tested box is one point, not "1 points"."""
    from carene.reports.console import print_polar
    from carene.sim.summaries import polar_summary

    polar = _polar()
    boat = read_boat(ROOT / "data" / "boat.toml")
    summary = polar_summary(polar, pd.DataFrame(), boat, box=BOX)
    print_polar(summary, boat, polar, pd.DataFrame(columns=["tws_kn"]), 0)
    out = " ".join(capsys.readouterr().out.split())
    assert "4 points sit at a bound of the hull table (held at its edge;" in out
    assert "leeway 12° at TWA 30° (TWS 8, 10 kn)" in out
    assert "rudder -15° at TWA 115° (TWS 20 kn)" in out and "speed 15.55 kn at TWA 150°" in out
    assert "1 point sails outside the box" in out and "1 points" not in out


@pytest.mark.parametrize("jobs,points,expect", [(1, 1, "1 polar, 1 of 1 point converged"),
                                                (3, 12, "3 polars, 11 of 12 points converged")])
def test_sweep_counts_in_english(capsys, jobs, points, expect):
    from carene.reports.console import print_sweep

    print_sweep({"jobs": jobs, "points": points, "converged": min(points, 11)}, 0)
    assert expect in capsys.readouterr().out


def test_one_of_a_thing_is_said_in_the_singular(capsys):
    """One run, day, bad run, sample, replica: no "1 days", "1 bad runs", "1 samples"."""
    from carene.reports.console import print_race, print_sweep, print_tank

    measured = pd.DataFrame({"drag_N": [1.0], "side_force_N": [0.0], "sinkage_mm": [0.0]})
    print_tank({"runs": 1, "days": 1, "water": "fresh", "water_temp_C": [15.0],
                "bad_runs": [7], "out": "m.csv", "truth": None}, measured)
    print_race({"tws_kn": 5.0, "target_twa_deg": 42.0, "target_awa_deg": 20.0,
                "completed": True, "start_lead_m": 4.0, "final_lead_m": 5.0, "end_time_s": 10.0,
                "gain_m": 1.0, "interaction": "none", "outside_hull_model_samples": 1,
                "wall_time_s": 0.1, "real_time_factor": 100.0}, "boat")
    print_sweep({"jobs": 2, "points": 2, "converged": 2,
                 "speed_sd_kn": {"median": 0.1, "max": 0.2}}, 1)
    out = " ".join(capsys.readouterr().out.split())
    assert "tested 1 run over 1 day in fresh water" in out
    assert "1 bad run slipped in" in out and "1 sample sails beyond a bound of the hull table" in out
    assert "the 1 replica' boat speed" not in out and "the 1 replica's boat speed" in out
    assert "clamped" not in out      # the VPP's words for the table's bound (held at its edge)
    for plural in ("1 runs", "1 days", "1 bad runs", "1 samples", "1 replicas"):
        assert plural not in out


def test_the_reports_solved_best_vmg_must_fit_its_polar():
    """The report takes carene vpp's solved best VMG from the polar's artefact, which does not
    hash polar.csv: a solved optimum below the grid's best point, or far above it, belongs
    to another polar (a copied file showed another boat's best VMG), and the report falls
    back to the grid's, said so."""
    from carene.reports.html import _stored_best_vmg

    polar = pd.DataFrame({"tws_kn": [10.0] * 4, "twa_deg": [40.0, 50.0, 140.0, 160.0],
                          "vmg_kn": [4.0, 3.8, -5.0, -5.1], "converged": True})
    best = {"tws_kn": 10.0, "upwind_twa_deg": 42.0, "upwind_vmg_kn": 4.05,
            "upwind_speed_kn": 5.4, "downwind_twa_deg": 155.0, "downwind_vmg_kn": 5.12,
            "downwind_speed_kn": 5.9}
    assert _stored_best_vmg({"best_vmg": [best]}, polar)[1]
    for wrong in ({"upwind_vmg_kn": 3.5}, {"upwind_vmg_kn": 4.5}, {"downwind_vmg_kn": 4.0}):
        assert not _stored_best_vmg({"best_vmg": [{**best, **wrong}]}, polar)[1], wrong


def test_a_tack_not_regained_within_the_run_says_so(capsys):
    """A run too short to regain 99 % of the speed read "99 % regained after never within
    the run" (the newcomer)."""
    from carene.reports import console as show

    s = {"completed": True, "recovery_s": float("nan"), "tws_kn": 8.0,
         "distance_lost_m": 8.9, "speed_before_mps": 2.66, "speed_min_mps": 1.27}
    show.print_tack(s, "First Class 8", 20.0)
    out = " ".join(capsys.readouterr().out.split())
    assert "99 % not regained within the run" in out and "after never" not in out
    show.print_tack({**s, "recovery_s": 31.5}, "First Class 8", 20.0)
    assert "99 % regained after 31.5 s" in " ".join(capsys.readouterr().out.split())
