"""What the command line prints: each command's result as rich text and tables on the
terminal, or as JSON under ``--json``.

The command line's rendering only: every figure printed here was computed by the library
and handed in (a results object or its plain-data summary, :mod:`carene.doe.planning`,
:mod:`carene.fits.summaries`, :mod:`carene.sim.summaries`); the library itself never prints.
"""

from __future__ import annotations

import json

import typer
from rich.console import Console
from rich.table import Table

from carene.artefacts import artefact_path

console = Console()
if not console.is_terminal:  # piped or captured: a fixed, roomy width rather than 80 columns
    console = Console(width=160)


def progress(as_json: bool):
    """A rich progress bar on a terminal; silent with --json or when output is not a terminal."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(),
                    console=console, transient=True,
                    disable=as_json or not console.is_terminal)


def emit_json(obj) -> None:
    from carene.artefacts import finite_json, json_default

    typer.echo(json.dumps(finite_json(obj), indent=2, default=json_default, allow_nan=False))


def finish(as_json: bool, summary: dict, render, *written) -> None:
    """A command's result: ``summary`` as JSON, or ``render()`` and the files written; and
    a cache of hull tables that could not be written, said (on stderr under ``--json``)."""
    if as_json:
        emit_json(summary)
    else:
        render()
        wrote(*written)
    cache_note(as_json)


def cache_note(as_json: bool = False) -> None:
    """One note where this command could not write the cache of hull tables
    (:func:`carene.hull_cache.unusable`): the command went on, tabulating the hull."""
    import sys

    cache = sys.modules.get("carene.hull_cache")     # not imported: not used
    why = cache.unusable(clear=True) if cache is not None else None
    if why is None:
        return
    text = (f"the cache of hull tables cannot be written ({why}): the hull is tabulated "
            "again each time; CARENE_CACHE_DIR names a folder to use instead")
    if as_json:
        typer.echo(f"note: {text}", err=True)
    else:
        notes([text])


def figure(plot, name: str, *args):
    """The PNG of figure ``name`` (:mod:`carene.reports.figures`) when --plot asks, or None."""
    if plot is None:
        return None
    from carene.reports import figures

    return figures.png_bytes(getattr(figures, name)(*args))


def wrote(*paths) -> None:
    for path in paths:
        if path is not None:
            console.print(f"wrote [bold]{path}[/bold]")


def notes(items, indent: str = "") -> None:
    for n in items:
        console.print(f"{indent}[yellow]note[/yellow]: {n}")


# ---------------------------------------------------------------------------------------- plan

def _count(n: int, thing: str) -> str:
    """``n`` things, singular for one."""
    return f"{n} {thing}" + ("" if n == 1 else "s")


def print_plan(plan, sheet=None) -> None:
    """A plan's diagnostics, why it was chosen, its effects' aliases, its run sheet's times."""
    from carene.doe.planning import term_name as _term
    from carene.doe.schedule import in_block

    d = plan.diagnostics
    names = [f.name for f in plan.factors]
    label = plan.kind + ("" if plan.orthogonal else "  [NOT ORTHOGONAL]")
    console.print(f"[bold]{label}[/bold]: {plan.description}")
    # strength 0: not even each factor's levels equally often (a D-optimal plan's usual lot)
    strength = f"{d.strength}" + (" (levels not balanced)" if d.strength == 0 else "")
    console.print(f"configurations: {d.runs}   strength: {strength}   "
                  f"GWLP (A1..): {', '.join(f'{x:g}' for x in d.gwlp[1:])}")
    smooth = f", order-3 tables of degree {d.order3_degree}" if d.order3_degree else ""

    def eff(value, estimable):
        return f"{value:.3f}" if estimable else "0 (not estimable)"

    console.print(f"D-efficiency vs full factorial: main effects "
                  f"{eff(d.d_efficiency_main, d.estimable_main)}, order 2 "
                  f"{eff(d.d_efficiency_order2, d.estimable_order2)}   "
                  f"(order-{d.order} model{smooth}: {d.parameters} parameters, rank {d.rank})")
    if d.order2_aliased:
        console.print("order-2 model not estimable: " + "; ".join(
            f"{_term(t, names)} aliased with {', '.join(_term(u, names) for u in us)}"
            for t, us in d.order2_aliased))
    bal = "; ".join(f"{names[i]} {'/'.join(map(str, b))}" for i, b in enumerate(d.balance))
    console.print(f"balance (runs per level): {bal}")
    console.print("[bold]why this plan[/bold]")
    for r in plan.reasons:
        console.print(f"  - {r}")
    if plan.alternatives:
        console.print("[bold]honest alternatives[/bold]")
        for a in plan.alternatives:
            console.print(f"  - {a}")
    table = Table(title="effects: estimability and aliases (terms up to order 3)")
    for col in ("term", "df", "averaged", "status", "aliased with (correlation)"):
        table.add_column(col, justify="right" if col == "df" else "left")
    for a in d.aliases:
        status = "clear" if a.clear else ("estimable" if a.estimable else "not estimable")
        al = ", ".join(f"{_term(u, names)} ({r:.2f})" for u, r in a.aliases[:6])
        if len(a.aliases) > 6:
            al += f", … {len(a.aliases) - 6} more"
        table.add_row(_term(a.term, names), str(a.df), "yes" if a.averaged else "no", status,
                      al or "-")
    console.print(table)
    if sheet is not None:
        c = sheet.changes
        n_ref = int(sheet.table["change"].str.startswith("reference").sum())
        n_pro = int(in_block(sheet.table["change"], "prohaska").sum())
        n_cur = int(in_block(sheet.table["change"], "upright curve").sum())
        console.print(f"[bold]run sheet[/bold]: {len(sheet.table)} carriage runs "
                      f"({_count(d.runs, 'configuration')} + {_count(n_ref, 'reference run')}"
                      + (f" + {_count(n_pro, 'Prohaska run')}" if n_pro else "")
                      + (f" + {_count(n_cur, 'upright-curve run')}" if n_cur else "") + "), "
                      f"{sheet.total_h:.1f} h over {_count(sheet.days, 'day')}; "
                      f"{_count(c['ballast'], 'ballast change')}, "
                      f"{_count(c['attitude'], 'attitude change')}")
        console.print(f"ordering saves {sheet.saving_h:.1f} h against a random order "
                      f"({sheet.random_total_h:.1f} h)")


def print_campaign_plan(cp, held: dict) -> None:
    """``carene plan``: the plan (:func:`print_plan`), the held factors, the tank-friendly
    alternatives and the notes of a :class:`~carene.doe.planning.CampaignPlan`."""
    print_plan(cp.plan, cp.sheet)
    if held:
        console.print("held (no model term; their value in every run of the plan): "
                      + ", ".join(f"{k} = {v:g}" for k, v in held.items()))
    for f in cp.friendly:
        console.print(f"tank-friendly alternative, more aberration for less tank time: "
                      f"{f['plan']}: {f['total_h']:.1f} h over {_count(f['days'], 'day')}, saving "
                      f"{f['saving_h']:.1f} h")
    notes(cp.notes)


def print_augment(cp) -> None:
    console.print(cp.augmentation.summary())
    sheet = cp.sheet
    if sheet is not None:
        console.print(f"run sheet: {len(sheet.table)} carriage runs, {sheet.total_h:.1f} h, "
                      f"days {int(sheet.table['day'].min())} to {int(sheet.table['day'].max())}")


# ---------------------------------------------------------------------------------------- tank

def print_tank(summary: dict, measured) -> None:
    """``carene tank``: the runs, days, water, bad runs, the ranges measured, the files."""
    t = summary["water_temp_C"]
    console.print(f"tested {_count(summary['runs'], 'run')} over "
                  f"{_count(summary['days'], 'day')} in "
                  f"{summary['water']} water at {min(t):.2f} to {max(t):.2f} °C; "
                  f"{_count(len(summary['bad_runs']), 'bad run')} slipped in (the truth file "
                  "says which)")
    for name in ("drag_N", "side_force_N", "sinkage_mm"):
        col = measured[name]
        console.print(f"  {name:>14}: {col.min():9.3f} to {col.max():9.3f}")
    truth = summary["truth"]
    console.print(f"wrote [bold]{summary['out']}[/bold]"
                  + (f" and [bold]{truth}[/bold]" if truth else ""))


# ---------------------------------------------------------------------------------------- scale

def print_reduction(red, summary: dict, dsyhs, lambda_: float) -> None:
    """``carene scale``: the form factor (Prohaska's, given, per heel), the DSYHS comparison,
    the flagged runs, the reference runs' drift, the upright drag by speed, the files."""
    import numpy as np

    pr, s = red.prohaska, red.settings
    console.print(f"[bold]convention[/bold]: {red.convention}")
    if pr is not None:
        console.print(f"[bold]form factor[/bold] (Prohaska): {pr.summary().splitlines()[0]}")
        for w in pr.warnings:
            console.print(f"  [yellow]warning[/yellow]: {w}")
    if red.form_factor_given is not None:
        console.print(f"  using the given 1 + k = {red.form_factor_given:g} instead")
    for h, r in red.by_heel.items():
        console.print(f"  heel {h:g}°: 1 + k = {r.form_factor:.4f} ± {r.form_factor_se:.4f} "
                      f"({_count(r.n_points, 'point')}"
                      f"{'; ' + '; '.join(r.warnings) if r.warnings else ''})")
    if dsyhs is not None:
        t = Table(title="upright Rr/(rho g V) x 1000, DSYHS convention, beside Keuning & "
                        "Katgert 2008")
        for col in ("model m/s", "Fn", "measured", "KK 2008", "difference"):
            t.add_column(col, justify="right")
        for r in dsyhs.itertuples():
            t.add_row(f"{r.speed_mps:g}", f"{r.froude:.3f}", f"{r.measured_x1000:.3f}",
                      "-" if not np.isfinite(r.kk2008_x1000) else f"{r.kk2008_x1000:.3f}",
                      "-" if not np.isfinite(r.difference_pct) else f"{r.difference_pct:+.1f} %")
        console.print(t)
    flagged = summary["flagged"]
    console.print(f"[bold]flagged runs[/bold] (kept in the file, left out of fits): "
                  f"{len(flagged)}; outliers are drag errors over "
                  f"{100 * red.checks.resolvable_error:.0f} %")
    for rec in flagged:
        console.print(f"  run {rec['run']} (config {rec['config']}): {rec['flag']}")
    if len(red.checks.drift):
        worst = red.checks.drift.iloc[red.checks.drift["change_pct"].abs().argmax()]
        console.print(f"reference runs: largest change within a day {worst['change_pct']:+.2f} % "
                      f"(day {int(worst['day'])})")
    by_speed = red.drag_by_speed()
    cond = by_speed.attrs.get("condition", {})
    # the condition in the caption: a title this long wrapped mid-phrase on a terminal
    table = Table(title=f"extrapolated upright drag by speed (lambda = {lambda_:g})",
                  caption=f"ship in {s.ship_water} water at {s.ship_temp_C:g} °C; the unflagged "
                          f"runs at heel and leeway 0, trim {cond.get('trim_deg', 0):g}°, "
                          f"{cond.get('displacement_kg', 0):g} kg (model)")
    for col in ("model m/s", "ship kn", "Fn", "runs", "CT model", "CR model", "CT ship",
                "drag ship N (mean)", "min", "max", "PE ship kW"):
        table.add_column(col, justify="right")
    for r in by_speed.itertuples():
        table.add_row(f"{r.speed_mps:g}", f"{r.speed_kn_ship:.2f}", f"{r.froude:.3f}", str(r.runs),
                      f"{r.ct_model_mean:.5f}", f"{r.cr_model_mean:.5f}", f"{r.ct_ship_mean:.5f}",
                      f"{r.drag_N_ship_mean:.1f}", f"{r.drag_N_ship_min:.1f}",
                      f"{r.drag_N_ship_max:.1f}", f"{r.effective_power_kW_ship_mean:.3g}")
    console.print(table)
    notes(summary["notes"])
    console.print(f"wrote [bold]{summary['out']}[/bold] and "
                  f"[bold]{artefact_path(summary['out'])}[/bold]")


# ---------------------------------------------------------------------------------------- fit

def print_error_table(et, unit: str) -> None:
    """One response's error table by order, in sample and cross-validated."""
    # an odd response's relative error is to its range (it crosses zero), which the title says
    norm = "relative error" if et.normalisation == "relative" else \
        f"relative error, to the response's range ({et.range_:.4g} {unit})"
    table = Table(title=f"{et.response}: {norm}")
    table.add_column("")
    table.add_column("")
    for col in et.in_sample.columns:
        table.add_column(col, justify="right")
    for label, frame in (("in sample", et.in_sample), (f"{et.folds}-fold CV", et.cross_validated)):
        for i, (stat, row) in enumerate(frame.iterrows()):
            pct = stat.endswith("%")
            cells = [f"{v:.2f} %" if pct else f"{v:.4g}" for v in row]
            if label == "in sample" and stat.startswith("mean |rel"):
                cells = [c + (" (saturated)" if sat else "") for c, sat in zip(cells, et.saturated)]
            name = stat.replace("mean |error|", f"mean |error| {unit}").replace(
                "std error", f"std error {unit}")
            table.add_row(label if i == 0 else "", name, *cells)
    console.print(table)
    if et.precision is not None:
        console.print(f"  dynamometer's stated precision: {et.precision:.3g} {unit}")
    top = len(et.in_sample.columns)
    if et.best_order < top:
        console.print(f"  [yellow]order {top} does not generalise here[/yellow]: its held-out "
                      f"error is larger than order {et.best_order}'s; the file keeps order "
                      f"{et.best_order} unless --store asked"
                      + (f" (the order-{top} model interpolates the plan's configurations)"
                         if et.saturated[-1] else ""))


def print_fit(hull, strata: dict | None = None) -> None:
    """``carene fit``: the fit, the reduction behind it, each response's error table and
    largest effects, the upright curve kept, and a split plot's error strata."""
    degree, p, order = hull.order3_degree, hull.parameters, hull.order_asked
    smooth = (f" (order-3 tables of degree {degree}: {p} parameters)"
              if degree and order >= 3 else f" ({p} parameters)")
    console.print(f"fitted {_count(len(hull.models), 'response')} on "
                  f"{_count(len(hull.runs), 'run')} "
                  f"({_count(hull.configurations, 'configuration')}), order {order}{smooth}, "
                  f"{hull.scale} scale")
    if hull.physics is not None and hull.physics.form_factor is not None:
        ph = hull.physics
        console.print(f"reduction behind it: 1 + k = {ph.form_factor:.4f}, {ph.friction_line}, "
                      f"{ph.ship_water} water at {ph.ship_temp_C:g} °C")
    for col, m in hull.models.items():
        print_error_table(hull.error_tables[col], hull.units.get(col, ""))
        shares = sorted(m.variance_shares().items(), key=lambda kv: -kv[1])[:5]
        console.print("  largest effects: " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in shares))
        if m.aliased:
            console.print(f"  [yellow]aliased[/yellow] ({_count(len(m.aliased), 'term')}, minimum-norm "
                          f"split): {', '.join(m.aliased[:8])}{' …' if len(m.aliased) > 8 else ''}")
    if hull.upright_curve:
        uc = hull.upright_curve
        console.print(f"upright curve: {_count(len(uc['speed_mps']), 'speed')} "
                      f"({_count(uc['runs'], 'unflagged run')}) "
                      "stored with the fit; the VPP takes the upright CT's shape between the "
                      "speed levels from it, and weighs it against the model at the levels")
    for col, st in (strata or {}).items():
        console.print(f"  {col}: two error strata (split-plot, {st['whole_plots']} whole "
                      f"plots): whole-plot share of the residual variance "
                      f"{100 * st['whole_plot_share']:.0f} %; {st['method']}")


# ---------------------------------------------------------------------------------------- vpp

def print_polar(summary: dict, boat, polar, best, filled: int) -> None:
    """``carene vpp``: convergence, defaults, mismatch, notes, points not converged or
    extrapolated, and the best VMG by wind speed."""
    res = summary["max_balance_residual"]
    hull = "its Delft hull" if summary.get("hull") == "delft" else \
        f"the fitted hull {summary.get('hull')}"
    console.print(f"{boat.name} on {hull}: {summary['converged']} of {summary['points']} "
                  "points converged"
                  + (f" (balances to {res:.1e} of the force scale)" if res is not None else
                     ": no point of this polar can be trusted"))
    for k, v, how in boat.defaults_used:
        console.print(f"  [yellow]default[/yellow] {k} = {v:.4g}: {how}")
    for m in summary["hull_mismatch"]:
        console.print(f"  [yellow]warning[/yellow]: {m} (sailed anyway: --allow-mismatch)")
    if filled:
        console.print(f"  [yellow]{_count(filled, 'point')} did not converge[/yellow]: the "
                      "routing files "
                      "hold them interpolated along TWA (the polar's CSV keeps them, their solution empty)")
    notes(summary["notes"], "  ")
    for r in polar[~polar["converged"]].itertuples():
        console.print(f"  [yellow]not converged[/yellow]: TWS {r.tws_kn:g} kn, TWA "
                      f"{r.twa_deg:g}°: {r.status}")
    if summary["outside_tested_box"]:
        n = summary["outside_tested_box"]
        console.print(f"  [yellow]{_count(n, 'point')} {'sails' if n == 1 else 'sail'} outside "
                      "the box the hull was tested in[/yellow] (extrapolated; column "
                      "outside_tested_box)")
    bound = summary.get("at_table_bound") or []
    if bound:
        console.print(f"  [yellow]{_count(len(bound), 'point')} "
                      f"{'sits' if len(bound) == 1 else 'sit'} at a bound of the hull "
                      "table[/yellow] (held at its edge; column at_table_bound): "
                      + _bound_places(bound))
    table = Table(title="best VMG")
    for col in ("TWS kn", "upwind TWA", "VMG kn", "speed kn", "downwind TWA", "VMG kn ",
                "speed kn "):
        table.add_column(col, justify="right")
    for r in best.itertuples():
        table.add_row(f"{r.tws_kn:g}", f"{r.upwind_twa_deg:.1f}°", f"{r.upwind_vmg_kn:.2f}",
                      f"{r.upwind_speed_kn:.2f}", f"{r.downwind_twa_deg:.1f}°",
                      f"{r.downwind_vmg_kn:.2f}", f"{r.downwind_speed_kn:.2f}")
    console.print(table)


def _bound_places(points) -> str:
    """``leeway 12° at TWA 30° (TWS 8, 10 kn); ...``: the points at a bound of the hull
    table (:func:`carene.sim.summaries.table_bound_points`), by bound and TWA."""
    groups: dict = {}
    for p in points:
        groups.setdefault((p["bound"], p["twa_deg"]), []).append(p["tws_kn"])
    return "; ".join(f"{b} at TWA {twa:g}° (TWS {', '.join(f'{t:g}' for t in tws)} kn)"
                     for (b, twa), tws in groups.items())


def print_sweep(summary: dict, bootstrap: int) -> None:
    """``carene sweep``: jobs and points converged, the hulls sailed though not tested for
    their boat, the replicas' spread."""
    console.print(f"{_count(summary['jobs'], 'polar')}, {summary['converged']} of "
                  f"{_count(summary['points'], 'point')} converged")
    for m in summary.get("hull_mismatch", []):
        for p in m["problems"]:
            console.print(f"  [yellow]warning[/yellow]: {m['boat']} on {m['hull']}: {p} "
                          "(sailed anyway: --allow-mismatch)")
    if bootstrap:
        whose = "replica's" if bootstrap == 1 else "replicas'"
        console.print(f"the {bootstrap} {whose} boat speed: standard deviation "
                      f"{summary['speed_sd_kn']['median']:.3f} kn at the median point, "
                      f"{summary['speed_sd_kn']['max']:.3f} kn at worst")


# ------------------------------------------------------------------------------------ rehearse

def print_rehearsal(table, summary: dict, with_polar: bool) -> None:
    """``carene rehearse``: the caveat, notes, the per-plan medians with their spread over
    seeds, and the plan picked."""
    from rich.markup import escape

    metric, target, seeds = summary["metric"], summary["target"], summary["seeds"]
    notes([escape(summary["caveat"]), *(escape(n) for n in summary["notes"])])
    t = Table(title=f"rehearsal: medians over {_count(seeds, 'seed')} (spread: lowest to "
                    "highest seed)")
    cols = [("plan", "plan"), ("truth", "truth"), ("hours", "h"), ("days", "days"),
            ("heldout_ct_mean %", "held-out CT %"),
            ("ct_ship cv %", f"{summary.get('folds', 5)}-fold CV CT %")]
    if with_polar:
        cols += [("polar_mean %", "polar mean %"), ("polar_p95 %", "polar 95th %"),
                 ("polar_max %", "polar worst %")]
    cols += [("rank", "rank"), ("pareto", "Pareto")]
    for _, head in cols:
        t.add_column(head, justify="left" if head in ("plan", "truth") else "right")
    for _, r in table.iterrows():
        row = []
        for key, _ in cols:
            v = r[key]
            if key == "heldout_ct_mean %" and v != v:
                row.append("none untested")     # a full factorial leaves no combination out
            elif key == metric and f"{key} min" in table:
                row.append(f"{v:.2f} ({r[f'{key} min']:.2f}–{r[f'{key} max']:.2f})")
            elif isinstance(v, bool) or key == "pareto":
                row.append("yes" if v else "")
            elif isinstance(v, str):
                row.append(v)
            else:
                row.append(f"{v:.3g}" if key != "rank" else f"{int(v)}")
        t.add_row(*row)
    console.print(t)
    # the metric in words, not its column's name (heldout_ct_mean)
    picked = summary["picked"]
    what = {"heldout_ct_mean %": "the mean CT error at the untested combinations",
            "polar_p95 %": "the polar's 95th-percentile speed error"}.get(
        metric, metric.replace(" %", ""))
    if picked is None and metric == "heldout_ct_mean %" and not table[metric].notna().any():
        console.print("no plan leaves a level combination untested: the held-out CT error "
                      "is not defined (--boat judges the plans by the polar instead)")
    elif picked is None:
        console.print(f"no plan reaches {what} <= {target:g} % on the campaign's hull")
    else:
        console.print(f"[bold]pick[/bold] for {what} <= {target:g} %: "
                      f"{picked['plan']}: {picked['hours']:.1f} h over "
                      f"{_count(round(picked['days']), 'day')}")


# -------------------------------------------------------------------------------------- simulate

def print_race(summary: dict, boat_name: str) -> None:
    s = summary
    console.print(f"{boat_name}, {s['tws_kn']:g} kn: best VMG at TWA {s['target_twa_deg']:.1f}° "
                  f"(apparent {s['target_awa_deg']:.1f}° at the masthead)")
    if not s["completed"]:
        console.print(f"[yellow]{s['message']}[/yellow]")
    console.print(f"the left boat's lead to windward: {s['start_lead_m']:.1f} m at the "
                  f"start, [bold]{s['final_lead_m']:.1f} m[/bold] after {s['end_time_s']:g} s "
                  f"(gain {s['gain_m']:+.1f} m; interaction: {s['interaction']})")
    if s["outside_hull_model_samples"]:
        # the VPP's words for the same bound (print_polar): held at the table's edge
        n = s["outside_hull_model_samples"]
        console.print(f"  [yellow]{_count(n, 'sample')} {'sails' if n == 1 else 'sail'} beyond a "
                      "bound of the hull table[/yellow] (held at its edge; column "
                      "outside_hull_model)")
    console.print(f"sailed in {s['wall_time_s']:.2f} s: {s['real_time_factor']:.0f} times "
                  "real time")


def print_tack(summary: dict, boat_name: str, tack_at: float) -> None:
    s = summary
    if not s["completed"]:
        console.print(f"[yellow]{s['message']}[/yellow]")
    r = s["recovery_s"]
    rec = "99 % not regained within the run" if r is None or r != r else \
        f"99 % regained after {r:.1f} s"
    console.print(f"{boat_name}, {s['tws_kn']:g} kn, tack at {tack_at:g} s: "
                  f"{s['distance_lost_m']:.1f} m lost to windward; speed "
                  f"{s['speed_before_mps']:.2f} → {s['speed_min_mps']:.2f} m/s, {rec}")
