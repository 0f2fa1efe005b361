"""The race's set-up made cheaper (issue 20): a kind of boat built once for all its boats, the
upwind target without the spinnaker's NLP. The answers are the same as before: the tracks
to the bit, the target to the bit."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def boat():
    from carene.sim.boat import read_boat

    return read_boat(ROOT / "data" / "boat.toml")


@pytest.fixture(scope="module")
def table(boat):
    from carene.api import hull_table

    return hull_table(boat)


def test_the_upwind_target_is_the_same_without_the_spinnaker(boat, table):
    """The scan to 60 degrees no longer builds the spinnaker's VPP (the simulator sails main
    and jib): the target is the full VPP's, every figure to the bit."""
    from carene.api import upwind_start
    from carene.sim.race import upwind_target
    from carene.sim.vpp import VPP

    for tws in (5.0, 12.0):
        full = VPP(boat, table)
        want = upwind_target(full, tws)
        _, got = upwind_start(boat, tws_kn=tws, table=table)
        assert full._kite is not None          # the full VPP did build its spinnaker
        assert set(got) == set(want)
        for k, v in want.items():
            assert got[k] == v or (v != v and got[k] != got[k]), k


@pytest.mark.parametrize("interaction", ["lifting line", None])
def test_the_race_tracks_are_those_of_boats_built_each_on_its_own(boat, table, interaction):
    """The paper's race with each boat's kind built separately (a second, equal table
    object: the construction as it was, boat by boat) gives the same tracks, to the bit, as
    the race's two boats built once."""
    from dataclasses import replace

    from carene.sim.interaction import Interaction
    from carene.sim.race import race_simulator, upwind_target
    from carene.sim.simulator import Simulator
    from carene.sim.vpp import VPP, HullTable

    inter = Interaction() if interaction else None
    target = upwind_target(VPP(boat, table, spinnaker=False), 5.0)
    shared = race_simulator(boat, table, target, duration_s=60.0, tacks_s=(30.0,),
                            interaction=inter)
    twin = HullTable(table.function, table.box, table.parts)
    apart = Simulator([shared.boats[0], replace(shared.boats[1], table=twin)], shared.wind,
                      shared.interaction, dt_s=shared.dt)
    assert len(shared._kinds) == 1 and len(apart._kinds) == 2
    a, b = shared.run(60.0), apart.run(60.0)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.tracks.select_dtypes("number").to_numpy(),
                                  b.tracks.select_dtypes("number").to_numpy())


def test_the_helms_check_and_the_race_share_the_boats_construction(boat, table):
    """A kind of boat built for the helm's check serves the race's simulator after it (the
    same functions), and a boat or table that is another object is built anew."""
    from dataclasses import replace

    from carene.sim.race import check_helm, race_simulator, upwind_target
    from carene.sim.vpp import VPP

    target = upwind_target(VPP(boat, table, spinnaker=False), 5.0)
    check_helm(boat, table, target, 5.0, 2.0)
    first = race_simulator(boat, table, target)
    again = race_simulator(boat, table, target)
    (a,), (b,) = first._kinds.values(), again._kinds.values()
    assert a is b and a["sails"] is not None
    other = race_simulator(replace(boat, name="another"), table, target)
    (c,) = other._kinds.values()
    assert c is not a


def test_the_tables_between_the_scalar_parts_give_the_same_right_hand_side(boat, table):
    """The race's right-hand side with the hull tables called in the MX graph between the
    boats' scalar parts equals, to the bit, the one with the tables inside the scalar graph
    (the construction before: the models given, so the tables stay in it), at states along
    a race; its Jacobian to rounding, and the integrations agree to the integrator's
    tolerance."""
    from dataclasses import replace

    from carene.sim.forces import default_models
    from carene.sim.race import race_simulator, upwind_target
    from carene.sim.rigid_body import rigid_body_mass
    from carene.sim.simulator import Simulator
    from carene.sim.vpp import VPP

    target = upwind_target(VPP(boat, table, spinnaker=False), 5.0)
    new = race_simulator(boat, table, target, duration_s=60.0, tacks_s=(30.0,))
    models = default_models(boat, table, rigid_body_mass(boat), None)
    old = Simulator([replace(b, models=models) for b in new.boats], new.wind, new.interaction,
                    dt_s=new.dt)
    assert [k["n_hull"] for k in new._kinds.values()] == [5]
    assert [k["n_hull"] for k in old._kinds.values()] == [0]
    run = new.run(60.0)
    for k in range(0, run.states.shape[1], 7):
        for t in (0.0, 45.0):
            np.testing.assert_array_equal(new.rhs(run.states[:, k], t), old.rhs(run.states[:, k], t))
    # the Jacobian composed otherwise: the same to rounding
    np.testing.assert_allclose(new.jacobian(run.states[:, 50]), old.jacobian(run.states[:, 50]),
                               rtol=1e-12, atol=1e-15)
    far = np.max(np.abs(old.run(60.0).states[[0, 1, 14, 15]] - run.states[[0, 1, 14, 15]]))
    assert far < 1e-3                                  # metres
