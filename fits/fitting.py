"""Fit a hull: every response of a reduced campaign as an effects model, with its error table.

What ``carene fit`` does, as one library call (Roncin sec. 4.6): the runs of the plan (not the
Prohaska or upright-curve blocks, not the flagged runs) at ship or model scale, each response
(CT, the forces and moments, sinkage) as mean + main effects + order-2 (+ order-3)
interactions, the paper's error table by order in sample and k-fold cross-validated over
configurations, the order that cross-validates best kept, and the upright resistance curve
and the reduction's physics (form factor, friction line and length, lambda, waters, the tested
box) carried as typed fields of the :class:`~carene.fits.hull.FittedHull`.

Ship-scale factor levels come from the reduction's own ship columns (``speed_mps_ship``,
``displacement_kg_ship``), so the waters the reduction was asked for are the ones the hull
file states.
"""

from __future__ import annotations

import hashlib
from itertools import combinations

import numpy as np
import pandas as pd

from carene.doe.factors import Factor
from carene.doe.properties import is_uniform, n_parameters
from carene.doe.schedule import outside_plan
from .checks import unflagged
from .components import DEFAULT_RESPONSES, ship_precision, unit_of
from .effects import fit_effects_many, symmetry_of
from .hull import FittedHull, HullPhysics, error_tables, upright_curve

__all__ = ["fit_hull", "fit_rows", "response_columns", "levels_at_scale"]


def fit_rows(frame: pd.DataFrame, keep_flagged: bool = False):
    """Masks of the runs of the plan (Prohaska and upright-curve runs out) and of those a fit
    takes (flagged runs out too, unless kept; an empty flag cell reads as NaN)."""
    # By the run's block (its column, or the change text of files written before it).
    planned = ~outside_plan(frame)
    return planned, planned.copy() if keep_flagged else planned & unflagged(frame)


def response_columns(responses, scale: str, columns) -> list[str]:
    """The table's columns of the responses asked for, at ``scale`` (by default CT and every
    component the table has)."""
    wanted = DEFAULT_RESPONSES if responses is None else list(responses)
    if scale == "ship":
        out = [r if r.endswith("_ship") else r + "_ship" for r in wanted]
    else:
        out = [r + "_model" if r + "_model" in columns else r for r in wanted]
    if responses is None:
        # By default, the components the tank measured (a resistance test has drag only);
        # CT is the reduction's own, so it is always asked for.
        out = [c for c in out if c in columns or c.split("_")[0] == "ct"]
    return out


def levels_at_scale(factors, table: pd.DataFrame, scale: str) -> list[Factor]:
    """The factors with their levels at the fitting scale.

    At ship scale a factor with a ``<column>_ship`` column in the reduced table (speed,
    displacement) takes, at each level, the mean of that column over the runs at the level:
    the scaling the reduction applied (its waters and temperatures), not one assumed here.
    A level without runs takes the mean ratio of the others. Such a factor's column is then
    the ship column (``speed_mps_ship``: :data:`carene.fits.hull.SHIP_COLUMNS`), so that the
    levels and the name say one scale.
    """
    if scale != "ship":
        return list(factors)
    out = []
    for f in factors:
        col = f.column + "_ship"
        if col not in table.columns:
            out.append(f)
            continue
        model_v = pd.to_numeric(table[f.column], errors="coerce").to_numpy(float)
        ship_v = pd.to_numeric(table[col], errors="coerce").to_numpy(float)
        ok = np.isfinite(model_v) & np.isfinite(ship_v)
        codes = np.full(len(model_v), -1)
        near = np.abs(model_v[ok, None] - np.asarray(f.levels)).argmin(axis=1)
        on_level = np.isclose(np.asarray(f.levels)[near], model_v[ok], rtol=1e-9, atol=1e-12)
        codes[np.flatnonzero(ok)[on_level]] = near[on_level]
        ratios = [np.mean(ship_v[codes == j]) / lv if np.any(codes == j) and lv != 0 else None
                  for j, lv in enumerate(f.levels)]
        known = [r for r in ratios if r is not None]
        if not known:
            out.append(f)
            continue
        fill = float(np.mean(known))
        levels = tuple(lv * (r if r is not None else fill) for lv, r in zip(f.levels, ratios))
        out.append(Factor(f.name, levels, f.unit, col))
    return out


def _numeric(series) -> np.ndarray:
    return pd.to_numeric(series, errors="coerce").to_numpy(float)


def _physics(table: pd.DataFrame, campaign, scale: str, factors_at_scale,
             settings: dict) -> HullPhysics:
    """What later stages need from the reduction: its settings and the campaign's model."""
    lam = float(campaign.model.scale)
    ff = float(_numeric(table["form_factor"])[0]) if "form_factor" in table.columns else None
    lwl = campaign.model.lwl_m * (lam if scale == "ship" else 1.0)
    # The friction line's length: LWL, or 0.7 LWL under the DSYHS convention (the boat's LWL
    # is compared with ``lwl``, the friction line runs on this one).
    friction_length = lwl * float(settings.get("friction_fraction", 1.0))
    box = {f.name: (float(min(f.levels)), float(max(f.levels))) for f in factors_at_scale}
    held = {}
    planned, _ = fit_rows(table)
    for name, value in getattr(campaign, "held", {}).items():
        col = {"speed": "speed_mps", "displacement": "displacement_kg"}.get(name)
        if scale == "ship" and col and col + "_ship" in table.columns and planned.any():
            # The reduction's own ship value (its waters), as the varied levels take.
            value = float(np.mean(_numeric(table[col + "_ship"])[planned]))
        held[name] = float(value)
    return HullPhysics(
        lambda_=lam, lwl_m=float(lwl), friction_length_m=float(friction_length),
        form_factor=ff,
        friction_line=settings.get("line", "ittc1957"),
        model_water=settings.get("model_water",
                                 campaign.tank.water if campaign.tank else "fresh"),
        ship_water=settings.get("ship_water", "sea"),
        ship_temp_C=float(settings.get("ship_temp_C", 15.0)),
        roughness=bool(settings.get("roughness", False)),
        tested_box=box, held=held)


def fit_hull(table, campaign, order: int | None = None, responses=None, factors=None,
             scale: str = "ship", folds: int = 10, seed: int = 0, store: str = "best",
             order3_degree: int | None = None, keep_flagged: bool = False,
             aliased: bool = False, source_file: str | None = None,
             source_sha256: str | None = None, reduction_settings: dict | None = None,
             progress=None) -> FittedHull:
    """Fit every response of a reduced campaign and keep what the VPP and the report need.

    Parameters
    ----------
    table : pandas.DataFrame or Reduction
        The reduced runs at both scales (``Reduction.table``, or ``fullscale.csv`` read back).
    campaign : Campaign
        Its factors and levels (model scale), lambda, LWL, dynamometer precision
        (``[virtual_tank.noise]``) and plan settings (``plan.order``, ``plan.order3_degree``).
    order : {1, 2, 3}, optional
        Highest order of interactions (default: the campaign's ``plan.order``).
    responses : list of str, optional
        Responses without suffix (``ct``, ``drag_N``, ...); default CT and every component.
    factors : list of str, optional
        A subset of the campaign's factor names (default: all).
    scale : {"ship", "model"}
    folds, seed : int
        Cross-validation over configurations (repeats stay in one fold).
    store : {"best", "asked"}
        Keep each response's best cross-validated order, or the order asked.
    order3_degree : int, optional
        Smooth order-3 tables of this degree (default ``plan.order3_degree``; 0 or None in
        the campaign: full tables).
    keep_flagged : bool
        Fit the flagged runs too.
    aliased : bool
        Fit even when the configurations are fewer than the parameters and do not form an
        orthogonal plan of the order's strength.
    source_file, source_sha256 : str, optional
        The file the table was read from, for the hull file's provenance.
    reduction_settings : dict, optional
        How the table was reduced (``Reduction.settings_dict()``: friction line, waters,
        roughness), when ``table`` is a DataFrame read back from a file; a Reduction
        carries its own.
    progress : callable, optional
        Called as ``progress(done, total, what)`` after each order of the error tables.

    Returns
    -------
    FittedHull

    Raises
    ------
    ValueError
        What is wrong with the data for this fit, in one sentence.
    """
    from .reduction import Reduction

    settings = dict(reduction_settings or {})
    if isinstance(table, Reduction):
        settings = table.settings_dict()
        frame = table.table
    else:
        frame = table
    order = campaign.plan.order if order is None else order
    if order not in (1, 2, 3):
        raise ValueError(f"order must be 1, 2 or 3, got {order}")
    if scale not in ("ship", "model"):
        raise ValueError(f"scale must be ship or model, got {scale!r}")
    if folds < 2:
        raise ValueError(f"folds must be at least 2, got {folds}")
    if store not in ("best", "asked"):
        raise ValueError(f"store must be best or asked, got {store!r}")
    degree = campaign.plan.order3_degree if order3_degree is None else (order3_degree or None)
    names = [f.name for f in campaign.factors]
    chosen = names if factors is None else list(factors)
    for nm in chosen:
        if nm not in names:
            raise ValueError(f"unknown factor {nm!r}; expected {', '.join(names)}")
    model_factors = [campaign.factor(nm) for nm in chosen]
    if degree is not None and order >= 3 and not any(degree < f.n_levels - 1
                                                     for f in model_factors):
        # a degree no factor's levels constrain smooths nothing: the order-3 tables are full
        # (the fit of the effects drops it the same way), and the hull says so instead of
        # "degree 99"
        degree = None
    cols = response_columns(responses, scale, frame.columns)
    for col in cols:
        if col not in frame.columns:
            raise ValueError(f"missing response column {col!r}")
    planned_rows, use = fit_rows(frame, keep_flagged)
    if not use.any():
        raise ValueError("no unflagged runs of the plan to fit")
    data = frame[use].reset_index(drop=True)
    for col in cols:
        if np.ptp(_numeric(data[col])) == 0:
            raise ValueError(f"{col} is constant: nothing to fit")
    codes = np.stack([f.codes(_numeric(data[f.column])) for f in model_factors], axis=1)
    for i, f in enumerate(model_factors):
        if len(np.unique(codes[:, i])) < 2:
            raise ValueError(f"factor {f.name} takes one level in the data "
                             f"({f.levels[codes[0, i]]:g}): it cannot have an effect; leave "
                             "it out of the factors")
    n_conf = len({tuple(r) for r in codes})
    p = n_parameters([f.n_levels for f in model_factors], order, degree)
    if n_conf < p and not aliased:
        # Whether the runs as made form an orthogonal plan of the order's strength (flagged
        # runs set aside afterwards do not change what was planned).
        try:
            as_run = frame[planned_rows]
            run_codes = np.unique(np.stack([f.codes(_numeric(as_run[f.column]))
                                            for f in model_factors], axis=1), axis=0)
            planned = all(is_uniform(run_codes, [f.n_levels for f in model_factors], cmb)
                          for cmb in combinations(range(len(model_factors)),
                                                  min(order, len(model_factors))))
        except ValueError:
            planned = False
        if not planned:
            raise ValueError(f"{n_conf} configurations are fewer than the {p} parameters of "
                             f"the order-{order} model and do not form an orthogonal plan of "
                             "that strength; lower the order or fit aliased (aliased=True, "
                             "carene fit --aliased) to fit the estimable combinations")
    lam = float(campaign.model.scale)
    fac = levels_at_scale(model_factors, frame, scale)
    x = np.column_stack([np.asarray(f.levels)[codes[:, i]] for i, f in enumerate(fac)])
    groups = data["config"].to_numpy() if "config" in data.columns else None
    noise = campaign.virtual_tank.get("noise", {})
    ratio = 1.0
    if scale == "ship" and "rho_ship" in data.columns and "rho_model" in data.columns:
        ratio = float(np.mean(_numeric(data["rho_ship"]) / _numeric(data["rho_model"])))
    precision = {}
    for col in cols:
        base = col.removesuffix("_ship").removesuffix("_model")
        prec = noise.get(base)
        precision[col] = ship_precision(col, prec, lam, ratio) if scale == "ship" else prec
    ys = {col: _numeric(data[col]) for col in cols}
    sym = {col: symmetry_of(col) for col in cols}
    by_order: dict = {}
    tables = error_tables(fac, x, ys, order, sym, groups, folds, seed, precision,
                          order3_degree=degree, models=by_order, progress=progress)
    kept = {col: tables[col].best_order if store == "best" else order for col in cols}
    models = {col: by_order[kept[col]][col] for col in cols}
    residuals = {col: {o: by_order[o][col].residuals for o in by_order} for col in cols}
    sha = source_sha256
    if sha is None:
        sha = hashlib.sha256(pd.util.hash_pandas_object(frame, index=False).values.tobytes()
                             ).hexdigest()
    import carene

    return FittedHull(models, scale, lam, {col: unit_of(col) for col in cols},
                      {"file": source_file or "<table>", "sha256": sha},
                      tables, carene.__version__, upright_curve(frame, scale),
                      physics=_physics(frame, campaign, scale, fac, settings), residuals=residuals,
                      runs=pd.DataFrame(x, columns=[f.column for f in fac]),
                      configurations=n_conf, parameters=p, order_asked=order,
                      order3_degree=degree, factors=tuple(fac))
