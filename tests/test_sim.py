"""The time-domain simulator: equilibrium, invariants, interaction, tacks, bad input."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from carene.sim.boat import delft_hull, read_boat
from carene.sim.control import ApparentWindHold, HeadingHold, SimulationError, tack_schedule
from carene.sim.forces import Wrench, default_models
from carene.sim.interaction import Interaction
from carene.sim.race import (check_helm, helm_stability, paper_race, steady_initial_state,
                             tack_test, upwind_target)
from carene.sim.rigid_body import rigid_body_mass
from carene.sim.simulator import BoatSetup, Simulator, Wind
from carene.sim.vpp import KNOT, VPP, tabulate_delft

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "data" / "boat.toml"


@pytest.fixture(scope="module")
def boat():
    return read_boat(BOAT)


@pytest.fixture(scope="module")
def table(boat):
    return tabulate_delft(delft_hull(boat), boat.mass.displacement_kg)


@pytest.fixture(scope="module")
def vpp(boat, table):
    return VPP(boat, table)


@pytest.fixture(scope="module")
def target5(vpp):
    return upwind_target(vpp, 5.0)


def test_settles_on_the_vpp_equilibrium_from_rest(boat, table, vpp):
    """From rest, a PI helm on the VPP's apparent wind angle ends on the VPP's point."""
    point = vpp.point(8 * KNOT, 50.0)
    assert point["converged"]
    awa = point["awa_deg"] - point["leeway_deg"]           # masthead: from the heading
    # the VPP's trim (ORC's fcdmult makes a sail a little flatter than full power the fastest)
    setup = BoatSetup("A", boat, table, ((0.0, ApparentWindHold(awa, 1.0, 0.2)),),
                      initial={"psi": np.radians(-45.0)}, reef=point["reef"],
                      flat=point["flat"], crew=point["crew"])
    res = Simulator([setup], Wind(8 * KNOT)).run(200.0)
    assert res.completed, res.message
    end = res.boat("A").iloc[-1]
    assert end["twa_deg"] == pytest.approx(50.0, abs=0.05)
    again = vpp.point(8 * KNOT, float(end["twa_deg"]), point["_x"])
    assert end["speed_mps"] == pytest.approx(again["speed_kn"] * KNOT, rel=1e-2)
    for k in ("heel_deg", "leeway_deg", "rudder_deg"):
        assert end[k] == pytest.approx(again[k], rel=1e-2), k
    # the pitch balance is the VPP's: the same trim
    assert end["trim_deg"] == pytest.approx(again["trim_deg"], abs=0.02)
    # and it is at rest in the rates
    assert abs(end["p_deg_s"]) < 1e-3 and abs(end["r_deg_s"]) < 1e-3


def test_a_boat_started_on_the_vpp_point_starts_at_its_trim(boat, table, vpp):
    """steady_initial_state carries the VPP's trim (it started every boat level), so that a
    boat started on the equilibrium stays on it: its trim at the start and after 20 s."""
    point = vpp.point(10 * KNOT, 45.0)
    assert abs(point["trim_deg"]) > 0.05                     # a trim to carry
    awa = point["awa_deg"] - point["leeway_deg"]
    setup = BoatSetup("A", boat, table, ((0.0, ApparentWindHold(awa, 1.0)),),
                      initial=steady_initial_state(point, +1), reef=point["reef"],
                      flat=point["flat"], crew=point["crew"])
    t = Simulator([setup], Wind(10 * KNOT)).run(20.0).boat("A")
    assert t["trim_deg"].iloc[0] == pytest.approx(point["trim_deg"], abs=1e-9)
    assert t["trim_deg"].iloc[-1] == pytest.approx(point["trim_deg"], abs=0.02)


def test_starboard_is_the_mirror_of_port(boat, table, vpp):
    point = vpp.point(10 * KNOT, 45.0)
    awa = point["awa_deg"] - point["leeway_deg"]
    runs = {}
    for tack in (+1, -1):
        init = steady_initial_state(point, tack)
        init["u"] *= 0.8                                     # a disturbance to recover from
        setup = BoatSetup("A", boat, table, ((0.0, ApparentWindHold(tack * awa, 1.0)),),
                          initial=init)
        runs[tack] = Simulator([setup], Wind(10 * KNOT)).run(30.0).boat("A")
    for k in ("heel_deg", "leeway_deg", "rudder_deg", "y0_m", "heading_deg"):
        np.testing.assert_allclose(runs[1][k], -runs[-1][k], atol=1e-4)
    np.testing.assert_allclose(runs[1]["speed_mps"], runs[-1]["speed_mps"], rtol=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kinetic_energy_and_impulse_conserved_with_every_force_off(boat, table, seed):
    rng = np.random.default_rng(seed)
    nu, omega = rng.normal(0, 1.0, 3), rng.normal(0, 0.1, 3)
    setup = BoatSetup("free", boat, table, ((0.0, HeadingHold(0.0)),), models={},
                      initial=dict(zip(("u", "v", "w", "p", "q", "r"), [*nu, *omega])))
    sim = Simulator([setup], Wind(5 * KNOT), dt_s=0.1, capsize_heel_deg=1e9, tol=1e-10)
    res = sim.run(5.0)
    t = res.boat("free")
    assert res.completed and t["trim_deg"].abs().max() < 80      # away from Euler's pole
    mass = rigid_body_mass(boat)
    xs = res.states
    energy = mass.kinetic_energy(xs[6:9].T, xs[9:12].T)
    assert np.ptp(energy) < 1e-7 * energy[0]
    # Kirchhoff: the impulse R(phi, theta, psi) M_l nu is constant in the earth frame
    impulse = []
    for phi, theta, psi, *v in xs[[3, 4, 5, 6, 7, 8]].T:
        cx, sx, cy, sy, cz, sz = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                                  np.cos(psi), np.sin(psi))
        r = (np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
             @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
             @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]))
        impulse.append(r @ (np.asarray(mass.linear) * v))
    impulse = np.array(impulse)
    assert np.max(np.abs(impulse - impulse[0])) < 1e-6 * np.max(np.abs(impulse[0]))


def test_identical_boats_without_interaction_keep_their_distance(boat, table, target5):
    race = paper_race(boat, table, target5, interaction=None, duration_s=120.0)
    assert race.result.completed
    assert np.max(np.abs(race.lead["lead_m"] - 4.0)) < 1e-9


def test_the_safe_leeward_boat_gains_with_the_paper_vortex(boat, table, target5):
    """Starboard tack: the left boat is ahead and to leeward; the paper's 2-D vortex gives it
    the race, and once both have tacked it stops gaining (the paper's Figure 13)."""
    race = paper_race(boat, table, target5, tacks_s=(125.0,),
                      interaction=Interaction(model="point"))
    assert race.result.completed, race.result.message
    lead = race.lead.set_index("time_s")["lead_m"]
    first = lead.loc[120.0] - lead.loc[20.0]
    second = lead.loc[250.0] - lead.loc[150.0]
    assert first > 5.0                   # grows while it is to leeward
    assert second < 0.5 * first          # and stalls once it is the windward boat
    assert race.final_lead_m > 10.0      # "more than 10 m ahead after 250 s"


def test_the_lifting_line_race_gains_until_the_other_boat_leaves_the_wake(boat, table, target5):
    """With the finite rig (the default) the left boat gains while to leeward, and after the
    tack, the other boat sailing in its wake, its gain falls as that boat's offset across
    the wake grows (the trailing vortices' header falls with it)."""
    race = paper_race(boat, table, target5, duration_s=400.0, tacks_s=(125.0,))
    assert race.result.completed, race.result.message
    lead = race.lead.set_index("time_s")["lead_m"]
    assert lead.loc[120.0] - lead.loc[20.0] > 5.0
    assert lead.loc[250.0] > 10.0
    early = (lead.loc[170.0] - lead.loc[150.0]) / 20.0       # m/s, just after the tack
    late = (lead.loc[400.0] - lead.loc[380.0]) / 20.0
    assert 0 <= late < 0.25 * early
    tr = race.result.tracks
    a, b = (tr[tr["boat"] == n].set_index("time_s") for n in ("left", "right"))

    def across(t):
        """The right boat's offset across the left boat's wake (its apparent wind's line)."""
        flow = np.radians(a.loc[t, "heading_deg"] + a.loc[t, "awa_deg"]) + np.pi
        dx, dy = b.loc[t, "x0_m"] - a.loc[t, "x0_m"], b.loc[t, "y0_m"] - a.loc[t, "y0_m"]
        return abs(-dx * np.sin(flow) + dy * np.cos(flow))

    assert across(400.0) > across(160.0) + 5.0     # the right boat has left the wake's line
    headers = [abs(b.loc[t, "twd_local_deg"]) for t in (160.0, 400.0)]
    assert headers[1] < 0.5 * headers[0]


def test_the_fast_integration_keeps_the_race(boat, table, target5):
    """The race's speed-up (each boat's own Jacobian in the Newton matrix, absolute
    tolerance 1e-6) against the integration as it was (the fleet's exact Jacobian, 1e-8):
    the same tracks to a centimetre over the 250 s race."""
    from carene.sim.race import race_simulator

    fast = race_simulator(boat, table, target5)
    exact = Simulator(fast.boats, fast.wind, fast.interaction, dt_s=fast.dt, abstol=1e-8,
                      exact_newton=True)
    a, b = fast.run(250.0), exact.run(250.0)
    assert a.completed and b.completed
    assert np.max(np.abs(a.states[[0, 1, 14, 15]] - b.states[[0, 1, 14, 15]])) < 0.01
    assert abs((a.states[0, -1] - a.states[14, -1]) - (b.states[0, -1] - b.states[14, -1])) < 0.01


def test_laws_are_the_law_at_each_time(boat, table, target5):
    from carene.sim.race import race_simulator

    sim = race_simulator(boat, table, target5)
    times = np.arange(0.0, 250.0, 0.5)
    np.testing.assert_array_equal(sim.laws(times), np.stack([sim.law(t) for t in times], 1))


def test_upwind_target_is_the_vmg_optimum_whatever_the_scan(vpp, target5):
    """The race's target is the VPP's VMG optimum (VPP.best_vmg_point), not the best point
    of the scan: a coarse scan finds the same angle, and no angle nearby does better."""
    coarse = upwind_target(vpp, 5.0, [30.0, 45.0, 60.0])
    assert target5["optimised"] and coarse["optimised"]
    assert coarse["twa_deg"] == pytest.approx(target5["twa_deg"], abs=1e-3)
    assert coarse["vmg_kn"] == pytest.approx(target5["vmg_kn"], rel=1e-9)
    for twa in (target5["twa_deg"] - 0.5, target5["twa_deg"] + 0.5, 41.0):
        p = vpp.point(5.0 * KNOT, twa)
        assert p["converged"] and p["vmg_kn"] < target5["vmg_kn"]


def test_the_rate_effects_heel_moment_of_a_heeled_foil(boat):
    """The keel's and rudder's lift increments are normal to their heeled span: the heeling
    moment about the centre of gravity is r x F of that lift (d / cos(phi) along the body's
    y at the foil's centre of effort), F z / cos(phi) as the hull table's (sim/delft.py)."""
    import casadi as ca

    from carene.sim.forces import Appendages, Controls, Motion
    from carene.sim.rigid_body import rot_x, rot_y

    app = Appendages.of(boat)
    phi, rudder = np.radians(25.0), np.radians(2.0)
    nu, omega = ca.DM([2.0, -0.1, 0.0]), ca.DM([0.05, 0.0, 0.08])     # roll and yaw rates
    r_hb = ca.mtimes(rot_y(0.0, ca), rot_x(phi, ca))
    m = Motion(nu, omega, phi, 0.0, 0.0, 0.0, r_hb, ca)
    w = app.wrench(m, Controls(rudder, 1.0, 1.0, 0.0), None)
    speed0, beta0 = m.horizontal()
    expected = 0.0
    for surf, extra in ((app.keel, 0.0), (app.rudder, rudder)):
        speed, beta = m.horizontal((surf.x_m, 0.0, surf.z_m))
        d = float(surf.lift(speed, beta + extra, phi, app.rho, ca)
                  - surf.lift(speed0, beta0 + extra, phi, app.rho, ca))
        normal = np.array([0.0, d / np.cos(phi), 0.0])          # body frame, normal to span
        expected += np.cross(np.array([surf.x_m, 0.0, surf.z_m]), normal)[0]
    assert abs(expected) > 1.0
    assert float(w.moment[0]) == pytest.approx(expected, rel=1e-12)


def test_the_myers_race_runs_through_its_tack(boat, table):
    """With Myers' sails (the paper's) the race diverged at the tack: C_L held at its pi/8
    value kept full lift head to wind. Below pi/8 the sails now luff (C_L to zero at AWA
    0, continuous at pi/8) and the race completes."""
    from carene.sim.aero import myers_lift_coefficient

    assert myers_lift_coefficient(0.0) == 0.0
    at = myers_lift_coefficient(np.pi / 8)
    assert myers_lift_coefficient(np.pi / 8 - 1e-9) == pytest.approx(at, rel=1e-7)
    assert myers_lift_coefficient(np.pi / 16) == pytest.approx(at / 2, rel=1e-12)
    myers = replace(boat, sails=replace(boat.sails, model="myers"))
    target = upwind_target(VPP(myers, table), 5.0)
    race = paper_race(myers, table, target, tacks_s=(125.0,))
    assert race.result.completed, race.result.message
    assert race.final_lead_m > 10.0


def test_the_race_steps_through_its_tack_in_one_call_per_law(boat, table, target5):
    """The helm's switch at the tack is a jump in the right-hand side: the run restarts the
    integrator there (one call per law) instead of carrying CVODES's history across it, which
    failed at the paper's tack (125.5 s) and fell back on 20-step windows at twice the cost."""
    from carene.sim.race import race_simulator

    sim = race_simulator(boat, table, target5)
    res = sim.run(250.0)
    assert res.completed, res.message
    assert not any(isinstance(k, tuple) for k in sim._maps), list(sim._maps)   # no windows
    lengths = sorted(k for k in sim._maps)
    assert sum(lengths) == 500 and len(lengths) >= 3     # before, during, after the tack


def test_a_tack_loses_distance_and_recovers_speed(boat, table, vpp):
    # 130 s after the tack: with the hull's windage and the rig in the wind gradient the boat
    # takes about 70 s to regain 99 % of its speed at 8 kn
    tk = tack_test(boat, table, upwind_target(vpp, 8.0), 8.0, duration_s=150.0)
    assert tk.result.completed and tk.reference.completed
    assert tk.distance_lost_m > 5.0
    assert tk.speed_min_mps < 0.8 * tk.speed_before_mps
    assert np.isfinite(tk.recovery_s) and tk.final_speed_ratio > 0.97
    heading = tk.result.boat("tacking")["heading_deg"]
    assert heading.iloc[0] < 0 < heading.iloc[-1]          # port to starboard


def test_a_constant_thrust_balances_the_hull_drag(boat, table):
    """A swapped-in model: constant thrust ahead, no sails; the boat accelerates straight to
    the speed where the hull table's drag equals the thrust."""

    class Thrust:
        def wrench(self, m, c, air):
            return Wrench([800.0, 0.0, 0.0], [0.0, 0.0, 0.0])

    models = default_models(boat, table, rigid_body_mass(boat))
    models.pop("sails")
    models["thrust"] = Thrust()
    setup = BoatSetup("towed", boat, table, ((0.0, HeadingHold(0.0, 1.0, 1.0)),),
                      models=models, crew=0.0)
    res = Simulator([setup], Wind(0.0)).run(120.0)
    end = res.boat("towed").iloc[-1]
    # at the trim it settled at (the drive-less boat trims to its hull's moment)
    drag = float(table.function([end["speed_mps"], 0.0, 0.0, 0.0, end["trim_deg"]])[0])
    assert drag == pytest.approx(800.0, rel=1e-4)


def test_stiff_roll_is_integrated_stably(boat, table, vpp):
    """A very stiff, light roll (natural period well under the output step) stays stable."""
    stiff = replace(boat, inertia=replace(boat.inertia, kxx_m=0.1),
                    mass=replace(boat.mass, gm_m=5.0))
    point = vpp.point(8 * KNOT, 60.0)
    setup = BoatSetup("stiff", stiff, table,
                      ((0.0, ApparentWindHold(point["awa_deg"] - point["leeway_deg"], 1.0)),),
                      initial=steady_initial_state(point, +1))
    res = Simulator([setup], Wind(8 * KNOT), dt_s=1.0).run(60.0)
    assert res.completed, res.message
    heel = res.boat("stiff")["heel_deg"]
    assert np.all(np.isfinite(heel)) and heel.abs().max() < point["heel_deg"] + 1


def test_a_capsize_ends_the_run_with_its_time_and_state(boat, table):
    tender = replace(boat, mass=replace(boat.mass, gm_m=0.02, crew_mass_kg=0.0))
    setup = BoatSetup("tender", tender, table, ((0.0, HeadingHold(-60.0, 1.0, 1.0)),),
                      initial={"psi": np.radians(-60.0)})
    res = Simulator([setup], Wind(25 * KNOT)).run(60.0)
    assert not res.completed
    assert "capsized" in res.message and "t = " in res.message
    t = res.boat("tender")
    assert np.all(np.isfinite(t.drop(columns=["boat"]).to_numpy(float)))
    assert t["heel_deg"].abs().iloc[-1] > 30 and res.end_time_s < 60.0


def test_wall_sided_righting_arm(boat, table, vpp):
    """GZ = sin(phi) (GM + BM tan^2(phi) / 2): equal to the linear arm at small heel, larger at
    large heel; the boat heels less with it in a breeze."""
    import casadi as ca

    from carene.sim.forces import Hydrostatics, waterplane_inertia

    lin, wall = Hydrostatics(boat, "linear"), Hydrostatics(boat, "wall_sided")
    small, large = np.radians(1.0), np.radians(30.0)
    assert float(wall.righting_arm(small, ca)) == pytest.approx(float(lin.righting_arm(small, ca)),
                                                                rel=1e-3)
    bm = waterplane_inertia(boat)[0] / (boat.mass.displacement_kg / 1025.9)
    expected = np.sin(large) * (boat.mass.gm_m + 0.5 * bm * np.tan(large) ** 2)
    assert float(wall.righting_arm(large, ca)) == pytest.approx(expected, rel=1e-12)
    point = vpp.point(16 * KNOT, 50.0)
    heel = {}
    for gz in ("linear", "wall_sided"):
        setup = BoatSetup("A", boat, table,
                          ((0.0, ApparentWindHold(point["awa_deg"] - point["leeway_deg"], 1.0,
                                                  0.2)),),
                          initial=steady_initial_state(point, +1), reef=point["reef"],
                          flat=point["flat"], crew=point["crew"], gz=gz)
        heel[gz] = Simulator([setup], Wind(16 * KNOT)).run(120.0).boat("A")["heel_deg"].iloc[-1]
    assert heel["linear"] == pytest.approx(point["heel_deg"], rel=0.02)
    assert heel["wall_sided"] < heel["linear"] - 0.2


def test_helm_stability_by_eigenvalues(boat, table, target5):
    assert helm_stability(boat, table, target5, 5.0, 2.0) < 0
    with pytest.raises(SimulationError, match="unstable"):
        check_helm(boat, table, target5, 5.0, 20.0)


def test_bad_input(boat, table):
    with pytest.raises(SimulationError, match="positive"):
        ApparentWindHold(25.0, -1.0)
    with pytest.raises(SimulationError, match="slam"):
        HeadingHold(0.0, 1e4)
    with pytest.raises(SimulationError, match="closer"):
        tack_schedule(25.0, [(10.0, 40.0), (12.0, -40.0)])
    setup = BoatSetup("A", boat, table, ((0.0, ApparentWindHold(25.0)),))
    with pytest.raises(SimulationError, match="duration"):
        Simulator([setup], Wind(5 * KNOT)).run(0.0)
    with pytest.raises(SimulationError, match="inertia"):
        Simulator([replace(setup, boat=replace(boat, inertia=None))], Wind(5 * KNOT))


def test_wake_reduces_the_wind_behind_a_boat_and_vortex_is_antisymmetric():
    import casadi as ca

    it = Interaction(vortex=False, wake=True)
    flow = (-3.0, 0.0)                   # the air flows south past the source
    dx, _ = it.disturbance((-10.0, 0.0), (0.0, 0.0), flow, 0.0, 100.0, 10.0, ca)
    assert float(dx) > 0                 # a deficit: the southward flow slows down
    ux, _ = it.disturbance((+10.0, 0.0), (0.0, 0.0), flow, 0.0, 100.0, 10.0, ca)
    assert abs(float(ux)) < 1e-3 * abs(float(dx))           # nothing upstream
    v = Interaction(vortex=True, wake=False, model="point")
    a = v.disturbance((5.0, 3.0), (0.0, 0.0), flow, 500.0, 0.0, 10.0, ca)
    b = v.disturbance((-5.0, -3.0), (0.0, 0.0), flow, 500.0, 0.0, 10.0, ca)
    np.testing.assert_allclose(np.array(a, float), -np.array(b, float), atol=1e-12)


def test_simulators_built_in_threads_are_the_serial_ones(boat, table, vpp):
    """The kinds of boats built once for the process (``simulator._KINDS``) are shared by
    simulators made in several threads, under a lock: each thread's run is the serial one.
    (The code before the lock passed this too: the hazard it guards, two threads evicting
    and building kinds at once, was named by a review, not seen.)"""
    import threading

    from carene.sim import simulator as simmod

    point = vpp.point(8 * KNOT, 50.0)
    awa = point["awa_deg"] - point["leeway_deg"]

    def run():
        setup = BoatSetup("A", boat, table, ((0.0, ApparentWindHold(awa, 1.0, 0.2)),),
                          initial={"psi": np.radians(-45.0)}, reef=point["reef"],
                          flat=point["flat"], crew=point["crew"])
        return Simulator([setup], Wind(8 * KNOT), Interaction()).run(5.0).boat("A")

    simmod._KINDS.clear()
    serial = run()
    simmod._KINDS.clear()
    out = [None] * 4
    threads = [threading.Thread(target=lambda i=i: out.__setitem__(i, run())) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for o in out:
        assert o is not None
        np.testing.assert_array_equal(o[["x0_m", "speed_mps", "heel_deg"]].to_numpy(),
                                      serial[["x0_m", "speed_mps", "heel_deg"]].to_numpy())
