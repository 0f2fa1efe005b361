"""`carene fit`: the error table by order, the hull file, and one-line errors."""

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from carene.fits.hull import FittedHull

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGN = ROOT / "data" / "campaign.toml"


@pytest.fixture(scope="module")
def fullscale(tmp_path_factory):
    from carene.reports.cli import main

    out = tmp_path_factory.mktemp("fit") / "full.csv"
    assert main(["scale", str(CAMPAIGN), str(ROOT / "data" / "measured.csv"), "--out", str(out)]) == 0
    return out


def test_fit_writes_hull_and_error_tables(tmp_path, cli, fullscale):
    out = tmp_path / "hull.json"
    code, stdout, err = cli("fit", CAMPAIGN, fullscale, "--order", "3", "--out", out, "--json",
                            "--responses", "ct,side_force_N", "--folds", "5")
    assert code == 0, err
    summary = json.loads(stdout)
    et = summary["responses"]["ct_ship"]["error_table"]
    assert list(et["in_sample"]) == ["main effects", "+ order 2", "+ order 3"]
    ins = [et["in_sample"][k]["mean |rel. error| %"] for k in et["in_sample"]]
    assert ins[0] >= ins[1] >= ins[2]
    assert et["saturated"] == [False, False, False]     # 191 parameters, 512 configurations
    hull = FittedHull.loads(out.read_text())
    assert hull.scale == "ship" and set(hull.models) == {"ct_ship", "side_force_N_ship"}
    # The file keeps the order that cross-validates best: on this plan, the smooth order 3.
    best = summary["responses"]["ct_ship"]["error_table"]["best_order"]
    assert hull.models["ct_ship"].order == best == summary["responses"]["ct_ship"]["stored_order"] == 3
    assert hull.models["ct_ship"].order3_degree == 2 == summary["order3_degree"]
    assert summary["parameters"] == 191
    assert len(hull.source["sha256"]) == 64
    # What the VPP needs to carry CT beyond the tested speeds: the reduction's 1 + k and the
    # ship's friction length.
    # The reduction's physics travels as typed fields, not as provenance.
    assert hull.physics.form_factor == pytest.approx(pd.read_csv(fullscale)["form_factor"][0])
    assert hull.physics.lwl_m == pytest.approx(2.84 * 2.5)
    assert hull.physics.ship_water == "sea" and hull.physics.ship_temp_C == 15.0
    assert hull.models["side_force_N_ship"].symmetry == "odd"
    # Ship-scale levels: model speeds times sqrt(lambda).
    speed = hull.models["ct_ship"].factors[0]
    np.testing.assert_allclose(speed.levels, np.arange(1.0, 3.01, 0.25) * np.sqrt(2.5))


def test_order_3_on_the_paper_budget_is_saturated_and_not_kept(tmp_path, cli):
    """On 128 configurations the smooth order-3 model (136 parameters) interpolates the plan:
    the table says so, and the file keeps the order that cross-validates best."""
    camp = tmp_path / "c.toml"
    text = CAMPAIGN.read_text()
    for old, new in (("runs = 512", "runs = 128"),
                     ("[1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0]", "[1.0, 1.5, 2.0, 2.5]")):
        assert old in text
        text = text.replace(old, new)
    camp.write_text(text)
    for args in (("plan", camp, "--order", "2", "--out", tmp_path / "p.csv"),
                 ("tank", camp, tmp_path / "p.csv", "--out", tmp_path / "m.csv"),
                 ("scale", camp, tmp_path / "m.csv", "--out", tmp_path / "f.csv")):
        assert cli(*args)[0] == 0
    code, stdout, err = cli("fit", camp, tmp_path / "f.csv", "--order", "3", "--aliased",
                            "--out", tmp_path / "h.json", "--json", "--responses", "ct",
                            "--folds", "5")
    assert code == 0, err
    r = json.loads(stdout)["responses"]["ct_ship"]
    assert r["error_table"]["saturated"][:2] == [False, False]
    assert r["stored_order"] == r["error_table"]["best_order"] < 3


def test_fit_human_output(tmp_path, cli, fullscale):
    code, stdout, _ = cli("fit", CAMPAIGN, fullscale, "--order", "2", "--out", tmp_path / "h.json",
                          "--responses", "drag_N", "--folds", "4")
    assert code == 0 and "10-fold" not in stdout and "4-fold CV" in stdout
    assert "main effects" in stdout and "+ order 2" in stdout and "largest effects" in stdout


def edit_csv(path, tmp_path, change):
    frame = pd.read_csv(path, keep_default_na=False)
    frame = change(frame)
    out = tmp_path / "bad.csv"
    frame.to_csv(out, index=False)
    return out


BAD = [
    ("missing response", lambda f: f.drop(columns=["drag_N_ship"]), ["--responses", "drag_N"],
     "missing response column 'drag_N_ship'", False),
    # the measurements themselves instead of the reduced file: say what to run first
    ("model-scale file", lambda f: f.drop(columns=[c for c in f.columns if c.endswith("_ship")]),
     ["--responses", "drag_N"], "`carene scale` writes the ship-scale columns", False),
    ("constant response", lambda f: f.assign(drag_N_ship=1.0), ["--responses", "drag_N"],
     "is constant", False),
    ("NaN", lambda f: f.assign(drag_N_ship=f["drag_N_ship"].where(f.index != 30, np.nan)),
     ["--responses", "drag_N"], "drag_N_ship is missing or not a number", True),
    ("too few runs", lambda f: f.sample(60, random_state=1), ["--responses", "drag_N", "--order", "2"],
     "fewer than the 135 parameters", False),
    ("one level", lambda f: f[f["displacement_kg"] == 100.0], ["--responses", "drag_N", "--order", "1"],
     "factor displacement takes one level", False),
]


@pytest.mark.parametrize("name,change,args,message,has_row", BAD, ids=[b[0] for b in BAD])
def test_bad_fit_input(tmp_path, cli, fullscale, name, change, args, message, has_row):
    path = edit_csv(fullscale, tmp_path, change)
    code, _, err = cli("fit", CAMPAIGN, path, "--out", tmp_path / "h.json", *args)
    assert code == 2 and err.count("\n") == 1, err
    assert re.match(rf"error: {re.escape(str(path))}{':[0-9]+' if has_row else ''}: ", err), err
    assert message in err
    if has_row:
        assert err.startswith(f"error: {path}:32:")        # data row 30 is line 32


def test_too_few_runs_can_be_forced(tmp_path, cli, fullscale):
    path = edit_csv(fullscale, tmp_path, lambda f: f.sample(60, random_state=1))
    code, _, err = cli("fit", CAMPAIGN, path, "--out", tmp_path / "h.json", "--responses", "drag_N",
                       "--order", "2", "--aliased", "--folds", "3")
    assert code == 0, err


def test_fit_takes_the_campaigns_order_when_not_told(tmp_path, cli, fullscale):
    """Without --order the fit is of the campaign's plan.order (it defaulted to 3 before)."""
    camp = tmp_path / "campaign.toml"
    camp.write_text(CAMPAIGN.read_text().replace("order = 3 ", "order = 2 ", 1))
    out = tmp_path / "hull.json"
    code, stdout, err = cli("fit", camp, fullscale, "--out", out, "--json", "--responses", "ct",
                            "--folds", "3")
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["order"] == 2
    assert list(summary["responses"]["ct_ship"]["error_table"]["in_sample"]) == \
        ["main effects", "+ order 2"]


def test_what_the_fit_did_other_than_asked_is_said(tmp_path, cli, fullscale):
    """More folds than configurations made one configuration a fold, and a degree no factor's
    levels constrain smoothed nothing: both were silent (the label read "degree 99")."""
    out = tmp_path / "h.json"
    code, stdout, err = cli("fit", CAMPAIGN, fullscale, "--order", "1", "--responses", "ct",
                            "--folds", "600", "--out", out, "--json")
    assert code == 0, err
    s = json.loads(stdout)
    n_conf = s["configurations"]
    assert n_conf < 600
    assert s["responses"]["ct_ship"]["error_table"]["folds"] == n_conf
    assert any(f"600 folds asked, {n_conf} made" in n for n in s["notes"])
    # speed has 9 levels, the most of any factor: degree 8 fits each factor's levels exactly
    code, stdout, err = cli("fit", CAMPAIGN, fullscale, "--order", "3", "--responses", "ct",
                            "--folds", "2", "--order3-degree", "8", "--out", out, "--force",
                            "--json")
    assert code == 0, err
    s = json.loads(stdout)
    assert s["order3_degree"] is None and s["responses"]["ct_ship"]["order3_degree"] is None
    assert any("order-3 degree 8 smooths nothing" in n for n in s["notes"])
    assert FittedHull.loads(out.read_text()).order3_degree is None
    # degree 7 does smooth the speed's tables: said as asked, no note
    code, stdout, err = cli("fit", CAMPAIGN, fullscale, "--order", "3", "--responses", "ct",
                            "--folds", "2", "--order3-degree", "7", "--out", out, "--force",
                            "--json")
    s = json.loads(stdout)
    assert code == 0 and s["order3_degree"] == 7 and not s["notes"]


def test_the_default_folds_are_not_said_to_be_asked():
    """A campaign of fewer configurations than the default 10 folds: the note says the
    default, not "10 folds asked" of a user who asked nothing (the review)."""
    from types import SimpleNamespace

    from carene.fits.summaries import fit_notes

    hull = SimpleNamespace(error_tables={"ct_ship": SimpleNamespace(folds=6)}, order_asked=2,
                           order3_degree=None)
    (note,) = fit_notes(hull, 10, None, folds_given=False)
    assert note.startswith("the default 10 folds, 6 made")
    (note,) = fit_notes(hull, 10, None, folds_given=True)
    assert note.startswith("10 folds asked, 6 made")
    assert fit_notes(hull, 6, None, folds_given=False) == []
    # an order-3 degree given to an order-2 fit, which has no order-3 tables: said (it was
    # ignored without a word; the newcomer), not when it is the campaign's own
    assert fit_notes(hull, 6, 3, degree_given=True) == [
        "--order3-degree 3 applies to order-3 tables; an order-2 fit has none"]
    assert fit_notes(hull, 6, 3, degree_given=False) == []
