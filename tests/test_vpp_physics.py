"""The VPP's answers a hydrodynamicist checks (issue 17): beat and run angles by
optimisation, the helm at equilibrium, the hull table's speed range."""

from pathlib import Path

import numpy as np
import pytest

from carene.sim.boat import delft_hull, read_boat
from carene.sim.vpp import KNOT, VPP, best_vmg, tabulate_delft

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "data" / "boat.toml"


def test_beat_angle_is_optimised_not_the_grids(vpp):
    """A grid that starts at 52 deg gave "upwind TWA 52" (its first point). Solved for, the
    beat angle is the same as the best of a fine 0.25-degree scan around it, whichever grid
    the polar had, and no angle near it does better."""
    tws = 8.0
    coarse = vpp.polar([tws], list(np.arange(52.0, 181.0, 8.0)))
    best = best_vmg(coarse, vpp).iloc[0]
    assert best["upwind_optimised"] and not best["upwind_at_twa_bound"]
    assert best["upwind_twa_deg"] < 50.0
    scan = vpp.polar([tws], list(np.arange(34.0, 46.01, 0.25)))
    fine = scan.loc[scan["vmg_kn"].idxmax()]
    assert scan["converged"].all()
    assert abs(best["upwind_twa_deg"] - fine["twa_deg"]) <= 0.25
    assert best["upwind_vmg_kn"] >= scan["vmg_kn"].max() - 1e-9
    assert best_vmg(coarse).iloc[0]["upwind_twa_deg"] == 52.0       # the grid's answer


def test_run_angle_is_optimised(vpp):
    tws = 12.0
    polar = vpp.polar([tws], list(np.arange(100.0, 171.0, 10.0)))
    best = best_vmg(polar, vpp).iloc[0]
    assert best["downwind_optimised"]
    for twa in (best["downwind_twa_deg"] - 3.0, min(best["downwind_twa_deg"] + 3.0, 180.0)):
        r = vpp.point(tws * KNOT, twa)
        assert r["converged"] and -r["vmg_kn"] <= best["downwind_vmg_kn"] + 1e-9


def test_hull_table_speed_range_comes_from_the_boat(vpp):
    """The table runs to Fn 1 on the boat's LWL (8.34 m/s for 7.10 m), not a fixed 6 m/s
    that capped every point of a strong wind at 11.663 kn; a point held at a table bound
    says so (the top speed, or the trim axis' end: the Delft hull's dynamic trim grows as
    Fn^3)."""
    lwl = vpp.boat.hull["lwl_m"]
    assert vpp.hull.box["speed_mps"][1] == pytest.approx(np.sqrt(9.80665 * lwl), rel=1e-3)
    polar = vpp.polar([25.0, 40.0, 60.0], [90.0, 150.0, 180.0])
    assert polar["converged"].all()
    top = vpp.hull.box["speed_mps"][1] / KNOT
    capped = np.isclose(polar["speed_kn"], top, rtol=1e-6) | np.isclose(
        polar["trim_deg"], vpp.hull.box["trim_deg"][0], atol=1e-5)
    assert (polar["at_table_bound"] == capped).all() and capped.any()
    free = polar[~capped]
    assert free["speed_kn"].nunique() == len(free) and (polar["speed_kn"] > 11.7).any()


def test_balanced_helm_on_the_beat(vpp):
    """With the canoe body's side force where slender-body theory puts it and the sails'
    centre of effort ahead of the keel (a positive lead), the beat needs 0 to 1.5 degrees of
    weather helm in 10-16 kn (the old placement needed a lead of -0.6 m, and up to 15
    degrees at this lead; the hull's windage, at the reference point, adds a little)."""
    tws = [10.0, 12.0, 14.0, 16.0]
    assert vpp.boat.sails.ce_lead_m > 0
    best = best_vmg(vpp.polar(tws, list(np.arange(30.0, 52.0, 4.0))), vpp)
    assert best["upwind_optimised"].all()
    assert best["upwind_rudder_deg"].between(0.0, 1.5).all(), best["upwind_rudder_deg"]


def test_the_vpp_picks_the_sail_set_per_point(vpp):
    """Upwind the jib, downwind the spinnaker where it is faster (a `sails` column); the
    spinnaker raises the downwind VMG; without it (spinnaker=False) every point is main+jib."""
    polar = vpp.polar([10.0], [40.0, 90.0, 120.0, 150.0, 180.0])
    jib = VPP(vpp.boat, vpp.hull, spinnaker=False).polar([10.0], [40.0, 90.0, 120.0, 150.0, 180.0])
    assert polar["converged"].all() and jib["converged"].all()
    assert (jib["sails"] == "main+jib").all()
    sails = dict(zip(polar["twa_deg"], polar["sails"]))
    assert sails[40.0] == "main+jib" and sails[150.0] == sails[180.0] == "main+spinnaker"
    faster = polar["speed_kn"].to_numpy() >= jib["speed_kn"].to_numpy() - 1e-9
    assert faster.all()
    assert polar["speed_kn"].iloc[3] > 1.1 * jib["speed_kn"].iloc[3]
    best, best_jib = best_vmg(polar, vpp).iloc[0], best_vmg(jib, VPP(vpp.boat, vpp.hull, spinnaker=False)).iloc[0]
    assert best["downwind_sails"] == "main+spinnaker"
    assert best["downwind_vmg_kn"] > best_jib["downwind_vmg_kn"] + 0.2


# ---------------------------------------------------------------- trim from the pitch balance
# Hand hydrostatics of the boat file (First Class 8: LWL 7.10, BWL 2.10, 1800 kg, GM 1.0 m):
# BM = I / volume on each axis, I_T = 0.045 L B^3, I_L = 0.045 L^3 B, GM_L = GM_T + BM_L - BM_T
# (KM = KB + BM, GM = KM - KG on either axis; Derrett & Barrass).
RHO_SEA = 1025.9      # carene.units.SEA_DENSITY
I_T, I_L = 0.045 * 7.10 * 2.10**3, 0.045 * 7.10**3 * 2.10
GM_L = 1.0 + (I_L - I_T) / (1800.0 / RHO_SEA)
G = 9.80665


def test_longitudinal_gm_by_hand():
    from carene.sim.hydrostatics import longitudinal_gm

    assert longitudinal_gm(read_boat(BOAT)) == pytest.approx(GM_L, rel=1e-12)
    assert 18.0 < GM_L < 20.0          # about 2.7 LWL, as for a light keelboat's waterplane


def _hull_windage_by_hand(sails, tws_mps, twa_rad, speed_mps):
    """ORC's hull windage (ORC VPP documentation, windage forces, as python-vpp has it):
    0.816 on the mean freeboard 0.625 F_fore + 0.375 F_aft times (1 - d) B_max + d LOA,
    d = sin^2(AWA), in the wind at half that freeboard (1/7 power law from 10 m where the
    boat file's gradient is on). Returns (drag N, AWA rad, height m)."""
    fb = 0.625 * sails.freeboard_fore_m + 0.375 * sails.freeboard_aft_m
    z = 0.5 * fb
    tws = tws_mps * ((z / 10.0) ** (1 / 7) if sails.wind_gradient else 1.0)
    ax, ay = tws * np.cos(twa_rad) + speed_mps, tws * np.sin(twa_rad)
    awa = np.arctan2(ay, ax)
    d = np.sin(awa) ** 2
    area = fb * ((1 - d) * sails.beam_max_m + d * sails.loa_m)
    return 0.5 * 1.225 * (ax**2 + ay**2) * 0.816 * area, awa, z


def _sails_pitch(boat, r):
    import casadi as ca
    from dataclasses import replace

    from carene.sim.aero import sail_forces

    bare = replace(boat.sails, freeboard_fore_m=0.0, freeboard_aft_m=0.0)
    tws, twa, v = r.tws_kn * KNOT, np.radians(r.twa_deg), r.speed_kn * KNOT
    a = sail_forces(bare, tws, twa, v, np.radians(r.heel_deg), r.reef, r.flat, ca, r.sails)
    # by hand: the drive at the heeled centre of effort, the mast-normal force's downward part
    # at the centre of effort's lead, the hull's windage drag at its own height
    side = float(a["heel_moment_Nm"]) / float(a["z_ce"])
    phi = np.radians(r.heel_deg)
    hull, awa, z = _hull_windage_by_hand(boat.sails, tws, twa, v)
    return float(a["drive_N"]) * float(a["z_ce"]) * np.cos(phi) \
        + side * np.sin(phi) * boat.sails.ce_lead_m - hull * np.cos(awa) * z


def test_pitch_balance_closes_against_the_delft_hull(vpp):
    """At the solution the pitch moments, recomputed here from the sail model and the Delft
    hull itself (not the table), sum to zero: the sails' moment, the hull's measured moment
    (drag at half the draft, its dynamic trim and the tank's waterplane restoring rho g I_L
    theta), less that restoring, plus the boat's own -Delta g GM_L sin(theta) cos(phi)."""
    from carene.fits.water import water

    boat = vpp.boat
    polar = vpp.polar([6.0, 12.0, 20.0], [45.0, 90.0, 150.0])
    assert polar["converged"].all()
    sea = water(15.0, "sea")
    hull = delft_hull(boat)
    for r in polar.itertuples():
        f = hull.forces(r.speed_kn * KNOT, r.heel_deg, r.trim_deg, r.leeway_deg,
                        boat.mass.displacement_kg, sea, r.rudder_deg).iloc[0]
        th, phi = np.radians(r.trim_deg), np.radians(r.heel_deg)
        hydro = f["pitch_moment_Nm"] + sea.rho * G * I_L * np.sin(th)
        total = _sails_pitch(boat, r) + hydro - 1800.0 * G * GM_L * np.sin(th) * np.cos(phi)
        # the table interpolates the hull between its knots (about 1 % of its 2-5 kN m)
        assert abs(total) < 0.02 * abs(hydro) + 20.0, (r.tws_kn, r.twa_deg, total, hydro)
        assert -4.0 < r.trim_deg < 1.0


def test_trim_by_hand_against_gm_l(vpp):
    """A hull with no pitch moment of its own: the sails' moment M against the hydrostatic
    restoring alone gives sin(trim) = M / (Delta g GM_L cos(heel)), to the solver's
    tolerance; the crew 1 m forward adds its weight's moment m_c g cos(trim), about
    m_c / (Delta GM_L) rad of trim."""
    from dataclasses import replace

    import casadi as ca

    from carene.sim.vpp import HullTable

    x = ca.MX.sym("x", 5)
    out = vpp.hull.function(x)
    silent = HullTable(ca.Function("silent", [x], [ca.vertcat(out[:4], 0.0)]), vpp.hull.box)
    boat = vpp.boat
    r = VPP(boat, silent).polar([10.0], [45.0]).iloc[0]
    assert r["converged"]
    m = _sails_pitch(boat, r)
    phi = np.radians(r["heel_deg"])
    assert m > 2000.0 and r["trim_deg"] > 0.0                            # bow down
    assert np.radians(r["trim_deg"]) == pytest.approx(
        np.arcsin(m / (1800.0 * G * GM_L * np.cos(phi))), rel=1e-6)
    forward = replace(boat, mass=replace(boat.mass, crew_x_m=1.0))
    f = VPP(forward, silent).polar([10.0], [45.0]).iloc[0]
    th, phi = np.radians(f["trim_deg"]), np.radians(f["heel_deg"])
    crew = 320.0 * G * 1.0 * np.cos(th)
    assert np.sin(th) == pytest.approx(
        (_sails_pitch(forward, f) + crew) / (1800.0 * G * GM_L * np.cos(phi)), rel=1e-6)
    # first order: the sails' moment moves a little with the speed the trim drag costs
    shift = np.radians(f["trim_deg"] - r["trim_deg"])
    assert shift == pytest.approx(320.0 / (1800.0 * GM_L), rel=0.1)


def test_pitch_moment_is_even_on_either_tack(vpp):
    """The simulator's hull: mirrored through upright (heel, sway and rudder negated) the
    pitch moment is the same, the roll and yaw moments change sign."""
    import casadi as ca

    from carene.sim.forces import Controls, Motion, StationaryHull
    from carene.sim.rigid_body import rot_x, rot_y

    hull = StationaryHull(vpp.hull)

    def wrench(s):
        phi, theta = s * np.radians(15.0), np.radians(-0.7)
        r = ca.mtimes(rot_y(theta, ca), rot_x(phi, ca))
        m = Motion(ca.DM([3.0, s * -0.2, 0.0]), ca.DM.zeros(3), phi, theta, 0.0, 0.0, r, ca)
        w = hull.wrench(m, Controls(s * np.radians(2.0), 1.0, 1.0, 0.0), None)
        return [float(v) for v in w.moment]

    port, starboard = wrench(1.0), wrench(-1.0)
    assert abs(port[1]) > 1000.0
    assert starboard[1] == pytest.approx(port[1], rel=1e-9)
    assert starboard[0] == pytest.approx(-port[0], rel=1e-9)
    assert starboard[2] == pytest.approx(-port[2], rel=1e-9)


def test_trim_enters_the_polar(vpp):
    """The Delft hull's drag depends on trim (its optimum moves bow up with speed): sailed at
    the trim of its pitch balance, the boat is faster than held at trim 0 where the trim
    drag is large (running fast), and the table's drag at the two trims differs."""
    from carene.sim.vpp import HullTable

    held = VPP(vpp.boat, HullTable(vpp.hull.function, {**vpp.hull.box, "trim_solved": False}))
    solved, level = (v.polar([25.0], [150.0]).iloc[0] for v in (vpp, held))
    assert solved["converged"] and level["converged"]
    assert level["trim_deg"] == pytest.approx(0.0, abs=1e-9) and solved["trim_deg"] < -1.0
    assert solved["speed_kn"] > 1.05 * level["speed_kn"]
    x = [solved["speed_kn"] * KNOT, solved["heel_deg"], solved["leeway_deg"],
         solved["rudder_deg"]]
    drag = [float(vpp.hull.function(x + [t])[0]) for t in (solved["trim_deg"], 0.0)]
    assert drag[0] < 0.98 * drag[1]


def test_table_with_axes_of_one_length_is_exact_at_its_knots():
    """A table whose axes share a length (5 speeds, heels, leeways, rudders, trims) is the
    Delft hull at its grid points: scipy's spline coefficients come back with the fitted
    axis first, and a test of the shape mistook two axes of one length for each other."""
    from carene.fits.water import water

    boat = read_boat(BOAT)
    hull = delft_hull(boat)
    axes = dict(speeds=np.linspace(1.0, 5.0, 5), heels=np.linspace(0.0, 30.0, 5),
                leeways=np.linspace(-6.0, 6.0, 5), rudders=np.linspace(-10.0, 10.0, 5))
    table = tabulate_delft(hull, 1800.0, trims=np.linspace(-2.0, 2.0, 5), **axes)
    f = hull.forces(4.0, 15.0, 0.0, 3.0, 1800.0, water(15.0, "sea"), -5.0).iloc[0]
    got = np.asarray(table.function([4.0, 15.0, 3.0, -5.0, 0.0])).ravel()
    want = [f["drag_N"], f["side_force_N"], f["heel_moment_Nm"], f["yaw_moment_Nm"]]
    assert got[:4] == pytest.approx(want, rel=1e-9)


# ---------------------------------------------------------------- the beat angle (issue 17)
def test_hull_windage_by_hand():
    """The hull's windage as ORC has it, added to the rig's: the drive falls by D cos(AWA),
    the side force rises by D sin(AWA), both heeling and pitching at half the mean freeboard,
    no yaw moment; head to wind its area is the mean freeboard times the beam, abeam times the
    length overall."""
    import casadi as ca
    from dataclasses import replace

    from carene.sim.aero import hull_windage_area, sail_forces

    sails = read_boat(BOAT).sails
    assert (sails.loa_m, sails.beam_max_m) == (8.50, 2.49)     # published particulars
    fb = 0.625 * sails.freeboard_fore_m + 0.375 * sails.freeboard_aft_m
    assert hull_windage_area(sails, 0.0) == pytest.approx(fb * 2.49)
    assert hull_windage_area(sails, np.pi / 2) == pytest.approx(fb * 8.50)
    bare = replace(sails, freeboard_fore_m=0.0, freeboard_aft_m=0.0)
    tws, twa, v, heel = 12 * KNOT, np.radians(40.0), 3.0, np.radians(18.0)
    full, rig = (sail_forces(s, tws, twa, v, heel, 1.0, 0.8, ca) for s in (sails, bare))
    drag, awa, z = _hull_windage_by_hand(sails, tws, twa, v)
    assert drag > 30.0                                         # tens of newtons upwind
    d = {k: float(full[k]) - float(rig[k]) for k in
         ("drive_N", "side_N", "heel_moment_Nm", "pitch_moment_Nm", "yaw_moment_Nm")}
    assert d["drive_N"] == pytest.approx(-drag * np.cos(awa), rel=1e-9)
    assert d["side_N"] == pytest.approx(drag * np.sin(awa), rel=1e-9)
    assert d["heel_moment_Nm"] == pytest.approx(drag * np.sin(awa) * z, rel=1e-9)
    assert d["pitch_moment_Nm"] == pytest.approx(-drag * np.cos(awa) * z, rel=1e-9)
    assert d["yaw_moment_Nm"] == pytest.approx(0.0, abs=1e-9)


def test_sails_are_not_flattened_past_orcs_minimum(vpp):
    """ORC flattens a sail to 0.53 at most (ORC VPP documentation 2026, sec. 5.1.3, as
    python-vpp has it) and reefs beyond: beating in 20 kn the boat reefs at flat 0.53, where
    it flattened to 0.44 at full area before."""
    from carene.sim.vpp import FLAT_MIN

    assert FLAT_MIN == 0.53
    polar = vpp.polar([16.0, 20.0], [40.0, 50.0, 90.0])
    assert polar["converged"].all() and (polar["flat"] >= FLAT_MIN - 1e-9).all()
    beat = polar[(polar["tws_kn"] == 20.0) & (polar["twa_deg"] == 40.0)].iloc[0]
    assert beat["flat"] == pytest.approx(FLAT_MIN, abs=1e-6) and beat["reef"] < 1.0 - 1e-4


def test_beat_angle_where_a_vpp_of_this_size_puts_it(vpp):
    """Issue 17: the best upwind TWA, found by optimisation, at 38-45 degrees in 6-12 kn of
    true wind (it was 36.8 at 12 kn before the hull's windage and the wind gradient)."""
    polar = vpp.polar([6.0, 8.0, 10.0, 12.0], list(np.arange(30.0, 61.0, 5.0)))
    best = best_vmg(polar, vpp)
    assert best["upwind_optimised"].all() and not best["upwind_at_twa_bound"].any()
    assert best["upwind_twa_deg"].between(38.0, 45.0).all(), best["upwind_twa_deg"]


def test_a_gz_curve_has_its_slope_at_upright():
    """A GZ curve made odd as sign(phi) GZ(|phi|) had a zero derivative at upright: the
    Newton-KKT path's checks then certified upright beats that were no optima (YD-41, whose
    boat file has a GZ curve, at 12 kn: heel 0, 5.94 kn at 37.5 deg, where heeling pays and
    SQP alone found 6.98 kn; the review of round 17). The slope at 0 is the curve's own, and
    the fast path's polar is SQP's there."""
    import casadi as ca

    from carene.sim.hydrostatics import righting_arm

    boat = read_boat(ROOT / "data" / "yd41.toml")
    assert boat.mass.gz_curve
    phi = ca.SX.sym("phi")
    gz = righting_arm(boat, phi, ca, "curve")
    f = ca.Function("f", [phi], [gz, ca.jacobian(gz, phi)])
    h = 1e-7
    right = (float(f(h)[0]) - float(f(0.0)[0])) / h
    assert right > 1.0                                 # m per rad: GM of a few metres
    assert float(f(0.0)[1]) == pytest.approx(right, rel=1e-5)
    assert float(f(-0.1)[0]) == pytest.approx(-float(f(0.1)[0]))   # odd
    hull = tabulate_delft(delft_hull(boat), boat.mass.displacement_kg)
    twa = [30.0, 37.5, 45.0, 52.5]
    fast = VPP(boat, hull).polar([12.0], twa)
    sqp = VPP(boat, hull, newton=False).polar([12.0], twa)
    assert fast["converged"].all() and sqp["converged"].all()
    np.testing.assert_allclose(fast["speed_kn"], sqp["speed_kn"], atol=1e-6)
    assert (fast["heel_deg"] > 1.0).all()
