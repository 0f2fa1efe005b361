"""`carene simulate race` and `carene simulate tack`: outputs, and bad input in one line."""

import json
import re
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "data" / "boat.toml"


def test_race_writes_tracks_and_plot(tmp_path, cli):
    track, plot = tmp_path / "race.csv", tmp_path / "race.png"
    code, out, err = cli("simulate", "race", BOAT, "--tws", "5", "--duration", "60",
                         "--tack-at", "none", "--out", track, "--plot", plot, "--json")
    assert code == 0, err
    s = json.loads(out)
    assert s["completed"] and s["end_time_s"] == pytest.approx(60.0)
    assert s["start_lead_m"] == pytest.approx(4.0)
    assert s["final_lead_m"] > s["start_lead_m"]          # the safe leeward boat gains
    t = pd.read_csv(track)
    assert set(t["boat"]) == {"left", "right"} and len(t) == 2 * 121
    assert {"time_s", "x0_m", "y0_m", "heel_deg", "speed_mps", "windward_m"} <= set(t.columns)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the artefact holds the settings asked for (the vortex's model, the helm's gain, the
    # tacks were missing: a point-vortex race read as a lifting-line one; the newcomer)
    art = json.loads((tmp_path / "race.summary.json").read_text())
    assert (art["vortex_model"], art["gain"], art["tacks_s"], art["gz"]) == (
        "lifting_line", 2.0, [], "auto")
    # nothing is overwritten without --force
    code, _, err = cli("simulate", "race", BOAT, "--duration", "10", "--out", track)
    assert code == 2 and "exists" in err and err.count("\n") == 1


def test_tack_reports_its_loss(cli):
    code, out, err = cli("simulate", "tack", BOAT, "--tws", "8", "--json")
    assert code == 0, err
    s = json.loads(out)
    assert s["completed"] and s["distance_lost_m"] > 5.0
    assert s["speed_min_mps"] < s["speed_before_mps"] and s["final_speed_ratio"] > 0.97
    # the helm's integral gain is the one asked (it was held at 0.2 whatever --integral-gain
    # said; the newcomer): without it the proportional helm loses its steady rudder and the
    # loss differs
    code, out, err = cli("simulate", "tack", BOAT, "--tws", "8", "--json", "--integral-gain",
                         "0")
    assert code == 0, err
    assert json.loads(out)["distance_lost_m"] != pytest.approx(s["distance_lost_m"], rel=1e-6)


def _one_line_error(err, path=None):
    assert err.count("\n") == 1 and err.startswith("error: "), err
    if path is not None:
        assert re.match(rf"error: {re.escape(str(path))}: ", err), err


def test_boat_without_inertia(tmp_path, cli):
    text = BOAT.read_text()
    start = text.index("[inertia]")
    end = text.index("[steering]")
    path = tmp_path / "boat.toml"
    path.write_text(text[:start] + text[end:])
    code, _, err = cli("simulate", "race", path)
    assert code == 2 and "[inertia]" in err
    _one_line_error(err, path)


@pytest.mark.parametrize("args, message", [
    (["--duration", "0"], "--duration must be positive"),
    (["--duration", "-5"], "--duration must be positive"),
    (["--interaction", "magic"], "--interaction"),
    (["--vortex-model", "ring"], "--vortex-model 'ring': expected lifting_line or point"),
    (["--tack-at", "soon"], "--tack-at"),
])
def test_race_bad_options(cli, args, message):
    code, _, err = cli("simulate", "race", BOAT, *args)
    assert code == 2 and message in err
    _one_line_error(err)


@pytest.mark.parametrize("gain, message", [("-1", "positive feedback"), ("40", "unstable")])
def test_unstable_helm_is_refused(cli, gain, message):
    code, _, err = cli("simulate", "race", BOAT, "--gain", gain)
    assert code == 2 and message in err
    # The option is at fault, not the boat file (issue 19).
    _one_line_error(err, "carene simulate race")
    assert "--gain" in err


def test_gz_curve_asked_of_a_boat_without_one(cli):
    code, _, err = cli("simulate", "race", BOAT, "--gz", "curve", "--duration", "10")
    assert code == 2 and "GZ curve" in err
    _one_line_error(err, BOAT)
    code, _, err = cli("simulate", "race", BOAT, "--gz", "steep")
    assert code == 2 and "--gz" in err
