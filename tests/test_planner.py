"""The planner's choices and the facts it must state, checked by counting."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from carene.doe.factors import Factor
from carene.doe.planner import BudgetError, make_plan
from carene.doe.properties import gwlp, is_uniform, strength


def factors(levels):
    return [Factor(f"f{i}", tuple(float(x) for x in range(s))) for i, s in enumerate(levels)]


def test_full_factorial_when_it_fits():
    p = make_plan(factors((3, 2, 2)), 20, order=2)
    assert p.kind == "full factorial" and p.runs == 12
    assert len({tuple(r) for r in p.codes}) == 12
    assert all(a.clear for a in p.diagnostics.aliases)


def test_paper_budget_plan(paper_plan):
    d = paper_plan.diagnostics
    assert paper_plan.runs == 128 and paper_plan.orthogonal
    assert d.strength == 3 == strength(paper_plan.codes, paper_plan.levels)
    assert d.balance == ((32,) * 4, (32,) * 4, (32,) * 4, (32,) * 4, (64, 64))
    assert any("strength 4 needs a multiple of 256" in r for r in paper_plan.reasons)
    # Every order-3 table is an average over equally filled cells (strength 3)...
    assert all(a.averaged for a in d.aliases)
    # ...but in a fraction the order-3 tables are aliased: the diagnostics say with what.
    assert all(a.aliases for a in d.aliases if len(a.term) == 3)
    assert d.d_efficiency_main == pytest.approx(1.0)


def test_default_campaign_plan_estimates_the_smooth_order_3_model(default_plan):
    """512 configurations for the order-3 model with quadratic order-3 tables: 191
    parameters (counted by hand for 9 speeds, three 4-level attitudes and 2 displacements:
    1 + 18 main + 116 order 2 + 4·8 + 6·4 order 3), every one estimable, and the D-optimal
    plan kept because it predicts better than the best orthogonal candidate."""
    from carene.doe.optimal import i_criterion
    from carene.doe.properties import model_matrix

    d = default_plan.diagnostics
    assert default_plan.runs == 512 and d.order == 3 and d.order3_degree == 2
    assert d.parameters == 1 + 18 + 116 + 4 * 8 + 6 * 4 == 191 and d.estimable
    assert all(a.estimable for a in d.aliases)
    assert not default_plan.orthogonal and default_plan.kind == "D-optimal"
    assert any("predicts best" in r for r in default_plan.reasons)
    # The average prediction variance by its definition: the mean over every level
    # combination of x' (X'X)^-1 x, against the trace formula the planner uses.
    levels = default_plan.levels
    x, _ = model_matrix(default_plan.codes, levels, 3, 2)
    grid = np.indices(levels).reshape(len(levels), -1).T
    g, _ = model_matrix(grid, levels, 3, 2)
    direct = np.mean(np.einsum("ij,ij->i", g @ np.linalg.inv(x.T @ x), g))
    assert i_criterion(default_plan.codes, levels, 3, 2) == pytest.approx(direct, rel=1e-9)
    # The contrasts are orthonormal over the full factorial (W = I), so by Cauchy-Schwarz on
    # the eigenvalues of X'X, trace((X'X)^-1) >= p^2 / trace(X'X).
    np.testing.assert_allclose(g.T @ g / len(g), np.eye(191), atol=1e-9)
    assert direct >= 191**2 / np.trace(x.T @ x) - 1e-12


def test_128_runs_cannot_balance_a_three_level_factor():
    p = make_plan(factors((4, 4, 3, 4, 2)), 128, order=2)
    assert any("128 = 2^7" in r and "f2 (3 levels)" in r for r in p.reasons)
    assert p.runs % 3 == 0 and p.runs <= 128          # the plan it does give is balanced
    assert all(len(set(np.bincount(p.codes[:, j]))) == 1 for j in range(5))
    assert any("f2 at 4 levels" in a and "strength 3" in a for a in p.alternatives)
    assert any("raise the budget" in a for a in p.alternatives)


def test_four_cubed_two_squared_is_resolution_five_in_128():
    p = make_plan(factors((4, 4, 4, 2, 2)), 128, order=2)
    assert p.diagnostics.strength == 4
    np.testing.assert_allclose(p.diagnostics.gwlp, [1, 0, 0, 0, 0, 1])
    # Resolution V: every main effect and order-2 interaction estimable.
    assert all(a.estimable for a in p.diagnostics.aliases if len(a.term) <= 2)
    assert p.diagnostics.d_efficiency_order2 == pytest.approx(1.0)


def test_oa_64_for_five_four_level_factors():
    p = make_plan(factors((4,) * 5), 64, order=1)
    assert p.runs == 64 and p.diagnostics.strength == 3


def test_d_optimal_when_no_orthogonal_array_fits():
    p = make_plan(factors((3, 3, 2)), 14, order=1)
    assert p.kind == "D-optimal" and not p.orthogonal
    assert any("NOT orthogonal" in r for r in p.reasons)
    assert p.runs == 14
    assert 0 < p.diagnostics.d_efficiency_main < 1


def test_taguchi_array_serves_six_levels():
    p = make_plan(factors((6, 3, 3, 3)), 20, order=1)
    assert p.kind == "orthogonal array" and "L18" in p.description
    assert p.diagnostics.strength == 2


def test_budget_below_parameters_is_refused():
    with pytest.raises(BudgetError, match="below the 80 parameters"):
        make_plan(factors((4, 4, 4, 4, 2)), 64, order=2)


@settings(max_examples=25, deadline=None)
@given(levels=st.lists(st.sampled_from([2, 3, 4]), min_size=2, max_size=5),
       budget=st.integers(8, 96), seed=st.integers(0, 3))
def test_claimed_properties_hold_by_counting(levels, budget, seed):
    from carene.doe.properties import n_parameters

    if n_parameters(levels, 1) > budget:
        with pytest.raises(BudgetError):
            make_plan(factors(levels), budget, order=1, seed=seed)
        return
    p = make_plan(factors(levels), budget, order=1, seed=seed, alternatives=False)
    assert p.runs <= budget
    d = p.diagnostics
    t = d.strength
    n = len(levels)
    from itertools import combinations
    for cols in combinations(range(n), min(t, n)):
        assert is_uniform(p.codes, levels, cols)
    if t < n:
        assert not all(is_uniform(p.codes, levels, c) for c in combinations(range(n), t + 1))
    np.testing.assert_allclose(d.gwlp, gwlp(p.codes, levels))
    if p.orthogonal:
        assert t >= 2


def test_tank_friendly_alternative_for_the_paper_budget(paper_plan, default_campaign):
    """Two speeds per set-up: half the set-ups, still strength 3, one more word of length 4
    (the only GWLP that structure allows over GF(2)), and a shorter run sheet."""
    from dataclasses import replace

    from carene.doe.planner import _distinct_setups
    from carene.doe.schedule import schedule

    assert _distinct_setups(paper_plan.codes, 0) == 128
    text, codes = paper_plan.tank_friendly[0]
    levels = paper_plan.levels
    assert _distinct_setups(codes, 0) == 64 and strength(codes, levels) == 3
    np.testing.assert_allclose(gwlp(codes, levels), [1, 0, 0, 0, 2, 1])
    assert "2 speed levels per set-up" in text
    c = default_campaign
    base = schedule(paper_plan, c.tank, seed=1)
    alt = schedule(replace(paper_plan, codes=codes), c.tank, seed=1)
    assert alt.total_h < base.total_h and alt.changes["attitude"] < base.changes["attitude"]


def test_paper_plan_order2_model_is_not_estimable(paper_plan):
    """Issue 22: the paper's 4^4·2 plan in 128 runs has an order-2 model matrix of rank 77 of
    80, so its D-efficiency is 0 and the planner says which pairs are confounded (the six
    interactions of the 4-level factors, aliased two by two), whatever the run order; the
    D-optimal alternative's efficiency is stated."""
    from carene.doe.properties import d_efficiency, model_matrix

    d = paper_plan.diagnostics
    x, _ = model_matrix(paper_plan.codes, paper_plan.levels, 2)
    assert x.shape[1] == 80 and np.linalg.matrix_rank(x) == 77       # numpy's own rank test
    assert d.d_efficiency_order2 == 0.0
    assert d.rank == 77 and not d.estimable and not d.estimable_order2
    for seed in range(3):                    # not roundoff that moves with the run order
        rows = np.random.default_rng(seed).permutation(paper_plan.runs)
        assert d_efficiency(paper_plan.codes[rows], paper_plan.levels, 2) == 0.0
    pairs = {frozenset((t, u[0])) for t, u in d.order2_aliased}
    four = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    assert sorted(t for t, _ in d.order2_aliased) == four
    assert pairs == {frozenset({(0, 1), (2, 3)}), frozenset({(0, 2), (1, 3)}),
                     frozenset({(0, 3), (1, 2)})}
    # Each couple shares a contrast exactly: a column of one is a column of the other.
    a = model_matrix(paper_plan.codes, paper_plan.levels, 2)
    cols = {t: a[0][:, [j for j, o in enumerate(a[1]) if o == t]] for t in four}
    for t, (u,) in d.order2_aliased:
        assert np.linalg.norm(cols[t].T @ cols[u] / paper_plan.runs, 2) == pytest.approx(1.0)
    text = next(r for r in paper_plan.reasons if "not estimable" in r)
    assert "rank 77 of its 80 parameters" in text and "speed×heel with trim×leeway" in text
    alt = next(a for a in paper_plan.alternatives if "D-optimal" in a)
    eff = float(alt.split("D-efficiency ")[1].split(")")[0])
    assert 0.5 < eff <= 1.0


def test_estimable_model_keeps_its_d_efficiency():
    """A full-rank plan: D-efficiency by the determinant, and an exact value where the plan
    is orthogonal for the model (a regular 2^(5-1) of resolution V estimates the order-2 model
    with X'X = N I, so D = 1)."""
    from carene.doe.properties import d_efficiency, model_rank

    p = make_plan(factors((2,) * 5), 16, order=2)
    assert model_rank(p.codes, p.levels, 2) == (16, 16)
    assert p.diagnostics.estimable_order2 and not p.diagnostics.order2_aliased
    assert d_efficiency(p.codes, p.levels, 2) == pytest.approx(1.0)
    # Drop one run: still full rank for the main effects, D below 1 and above 0.
    assert 0 < d_efficiency(p.codes[1:], p.levels, 1) < 1
    # Drop a run for the order-2 model: 15 runs for 16 parameters, not estimable.
    assert d_efficiency(p.codes[1:], p.levels, 2) == 0.0


def test_two_to_the_nine_in_128_is_stopped_by_raos_bound():
    """Issue 22: 2^9 in 128 runs tops out at strength 5, and the reason is Rao's bound (for
    t = 6 = 2u, the parameters of the order-3 model: 1 + 9 + 36 + 84 = 130 > 128; Rao 1947,
    Hedayat, Sloane & Stufken 1999, thm. 9.4), not divisibility (128 is a multiple of 2^6)."""
    from math import comb

    from carene.doe.properties import rao_bound

    assert rao_bound((2,) * 9, 6) == sum(comb(9, i) for i in range(4)) == 130
    assert 128 % 2**6 == 0
    p = make_plan(factors((2,) * 9), 128, order=2)
    assert p.diagnostics.strength == 5
    text = next(r for r in p.reasons if "strength 6" in r)
    assert "Rao's bound" in text and "130 runs" in text
    assert "multiple of 64" not in text


def _max_factors(n_runs, t, s=2, k_cap=12):
    """Largest k with an OA(n_runs, s^k, t), by OApackage's complete enumeration of the
    non-isomorphic arrays column by column (an independent implementation)."""
    import oapackage

    ad = oapackage.arraydata_t(s, n_runs, t, k_cap)
    arrays, k = [ad.create_root()], t
    for cols in range(t + 1, k_cap + 1):
        arrays = oapackage.extend_arraylist(arrays, ad)
        if not arrays:
            break
        k = cols
    return k


@pytest.mark.filterwarnings("ignore:arraydata_t")
def test_known_non_existence_by_enumeration():
    """Each entry of MAX_FACTORS against a complete enumeration, and each one a result
    beyond divisibility and Rao's bound (which allow one factor more)."""
    from carene.doe.properties import MAX_FACTORS, rao_bound

    for (s, n_runs, t), k_max in MAX_FACTORS.items():
        assert _max_factors(n_runs, t, s) == k_max, (s, n_runs, t)
        assert n_runs % s**t == 0 and rao_bound((s,) * (k_max + 1), t) <= n_runs


def test_two_to_the_seven_in_32_says_no_strength_4_array_exists():
    """Issue 22: divisibility and Rao's bound (29 <= 32) allow strength 4 for 2^7 in 32
    runs, but no OA(32, 2^7, 4) exists (the enumeration above stops at 6 factors): the
    planner says so instead of 'none of the candidates reaches it'."""
    p = make_plan(factors((2,) * 7), 32, order=1)
    assert p.diagnostics.strength == 3
    text = next(r for r in p.reasons if "strength 4" in r)
    assert "no OA(32, 2^7, 4) exists" in text
    assert "none of the candidates reaches it" not in text


def test_planner_cites_the_catalogue_minimum_aberration():
    """2^7 in 32 runs: the plan's pattern is the published minimum-aberration 2^(7-2)'s
    (Chen, Sun & Wu 1993: F = ABCD, G = ABDE; A4 = 1, A5 = 2)."""
    p = make_plan(factors((2,) * 7), 32, order=1)
    np.testing.assert_allclose(p.diagnostics.gwlp, [1, 0, 0, 0, 1, 2, 0, 0])
    text = next(r for r in p.reasons if "catalogue" in r)
    assert text.startswith("its word-length pattern is that of the minimum-aberration 2^(7-2)")
    assert "F = ABCD, G = ABDE" in text


@pytest.mark.parametrize("levels, runs, order, seed, degree", [
    ((3, 3, 2), 14, 1, 0, None),        # the test above's plan
    ((3, 4), 8, 1, 0, None),            # symmetric: many candidates tie
    ((2, 2, 2, 2, 3), 8, 1, 3, None),
    ((3, 4, 3), 26, 1, 0, None),
    ((2, 5, 3), 8, 1, 1, None),         # saturated: the design is singular at first
    ((4, 2), 9, 2, 1, None),            # fewer candidates than runs: repeats
    ((5, 3, 2), 11, 1, 3, None),        # a swap of leverage 1 (removal singular)
    ((2, 3, 3, 4), 40, 2, 0, None),
    ((3, 4, 4), 53, 3, 3, 2),           # smooth order-3 tables
    ((2, 2, 3), 16, 3, 4, 1),
    ((4, 3, 3), 60, 3, 2, 1),
])
def test_fast_exchange_equals_the_plain_exchange(levels, runs, order, seed, degree):
    """The block exchange (gains of many points in one product, Sherman–Morrison updates)
    makes the plain exchange's decisions (:func:`carene.doe.optimal.d_optimal_plain`, one
    point at a time, its inverse taken afresh at each point or updated), ties included. Before the ties were broken by the
    candidate's index, several of these plans changed with the BLAS kernel's rounding
    (OPENBLAS_CORETYPE=SANDYBRIDGE against the default, 5 of 6 small cases)."""
    from carene.doe.optimal import d_optimal, d_optimal_plain

    fast = d_optimal(levels, runs, order, seed=seed, order3_degree=degree)
    for afresh in (True, False):     # the inverse afresh at every point, or updated
        np.testing.assert_array_equal(fast, d_optimal_plain(levels, runs, order, seed=seed,
                                                            order3_degree=degree,
                                                            afresh=afresh))


def test_fast_exchange_with_many_swaps_a_pass_equals_the_plain_exchange():
    """A pass with many swaps: the rank-one terms of ``M^-1`` added into it several times
    (every ``_FLUSH`` swaps: 13 times in this search) and the block's rows brought up to date after each
    swap; the plain exchange's plan, whose inverse is updated after every swap."""
    from carene.doe import optimal

    levels, runs = (4, 4, 3, 2), 120
    fast = optimal.d_optimal(levels, runs, 3, seed=7, order3_degree=1)
    np.testing.assert_array_equal(fast, optimal.d_optimal_plain(levels, runs, 3, seed=7,
                                                                order3_degree=1))


@pytest.mark.parametrize("levels, runs, order, seed", [
    ((4, 4, 5), 44, 2, 758), ((2, 5, 5), 52, 3, 81), ((5, 4, 2), 29, 2, 346)])
def test_a_singular_design_is_never_returned(levels, runs, order, seed):
    """A saturated budget where every restart ends on a design held by the ridge alone: its
    determinant's sign came out positive by rounding and the plan was returned, rank 43 of
    44 (the review found 12 such in 47 000 random cases). Each exchange now keeps only a
    design whose information matrix is regular, and says when it found none."""
    from carene.doe.optimal import d_optimal, d_optimal_plain
    from carene.doe.properties import model_matrix

    for make in (d_optimal, d_optimal_plain):
        try:
            plan = make(levels, runs, order, seed=seed)
        except ValueError as e:
            assert "no non-singular design" in str(e)
            continue
        x, _ = model_matrix(plan, levels, order, None)
        assert np.linalg.matrix_rank(x) == x.shape[1]


def test_default_campaign_plan_unchanged_by_the_faster_exchange(default_plan):
    """The default campaign's D-optimal plan, the same as before the exchange was made faster:
    the SHA-256 of its level codes (int64, C order) as computed by the point-by-point
    exchange of commit 73e15ee (``hashlib.sha256(d_optimal((9, 4, 4, 4, 2), 512, 3, seed=1,
    order3_degree=2).tobytes())``), the same with OPENBLAS_CORETYPE=SANDYBRIDGE."""
    import hashlib

    codes = np.ascontiguousarray(default_plan.codes, dtype=np.int64)
    assert hashlib.sha256(codes.tobytes()).hexdigest() == (
        "6a658777a359872cb6eb13ed62addc688d685ba3aadb60c5166cb543727cb780")


def test_a_plan_asked_again_is_the_same_and_its_own():
    """The exchange's plans are kept for the process: asked again, the same plan as a fresh
    search, and a copy (changing one leaves the next untouched)."""
    from carene.doe import optimal

    args = ((3, 4, 3), 26, 1)
    first = optimal.d_optimal(*args, seed=2)
    first[:] = -1
    again = optimal.d_optimal(*args, seed=2)
    optimal._d_optimal.cache_clear()
    fresh = optimal.d_optimal(*args, seed=2)
    np.testing.assert_array_equal(again, fresh)
    assert again.min() >= 0 and again is not fresh


def test_a_saturated_plan_says_it_leaves_no_margin(tmp_path, cli):
    """A budget of as many runs as parameters plans without a word, and its fit is refused
    once the tank flags a run (the newcomer): the plan's reasons say so."""
    import json
    from pathlib import Path

    example = Path(__file__).resolve().parent.parent / "data" / "campaign_heel_leeway.toml"
    camp = tmp_path / "c.toml"
    camp.write_text(example.read_text().replace("runs = 45 ", "runs = 29 "))
    code, out, err = cli("plan", camp, "--out", tmp_path / "p.csv", "--json")
    assert code == 0, err
    d = json.loads(out)
    text = json.dumps(d)
    assert "29 configurations for 29 parameters leave no residual degrees of freedom" in text
    code, out, err = cli("plan", example, "--out", tmp_path / "q.csv", "--json")
    assert "residual degree" not in out                    # 45 for 29: a margin
