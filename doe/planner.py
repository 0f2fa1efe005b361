"""Choose the best plan for a set of factors and a run budget, and say why.

Candidates, each checked by counting (:mod:`carene.doe.properties`):

1. the full factorial, when it fits the budget (nothing is aliased);
2. regular fractions of prime-power levels from generator matrices over GF(p), with
   pseudo-factors for 4- and 8-level factors, minimum aberration by search
   (:mod:`carene.doe.fractions`); factors of different primes are crossed (the product of
   orthogonal arrays keeps the smaller strength);
3. pydoe's Taguchi arrays (:mod:`carene.doe.known`), with their columns assigned for minimum
   aberration, for levels such as 6 or mixed 2/3 that regular fractions do not reach;
4. when no orthogonal array fits, a D-optimal plan from the full factorial candidates
   (:mod:`carene.doe.optimal`), labelled as not orthogonal.

The best orthogonal candidate is the one with the lexicographically smallest generalised
word-length pattern (hence the highest strength, then the least aliasing: minimum aberration
in the sense of Xu & Wu 2001), the fewer runs breaking ties. The budget must hold at least the
parameters of the model of the asked order.

What the planner says about its plan is theory that holds, or says it is not settled: why no
higher strength fits is the first result that excludes it
(:func:`carene.doe.properties.strength_obstacle`: divisibility, Rao's bound, enumerated
non-existence), a two-level plan's word-length pattern is compared with the published
minimum-aberration design (:data:`carene.doe.fractions.MA_CATALOGUE`), and a model the plan
cannot estimate is said so, with its confounded terms, by a rank test.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from itertools import product as iproduct
from math import prod

import numpy as np

from .factors import Factor
from .fractions import best_fraction, catalogue_design, prime_power
from .known import best_columns, serving_arrays
from .optimal import d_optimal, i_criterion, one_blas_thread
from .properties import (
    AliasEntry,
    alias_structure,
    balance,
    d_efficiency,
    gwlp,
    matrix_rank,
    model_matrix,
    model_rank,
    n_parameters,
    strength,
    strength_obstacle,
)

__all__ = ["Candidate", "Diagnostics", "Plan", "diagnose", "candidates", "make_plan",
           "Augmentation", "augment_plan", "split_plot_plan",
           "BudgetError"]


class BudgetError(ValueError):
    """The budget cannot hold the asked model."""


@dataclass(frozen=True)
class Candidate:
    """A plan the planner considered."""

    kind: str
    description: str
    codes: np.ndarray = field(repr=False)
    pattern: np.ndarray = field(repr=False)
    strength: int
    orthogonal: bool = True

    @property
    def runs(self) -> int:
        return int(self.codes.shape[0])

    def key(self):
        return (tuple(np.round(self.pattern[1:], 9)), self.runs)


@dataclass(frozen=True)
class Diagnostics:
    """Properties of a plan, every one obtained by counting or from its model matrix.

    ``d_efficiency_main`` and ``d_efficiency_order2`` are 0 exactly when that model is not
    estimable (``estimable_main``, ``estimable_order2``: its model matrix has full column
    rank by :func:`carene.doe.properties.matrix_rank`); ``order2_aliased`` then lists the
    terms of the order-2 model that are not estimable, each with the terms of order <= 2 it
    is confounded with.
    """

    runs: int
    balance: tuple[tuple[int, ...], ...]
    strength: int
    gwlp: tuple[float, ...]
    order: int
    parameters: int
    d_efficiency_main: float
    d_efficiency_order2: float
    aliases: tuple[AliasEntry, ...]
    order3_degree: int | None = None
    rank: int = 0
    estimable_main: bool = True
    estimable_order2: bool = True
    order2_aliased: tuple = ()

    @property
    def estimable(self) -> bool:
        """The whole model of the asked order (smooth order-3 tables if asked) is estimable."""
        return self.rank == self.parameters


def _order2_aliased(codes, levels, order, order3_degree, aliases):
    """Terms of the order-2 model not estimable in it, each with the terms of order <= 2 it
    shares a contrast with (correlation 1), or failing that every such term it is correlated
    with."""
    if order != 2:
        aliases = alias_structure(codes, levels, 2, max_order=2)
    out = []
    for a in aliases:
        if len(a.term) > 2 or a.estimable:
            continue
        low = [(u, r) for u, r in a.aliases if len(u) <= 2]
        full = tuple(u for u, r in low if r >= 1.0 - 1e-6)
        out.append((a.term, full or tuple(u for u, _ in low)))
    return tuple(out)


def diagnose(codes, levels, order: int, order3_degree: int | None = None) -> Diagnostics:
    """Every diagnostic the planner prints, for any design (ours or someone else's)."""
    levels = tuple(levels)
    n = len(levels)
    x, _ = model_matrix(np.unique(np.asarray(codes), axis=0), levels, order, order3_degree)
    aliases = tuple(alias_structure(codes, levels, order, max_order=min(3, n),
                                    order3_degree=order3_degree))
    rank_main, p_main = model_rank(codes, levels, 1)
    if n >= 2:
        rank_2, p_2 = model_rank(codes, levels, 2)
        estimable_2 = rank_2 == p_2
        d2 = d_efficiency(codes, levels, 2)
        aliased = () if estimable_2 else _order2_aliased(codes, levels, order, order3_degree,
                                                         aliases)
    else:
        estimable_2, d2, aliased = True, float("nan"), ()
    return Diagnostics(
        runs=int(np.asarray(codes).shape[0]),
        balance=tuple(tuple(int(c) for c in b) for b in balance(codes, levels)),
        strength=strength(codes, levels),
        gwlp=tuple(float(x) for x in gwlp(codes, levels)),
        order=order,
        parameters=n_parameters(levels, order, order3_degree),
        d_efficiency_main=d_efficiency(codes, levels, 1),
        d_efficiency_order2=d2,
        aliases=aliases,
        order3_degree=order3_degree,
        rank=matrix_rank(x),
        estimable_main=rank_main == p_main,
        estimable_order2=estimable_2,
        order2_aliased=aliased,
    )


def _product(parts: list[np.ndarray]) -> np.ndarray:
    """Cross designs on disjoint factor sets: every run of one with every run of the others."""
    out = parts[0]
    for part in parts[1:]:
        out = np.hstack([np.repeat(out, part.shape[0], axis=0), np.tile(part, (out.shape[0], 1))])
    return out


@lru_cache(maxsize=512)
def _fraction(groups: tuple[int, ...], p: int, k: int, seed: int, easy: int | None):
    return best_fraction(groups, p, k, seed=seed, easy=easy)


def _regular_candidates(levels: tuple[int, ...], budget: int, seed: int,
                        easy: int | None = None) -> list[Candidate]:
    pp = [prime_power(s) for s in levels]
    if any(x is None for x in pp):
        return []
    primes = sorted({p for p, _ in pp})
    members = {p: [i for i, (q, _) in enumerate(pp) if q == p] for p in primes}
    groups = {p: tuple(pp[i][1] for i in members[p]) for p in primes}
    ranges = {p: range(max(groups[p]), sum(groups[p]) + 1) for p in primes}
    order = [i for p in primes for i in members[p]]
    back = np.argsort(order)
    out = []
    for ks in iproduct(*(ranges[p] for p in primes)):
        runs = prod(p**k for p, k in zip(primes, ks))
        if runs > budget:
            continue
        parts, descr = [], []
        for p, k in zip(primes, ks):
            local_easy = members[p].index(easy) if easy in members[p] else None
            frac = _fraction(groups[p], p, k, seed, local_easy)
            if frac is None:
                break
            parts.append(frac.codes())
            lv = "·".join(f"{levels[i]}" for i in members[p])
            n_c = sum(groups[p])
            if k == n_c:
                descr.append(f"full factorial of ({lv}) in {p}^{k} runs")
            else:
                pseudo = " by pseudo-factors" if max(groups[p]) > 1 else ""
                descr.append(f"regular {p}^({n_c}-{n_c - k}) fraction of ({lv}) from a "
                             f"{k}x{n_c} generator over GF({p}){pseudo}")
        else:
            codes = _product(parts)[:, back]
            pattern = gwlp(codes, levels)
            t = strength(codes, levels)
            if t >= 1:
                out.append(Candidate("regular fraction", "; crossed with ".join(descr),
                                     codes, pattern, t, orthogonal=t >= 2))
    return out


def _known_candidates(levels: tuple[int, ...], budget: int) -> list[Candidate]:
    out = []
    for arr in serving_arrays(levels, budget):
        found = best_columns(arr, levels)
        if found is None:
            continue
        cols, pattern = found
        codes = arr.codes[:, cols]
        t = strength(codes, levels)
        if t >= 2:
            out.append(Candidate("orthogonal array", f"pydoe {arr.name}, columns {cols}",
                                 codes, pattern, t))
    return out


def _full_factorial(levels: tuple[int, ...]) -> np.ndarray:
    grids = np.meshgrid(*[np.arange(s) for s in levels], indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def candidates(levels, budget: int, seed: int = 0, easy: int | None = None) -> list[Candidate]:
    """Every orthogonal candidate within ``budget`` runs, best first (``easy``: see make_plan)."""
    levels = tuple(int(s) for s in levels)
    out: list[Candidate] = []
    if prod(levels) <= budget:
        codes = _full_factorial(levels)
        out.append(Candidate("full factorial", f"full factorial {'×'.join(map(str, levels))}",
                             codes, gwlp(codes, levels), len(levels)))
    else:
        out += [c for c in _regular_candidates(levels, budget, seed, easy) if c.orthogonal]
        out += _known_candidates(levels, budget)
    out.sort(key=Candidate.key)
    return out


@dataclass(frozen=True)
class Plan:
    """A test plan: the distinct configurations to run, and why this plan was chosen.

    Attributes
    ----------
    factors : tuple of Factor
    codes : numpy.ndarray
        Level indices, one row per configuration.
    kind : str
        ``"full factorial"``, ``"regular fraction"``, ``"orthogonal array"`` or
        ``"D-optimal"``.
    description : str
        How it was built.
    orthogonal : bool
    reasons : tuple of str
        Why it is the best within the budget, and the facts the planner knows about it.
    alternatives : tuple of str
        Honest alternatives, where the budget breaks balance.
    considered : int
        Number of candidate plans compared.
    diagnostics : Diagnostics
    """

    factors: tuple[Factor, ...]
    codes: np.ndarray = field(repr=False)
    kind: str
    description: str
    orthogonal: bool
    reasons: tuple[str, ...]
    alternatives: tuple[str, ...]
    considered: int
    diagnostics: Diagnostics = field(repr=False)
    tank_friendly: tuple = field(default=(), repr=False)

    @property
    def levels(self) -> tuple[int, ...]:
        return tuple(f.n_levels for f in self.factors)

    @property
    def runs(self) -> int:
        return int(self.codes.shape[0])

    def values(self) -> dict[str, np.ndarray]:
        """Engineering values per factor column, one entry per configuration."""
        return {f.column: f.values(self.codes[:, i]) for i, f in enumerate(self.factors)}

    @property
    def design(self):
        """The configurations as a table (one row each, factor columns in their units)."""
        import pandas as pd

        return pd.DataFrame(self.values())

    def summary(self) -> str:
        """Plain-text summary: the kind, its diagnostics, why it was chosen."""
        d = self.diagnostics
        lines = [f"{self.kind}{'' if self.orthogonal else ' (NOT orthogonal)'}: "
                 f"{self.description}",
                 f"configurations {d.runs}, strength {d.strength}, GWLP (A1..) "
                 + ", ".join(f"{x:g}" for x in d.gwlp[1:]),
                 f"order-{d.order} model: {d.parameters} parameters, rank {d.rank}"]
        lines += [f"  - {r}" for r in self.reasons]
        if self.alternatives:
            lines.append("alternatives:")
            lines += [f"  - {a}" for a in self.alternatives]
        return "\n".join(lines)

    def summary_dict(self, sheet=None) -> dict:
        """The plan and its diagnostics (and ``sheet``'s times) as plain data, what
        ``carene plan --json`` prints (:func:`carene.doe.planning.plan_summary`)."""
        from .planning import plan_summary

        return plan_summary(self, sheet)

    def _repr_html_(self) -> str:
        import html

        return f"<pre>{html.escape(self.summary())}</pre>"


def _balance_facts(factors, budget: int) -> list[str]:
    facts = []
    bad = [f for f in factors if budget % f.n_levels]
    if bad:
        what = ", ".join(f"{f.name} ({f.n_levels} levels)" for f in bad)
        base = f"{budget} runs"
        two = budget & (budget - 1) == 0
        if two:
            base = f"{budget} = 2^{budget.bit_length() - 1}, so only 2-, 4-, 8-, ...-level factors can be balanced"
        facts.append(f"{base}: {what} cannot be balanced in {budget} runs, which breaks orthogonality")
    return facts


def _distinct_setups(codes: np.ndarray, easy: int) -> int:
    rest = np.delete(codes, easy, axis=1)
    return len(np.unique(rest, axis=0))


def arrange_for_tank(codes: np.ndarray, levels: tuple[int, ...], easy: int = 0) -> np.ndarray:
    """Permute columns among factors of equal level count (the GWLP and strength do not change)
    so that the cheap factor ``easy`` varies within as few set-ups of the others as possible.

    In a tank the set-ups (attitude, ballast) cost far more than a new carriage speed; a
    fraction where each set-up holds several speeds lets the crew sweep them in one set-up.
    """
    from itertools import permutations

    same = [j for j, s in enumerate(levels) if s == levels[easy]]
    best, best_n = codes, _distinct_setups(codes, easy)
    if len(same) > 6:
        return codes
    for perm in permutations(same):
        c = codes.copy()
        c[:, same] = codes[:, list(perm)]
        n = _distinct_setups(c, easy)
        if n < best_n:
            best, best_n = c, n
    return best


@one_blas_thread()
def make_plan(factors, budget: int, order: int = 2, seed: int = 0, alternatives: bool = True,
              easy: int | None = 0, order3_degree: int | None = None) -> Plan:
    """The best plan for ``factors`` within ``budget`` configurations.

    ``easy`` is the index of the factor that is cheap to change (the carriage speed): among
    equally good assignments of the design's columns, the one with the fewest set-ups of the
    other factors is kept (:func:`arrange_for_tank`). None keeps the design as found.
    ``order3_degree`` asks for the smooth order-3 model (order-3 tables polynomial of that
    degree along each factor, :func:`carene.doe.properties.term_contrasts`): fewer
    parameters, and the plan's estimability is judged for that model.

    Raises
    ------
    BudgetError
        When the budget is below the number of parameters of the order-``order`` model.
    """
    factors = tuple(factors)
    levels = tuple(f.n_levels for f in factors)
    if order < 1 or order > 3:
        raise ValueError(f"order must be 1, 2 or 3, got {order}")
    order = min(order, len(factors))
    if order < 3:
        order3_degree = None
    p = n_parameters(levels, order, order3_degree)
    model = f"order-{order}" + (f" (order-3 tables of degree {order3_degree})"
                                if order3_degree else "")
    if budget < p:
        raise BudgetError(f"a budget of {budget} runs is below the {p} parameters of the "
                          f"{model} model; raise the budget to at least {p} or lower the order")
    full = prod(levels)
    reasons = []
    alts = []
    cands = candidates(levels, budget, seed, easy)
    if cands:
        best = cands[0]
        if best.kind == "full factorial":
            reasons.append(f"the full factorial ({full} runs) fits the budget of {budget}: "
                           "every effect and interaction is estimable and none is aliased")
        else:
            reasons.append(f"the full factorial needs {full} runs, over the budget of {budget}")
            reasons.append(f"best of {len(cands)} orthogonal candidates by minimum aberration "
                           f"(lexicographically smallest generalised word-length pattern): "
                           f"{best.description}")
            reasons.append(f"strength {best.strength}: every projection on {best.strength} "
                           f"factors holds each level combination equally often")
            nxt = best.strength + 1
            if nxt <= len(levels):
                why = strength_obstacle(levels, budget, nxt, [f.name for f in factors])
                if why is not None:
                    reasons.append(f"strength {best.strength} is the most {budget} runs allow: "
                                   f"strength {nxt} {why}")
                else:
                    reasons.append(f"divisibility, Rao's bound and the non-existence results "
                                   f"known here allow strength {nxt} in {budget} runs, but none "
                                   "of the candidates reaches it (whether such an array exists "
                                   "is not settled here)")
            fact = _catalogue_fact(levels, best)
            if fact:
                reasons.append(fact)
        reasons += _balance_facts(factors, budget)
        if len(cands) > 1 and cands[1].runs != best.runs:
            reasons.append(f"runner-up: {cands[1].description} ({cands[1].runs} runs, "
                           f"strength {cands[1].strength})")
        codes, kind, descr, ortho = best.codes, best.kind, best.description, True
        considered = len(cands)
        if order3_degree and best.kind != "full factorial":
            # The smooth order-3 tables come from least squares on any plan, so an orthogonal
            # array buys no averages here: keep whichever plan predicts the untested
            # configurations best (least average prediction variance over the full grid).
            dopt = d_optimal(levels, budget, order, seed=seed, order3_degree=order3_degree)
            v_orth = i_criterion(best.codes, levels, order, order3_degree)
            v_dopt = i_criterion(dopt, levels, order, order3_degree)
            considered += 1
            if v_dopt < v_orth:
                codes, kind, ortho = dopt, "D-optimal", False
                descr = (f"D-optimal {budget}-run plan for the {model} model by Fedorov "
                         f"exchange over {min(full, 20000)} candidates")
                reasons = [f"the {model} model is fitted by least squares on any plan, so an "
                           "orthogonal array buys no averages: the plan kept is the one that "
                           "predicts best", f"{descr}: average prediction variance over every "
                           f"level combination {v_dopt:.3f} σ², against "
                           + (f"{v_orth:.3f} σ² for the best orthogonal candidate "
                              f"({best.description}, {best.runs} runs)" if np.isfinite(v_orth)
                              # a singular information matrix: an infinite variance
                              else f"the best orthogonal candidate ({best.description}, "
                              f"{best.runs} runs), which cannot estimate the model")
                           + "; it is NOT orthogonal"]
                n_distinct = len(np.unique(dopt, axis=0))
                if n_distinct < budget:
                    reasons.append(f"{n_distinct} distinct configurations, {budget - n_distinct} "
                                   "of them tested twice (repeats measure the pure error)")
                reasons += _balance_facts(factors, budget)
            else:
                reasons.append(f"average prediction variance of the {model} model over every "
                               f"level combination {v_orth:.3f} σ², no more than the D-optimal "
                               f"{budget}-run plan's {v_dopt:.3f} σ²")
    else:
        codes = d_optimal(levels, budget, order, seed=seed, order3_degree=order3_degree)
        kind, descr, ortho, considered = "D-optimal", (
            f"D-optimal {budget}-run plan for the {model} model by Fedorov exchange "
            f"over {min(full, 20000)} candidates"), False, 0
        reasons.append(f"no orthogonal array of these levels fits {budget} runs: the plan is "
                       "D-optimal and NOT orthogonal (effects from least squares, not averages)")
        reasons += _balance_facts(factors, budget)
    if alternatives and any(budget % s for s in levels):
        best_key = (strength(codes, levels), int(np.asarray(codes).shape[0]))
        alts = _alternatives(factors, budget, order, seed, best_key)
    friendly = ()
    if easy is not None and ortho:
        codes = arrange_for_tank(np.asarray(codes), levels, easy)
        if kind == "regular fraction" and alternatives:
            friendly = _tank_friendly(levels, int(np.asarray(codes).shape[0]), easy, seed,
                                      _distinct_setups(np.asarray(codes), easy),
                                      factors[easy].name)
    diag = diagnose(codes, levels, order, order3_degree)
    missing = [a for a in diag.aliases if len(a.term) <= order and not a.estimable]
    if order3_degree:
        reasons.append(f"the {model} model has {p} parameters: "
                       + ("every one is estimable here" if diag.estimable else
                          f"only {diag.rank} combinations are estimable here"))
    n_conf = len(np.unique(np.asarray(codes), axis=0))
    spare = n_conf - p
    if diag.estimable and 0 <= spare < max(3, int(np.ceil(0.05 * p))):
        # a saturated plan estimates every term only if no run is lost: the tank flags a
        # few in every campaign, and its fit then needs --aliased (the plan said nothing)
        reasons.append(f"{n_conf} configurations for {p} parameters leave "
                       f"{'no' if spare == 0 else spare} residual degree"
                       f"{'' if spare == 1 else 's'} of freedom: a run or two flagged in the "
                       "tank leaves the model inestimable (carene fit then needs --aliased), "
                       "and the in-sample error says nothing of the model; a few more runs "
                       "would keep a margin")
    if missing and ortho:
        names = [f.name for f in factors]
        reasons.append(f"the {model} model is not estimable here (rank {diag.rank} of its "
                       f"{p} parameters, so its D-efficiency is 0): {len(missing)} of its "
                       "terms share contrasts with other terms, "
                       + "; ".join(f"{_name(a.term, names)} with "
                                   + ", ".join(_name(u, names) for u in _confounded(a, order))
                                   for a in missing)
                       + "; their averaged tables carry these aliases")
    if (missing or not diag.estimable) and ortho:
        if alternatives:
            try:
                dopt = d_optimal(levels, budget, order, seed=seed, order3_degree=order3_degree)
                eff = d_efficiency(dopt, levels, order, order3_degree)
                alts.append(f"a D-optimal {budget}-run plan estimates the whole {model} "
                            f"model (D-efficiency {eff:.3f}) but is "
                            f"not orthogonal: effects by least squares, not averages")
            except ValueError:
                pass
    return Plan(factors, np.asarray(codes, dtype=np.int64), kind, descr, ortho, tuple(reasons),
                tuple(alts), considered, diag, friendly)


def _catalogue_fact(levels, best: Candidate) -> str | None:
    """The plan's word-length pattern against the published minimum-aberration 2^(n-p)
    design of the same size (:data:`carene.doe.fractions.MA_CATALOGUE`), where it has one."""
    n, runs = len(levels), best.runs
    if set(levels) != {2} or runs & (runs - 1) or runs >= 2**n:
        return None
    p = n - (runs.bit_length() - 1)
    found = catalogue_design(n, p)
    if found is None:
        return None
    codes, generators = found
    published = gwlp(codes, levels)
    ours = tuple(np.round(best.pattern[1:], 9))
    theirs = tuple(np.round(published[1:], 9))
    words = ", ".join(f"{x:g}" for x in published[3:])
    where = (f"the minimum-aberration 2^({n}-{p}) design of Chen, Sun & Wu's catalogue (1993; "
             f"{generators}): word-length pattern (A3, A4, ...) = ({words})")
    if ours == theirs:
        return f"its word-length pattern is that of {where}"
    if ours < theirs:
        return f"its word-length pattern is smaller than that of {where}, the best regular one"
    return (f"the catalogue holds a design of less aberration than this plan, {where}: the "
            "search missed it")


def _name(term, names) -> str:
    return "×".join(names[i] for i in term) if term else "mean"


def _confounded(entry: AliasEntry, order: int) -> tuple:
    """Terms of order <= ``order`` sharing a contrast with ``entry`` (correlation 1), or
    failing that every such term it is correlated with."""
    low = [(u, r) for u, r in entry.aliases if len(u) <= order]
    return tuple(u for u, r in low if r >= 1.0 - 1e-6) or tuple(u for u, _ in low)


def _tank_friendly(levels, runs: int, easy: int, seed: int, setups_now: int, name: str):
    """Fractions of the same size whose set-ups hold several runs of the easy factor.

    Only for a single prime (the common two-level case): ``p^d`` easy-factor levels per set-up,
    d = 1 .. the easy factor's pseudo-columns. Returns ((description, codes), ...) that cut the
    number of set-ups, each strictly orthogonal (strength >= 2).
    """
    pp = [prime_power(s) for s in levels]
    if any(x is None for x in pp) or len({p for p, _ in pp}) != 1:
        return ()
    p = pp[0][0]
    groups = tuple(m for _, m in pp)
    k = int(round(np.log(runs) / np.log(p)))
    if p**k != runs:
        return ()
    out = []
    for d in range(1, groups[easy] + 1):
        frac = best_fraction(groups, p, k, seed=seed, easy=easy, setup_deficit=d)
        if frac is None:
            continue
        codes = frac.codes()
        t = strength(codes, levels)
        n_set = _distinct_setups(codes, easy)
        if t >= 2 and n_set < setups_now:
            pattern = ", ".join(f"{x:g}" for x in gwlp(codes, levels)[1:])
            out.append((f"{p ** d} {name} levels per set-up: {n_set} set-ups instead of "
                        f"{setups_now}, strength {t}, GWLP ({pattern})", codes))
    return tuple(out)


def _nearest_divisor_levels(s: int, budget: int) -> list[int]:
    near = [c for c in range(2, 9) if budget % c == 0 and c != s]
    near.sort(key=lambda c: (abs(c - s), -c))
    return near[:2]


def _alternatives(factors, budget: int, order: int, seed: int, best: tuple[int, int]) -> list[str]:
    """Balanced plans that beat the chosen one (strength, then runs used): other level counts
    for the factors the budget cannot balance, or a larger budget."""
    levels = tuple(f.n_levels for f in factors)
    out = []
    offending = [i for i, s in enumerate(levels) if budget % s]
    for i in offending:
        for s_new in _nearest_divisor_levels(levels[i], budget):
            lv = list(levels)
            lv[i] = s_new
            if n_parameters(lv, order) > budget:
                continue
            c = candidates(lv, budget, seed)
            if c and (c[0].strength, c[0].runs) > best:
                out.append((f"{factors[i].name} at {s_new} levels instead of {levels[i]}: "
                            f"{c[0].runs} runs, strength {c[0].strength}, orthogonal", c[0].strength))
    # The smallest larger budget at which the present levels reach one more strength.
    target = best[0] + 1
    for runs in sorted({budget * m // d for m in range(2, 9) for d in range(1, 5)
                        if budget * m // d > budget}):
        c = [x for x in candidates(levels, runs, seed) if x.strength >= target and x.runs > budget]
        if c:
            best = min(c, key=lambda x: (x.runs, x.key()))
            out.append((f"keep the levels and raise the budget to {best.runs} runs: "
                        f"{best.description}, strength {best.strength}", best.strength))
            break
    return [text for text, _ in out]


@dataclass(frozen=True)
class Augmentation:
    """New configurations chosen given the runs already made (:func:`augment_plan`).

    Attributes
    ----------
    plan : Plan
        The new configurations alone (what the run sheet schedules).
    made : int
        Distinct configurations already made.
    log_det_before, log_det_after : float
        ``log det(X'X / N)`` of the order's model over the made runs, then over made and new
        (-inf: not estimable).
    d_efficiency_before, d_efficiency_after : float
        ``det(X'X / N)^(1/p)`` of the same (0 when not estimable).
    rank_before, rank_after : int
        Rank of the model matrix (the parameters it can estimate) before and after.
    """

    plan: Plan
    made: int
    log_det_before: float
    log_det_after: float
    d_efficiency_before: float
    d_efficiency_after: float
    rank_before: int
    rank_after: int
    parameters: int

    def summary(self) -> str:
        return (f"augmentation: {self.plan.runs} configurations added to the {self.made} made; "
                f"order-{self.plan.diagnostics.order} model rank {self.rank_before} -> "
                f"{self.rank_after} of {self.parameters}, D-efficiency "
                f"{self.d_efficiency_before:.3f} -> {self.d_efficiency_after:.3f}")


def augment_plan(factors, made_codes, n_new: int, order: int = 2, seed: int = 0,
                 order3_degree: int | None = None) -> Augmentation:
    """The ``n_new`` configurations that most raise the D-criterion of the order-``order``
    model given the configurations already made (:func:`carene.doe.optimal.d_augment`)."""
    from .optimal import d_augment, log_det_information

    factors = tuple(factors)
    levels = tuple(f.n_levels for f in factors)
    made = np.asarray(made_codes, dtype=np.int64).reshape(-1, len(levels))
    new = d_augment(made, levels, n_new, order, seed, order3_degree=order3_degree)
    both = np.vstack([made, new])
    p = n_parameters(levels, order, order3_degree)

    def eff(codes):
        ld = log_det_information(codes, levels, order, order3_degree) if len(codes) else -np.inf
        rank = matrix_rank(model_matrix(codes, levels, order, order3_degree)[0]) \
            if len(codes) else 0
        return ld, (float(np.exp(ld / p)) if np.isfinite(ld) else 0.0), rank

    before, after = eff(made), eff(both)
    d = diagnose(new, levels, order, order3_degree)
    plan = Plan(factors, new, "D-optimal augmentation",
                f"{n_new} configurations added by Fedorov exchange to the {len(made)} made, "
                f"for the order-{order} model", False,
                (f"D-efficiency of made + new {after[1]:.3f} (made alone {before[1]:.3f}); "
                 f"rank {before[2]} -> {after[2]} of {p}",), (), 1, d)
    return Augmentation(plan, len(made), before[0], after[0], before[1], after[1], before[2],
                        after[2], p)


def split_plot_plan(factors, whole_plots: int, order: int = 2, seed: int = 0,
                    order3_degree: int | None = None, swept: str = "speed") -> Plan:
    """A split-plot plan, as a tank runs one: the whole plots are set-ups of the hard-to-change
    factors (attitude and ballast), planned by :func:`make_plan` within ``whole_plots``; the
    ``swept`` factor (the speed, a set-point) takes every level within each whole plot.

    One attitude change per whole plot; the runs of a whole plot share its set-up's error
    (the whole-plot stratum), which a fit must know (:mod:`carene.fits.strata`).
    """
    factors = tuple(factors)
    names = [f.name for f in factors]
    if swept not in names:
        raise ValueError(f"the swept factor {swept!r} is not varied; varied: {', '.join(names)}")
    i = names.index(swept)
    whole = factors[:i] + factors[i + 1:]
    if not whole:
        raise ValueError("a split-plot plan needs a factor besides the swept one")
    wp = make_plan(whole, whole_plots, min(order, len(whole)), seed,
                   order3_degree=order3_degree, alternatives=False, easy=None)
    k = factors[i].n_levels
    rows = np.repeat(wp.codes, k, axis=0)
    sweep = np.tile(np.arange(k), len(wp.codes))
    codes = np.insert(rows, i, sweep, axis=1).astype(np.int64)
    levels = tuple(f.n_levels for f in factors)
    d = diagnose(codes, levels, order, order3_degree)
    reasons = (f"{wp.runs} whole plots ({wp.kind} of {', '.join(f.name for f in whole)}: "
               f"{wp.description}), each sweeping all {k} {swept} levels: one set-up change per "
               "whole plot",) + tuple(f"whole plots: {r}" for r in wp.reasons)
    return Plan(factors, codes, "split-plot",
                f"{wp.runs} whole plots x {k} {swept} levels", wp.orthogonal, reasons, (),
                wp.considered, d)
