"""Rehearse a campaign before booking the tank: each candidate plan's predicted accuracy per
hour of tank time.

A tank manager books days, not parameters. For each candidate plan (the campaign's own, the
planner's tank-friendly alternatives, plans given as run sheets, and a ladder of budgets) the
whole chain is run on the campaign's virtual hull (``[hull]``, the DSYHS regressions) with
several seeds of the tank's faults: the run sheet and its hours, the virtual tank, the ITTC
reduction, the effects fit with its error tables (in sample and cross-validated), the fitted
CT at the level combinations the plan did not test against the truth there, and the fitted
hull's polar against the truth's polar inside the tested box (mean, 95th percentile and worst
speed error). The cost of a plan is its tank hours; the figure of merit what the user targets.

The rehearsal is only as good as the virtual hull's likeness to the real one. To keep a plan
from being chosen for fitting one regression well, every plan is also rehearsed on a second,
perturbed truth: the hull's residuary resistance (upright, heeled and keel parts) multiplied
by ``1 + e(Fn, heel)``, a smooth random field of the size of the Delft regression's error on
a real hull (the KK 2008 upright regression misses the Sysser 1 towing test by 2.9 % on
average, at most 5.9 %, in total resistance: ``benchmarks/bench_delft.py``), and the ranking
of the plans under both truths is reported.
"""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from carene.inputs import InputError

__all__ = ["Candidate", "candidate_plans", "PerturbedHull", "RehearsalJob", "rehearse_job",
           "rehearse", "pareto_front", "pick_plan", "Rehearsal"]

#: Responses the rehearsal fits: CT (held-out error) and what the VPP sails, the pitch moment
#: included: the VPP solves the trim from the pitch balance, and without the hull's measured
#: pitch moment it takes the resistance at half the draft, which missed the truth's trim and
#: put the fitted polar 5-6 % from the truth's at the 95th percentile (0.5 % with it).
_RESPONSES = ["ct", "side_force_N", "heel_moment_Nm", "yaw_moment_Nm", "pitch_moment_Nm"]
#: Relative size of the perturbed truth's residuary field (RMS): with friction about half of
#: the resistance at the speeds a polar sails, about 3 % of the total, the KK 2008 regression's
#: mean error on Sysser 1.
PERTURBATION_RMS = 0.06


@dataclass(frozen=True)
class Candidate:
    """A plan to rehearse: its configurations as level codes of the campaign's factors."""

    label: str
    codes: np.ndarray = field(repr=False)
    source: str = ""
    order: int = 3            # the order it is planned for and fitted at


def candidate_plans(campaign, budgets=(128, 192, 256, 384, 512), plan_files=(),
                    seed: int | None = None) -> tuple[list[Candidate], list[str]]:
    """The campaign's own plan, its tank-friendly alternatives, each budget of the ladder
    (planned for the campaign's order, or the highest lower order the budget can estimate,
    said in its label) and each run sheet given (its planned configurations, fitted at the
    campaign's order). Returns the candidates and notes."""
    from carene.doe.planner import BudgetError, make_plan
    from carene.doe.schedule import outside_plan

    p = campaign.plan
    seed = p.seed if seed is None else seed
    own = make_plan(campaign.factors, p.runs, p.order, seed, order3_degree=p.order3_degree)
    out = [Candidate(f"campaign: {own.kind}, {own.runs} configurations", own.codes, "campaign",
                     p.order)]
    notes = []
    for text, codes in own.tank_friendly:
        out.append(Candidate(f"tank-friendly: {text}", codes, "alternative", p.order))
    for b in budgets:
        if b == p.runs:
            continue
        first = None
        for order in range(p.order, 0, -1):
            try:
                plan = make_plan(campaign.factors, int(b), order, seed,
                                 order3_degree=p.order3_degree, alternatives=False)
            except BudgetError as e:
                first = first or str(e)
                continue
            if order < p.order:
                notes.append(f"budget {b}: {first}; planned and fitted for order {order} "
                             "instead")
            same = next((c for c in out if c.order == order
                         and np.array_equal(np.asarray(c.codes), np.asarray(plan.codes))), None)
            if same is not None:
                # a budget past the full factorial plans it again: rehearsed once (six
                # identical rows on the heel-leeway example; the newcomer)
                notes.append(f"budget {b}: the same plan as {same.label!r}, rehearsed once")
            else:
                out.append(Candidate(f"budget {b}: {plan.kind}, {plan.runs} configurations, "
                                     f"order {order}", plan.codes, "budget", order))
            break
        else:
            notes.append(f"budget {b}: {first}")
    for label, sheet in plan_files:
        planned = sheet[~outside_plan(sheet["change"])].drop_duplicates("config")
        codes = np.column_stack([f.codes(planned[f.column].to_numpy(float))
                                 for f in campaign.factors])
        out.append(Candidate(f"file {label}: {len(codes)} configurations", codes, "file",
                             p.order))
    return out, notes


@dataclass(frozen=True)
class PerturbedHull:
    """A Delft hull whose residuary resistance carries a smooth random error field.

    ``e(Fn, heel) = rms * sqrt(2 / K) * sum_k cos(a_k Fn + b_k heel + c_k)``, seeded; the same
    field at model and full scale (it depends on Froude number and heel alone), so that the
    tank and the truth's polar see one hull.
    """

    base: object
    seed: int = 0
    rms: float = PERTURBATION_RMS

    def _field(self, fn, heel_deg):
        rng = np.random.default_rng(self.seed)
        k = 6
        a = rng.uniform(5.0, 25.0, k)           # a few humps over Fn 0.1 to 0.6
        b = rng.uniform(0.02, 0.12, k)          # and over 0 to 30 degrees of heel
        c = rng.uniform(0.0, 2 * np.pi, k)
        fn, h = np.asarray(fn, float), np.abs(np.asarray(heel_deg, float))
        e = sum(np.cos(a[i] * fn + b[i] * h + c[i]) for i in range(k))
        return self.rms * np.sqrt(2.0 / k) * e

    @property
    def geometry(self):
        return self.base.geometry

    def scaled(self, factor: float) -> "PerturbedHull":
        return PerturbedHull(self.base.scaled(factor), self.seed, self.rms)

    def forces(self, speed_mps, heel_deg, trim_deg, leeway_deg, displacement_kg, water,
               rudder_deg=0.0) -> pd.DataFrame:
        f = self.base.forces(speed_mps, heel_deg, trim_deg, leeway_deg, displacement_kg, water,
                             rudder_deg)
        heel = np.broadcast_to(np.asarray(heel_deg, float), (len(f),))
        e = self._field(f["froude"].to_numpy(), heel)
        parts = [c for c in ("residuary_upright_N", "residuary_heel_N", "keel_residuary_N")
                 if c in f.columns]
        extra = e * f[parts].sum(axis=1).to_numpy()
        f = f.copy()
        f["drag_N"] = f["drag_N"].to_numpy() + extra
        return f

    def __getattr__(self, name):   # everything else as the base hull
        if name == "base":
            raise AttributeError(name)
        return getattr(self.base, name)


#: The cross-validation of each rehearsed plan's fit: 5 folds, where ``carene fit`` takes 10
#: by default (a rehearsal fits many plans and seeds); the command's table says which.
REHEARSAL_FOLDS = 5


@dataclass(frozen=True)
class RehearsalJob:
    """One plan, one seed of the tank's faults, one truth (what a worker runs)."""

    campaign: object
    candidate: Candidate
    seed: int
    truth: str = "delft"                 # "delft" or "perturbed"
    boat: object = None                  # None: no polar
    tws_kn: tuple = (6.0, 10.0, 14.0, 18.0)
    twa_deg: tuple = tuple(float(a) for a in range(35, 176, 10))
    folds: int = REHEARSAL_FOLDS
    perfect: bool = False

    def key(self) -> str:
        """A cache key: the campaign's content, the plan, the seed, the truth, the polar grid."""
        h = hashlib.sha256()
        h.update(repr(self.campaign).encode())
        h.update(np.ascontiguousarray(self.candidate.codes, dtype=np.int64).tobytes())
        # The whole boat, not its name: two boat files of one name sail different polars.
        h.update(repr((self.candidate.order, self.seed, self.truth, self.boat,
                       self.tws_kn, self.twa_deg, self.folds, self.perfect)).encode())
        h.update(_code_digest().encode())
        return h.hexdigest()[:32]


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """A digest of carene's own source: a record computed by other code is not reused (the
    version number does not change with every edit of a working copy)."""
    import importlib

    h = hashlib.sha256()
    # The subpackages are installed from folders beside carene/, not inside it.
    for name in ("carene", "carene.doe", "carene.fits", "carene.sim"):
        root = Path(importlib.import_module(name).__file__).resolve().parent
        for f in sorted(root.glob("*.py")):
            h.update(f"{name}/{f.name}".encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def _truth_hull(job: RehearsalJob):
    from carene.sim.delft import DelftHull

    hull = DelftHull.from_particulars(job.campaign.model)
    return PerturbedHull(hull, seed=1000) if job.truth == "perturbed" else hull


def _truth_polar(job: RehearsalJob, hull_model):
    """The truth's polar: the boat sailing the virtual hull itself at full scale."""
    from carene.sim.vpp import VPP, tabulate_delft

    lam = job.campaign.model.scale
    table = tabulate_delft(hull_model.scaled(lam), job.boat.mass.displacement_kg)
    return VPP(job.boat, table).polar(list(job.tws_kn), list(job.twa_deg))


def rehearse_job(job: RehearsalJob) -> dict:
    """Run the chain for one job and measure it against its truth. Returns a flat record."""
    import carene
    from carene.doe.planner import Plan
    from carene.sim.tank import BoundaryLayer, TankFaults, compare_to_truth, tow_run_sheet

    c = job.campaign
    # A Plan carrying the candidate's configurations: the run sheet only needs those.
    plan = Plan(tuple(c.factors), np.asarray(job.candidate.codes), "candidate",
                job.candidate.label, False, (), (), 0, None)
    sheet = carene.schedule(plan, c)
    hull_model = _truth_hull(job)
    vt = c.virtual_tank
    faults = TankFaults.perfect(vt.get("water_temp_C", 15.0), c.tank.water) if job.perfect \
        else TankFaults.from_campaign({**vt, "water": c.tank.water}, job.seed)
    # towed as the campaign says its model is stimulated, as `carene tank` tows it: an
    # unstimulated model's laminar friction is part of what the rehearsal has to show
    measured, _ = tow_run_sheet(sheet.table, hull_model, faults, BoundaryLayer.from_campaign(c))
    n_conf = len(np.unique(np.asarray(job.candidate.codes), axis=0))
    rec = {"plan": job.candidate.label, "source": job.candidate.source,
           "order": job.candidate.order, "seed": job.seed,
           "truth": job.truth, "configurations": n_conf, "carriage_runs": len(sheet.table),
           "hours": sheet.total_h, "days": sheet.days}
    try:
        # the reduction refuses what a real tank's file would be refused for (a laminar
        # model's 1 + k out of band): the plan's record says so
        red = carene.reduce(c, measured)
    except ValueError as e:
        rec["error"] = str(e)
        return rec
    rec["form_factor"] = red.form_factor
    try:
        hull = carene.fit_hull(red, c, order=job.candidate.order, responses=_RESPONSES,
                               folds=job.folds, store="asked", aliased=True)
    except ValueError as e:
        rec["error"] = str(e)
        return rec
    for col, et in hull.error_tables.items():
        top = et.in_sample.columns[-1]
        rec[f"{col} in-sample %"] = float(et.in_sample.loc["mean |rel. error| %", top])
        rec[f"{col} cv %"] = float(et.cross_validated.loc["mean |rel. error| %", top])
    # CT at the untested level combinations against the truth there.
    # the truth at the campaign's held factors too (without them the truth's run sheet had
    # no trim or displacement column: a KeyError's traceback on the heel-leeway example)
    cmp = compare_to_truth(red.table, c.factors, hull_model, red.settings,
                           vt.get("water_temp_C", 15.0), c.tank.water, held=c.held_columns)
    ct = hull.models["ct_ship"]
    ship_levels = {f.name: np.asarray(f.levels) for f in hull.factors}
    codes = np.column_stack([f.codes(cmp.grid[:, i]) for i, f in enumerate(c.factors)])
    x = np.column_stack([ship_levels[f.name][codes[:, i]] for i, f in enumerate(c.factors)])
    held = cmp.held_out
    err = ct.predict(x[held]) / cmp.ct_ship[held] - 1 if held.any() else np.zeros(0)
    tank = cmp.tank_error.to_numpy()
    rec.update({"held_out": int(held.sum()),
                "heldout_ct_mean %": 100 * float(np.mean(np.abs(err))) if err.size else np.nan,
                "heldout_ct_rms %": 100 * float(np.sqrt(np.mean(err**2))) if err.size else np.nan,
                "tank_ct_rms %": 100 * float(np.sqrt(np.mean(tank**2))) if tank.size else np.nan})
    if job.boat is not None:
        from carene.sim.boat import delft_hull
        from carene.sim.vpp import VPP, tabulate_fitted

        truth_polar = _truth_polar(job, hull_model)
        fitted_polar = VPP(job.boat, tabulate_fitted(hull, delft_hull(job.boat),
                                                     job.boat.mass.displacement_kg)
                           ).polar(list(job.tws_kn), list(job.twa_deg))
        both = truth_polar["converged"].to_numpy() & fitted_polar["converged"].to_numpy()
        inside = both & ~fitted_polar["outside_tested_box"].to_numpy(bool)
        rel = 100 * np.abs(fitted_polar["speed_kn"].to_numpy()
                           / truth_polar["speed_kn"].to_numpy() - 1)
        r = rel[inside]
        rec.update({"polar_points": int(len(rel)), "polar_inside": int(inside.sum()),
                    "polar_converged": int(both.sum()),
                    "polar_mean %": float(r.mean()) if r.size else np.nan,
                    "polar_p95 %": float(np.quantile(r, 0.95)) if r.size else np.nan,
                    "polar_max %": float(r.max()) if r.size else np.nan})
    return rec


def _cached(job: RehearsalJob, cache: Path | None) -> dict | None:
    if cache is None:
        return None
    p = cache / f"{job.key()}.json"
    if not p.exists():
        return None
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return None


def _store(job: RehearsalJob, rec: dict, cache: Path | None) -> None:
    if cache is None:
        return
    from carene.outputs import write_atomic

    # atomically, as every output: an interrupted run leaves whole records or none
    write_atomic(cache / f"{job.key()}.json", json.dumps(rec, default=float), force=True)


@dataclass(frozen=True)
class Rehearsal:
    """What :func:`rehearse` found: one record per job (``runs``) and per plan and truth
    (``plans``: medians over seeds with the spread)."""

    runs: pd.DataFrame
    plans: pd.DataFrame
    notes: tuple = ()

    def summary(self) -> str:
        cols = [c for c in ("plan", "truth", "hours", "days", "heldout_ct_mean %",
                            "polar_p95 %", "polar_p95 % max", "rank") if c in self.plans]
        text = self.plans[cols].to_string(index=False, float_format=lambda v: f"{v:.3g}")
        return ("rehearsal on the campaign's virtual hull (only as good as its likeness to "
                "the real one)\n" + text)


def pareto_front(hours, error) -> np.ndarray:
    """Mask of the plans no other beats in both tank hours and error."""
    hours, error = np.asarray(hours, float), np.asarray(error, float)
    front = np.ones(len(hours), dtype=bool)
    for i in range(len(hours)):
        better = (hours <= hours[i]) & (error <= error[i]) & \
            ((hours < hours[i]) | (error < error[i]))
        front[i] = not better.any()
    return front


def pick_plan(plans: pd.DataFrame, metric: str, target: float, truth: str = "delft"):
    """The plan with the fewest tank hours whose ``metric`` (median over seeds) meets
    ``target``, or None."""
    ok = plans[(plans["truth"] == truth) & (plans[metric] <= target)]
    if ok.empty:
        return None
    return ok.sort_values("hours").iloc[0]


def rehearse(campaign, candidates, seeds=(1, 2, 3, 4), boat=None, perturbed: bool = True,
             workers: int | None = None, scheduler: str | None = None, cache=None,
             on_done=None, folds: int = REHEARSAL_FOLDS, perfect: bool = False,
             **grid) -> Rehearsal:
    """Rehearse every candidate plan with every seed (and the perturbed truth when asked).

    ``cache``: a folder where each job's record is kept, so that a re-run with more seeds
    adds to the old ones. ``grid``: ``tws_kn``, ``twa_deg`` of the polars.
    """
    from .parallel import parallel_map

    cache = Path(cache) if cache is not None else None
    truths = ("delft", "perturbed") if perturbed else ("delft",)
    jobs = [RehearsalJob(campaign, cand, int(s), t, boat, folds=folds, perfect=perfect, **grid)
            for cand in candidates for t in truths for s in seeds]
    records = [None] * len(jobs)
    todo = []
    for i, job in enumerate(jobs):
        rec = _cached(job, cache)
        if rec is not None:
            records[i] = rec
            if on_done:
                on_done(i)
        else:
            todo.append(i)
    def keep(k, rec):   # each record cached as it arrives: an interrupt loses only the rest
        records[todo[k]] = rec
        _store(jobs[todo[k]], rec, cache)

    parallel_map(rehearse_job, [jobs[i] for i in todo], workers, scheduler,
                 (lambda k: on_done(todo[k])) if on_done else None, keep)
    runs = pd.DataFrame(records)
    if "error" in runs and runs["error"].notna().all():
        # no plan went through the chain: nothing to rank, and the reason is the campaign's
        raise InputError(f"no rehearsed plan could be reduced and fitted: {runs['error'].iloc[0]}",
                         getattr(campaign, "source", None))
    return Rehearsal(runs, summarise(runs))


def summarise(runs: pd.DataFrame) -> pd.DataFrame:
    """Per plan and truth: the medians over seeds, the spread (min and max) of the held-out
    CT and polar errors, the Pareto front on hours and the ranking by polar (or CT) error."""
    metric = "polar_p95 %" if "polar_p95 %" in runs else "heldout_ct_mean %"
    num = [c for c in runs.columns if c not in ("plan", "source", "seed", "truth", "error")
           and pd.api.types.is_numeric_dtype(runs[c])]
    g = runs.groupby(["plan", "truth"], sort=False)
    out = g[num].median()
    for m in ("heldout_ct_mean %", "polar_p95 %", "polar_mean %"):
        if m in runs:
            out[f"{m} min"] = g[m].min()
            out[f"{m} max"] = g[m].max()
    out["seeds"] = g.size()
    out = out.reset_index()
    out["pareto"] = False
    out["rank"] = 0
    for t, sub in out.groupby("truth"):
        out.loc[sub.index, "pareto"] = pareto_front(sub["hours"], sub[metric].fillna(np.inf))
        out.loc[sub.index, "rank"] = sub[metric].rank(method="min", na_option="bottom").astype(int)
    return out
