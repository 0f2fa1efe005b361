"""The VPP's, the sweep's, the rehearsal's and the simulator's results as plain data: what
``carene vpp``, ``sweep``, ``rehearse`` and ``simulate --json`` print and their artefacts
keep.

Plain dictionaries built from the results objects (the polar table and its best VMG,
:class:`~carene.sim.rehearsal.Rehearsal`, :class:`~carene.sim.race.RaceResult`,
:class:`~carene.sim.race.TackResult`); every non-converged point, every extrapolation and
every default the boat file left to carene is said, as the numbers' honesty asks.
"""

from __future__ import annotations

from carene.units import KNOT

__all__ = ["tank_summary", "held_notes", "polar_summary", "table_bound_points", "TABLE_BOUNDS",
           "sweep_summary", "rehearsal_summary",
           "REHEARSAL_CAVEAT", "race_summary", "tack_summary"]

#: What a rehearsal cannot know: said with every one.
REHEARSAL_CAVEAT = ("the rehearsal is only as good as the campaign's virtual hull ([hull], "
                    "the Delft regressions) is like the real one; the perturbed truth shows "
                    "how the ranking moves when the hull is not the regression")


def tank_summary(measured, truth, faults) -> dict:
    """A virtual tank's test (:func:`carene.sim.tank.tow_run_sheet`): runs, days, the water
    and its temperatures, the bad runs that slipped in (from the truth) and the seed."""
    return {"runs": int(len(measured)), "days": int(measured["day"].max()),
            "water": faults.water,
            "water_temp_C": sorted(set(float(t) for t in measured["water_temp_C"])),
            "bad_runs": [int(r) for r in truth.loc[truth["bad_run"], "run"]],
            "seed": faults.seed}


def held_notes(hull, boat) -> list[str]:
    """What a fitted hull tested at one trim or one displacement means for the boat's polar."""
    held = getattr(getattr(hull, "physics", None), "held", None) or {}
    notes = []
    if "trim" in held:
        notes.append(f"the hull was tested at one trim, {held['trim']:g}°: every point sails "
                     "at it")
    elif "pitch_moment_Nm_ship" not in getattr(hull, "models", {}) and any(
            f.name == "trim" for m in getattr(hull, "models", {}).values() for f in m.factors):
        # the trim is solved from the pitch balance (carene.sim.vpp): without the hull's own
        # pitch moment it stands on the resistance at half the draft and the hydrostatics
        notes.append("the hull file has no pitch moment: the trim is solved with the hull's "
                     "resistance at half its draft for the hull's moment (fit "
                     "pitch_moment_Nm for the hull's own)")
    if "displacement" in held:
        disp = boat.mass.displacement_kg
        from .vpp import HELD_BAND

        off = abs(disp / held["displacement"] - 1) > HELD_BAND
        notes.append(f"the hull was tested at one displacement, {held['displacement']:.4g} kg "
                     "full scale" + (f", not the boat's {disp:.4g} kg: the hull's forces are "
                                     "those of the tested displacement" if off else ""))
    return notes


#: The hull table's bounds a VPP point can sit at (:meth:`carene.sim.vpp.VPP.polar`'s
#: ``at_table_bound``): the box's key, the polar's column, the name said, to the unit said.
TABLE_BOUNDS = (("speed_mps", "speed_kn", "speed", "kn", 1 / KNOT),
                ("leeway_deg", "leeway_deg", "leeway", "°", 1.0),
                ("rudder_deg", "rudder_deg", "rudder", "°", 1.0),
                ("trim_deg", "trim_deg", "trim", "°", 1.0))


def table_bound_points(polar, box=None) -> list[dict]:
    """The converged points of a polar at a bound of the hull table (column
    ``at_table_bound``: held there by the table, not found by the balance), each with the bound it sits at, e.g.
    ``"leeway 12°"`` (``box``: the hull table's box; "a bound of the hull table" without
    it)."""
    if "at_table_bound" not in polar:
        return []
    out = []
    # a point that did not converge is no result (it is listed as not converged)
    held = polar["at_table_bound"].astype(bool)
    if "converged" in polar:
        held &= polar["converged"].astype(bool)
    for r in polar[held].to_dict(orient="records"):
        which = []
        for key, col, name, unit, factor in TABLE_BOUNDS:
            bounds = (box or {}).get(key)
            if bounds is None or col not in r:
                continue
            v = r[col] / factor if key == "speed_mps" else r[col]
            for b in bounds:
                if abs(v - b) < 1e-6 * max(1.0, abs(b)):
                    which.append(f"{name} {b * factor:g}{unit}" if unit == "°" else
                                 f"{name} {b * factor:.2f} {unit}")
        out.append({"tws_kn": float(r["tws_kn"]), "twa_deg": float(r["twa_deg"]),
                    "bound": ", ".join(which) or "a bound of the hull table"})
    return out


def polar_summary(polar, best, boat, hull=None, hull_label: str = "delft", box=None) -> dict:
    """A polar table (:meth:`carene.sim.vpp.VPP.polar`) and its best VMG as plain data: the
    points converged and not (with the solver's status), those outside the hull's tested
    box, those at a bound of the hull table (:func:`table_bound_points`), the largest
    balance residual of a converged point, the boat file's defaults, the hull's mismatch
    with the boat (``box``: the hull table's box) and notes."""
    failed = polar[~polar["converged"]]
    ok = polar["converged"]
    return {"points": int(len(polar)), "converged": int(ok.sum()),
            "notes": held_notes(hull, boat),
            "hull": hull_label,
            "outside_tested_box": int(polar["outside_tested_box"].sum()),
            "at_table_bound": table_bound_points(polar, box),
            "not_converged": failed[["tws_kn", "twa_deg", "status"]].to_dict(orient="records"),
            "best_vmg": best.to_dict(orient="records"),
            "max_balance_residual": float(polar.loc[ok, "balance_residual"].max())
            if ok.any() else None,
            "defaults_used": [{"key": k, "value": v, "from": how}
                              for k, v, how in boat.defaults_used],
            "hull_mismatch": list((box or {}).get("mismatch", []))}


def sweep_summary(polars, jobs: int, spread=None, mismatches=()) -> dict:
    """A sweep's polars: jobs, points, converged; with replicas' ``spread``
    (:func:`carene.sim.sweep.polar_spread`) the boat speed's standard deviation at the
    median point and at worst; the boats sailed on hulls not tested for them
    (``mismatches``: :func:`carene.sim.sweep.mismatches`)."""
    out = {"jobs": jobs, "points": int(len(polars)), "converged": int(polars["converged"].sum()),
           "hull_mismatch": [{"boat": b, "hull": h, "problems": list(p)}
                             for b, h, p in mismatches]}
    if spread is not None:
        out["speed_sd_kn"] = {"median": float(spread["speed_sd_kn"].median()),
                              "max": float(spread["speed_sd_kn"].max())}
    return out


def rehearsal_summary(result, metric: str, target: float, picked, seeds: int,
                      notes=()) -> dict:
    """A rehearsal (:class:`~carene.sim.rehearsal.Rehearsal`) with the plan picked for
    ``metric <= target`` (:func:`~carene.sim.rehearsal.pick_plan`; None: no plan reaches
    it), the ranking under each truth, the candidates' ``notes`` and
    :data:`REHEARSAL_CAVEAT`."""
    table = result.plans
    ranks = {t: list(sub.sort_values("rank")["plan"]) for t, sub in table.groupby("truth")}
    return {"plans": table.to_dict(orient="records"), "metric": metric, "target": target,
            "picked": None if picked is None else {"plan": picked["plan"],
                                                   "hours": float(picked["hours"]),
                                                   "days": float(picked["days"]),
                                                   metric: float(picked[metric])},
            "ranking": ranks, "notes": list(notes), "caveat": REHEARSAL_CAVEAT,
            "seeds": seeds}


def race_summary(race, target: dict, tws_kn: float, interaction: str, tacks,
                 wall_s: float) -> dict:
    """The two-boat race (:class:`~carene.sim.race.RaceResult`): the target, the left boat's
    lead at the start and the end, the gain, how fast it ran, and the samples sailed beyond
    a bound of the hull table (held at its edge: clamped)."""
    res = race.result
    return {"completed": res.completed, "message": res.message, "end_time_s": res.end_time_s,
            "tws_kn": tws_kn, "target_twa_deg": target["twa_deg"],
            "target_awa_deg": target["instrument_awa_deg"],
            "start_lead_m": race.start_lead_m,
            "final_lead_m": race.final_lead_m, "gain_m": race.final_gain_m,
            "interaction": interaction, "tacks_s": list(tacks), "wall_time_s": wall_s,
            "real_time_factor": res.end_time_s / wall_s,
            "outside_hull_model_samples": int(res.columns["outside_hull_model"].sum())}


def tack_summary(tack, target: dict, tws_kn: float) -> dict:
    """One tack against the same boat not tacking (:class:`~carene.sim.race.TackResult`):
    distance lost to windward, speeds, the time to regain 99 % of the speed (NaN: never)."""
    return {"completed": tack.result.completed, "message": tack.result.message,
            "tws_kn": tws_kn, "target_twa_deg": target["twa_deg"],
            "distance_lost_m": tack.distance_lost_m, "speed_before_mps": tack.speed_before_mps,
            "speed_min_mps": tack.speed_min_mps, "recovery_s": tack.recovery_s,
            "final_speed_ratio": tack.final_speed_ratio}
