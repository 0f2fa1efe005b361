"""The VPP on the default First Class 8 (Delft hull): physics, balances, status, bad input."""

import re
from pathlib import Path

import numpy as np
import pytest

from carene.sim.aero import apparent_wind
from carene.sim.boat import delft_hull, read_boat
from carene.sim.vpp import KNOT, VPP, best_vmg, tabulate_delft

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "data" / "boat.toml"


@pytest.fixture(scope="module")
def polar(vpp):
    return vpp.polar([4.0, 8.0, 12.0, 16.0, 20.0], [30, 35, 40, 45, 50, 60, 90, 120, 150, 180])


def test_apparent_wind_by_hand():
    # Beam reach: true wind 10 m/s from 90 deg, boat 5 m/s: AWS = sqrt(125), AWA = atan2(10, 5).
    aws, awa, aws_e, awa_e = apparent_wind(10.0, np.pi / 2, 5.0, 0.0)
    assert aws == pytest.approx(np.sqrt(125.0)) and awa == pytest.approx(np.arctan2(10, 5))
    # Heel turns the sail plane: tan(AWA_e) = tan(AWA) cos(heel).
    _, awa0, _, awa_e = apparent_wind(6.0, np.radians(45), 3.0, np.radians(20))
    assert np.tan(awa_e) == pytest.approx(np.tan(awa0) * np.cos(np.radians(20)))


def test_every_point_converges_with_balances_held(polar):
    assert polar["converged"].all(), polar[~polar["converged"]][["tws_kn", "twa_deg", "status"]]
    assert (polar["balance_residual"] < 1e-6).all()


def test_balances_recomputed_independently(vpp, polar):
    """Surge, sway, roll and yaw from the hull table and the sail model, summed here (the
    pitch balance: tests/test_vpp_physics.py)."""
    import casadi as ca

    from carene.fits.water import GRAVITY
    from carene.sim.aero import sail_forces

    r = polar[(polar["tws_kn"] == 12.0) & (polar["twa_deg"] == 45)].iloc[0]
    x = [r.speed_kn * KNOT, r.heel_deg, r.leeway_deg, r.rudder_deg, r.trim_deg]
    hyd = np.asarray(vpp.hull.function(x)).ravel()
    aero = sail_forces(vpp.boat.sails, 12.0 * KNOT, np.radians(45), x[0], np.radians(r.heel_deg),
                       r.reef, r.flat, ca)
    m = vpp.boat.mass
    rm = m.displacement_kg * GRAVITY * m.gm_m * np.sin(np.radians(r.heel_deg)) \
        + r.crew * m.crew_mass_kg * GRAVITY * m.crew_arm_m * np.cos(np.radians(r.heel_deg))
    scale = m.displacement_kg * GRAVITY
    assert abs(float(aero["drive_N"]) - hyd[0]) < 1e-5 * scale
    assert abs(float(aero["side_N"]) - hyd[1]) < 1e-5 * scale
    assert abs(float(aero["heel_moment_Nm"]) + hyd[2] - rm) < 1e-5 * scale
    assert abs(float(aero["yaw_moment_Nm"]) + hyd[3]) < 1e-5 * scale


def test_speed_rises_with_wind_until_hull_speed(polar):
    for twa in (45, 90, 150):
        s = polar[polar["twa_deg"] == twa].sort_values("tws_kn")["speed_kn"].to_numpy()
        assert np.all(np.diff(s) > -1e-6)
    up = polar[polar["twa_deg"] == 45].sort_values("tws_kn")["speed_kn"].to_numpy()
    assert up[-1] - up[-2] < 0.5 * (up[1] - up[0])      # hull speed limits the gain
    # Held below Fn 0.5, where wave resistance climbs steeply (a light boat can pass the
    # 1.34 sqrt(LWL ft) rule of thumb, Fn 0.40).
    assert up[-1] * KNOT / np.sqrt(9.80665 * 7.10) < 0.5


def test_heel_within_limit_by_depowering(polar, vpp):
    limit = vpp.boat.sails.max_heel_deg
    assert polar["heel_deg"].max() <= limit + 1e-6
    # With the ORC drag complete (flattening lowers the centre of effort) and a helm that
    # costs drag, the default boat flattens before it reaches 30 degrees up to 20 kn: a
    # 20-degree limit makes the limit bind, and the boat depowers to hold it.
    from dataclasses import replace

    boat = replace(vpp.boat, sails=replace(vpp.boat.sails, max_heel_deg=20.0))
    tight = VPP(boat, vpp.hull).polar([12.0, 20.0], [35, 45, 60, 90])
    assert tight["converged"].all() and tight["heel_deg"].max() <= 20.0 + 1e-6
    at_limit = tight[tight["heel_deg"] > 20.0 - 0.01]
    assert len(at_limit) and ((at_limit["reef"] < 0.999) | (at_limit["flat"] < 0.999)).all()


def test_best_upwind_vmg_angle(polar):
    best = best_vmg(polar)
    assert best["upwind_twa_deg"].between(35, 50).all()
    assert (best["downwind_twa_deg"] >= 120).all()


BAD = [
    ("missing sails", lambda t: t[:t.index("[sails]")], "missing section [sails]", False),
    ("no jib", lambda t: t.replace("jib_area_m2 = 18.5", ""), "lacks 'jib_area_m2'", True),
    ("negative area", lambda t: t.replace("main_area_m2 = 20.3", "main_area_m2 = -20.3"),
     "sails.main_area_m2 must be positive", True),
    ("unknown key", lambda t: t.replace("gm_m = 1.0 ", "gm = 1.0 "), "unknown key 'gm'", True),
    ("GZ curve lengths", lambda t: t.replace("gm_m = 1.0 ", "gz_heel_deg = [0, 10, 20, 30]\n"
                                             "gz_m = [0, 0.17, 0.34]\ngm_m = 1.0 "),
     "same length", True),
    ("GZ curve start", lambda t: t.replace("gm_m = 1.0 ", "gz_heel_deg = [5, 10, 20, 30]\n"
                                           "gz_m = [0, 0.17, 0.34, 0.5]\ngm_m = 1.0 "),
     "start at 0 degrees", True),
    ("GZ curve half", lambda t: t.replace("gm_m = 1.0 ", "gz_m = [0, 0.17, 0.34, 0.5]\ngm_m = 1.0 "),
     "needs both", True),
    ("keel ahead of the bow", lambda t: t.replace("keel_x_m = 0.0", "keel_x_m = -4.0"),
     "off the waterline", True),
    ("rudder behind the stern", lambda t: t.replace("rudder_x_m = 3.0", "rudder_x_m = 3.5"),
     "off the waterline", True),
    ("keel sweep 90", lambda t: t.replace("keel_sweep_deg = 8.0", "keel_sweep_deg = 90.0"),
     "between -90 and 90", True),
    ("crew lists of two lengths", lambda t: t.replace("crew_mass_kg = 320.0", "crew_masses_kg = [240, 80]")
     .replace("crew_arm_m = 1.0 ", "crew_arms_m = [0.9] "), "same length", True),
    ("crew twice", lambda t: t.replace("crew_mass_kg = 320.0", "crew_masses_kg = [240, 80]\ncrew_arms_m = [0.9, 1.6]\ncrew_mass_kg = 320.0"),
     "not both", True),
]


def test_sails_from_rig_dimensions():
    """P, E, I, J give triangle areas and centroid heights; given areas win."""
    from carene.sim.boat import parse_boat

    text = BOAT.read_text()
    start, end = text.index("main_area_m2"), text.index("boom_height_m")
    rig = "p_m = 9.0\ne_m = 3.2\ni_m = 8.0\nj_m = 2.6\n"
    boat = parse_boat(text[:start] + rig + text[end:])
    s = boat.sails
    assert s.main_area_m2 == pytest.approx(0.5 * 9.0 * 3.2)
    assert s.jib_area_m2 == pytest.approx(0.5 * 8.0 * 2.6)
    assert s.main_ce_m == pytest.approx(s.boom_height_m + 3.0)
    assert s.jib_ce_m == pytest.approx(8.0 / 3.0)
    both = parse_boat(text[:start] + rig + text[start:])
    assert both.sails.main_area_m2 == read_boat(BOAT).sails.main_area_m2


def test_gz_curve_replaces_the_linear_righting_arm():
    """A GZ curve sampled from GM sin(heel) sails as the linear arm does; a stiffer curve
    (GZ half as large again) heels the boat less and makes it faster upwind in a breeze."""
    from dataclasses import replace

    boat = read_boat(BOAT)
    table = tabulate_delft(delft_hull(boat), boat.mass.displacement_kg)
    heel = np.arange(0.0, 91.0, 5.0)
    results = {}
    for name, scale in (("linear", None), ("sampled", 1.0), ("stiff", 1.5)):
        b = boat if scale is None else replace(boat, mass=replace(
            boat.mass, gz_curve=tuple(zip(heel, scale * boat.mass.gm_m * np.sin(np.radians(heel))))))
        results[name] = VPP(b, table).point(16 * KNOT, 45.0)
    lin, sampled, stiff = results["linear"], results["sampled"], results["stiff"]
    assert all(r["converged"] for r in results.values())
    assert sampled["speed_kn"] == pytest.approx(lin["speed_kn"], rel=1e-4)
    assert sampled["heel_deg"] == pytest.approx(lin["heel_deg"], abs=0.02)
    assert stiff["speed_kn"] > lin["speed_kn"]
    assert stiff["heel_deg"] < lin["heel_deg"] or stiff["reef"] > lin["reef"] + 1e-3


@pytest.mark.parametrize("name,change,message,has_row", BAD, ids=[b[0] for b in BAD])
def test_bad_boat_files(tmp_path, cli, name, change, message, has_row):
    path = tmp_path / "boat.toml"
    path.write_text(change(BOAT.read_text()))
    code, _, err = cli("vpp", path, "--tws", "10", "--twa", "45")
    assert code == 2 and err.count("\n") == 1
    assert re.match(rf"error: {re.escape(str(path))}{':[0-9]+' if has_row else ''}: ", err), err
    assert message in err


@pytest.mark.parametrize("twa", ["20:200:10", "-5,40"])
def test_twa_outside_range(cli, twa):
    code, _, err = cli("vpp", BOAT, "--tws", "10", "--twa", twa)
    assert code == 2 and "--twa" in err and "0 to 180" in err


def test_vpp_sails_a_fitted_hull_and_flags_the_box(tmp_path, cli):
    """plan → tank → scale → fit → VPP, with the points outside the tested box flagged."""
    full, hull = tmp_path / "full.csv", tmp_path / "hull.json"
    campaign = ROOT / "data" / "campaign.toml"
    assert cli("scale", campaign, ROOT / "data" / "measured.csv", "--out", full)[0] == 0
    assert cli("fit", campaign, full, "--order", "2", "--folds", "3", "--out", hull, "--responses",
               "drag_N,side_force_N,heel_moment_Nm,yaw_moment_Nm")[0] == 0
    import json

    code, out, err = cli("vpp", BOAT, "--hull", hull, "--tws", "4,20", "--twa", "40,100,180", "--json")
    assert code == 0, err
    s = json.loads(out)
    assert s["hull"] == str(hull) and s["converged"] >= 4
    # 4 kn dead downwind, even under spinnaker: slower than the slowest tested speed (3.1 kn),
    # so outside the box.
    assert s["outside_tested_box"] >= 1
    # fitted without the pitch moment, its trim stands on a stand-in moment: said
    assert any("no pitch moment" in n for n in s["notes"]), s["notes"]


def test_a_hull_with_its_pitch_moment_needs_no_such_note(fitted):
    from carene.sim.summaries import held_notes

    assert not any("pitch moment" in n for n in held_notes(fitted, read_boat(BOAT)))


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """The embedded measurements reduced and fitted at order 3, as `make demo` does (through
    the library: the command line is tested in its own files)."""
    import carene

    campaign = carene.read_campaign(ROOT / "data" / "campaign.toml")
    runs = carene.read_measurements(ROOT / "data" / "measured.csv", campaign)
    return carene.fit_hull(carene.reduce(campaign, runs), campaign, order=3, folds=3,
                           responses=["ct", "side_force_N", "heel_moment_Nm", "yaw_moment_Nm",
                                      "pitch_moment_Nm"])


def test_fitted_polar_follows_the_truth_beyond_the_tested_speeds(fitted):
    """Below the slowest tested speed (4 kn of wind, dead downwind) and above the fastest (25
    kn, reaching at 10 kn) the fitted CT is carried on by the upright curve, the friction line
    and its residue: the fitted hull's speed stays within 1 % of the truth's below (the
    tank's hull at ship scale: the foils on the hull's friction line), and within 5 % above,
    where the residue held at its last tested value misses CT past the hump (the tank tested
    up to 9.2 kn; the table now runs to Fn 1). With the trim solved from the pitch balance
    the truth at 25 kn trims 3.7 degrees bow up, beyond the tested -1 degree, where the fitted
    drag holds its edge value (flagged): 9 % slow there, hence 10 %."""
    from dataclasses import replace

    from carene.sim.vpp import tabulate_fitted

    boat = read_boat(BOAT)
    delft = replace(delft_hull(boat), foil_reynolds=False)
    for tws, twa, tol in ((4.0, 180.0, 0.01), (25.0, 110.0, 0.10)):
        d = VPP(boat, tabulate_delft(delft, boat.mass.displacement_kg)).polar([tws], [twa])
        f = VPP(boat, tabulate_fitted(fitted, delft, boat.mass.displacement_kg)).polar([tws], [twa])
        assert f["converged"].all() and f["outside_tested_box"].all()
        assert f["speed_kn"].iloc[0] == pytest.approx(d["speed_kn"].iloc[0], rel=tol)


def test_fitted_hull_trims_as_the_truth(fitted):
    """Trim from the pitch balance through the fitted hull: its fitted pitch moment (the tank
    held each trim) and CT over the tested trims give the trim and speed the tank's own hull
    gives, within the chain's 1 % (10 kn beating, 16 kn reaching: trim about -0.5 and -0.7
    deg)."""
    from dataclasses import replace

    from carene.sim.vpp import tabulate_fitted

    boat = read_boat(BOAT)
    delft = replace(delft_hull(boat), foil_reynolds=False)
    disp = boat.mass.displacement_kg
    truth = VPP(boat, tabulate_delft(delft, disp)).polar([10.0, 16.0], [45.0, 120.0])
    fit = VPP(boat, tabulate_fitted(fitted, delft, disp)).polar([10.0, 16.0], [45.0, 120.0])
    assert fit["converged"].all() and truth["converged"].all()
    assert (truth["trim_deg"] < -0.3).all()
    assert np.abs(fit["trim_deg"] - truth["trim_deg"]).max() < 0.1
    assert np.abs(fit["speed_kn"] / truth["speed_kn"] - 1).max() < 0.01


def test_upright_curve_sets_upright_ct(fitted):
    """By construction: at the curve's own condition (upright, its trim and displacement) CT
    is the curve where the curve has all the weight, the model where it has none, and their
    weighted mean at the speed levels; between the levels the curve's shape is added to the
    model's straight line whatever the weight."""
    from carene.fits.water import water
    from carene.sim.vpp import CURVE_WEIGHT, _ct_beyond_speeds, curve_offset, curve_pchip

    curve, model = fitted.upright_curve, fitted.models["ct_ship"]
    assert curve is not None and len(curve["speed_mps"]) == 21
    sea = water(15.0, "sea")
    levels = np.asarray(model.factors[0].levels)
    v = np.linspace(levels[0], levels[-1], 97)
    one = np.ones_like(v)
    at = {"speed": v, "heel": 0 * one, "leeway": 0 * one,
          "trim": curve["trim_deg"] * one, "displacement": curve["displacement_kg"] * one}
    base = _ct_beyond_speeds(model, fitted.friction, at, model.predict(at), v, sea)
    shape = curve_pchip(curve)(v)
    ct = {w: base + curve_offset(curve, model, fitted.friction, v, sea, w) for w in (0, 0.7, 1)}
    assert ct[1] == pytest.approx(shape, rel=1e-12)
    on = np.isclose(v[:, None], levels[None, :], rtol=1e-9).any(axis=1)
    assert on.sum() == len(levels)
    assert ct[0][on] == pytest.approx(base[on], rel=1e-12)
    assert ct[0.7][on] == pytest.approx(0.7 * shape[on] + 0.3 * base[on], rel=1e-12)
    lin = np.interp(v, levels, curve_pchip(curve)(levels))
    assert ct[0] == pytest.approx(base + shape - lin, rel=1e-12)
    assert 0 < CURVE_WEIGHT < 1


def test_upright_curve_brings_the_fitted_drag_to_the_truth(fitted):
    """Upright at the sailing displacement, between the slowest and fastest speed levels: the
    model alone interpolates CT linearly between levels 0.047 apart in Fn and misses the
    wave resistance's hollow near Fn 0.3 (3 % on perfect data); with the upright curve the
    fitted drag comes closer to the truth on average and at worst."""
    from dataclasses import replace

    from carene.sim.vpp import tabulate_fitted

    boat = read_boat(BOAT)
    delft = replace(delft_hull(boat), foil_reynolds=False)      # the tank's hull, ship scale
    disp = boat.mass.displacement_kg
    truth = tabulate_delft(delft, disp).function
    levels = fitted.models["ct_ship"].factors[0].levels
    v = np.linspace(levels[0], levels[-1], 120)
    err = {}
    for name, hull in (("curve", fitted), ("model", replace(fitted, upright_curve=None))):
        f = tabulate_fitted(hull, delft, disp).function
        e = [float(f([x, 0.0, 0.0, 0.0, 0.0])[0]) / float(truth([x, 0.0, 0.0, 0.0, 0.0])[0]) - 1
             for x in v]
        err[name] = np.abs(e)
    assert err["curve"].mean() < 0.8 * err["model"].mean()
    assert err["curve"].max() < err["model"].max()
    # Within 2 %: both tables hold the drag on the same grid of speeds (0.25 m/s apart at full
    # scale), where the truth's own table is up to 1.3 % off the Delft hull between its knots.
    assert err["curve"].max() < 0.02


@pytest.mark.parametrize("spoil", [
    lambda c: c.update(ct=c["ct"][:-1]),
    lambda c: c.update(speed_mps=c["speed_mps"][::-1]),
    lambda c: c.update(ct=["x"] * len(c["ct"])),
    lambda c: c.pop("displacement_kg"),
], ids=["lengths", "order", "not numbers", "no displacement"])
def test_hull_file_with_a_broken_upright_curve(tmp_path, cli, fitted, spoil):
    import copy
    import json

    from carene.fits.hull import CHECKSUM_KEY, content_sha256

    d = copy.deepcopy(fitted.to_dict())
    spoil(d["upright_curve"])
    d[CHECKSUM_KEY] = content_sha256(d)    # the curve's checks, not the checksum's
    path = tmp_path / "hull.json"
    path.write_text(json.dumps(d))
    code, _, err = cli("vpp", BOAT, "--hull", path, "--tws", "10", "--twa", "45")
    assert code == 2 and err.startswith(f"error: {path}: ") and "upright_curve" in err
    assert err.count("\n") == 1


def test_hull_file_of_another_schema_version(tmp_path, cli):
    path = tmp_path / "hull.json"
    path.write_text('{"schema": "carene.fitted_hull", "schema_version": 99, "responses": {}}')
    code, _, err = cli("vpp", BOAT, "--hull", path, "--tws", "10", "--twa", "45")
    assert code == 2 and "schema version" in err and err.startswith(f"error: {path}: ")


def test_myers_sail_model_by_hand():
    """The paper's Myers model: F = q A C_L / cos(gamma), side F cos(b - gamma) cos(heel),
    drive F sin(b - gamma), C_L = 1.04 + 0.344 b + 0.041 b^2 (no windage here)."""
    import casadi as ca
    from dataclasses import replace

    from carene.sim.aero import RHO_AIR, sail_forces

    sails = replace(read_boat(BOAT).sails, model="myers", windage_cda_m2=0.0,
                    freeboard_fore_m=0.0, freeboard_aft_m=0.0, wind_gradient=False)
    tws, twa, v, heel = 6.0, np.radians(45.0), 2.5, np.radians(15.0)
    out = sail_forces(sails, tws, twa, v, heel, 1.0, 1.0, ca)
    ax, ay = tws * np.cos(twa) + v, tws * np.sin(twa)
    b = np.arctan2(ay, ax)
    cl = 1.04 + 0.344 * b + 0.041 * b**2
    f = 0.5 * RHO_AIR * (ax**2 + ay**2) * (sails.main_area_m2 + sails.jib_area_m2) * cl \
        / np.cos(np.radians(10))
    assert float(out["side_N"]) == pytest.approx(f * np.cos(b - np.radians(10)) * np.cos(heel))
    assert float(out["drive_N"]) == pytest.approx(f * np.sin(b - np.radians(10)))


def test_vpp_sails_with_myers_upwind():
    from dataclasses import replace

    boat = read_boat(BOAT)
    myers = replace(boat, sails=replace(boat.sails, model="myers"))
    v = VPP(myers, tabulate_delft(delft_hull(boat), boat.mass.displacement_kg))
    polar = v.polar([8.0, 12.0], [35, 40, 45, 50, 60])
    assert polar["converged"].all() and (polar["balance_residual"] < 1e-6).all()
    best = best_vmg(polar)
    assert (best["upwind_twa_deg"] >= 35).all() and (best["upwind_twa_deg"] <= 50).all()


def _no_gain_from_neighbours(vpp, tws, twa, rel=1e-7):
    """Every point of a polar along ``twa`` at least as fast as a solve from either
    neighbour's solution (returns the polar). A neighbour's start that ends on the table's
    leeway bound (12 deg; the fitted hull beating at 16 kn finds one, 0.1 % faster, at 30 deg)
    is the table's edge holding the answer, not a second optimum: not counted."""
    cols = ["heel_deg", "leeway_deg", "rudder_deg", "reef", "flat", "crew", "trim_deg"]
    p = vpp.polar([tws], list(twa))
    assert p["converged"].all()
    x = [np.r_[r.speed_kn * KNOT, [getattr(r, c) for c in cols]] for r in p.itertuples()]
    for j in range(len(x)):
        for k in (j - 1, j + 1):
            if 0 <= k < len(x):
                other, ok, _, _ = vpp._solve(tws * KNOT, np.radians(twa[j]), x[k], "sqp")
                edge = min(abs(other[2] - b) for b in vpp.hull.box["leeway_deg"]) < 1e-6
                assert not ok or edge or other[0] <= x[j][0] * (1 + rel), (tws, twa[j], twa[k])
    return p


def test_no_point_is_faster_from_a_neighbours_solution(vpp):
    """Two optima can coexist near where heel reaches its limit; the polar keeps the faster.
    Around those angles at 1 deg steps, no point gains from starting at either neighbour.
    The default boat flattens before 30 degrees up to 20 kn (ORC drag complete, a helm that
    costs drag, the hull's windage): a 17-degree limit makes it bind, from about 32 to 82
    degrees at 14 kn."""
    from dataclasses import replace

    boat = replace(vpp.boat, sails=replace(vpp.boat.sails, max_heel_deg=17.0))
    tight = VPP(boat, vpp.hull)
    for tws, twa in ((14.0, np.arange(30.0, 42.0)), (14.0, np.arange(76.0, 90.0)),
                     (16.0, np.arange(84.0, 96.0))):
        p = _no_gain_from_neighbours(tight, tws, twa)
        assert (p["heel_deg"] > tight.ubx[1] - 1e-6).any() and (p["heel_deg"] < tight.ubx[1] - 1).any()


def test_fitted_hull_keeps_the_faster_branch_running(fitted):
    """The fitted hull running in a breeze has two optima over a range of angles: heeled a
    few degrees with the crew in, or upright with the crew partly out. On the default grid the
    forward pass stays on the first until it ends (0.1 % slow at 150-165 deg) unless the
    backward pass takes upright as a bound. Left: gains of 3e-6 where the crew's limit
    changes (TWS 16 kn, 115 deg)."""
    from carene.sim.vpp import tabulate_fitted

    boat = read_boat(BOAT)
    vpp = VPP(boat, tabulate_fitted(fitted, delft_hull(boat), boat.mass.displacement_kg))
    p = _no_gain_from_neighbours(vpp, 16.0, np.arange(30.0, 181.0, 5.0), rel=1e-5)
    upright = p["heel_deg"] < 1e-6
    assert upright.any() and (~upright).any()


#: The [hull] inputs a designer may not have, and the sails' lead: all left to defaults.
DERIVED = ("lcb_fraction", "lcf_fraction", "waterplane_area_m2", "keel_sweep_deg", "keel_x_m",
           "rudder_x_m", "ce_lead_m")


def _without(text, keys):
    for k in keys:
        text = re.sub(rf"^{k} = .*\n", "", text, flags=re.M)
    return text


def test_boat_file_with_the_dsyhs_basics_only(tmp_path, cli):
    """Issue 22: LCB, LCF, waterplane area, sweep, x positions and the lead are optional; the
    defaults come from the hull's form and are named in the output."""
    from carene.sim.boat import parse_boat

    text = _without(BOAT.read_text(), DERIVED)
    boat = parse_boat(text)
    used = {k: v for k, v, _ in boat.defaults_used}
    assert set(used) == set(DERIVED)
    h = boat.hull
    # The DSYHS parent Sysser 1 (LCBfpp/LWL 0.53664, LCFfpp/LWL 0.55328; shared data notes,
    # sec. 8): its LCB, and its LCF as the LCB plus their published spacing.
    assert h["lcb_fraction"] == pytest.approx(0.53664) and h["lcf_fraction"] == pytest.approx(0.55328)
    assert h["keel_sweep_deg"] == 0.0 and h["keel_x_m"] == 0.0
    assert h["rudder_x_m"] == pytest.approx((0.95 - 0.53664) * 7.10)
    # No lead: the centre of effort over the area-weighted centre of keel (0.80 m2 at the
    # reference point) and rudder (0.32 m2 at rudder_x_m aft), by hand.
    assert boat.sails.ce_lead_m == pytest.approx(-0.32 * h["rudder_x_m"] / (0.80 + 0.32))
    # Cwp = 0.55 + 0.45 Cb on the default hull's Cp 0.55, Cm 0.70.
    assert h["waterplane_area_m2"] == pytest.approx((0.55 + 0.45 * 0.55 * 0.70) * 7.10 * 2.10)
    path = tmp_path / "basics.toml"
    path.write_text(text)
    code, out, err = cli("vpp", path, "--tws", "12", "--twa", "45")
    assert code == 0, err
    assert "default lcb_fraction = 0.5366" in out and "default ce_lead_m" in out


def test_waterplane_default_against_sysser_1():
    """The waterplane-area regression on the DSYHS parent's own particulars (LWL 1.6, BWL
    0.5072, Tc 0.12704, Cp 0.5644, Cm 0.6464) against its measured Aw = 0.558566 m2 (shared
    data notes, sec. 8): within 4 % (+3.8 %)."""
    from carene.sim.boat import parse_boat

    text = BOAT.read_text()
    # Its displacement from Cb = Cp Cm (0.0376 m3, 38.6 kg of sea water) and a wetted area in
    # proportion (2.9 sqrt(volume LWL)): the boat file's 1800 kg and 10.6 m2 on a 1.6 m hull
    # are refused as absurd (issue 19); neither enters the waterplane's default.
    for key, value in [("lwl_m", 1.6), ("bwl_m", 0.5072), ("tc_m", 0.12704), ("cp", 0.5644),
                       ("cm", 0.6464), ("keel_x_m", 0.0), ("rudder_x_m", 0.6),
                       ("displacement_kg", 38.6), ("wetted_area_m2", 0.71)]:
        text = re.sub(rf"^{key} = .*$", f"{key} = {value}", text, flags=re.M)
    boat = parse_boat(_without(text, ["waterplane_area_m2"]))
    aw = boat.hull["waterplane_area_m2"]
    assert aw == pytest.approx(0.558566, rel=0.04) and aw > 0.558566


def test_keel_sweep_zero_and_keel_forward_of_the_reference():
    """Issue 22: a keel sweep of 0 and a keel forward of the reference point (keel_x_m < 0,
    still on the waterline) are geometry, not faults."""
    from carene.sim.boat import parse_boat

    text = BOAT.read_text().replace("keel_sweep_deg = 8.0", "keel_sweep_deg = 0.0")
    text = text.replace("keel_x_m = 0.0", "keel_x_m = -0.3")
    boat = parse_boat(text)
    assert boat.hull["keel_sweep_deg"] == 0.0 and boat.hull["keel_x_m"] == -0.3
    assert boat.defaults_used == ()
    g = delft_hull(boat).geometry
    assert g.keel_sweep_deg == 0.0 and g.keel_x_m == -0.3


def test_several_crew_positions():
    """Issue 22: hiking and trapeze positions sum to one righting moment, sum m_i a_i (what
    the VPP and the simulator's crew model use); the single-mass form loads as before."""
    from types import SimpleNamespace

    from carene.sim.boat import parse_boat
    from carene.sim.forces import GRAVITY, Controls, Crew

    single = read_boat(BOAT).mass
    assert (single.crew_mass_kg, single.crew_arm_m, single.crew) == (320.0, 1.0, ((320.0, 1.0),))
    text = BOAT.read_text().replace("crew_mass_kg = 320.0", "crew_masses_kg = [240, 80]")
    text = text.replace("crew_arm_m = 1.0 ", "crew_arms_m = [0.9, 1.6] ")
    boat = parse_boat(text)
    m = boat.mass
    assert m.crew == ((240.0, 0.9), (80.0, 1.6)) and m.crew_mass_kg == 320.0
    assert m.crew_mass_kg * m.crew_arm_m == pytest.approx(240 * 0.9 + 80 * 1.6)
    w = Crew(boat).wrench(SimpleNamespace(ca=np, phi=0.0, theta=0.0), Controls(0.0, 0.0, 0.0, 1.0),
                          None)
    assert w.moment[0] == pytest.approx(-(240 * 0.9 + 80 * 1.6) * GRAVITY)


def test_vpp_refuses_a_hull_file_tested_for_another_boat(fitted):
    """A 10 m, 5 t boat on the First Class 8's hull file (7.1 m, 1.6–2.0 t tested): refused
    with the figures, or sailed with them under mismatch="warn"; the boat the hull was
    tested for passes."""
    from dataclasses import replace

    from carene.sim.vpp import hull_boat_mismatch, tabulate_fitted

    boat = read_boat(BOAT)
    assert hull_boat_mismatch(fitted, boat.hull["lwl_m"], boat.mass.displacement_kg) == []
    big = replace(boat, hull={**boat.hull, "lwl_m": 10.0},
                  mass=replace(boat.mass, displacement_kg=5000.0))
    found = hull_boat_mismatch(fitted, 10.0, 5000.0)
    assert len(found) == 2
    assert "10.000 m" in found[0] and "7.100 m" in found[0] and "+41 %" in found[0]
    assert "5000 kg" in found[1] and "1605 to 2006 kg" in found[1]
    # 4 % off in LWL, 3 % below the lightest tested: within the tolerance
    assert hull_boat_mismatch(fitted, 7.1 * 1.04, 1605 * 0.97) == []
    with pytest.raises(ValueError, match="not tested for this boat.*LWL 10.000 m"):
        tabulate_fitted(fitted, delft_hull(big), 5000.0)
    table = tabulate_fitted(fitted, delft_hull(big), 5000.0, mismatch="warn",
                            speeds=np.linspace(0.5, 5.0, 6), heels=np.linspace(0, 30, 4),
                            leeways=np.linspace(-6, 6, 5), rudders=np.linspace(-10, 10, 5))
    assert table.box["mismatch"] == found
    # A model-scale hull is judged by nothing here (its lengths and masses are the model's:
    # its 112 kg read as "the one displacement tested, ship scale" to a library caller)
    from dataclasses import replace as _replace

    assert hull_boat_mismatch(_replace(fitted, scale="model"), 10.0, 5000.0) == []


def test_held_displacement_outside_the_tested_box_is_flagged(fitted):
    """The table holds trim 0 and the boat's displacement: a point sailed at a displacement
    the tank never tested is flagged like a speed it never tested."""
    from dataclasses import replace

    from carene.sim.vpp import tabulate_fitted

    boat = read_boat(BOAT)
    axes = dict(speeds=np.linspace(0.5, 5.0, 6), heels=np.linspace(0, 30, 4),
                leeways=np.linspace(-6, 6, 5), rudders=np.linspace(-10, 10, 5))
    lo, hi = fitted.physics.tested_box["displacement"]
    inside = VPP(boat, tabulate_fitted(fitted, delft_hull(boat), boat.mass.displacement_kg, **axes))
    heavy = replace(boat, mass=replace(boat.mass, displacement_kg=hi * 1.04))
    outside = VPP(heavy, tabulate_fitted(fitted, delft_hull(heavy), hi * 1.04, **axes))
    # the trim is solved (the tank varied it), the displacement held
    assert outside.hull.box["held"] == {"displacement": hi * 1.04}
    x = np.array([3.0, 10.0, 3.0, 0.0, 1.0, 1.0, 1.0, 0.0])  # within speed, heel, leeway, trim tested
    g = np.zeros(5)
    assert not inside._row(5.0, 45.0, x, True, "", g)["outside_tested_box"]
    assert outside._row(5.0, 45.0, x, True, "", g)["outside_tested_box"]


def test_vpp_writes_each_routing_format(tmp_path, cli):
    pol, txt, csv = tmp_path / "p.pol", tmp_path / "p.txt", tmp_path / "p.csv"
    code, out, err = cli("vpp", BOAT, "--tws", "8", "--twa", "40,90,150", "--polar-file", pol,
                         "--polar-file", txt, "--polar-file", csv)
    assert code == 0, err
    lines = pol.read_text().splitlines()
    assert lines[0].split("\t") == ["TWA\\TWS", "0", "8"] and lines[1].split("\t")[0] == "0"
    assert txt.read_text().startswith("!Expedition polar")
    assert csv.read_text().startswith("tws_kn,twa_deg,speed_kn")
    code, out, err = cli("vpp", BOAT, "--tws", "8", "--polar-file", tmp_path / "p.xls")
    assert code == 2 and err.count("\n") == 1 and ".pol" in err


def test_sail_set_stop_keeps_the_faster_set_at_every_point(vpp):
    # The polar stops solving the main and jib once the spinnaker leads by 5 % at two
    # consecutive angles: against each set solved at every angle (and the faster converged
    # kept), the same set and speed at every point, across the crossing (85-105 deg).
    tws, twa = [6.0, 14.0, 20.0], list(np.arange(30.0, 181.0, 5.0))
    polar = vpp.polar(tws, twa)
    jib = VPP(vpp.boat, vpp.hull, spinnaker=False).polar(tws, twa)
    kite = VPP(vpp.boat, vpp.hull, "main+spinnaker").polar(tws, [a for a in twa if a >= 60.0])
    both = jib.merge(kite, on=["tws_kn", "twa_deg"], how="left", suffixes=("", "_k"))
    assert jib["converged"].all() and kite["converged"].all()
    faster = both["speed_kn_k"].fillna(-1.0).to_numpy() > both["speed_kn"].to_numpy()
    expect = np.where(faster, both["speed_kn_k"], both["speed_kn"])
    assert (polar["sails"].to_numpy() == np.where(faster, "main+spinnaker", "main+jib")).all()
    assert np.abs(polar["speed_kn"].to_numpy() - expect).max() < 1e-6
    assert faster.any() and not faster.all()


def test_every_point_of_a_fine_grid_converges_where_scaled_unknowns_failed(vpp):
    # Scaling the NLP's unknowns (V by 3 m/s, heel 60 deg, ...) halved the SQP iterations on
    # the default 9 x 31 polar but left 11 of the 19 565 points of `carene vpp --tws
    # 4:20:0.25 --twa 30:180:0.5` unconverged (SQP's search direction too small, iterates
    # far outside the bounds: -4.7 kn, heel -23 deg), and CasADi printed NaN warnings: these
    # are the points it lost, in 0.5 deg steps from the beat.
    twa = list(np.arange(30.0, 40.01, 0.5))
    polar = vpp.polar([5.75, 6.0, 6.25], twa)
    assert polar["converged"].all()
    assert (polar["speed_kn"] > 0).all() and (polar["heel_deg"] >= -1e-9).all()


def test_main_and_jib_solved_where_the_spinnaker_fails_after_it_stopped(vpp, monkeypatch):
    # Where the spinnaker does not converge beyond the angle the main and jib stopped at, the
    # point is solved with the main and jib after all (not left with the failed row).
    kite = VPP(vpp.boat, vpp.hull)
    spin = kite.for_sails("main+spinnaker")
    solve = spin._solve

    def failing(tws, twa_rad, x0, method="ipopt"):
        x, ok, status, g = solve(tws, twa_rad, x0, method)
        return x, ok and np.degrees(twa_rad) < 160.0, status, g

    warm = spin._warm

    def failing_warm(tws, twa_rad, x0, previous):      # the Newton-KKT fast path fails too
        x, ok, status, g = warm(tws, twa_rad, x0, previous)
        return x, ok and np.degrees(twa_rad) < 160.0, status, g

    monkeypatch.setattr(spin, "_solve", failing)
    monkeypatch.setattr(spin, "_warm", failing_warm)
    twa = list(np.arange(30.0, 181.0, 10.0))
    p = kite.polar([10.0], twa).set_index("twa_deg")
    assert p["converged"].all()
    assert (p.loc[[160.0, 170.0, 180.0], "sails"] == "main+jib").all()
    assert (p.loc[[130.0, 140.0, 150.0], "sails"] == "main+spinnaker").all()


def test_a_polar_prints_nothing(vpp, capfd):
    # The 17 x 61 grid of benchmarks/bench_vpp.py: trial steps there meet NaNs, which CasADi
    # reported on stderr ("nlp_fg failed: NaN detected"), interleaved with the command line's
    # one-line errors. The points converge all the same (their balances are checked).
    polar = vpp.polar(list(np.linspace(4.0, 20.0, 17)), list(np.linspace(30.0, 180.0, 61)))
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert polar["converged"].all()


def test_newton_fast_path_gives_sqps_polar(vpp):
    # The default polar (9 TWS x 31 TWA) with the warm starts' verified Newton-KKT path and
    # with SQP alone: the same speed at every point (to 1e-6 kn; 6e-11 measured), the same
    # sails, every point converged, heel, leeway and trim within 1e-4 deg (SQP's own dual
    # tolerance: 6e-6 measured). The path answers most points, so this tests it.
    tws, twa = list(np.arange(4.0, 22.0, 2.0)), list(np.linspace(30.0, 180.0, 31))
    fast = vpp.polar(tws, twa)
    sqp = VPP(vpp.boat, vpp.hull, newton=False).polar(tws, twa)
    assert fast["converged"].all() and sqp["converged"].all() and len(fast) == 279
    assert np.abs(fast["speed_kn"] - sqp["speed_kn"]).max() < 1e-6
    assert (fast["sails"] == sqp["sails"]).all()
    for c in ("heel_deg", "leeway_deg", "trim_deg"):
        assert np.abs(fast[c] - sqp[c]).max() < 1e-4, c
    assert (fast["status"] == "Newton-KKT: converged").sum() > 200
    assert not sqp["status"].str.startswith("Newton").any()


@pytest.mark.parametrize("child_fails", [False, True])
def test_polar_in_two_processes_is_the_same(vpp, monkeypatch, child_fails):
    # A large polar's wind speeds are solved in two processes (sim.vpp.PARALLEL_MIN_POINTS):
    # here forced on a small one, the same rows, bit for bit, as in one process; where the
    # child fails (its rows cannot be pickled), this process solves its wind speeds.
    import os
    import pickle
    import threading

    import carene.sim.vpp as vpp_module

    tws, twa = [6.0, 10.0, 14.0], list(np.arange(40.0, 181.0, 20.0))
    one = vpp.polar(tws, twa)
    forks = []
    fork = os.fork

    def counted():
        forks.append(1)
        return fork()

    monkeypatch.setattr(vpp_module, "PARALLEL_MIN_POINTS", 1)
    monkeypatch.setattr(threading, "active_count", lambda: 1)   # pytest-xdist's own threads
    monkeypatch.setattr(os, "fork", counted)
    if child_fails:
        monkeypatch.setattr(pickle, "dumps", lambda *a, **k: 1 / 0)
    two = vpp.polar(tws, twa)
    assert len(forks) == 1
    assert one.equals(two)


def test_an_interrupted_two_process_polar_stops_its_child(monkeypatch):
    """When this process stops while the forked child still solves (Ctrl-C, SIGTERM sent to
    this process alone), the child is stopped at once: it used to solve its whole share
    before this process could exit."""
    import os
    import threading
    import time

    import carene.sim.vpp as vpp_module

    monkeypatch.setattr(vpp_module, "PARALLEL_MIN_POINTS", 1)
    monkeypatch.setattr(threading, "active_count", lambda: 1)   # pytest-xdist's own threads
    parent = os.getpid()

    def solve(tws):
        if os.getpid() != parent:
            time.sleep(30.0)          # the child's share: long
            return tws
        raise KeyboardInterrupt

    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        vpp_module._map_wind_speeds(solve, [6.0, 10.0], 10**6)
    assert time.perf_counter() - t0 < 10.0
