"""Newton's method on the KKT conditions at a guessed active set (carene.sim.kkt), on small
NLPs solved by hand, and the VPP's fallback to SQP where the guess is wrong."""

import casadi as ca
import numpy as np
import pytest

from carene.sim.kkt import NewtonKKT, active_set

LBX, UBX = [-10.0, 0.0, -10.0], [10.0, 1.0, 10.0]


def _nlp(curve):
    """max x0 s.t. x0 = x1 + 2 x2 and x2 = curve(x1), 0 <= x1 <= 1: one degree of freedom."""
    x, p = ca.MX.sym("x", 3), ca.MX.sym("p", 1)
    g = ca.vertcat(x[0] - x[1] - 2.0 * x[2], x[2] - curve(x[1], p))
    return NewtonKKT(x, p, g, [-1.0, 0.0, 0.0])


def test_square_active_set_by_hand():
    # x0 = x1 + 2 x1^2 rises on [0, 1]: the optimum is x1 = 1 (its upper bound), x0 = 3.
    # Stationarity c + J^T lam + lam_x = 0 with J = [[1, -1, -2], [0, -2 x1, 1]]: lam = (1, 2)
    # and the bound's multiplier 1 + 4 x1 = 5 (positive: the bound holds x1 from going up).
    kkt = _nlp(lambda x1, p: x1 ** 2)
    r = kkt.solve([2.0, 0.8, 0.7], [0.0], LBX, UBX, [0, 1, 0])
    assert r.accepted, r.reason
    assert r.x == pytest.approx([3.0, 1.0, 1.0], abs=1e-12)
    assert r.lam_g == pytest.approx([1.0, 2.0], abs=1e-10)
    assert r.lam_x == pytest.approx([0.0, 5.0, 0.0], abs=1e-10)
    assert 1 <= r.iterations <= 6


def test_interior_optimum_by_hand():
    # x2 = -x1^2 / 2 + p x1: x0 = x1 + 2 x2 = (1 + 2p) x1 - x1^2, the maximum inside the bounds
    # at x1 = 1/2 + p (x0 = x1^2), where the reduced Hessian of -x0 is 2.
    kkt = _nlp(lambda x1, p: -0.5 * x1 ** 2 + p * x1)
    for p, x1 in ((0.0, 0.5), (0.2, 0.7)):
        r = kkt.solve([0.0, 0.3, 0.0], [p], LBX, UBX, [0, 0, 0], nonbasic_order=(1,))
        assert r.accepted, r.reason
        assert r.x == pytest.approx([x1 ** 2, x1, -0.5 * x1 ** 2 + p * x1], abs=1e-9)
        assert r.lam_x == pytest.approx([0.0, 0.0, 0.0])     # no bound active
        # the multipliers: x0's row of the stationarity gives lam0 = 1, x2's lam1 = 2
        assert r.lam_g == pytest.approx([1.0, 2.0], abs=1e-8)


def test_wrong_guesses_are_rejected():
    interior = _nlp(lambda x1, p: -0.5 * x1 ** 2 + p * x1)
    # at the upper bound x1 = 1 the objective wants x1 lower: the bound's multiplier is
    # dx0/dx1 = 1 - 2 x1 = -1, the wrong sign for an upper bound
    r = interior.solve([0.0, 0.9, 0.0], [0.0], LBX, UBX, [0, 1, 0])
    assert not r.accepted and "multiplier" in r.reason
    assert r.lam_x[1] == pytest.approx(-1.0, abs=1e-9)
    # minimising x0 instead: its stationary point x1 = 1/2 is a maximum of -x0, the reduced
    # Hessian negative
    x, p = ca.MX.sym("x", 3), ca.MX.sym("p", 1)
    g = ca.vertcat(x[0] - x[1] - 2.0 * x[2], x[2] + 0.5 * x[1] ** 2)
    saddle = NewtonKKT(x, p, g, [1.0, 0.0, 0.0])
    r = saddle.solve([0.0, 0.3, 0.0], [0.0], LBX, UBX, [0, 0, 0], nonbasic_order=(1,))
    assert not r.accepted and "Hessian" in r.reason
    assert r.x[1] == pytest.approx(0.5, abs=1e-9)       # it did find the stationary point
    # x0 = x1 + 2 x1^2 guessed interior: its stationary point x1 = -1/4 is beyond x1 >= 0
    square = _nlp(lambda x1, p: x1 ** 2)
    r = square.solve([2.0, 0.8, 0.7], [0.0], LBX, UBX, [0, 0, 0], nonbasic_order=(1,))
    assert not r.accepted
    assert square.counts == {"tried": 1, "accepted": 0, "steps": r.iterations}


def test_a_balance_that_is_not_a_number_is_rejected():
    # CasADi's mmax passes over a NaN: a balance of NaN (0 * log of a negative, where p = 0)
    # read as converged, and the point was accepted, even one that solves nothing (x1 = 7,
    # not 2). The reviewer's case.
    x, p = ca.MX.sym("x", 3), ca.MX.sym("p", 1)
    g = ca.vertcat(x[0] - 1.0, x[1] - 2.0 + p[0] * ca.log(x[0] - 5.0))
    kkt = NewtonKKT(x, p, g, c=[0.0, 0.0, -1.0])
    for start in ([1.0, 2.0, 3.0], [1.0, 7.0, 3.0]):
        r = kkt.solve(start, [0.0], [-10, -10, -10], [10, 10, 3], [0, 0, 1])
        assert not r.accepted and r.reason == "not finite"


def test_active_set():
    assert list(active_set([1.0, 0.5, 0.0, 1e-9], [0.0] * 4, [1.0] * 4)) == [1, 0, -1, -1]


def test_vpp_falls_back_to_sqp_on_a_wrong_guess(vpp):
    # The default boat at 10 kn, 60 deg sails with the crew on the rail (crew = 1): guessed
    # in (crew = 0, its lower bound), Newton converges with the crew held in, the bound's
    # multiplier says the boat wants it out, and the point is SQP's.
    from carene.sim.vpp import KNOT, VPP

    tws, twa = 10.0 * KNOT, np.radians(60.0)
    sqp = VPP(vpp.boat, vpp.hull, newton=False)
    x = sqp.point(10.0 * KNOT, 60.0)["_x"]
    assert abs(x[6] - 1.0) < 1e-9
    wrong = x.copy()
    wrong[6] = 0.0
    before = vpp.newton_counts
    xw, okw, status, _ = vpp._warm(tws, twa, x, wrong)
    assert okw and status.startswith("SQP") and np.abs(xw - x).max() < 1e-6
    assert vpp.newton_counts["tried"] == before["tried"] + 1
    assert vpp.newton_counts["accepted"] == before["accepted"]
    assert "multiplier" in vpp._kkt.last_reason
    # from the right guess, Newton's answer is SQP's
    xr, okr, status, _ = vpp._warm(tws, twa, x, x)
    assert okr and status == "Newton-KKT: converged" and np.abs(xr - x).max() < 1e-6


def test_vpp_balances_jacobian_is_casadis_to_the_bit(vpp):
    # The balances' Jacobian as one SX graph (the hull's derivative splines call nodes), the
    # Newton path's and, given to CasADi, the solvers', against CasADi's Jacobian of the
    # balances' plain MX graph, at points across the box (both sail sets): the same numbers,
    # bit for bit, and the same balances.
    from carene.sim.vpp import _balances_with_jacobian, _hull_inputs

    rng = np.random.default_rng(3)
    lo, hi = np.array(vpp.lbx), np.array(vpp.ubx)
    for v in (vpp, vpp.for_sails("main+spinnaker")):
        x, p = ca.MX.sym("x", 8), ca.MX.sym("p", 2)
        g = v._balances(x, p, v.hull.function(_hull_inputs(x)))
        reference = ca.Function("gj", [x, p], [g, ca.jacobian(g, x), ca.jacobian(g, p)])
        fast, given = _balances_with_jacobian(v._balances, v.hull)
        solver = ca.Function("nlp_jac", [v._nlp["x"], v._nlp["p"]],
                             [v._nlp["g"], ca.jacobian(v._nlp["g"], v._nlp["x"])])
        for _ in range(6):
            xs = lo + rng.uniform(0.05, 0.95, lo.size) * (hi - lo)
            ps = [rng.uniform(2.0, 10.0), np.radians(rng.uniform(30.0, 180.0))]
            ref, got, nlp = reference(xs, ps), fast(xs, ps), solver(xs, ps)
            jx, jp = given(xs, ps, ref[0])
            for a, b in ((got[0], ref[0]), (got[1], ref[1]), (nlp[0], ref[0]), (nlp[1], ref[1]),
                         (jx, ref[1]), (jp, ref[2])):
                assert np.array_equal(np.array(a), np.array(b))
            assert np.abs(np.array(got[1])).max() > 0.0
    # the hull table's derivative splines called directly, not its function's Jacobian
    assert sorted(fast.get_function()) == sorted(
        [f"hull_{t}table{d}" for t in ("", "trim_") for d in ("", "_d0", "_d1", "_d2", "_d3")])


def test_balances_jacobian_of_a_table_without_its_splines(vpp):
    # A hull table known only by its function (no spline parts): its Jacobian is the
    # function's own, one call; the same numbers, to the bit, as CasADi's of the MX graph.
    from carene.sim.vpp import HullTable, _balances_with_jacobian, _hull_inputs

    plain = HullTable(vpp.hull.function, vpp.hull.box)
    fast, given = _balances_with_jacobian(vpp._balances, plain)
    assert fast.get_function() == ["hull_hull", "jac_hull_hull"]
    x, p = ca.MX.sym("x", 8), ca.MX.sym("p", 2)
    g = vpp._balances(x, p, vpp.hull.function(_hull_inputs(x)))
    reference = ca.Function("gj", [x, p], [g, ca.jacobian(g, x)])
    xs = np.array([3.0, 12.0, 3.0, 1.0, 0.9, 0.8, 1.0, -0.5])
    ps = [5.0, np.radians(50.0)]
    for a, b in zip(fast(xs, ps), reference(xs, ps)):
        assert np.array_equal(np.array(a), np.array(b))
