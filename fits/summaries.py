"""The reduction and the fitted hull as plain data: what ``carene scale --json`` and
``carene fit --json`` print, and what ``fullscale.summary.json`` keeps for the report.

Plain dictionaries of numbers, strings and lists (numpy values are made plain by
:func:`carene.artefacts.json_default` when written), built from the results objects
(:class:`~carene.fits.reduction.Reduction`, :class:`~carene.fits.hull.FittedHull`); the
text summaries are those objects' own ``summary()``.
"""

from __future__ import annotations

__all__ = ["reduction_summary", "hull_summary", "hull_error_strata"]


def reduction_summary(red) -> dict:
    """A Reduction as plain data: Prohaska's line and warnings, the form factor applied, the
    per-heel form factors, the flagged runs, the reference runs' drift, the upright drag by
    speed, and notes (a 1 + k below 1 said so)."""
    pr = red.prohaska
    flagged = red.table[red.table["flag"] != ""][["run", "config", "flag"]]
    by_speed = red.drag_by_speed()
    notes = list(red.notes)
    if red.form_factor < 1.0:
        notes.append(f"1 + k = {red.form_factor:.4f} is below 1: the model's boundary layer is "
                     "partly laminar (stimulate turbulence, or give --form-factor)")
    return {
        "form_factor": pr.form_factor if pr else None,
        "form_factor_se": pr.form_factor_se if pr else None,
        "prohaska_slope": pr.slope if pr else None,
        "prohaska_points": pr.n_points if pr else 0,
        "prohaska_froude": [float(x) for x in pr.froude] if pr else [],
        "prohaska_r2": pr.r2 if pr else None,
        "prohaska_warnings": list(pr.warnings) if pr else [],
        "form_factor_used": red.form_factor,
        "by_heel": {str(h): {"form_factor": r.form_factor, "se": r.form_factor_se,
                             "points": r.n_points, "warnings": list(r.warnings)}
                    for h, r in red.by_heel.items()},
        "flagged": flagged.to_dict(orient="records"),
        "outlier_resolution": red.checks.resolvable_error,
        "reference_drift": red.checks.drift.to_dict(orient="records"),
        "drag_by_speed": by_speed.to_dict(orient="records"),
        "drag_by_speed_condition": by_speed.attrs.get("condition"),
        "notes": notes,
        # the friction line and flow regime the reduction assumed (fits/reduction.py)
        "friction_convention": red.convention,
    }


def hull_summary(hull, strata: bool = False) -> dict:
    """A FittedHull as plain data: per response the stored order, its model and error
    table and variance shares; the runs, configurations, orders, scale and physics; with
    ``strata`` (a split-plot campaign) the residuals' error strata
    (:func:`hull_error_strata`, key ``error_strata``, where there are any)."""
    out = {"responses": {}}
    for col, m in hull.models.items():
        et = hull.error_tables[col]
        out["responses"][col] = {"stored_order": m.order, "order3_degree": m.order3_degree,
                                 "symmetry": m.symmetry, "method": m.method, "rank": m.rank,
                                 "parameters": m.n_parameters, "aliased": m.aliased,
                                 "error_table": et.to_dict(),
                                 "variance_shares": m.variance_shares()}
    out.update({"runs": int(len(hull.runs)), "configurations": hull.configurations,
                "order": hull.order_asked, "order3_degree": hull.order3_degree,
                "parameters": hull.parameters, "scale": hull.scale,
                "physics": hull.physics.to_dict() if hull.physics else None,
                "upright_curve_speeds": len(hull.upright_curve["speed_mps"])
                if hull.upright_curve else 0})
    st = hull_error_strata(hull) if strata else {}
    if st:
        out["error_strata"] = st
    return out


def hull_error_strata(hull) -> dict:
    """Whole-plot and run variances of each response's residuals (a split-plot campaign,
    :func:`carene.fits.strata.error_strata`); responses without them left out."""
    from .strata import error_strata

    out = {}
    for col, m in hull.models.items():
        res = hull.residuals.get(col, {}).get(m.order)
        if res is None or hull.runs is None or len(res) != len(hull.runs):
            continue
        st = error_strata(hull.runs, res)
        if st is not None:
            out[col] = st
    return out


def fit_notes(hull, folds_asked: int, degree_asked, folds_given: bool = True,
              degree_given: bool = False) -> list:
    """What a fit did other than asked: fewer folds than ``folds_asked`` (one configuration
    per fold at most: cross-validation leaves out configurations; ``folds_given``: asked by
    the user, else the default), an order-3 degree (``degree_asked``) that smooths nothing
    (no factor has more levels than it fits), or one given (``degree_given``) to a fit
    without order-3 tables."""
    out = []
    used = {et.folds for et in hull.error_tables.values() if hasattr(et, "folds")}
    if used and max(used) < folds_asked:
        n = max(used)
        asked = f"{folds_asked} folds asked" if folds_given else \
            f"the default {folds_asked} folds"
        out.append(f"{asked}, {n} made: cross-validation leaves out whole configurations, "
                   f"and there are {n} (leave-one-configuration-out)")
    if degree_asked and degree_given and hull.order_asked < 3:
        out.append(f"--order3-degree {degree_asked} applies to order-3 tables; an order-"
                   f"{hull.order_asked} fit has none")
    if degree_asked and hull.order_asked >= 3 and hull.order3_degree is None:
        out.append(f"order-3 degree {degree_asked} smooths nothing (no factor has more than "
                   f"{degree_asked + 1} levels): the order-3 tables are full")
    return out

