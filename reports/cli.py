"""The ``carene`` command line: plan a campaign, and later reduce, fit, sail and report it.

Each command checks its options (:mod:`.options`), reads, calls the library (:mod:`carene.api`
and the packages), prints (:mod:`.console`; ``--json``: its result for scripts) and writes
(:mod:`carene.outputs`: atomically, never over a user's file without ``--force``). Bad input is
one line ``error: <file>[:<row>]: <what>``, exit status 2 (:mod:`.main`, the entry point).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from carene.reports.main import main, print_version, run, write  # noqa: F401  (first: BLAS)

import typer  # noqa: E402

from carene import api  # noqa: E402  (each of its functions imports what it needs)
from carene.artefacts import artefact_path, artefact_text  # noqa: E402
from carene.inputs import InputError, read_csv  # noqa: E402,F401
from carene.outputs import check_outputs, to_csv  # noqa: E402,F401
from carene.reports import console as show, options as opt  # noqa: E402
from carene.reports.coercion import CommandGroup  # noqa: E402
from carene.reports.console import console, figure, finish, progress  # noqa: E402
from carene.reports.options import blame, fail  # noqa: E402
from carene.sim import summaries as sim_summaries  # noqa: E402

app = typer.Typer(
    name="carene",
    help="Towing-tank campaigns for sailing yachts: plan the tests, reduce and fit the "
         "measurements, sail the fitted hull.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Help texts as written: "[hull] and [tank]" and "a:b:step" are not markup.
    rich_markup_mode=None,
    cls=CommandGroup,   # options coerced without pydantic where the answer is certain
)
simulate_app = typer.Typer(help="Sail the hull in time: the reference paper's two-boat race, "
                           "a tack.", no_args_is_help=True, cls=CommandGroup)
app.add_typer(simulate_app, name="simulate")

NO_TANK = "the campaign has no [tank] section: a run sheet needs the tank's times"
ACCEPT_EDITED = typer.Option(False, "--accept-edited-hull", help="Use a hull file changed "
                             "since carene wrote it (its checksum no longer matches).")


@app.callback()
def _main_options(
    version: bool = typer.Option(False, "--version", callback=print_version, is_eager=True,
                                 help="Print carene's version and exit."),
):
    """Towing-tank campaigns for sailing yachts: plan the tests, reduce and fit the
    measurements, sail the fitted hull."""


@app.command()
def init(
    directory: Path = typer.Argument(..., help="Folder to write the default files into."),
    example: Optional[str] = typer.Option(None, "--example", help="An example campaign "
                                          "instead: sysser1 (the DSYHS Sysser 1 towing test "
                                          "in its published columns) or heel-leeway (three "
                                          "heels, three leeways, five speeds, trim held)."),
    force: bool = typer.Option(False, "--force", help="Overwrite files that exist."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """Write the embedded default files (the First Class 8 campaign and boat) into DIRECTORY,
    commented, for you to start from."""
    from carene.data import DEFAULT_FILES, EXAMPLES, read_text

    if example is not None and example not in EXAMPLES:
        fail(f"--example must be one of {', '.join(EXAMPLES)}, got {example!r}")
    files = DEFAULT_FILES if example is None else EXAMPLES[example]
    items = [(directory / name, read_text(resource)) for resource, name in files.items()]
    write(items, force)
    written = [str(p) for p, _ in items]
    finish(as_json, {"written": written}, lambda: None, *written)


@app.command()
def plan(
    campaign: Path = typer.Argument(..., help="Campaign file (TOML)."),
    out: Optional[Path] = typer.Option(None, "--out", help="Write the run sheet (CSV) here."),
    runs: Optional[int] = typer.Option(None, "--runs", help="Budget of configurations "
                                       "(default: the campaign's plan.runs)."),
    order: Optional[int] = typer.Option(None, "--order", help="Order of the effects model the "
                                        "plan must estimate: 1, 2 or 3 (default: plan.order)."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0,
                                       help="Seed of the search and of any "
                                       "randomisation (default: plan.seed)."),
    order3_degree: Optional[int] = typer.Option(None, "--order3-degree", help="Smooth "
                                                "order-3 tables of this polynomial degree "
                                                "(default: plan.order3_degree; 0: full tables)."),
    randomise: Optional[bool] = typer.Option(None, "--randomise/--no-randomise",
                                             help="Shuffle within ballast and attitude blocks."),
    whole_plots: Optional[int] = typer.Option(
        None, "--whole-plots", help="A split-plot plan: this many set-ups of attitude and ballast "
        "(whole plots), every speed swept in each (default: plan.whole_plots; 0: not split)."),
    augment: Optional[Path] = typer.Option(None, "--augment", help="Runs already made "
                                           "(a run sheet or measurements): add the --runs "
                                           "configurations that most raise the D-criterion "
                                           "given them, scheduled after their last day."),
    force: bool = typer.Option(False, "--force", help="Overwrite --out if it exists."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """Build the best orthogonal plan for the campaign's levels and budget, say why it is the
    best, and order it into a run sheet with a time estimate."""
    from carene.doe.campaign import line_of
    from carene.doe.planner import BudgetError
    from carene.doe.planning import augment_campaign, plan_campaign
    from carene.doe.schedule import validate_run_sheet

    c = api.read_campaign(campaign)
    budget = opt.budget(runs, c, augment is not None)
    the_order, degree = opt.order(order, c), opt.order3_degree(order3_degree, c)
    the_seed = seed if seed is not None else c.plan.seed
    inputs = {"campaign": campaign, "augment": augment}
    if out is not None:   # before the search, which takes a while
        check_outputs([out, artefact_path(out)], inputs.values(), force)
        if c.tank is None and augment is None:
            fail(NO_TANK, str(campaign))
    if augment is not None:   # D-optimal configurations added to the runs made
        made = validate_run_sheet(read_csv(augment), c.factors, str(augment), held=c.held_columns)
        with blame(augment):
            cp = augment_campaign(c, made, runs, the_order, the_seed, degree)
        if out is not None and cp.sheet is None:
            fail(NO_TANK, str(campaign))
    else:
        split = whole_plots if whole_plots is not None else c.plan.whole_plots
        rnd = randomise if randomise is not None else c.plan.randomise
        with progress(as_json) as bar, blame(campaign, row=line_of(c, "plan", "whole_plots")), \
                blame(campaign, BudgetError, row=None if runs is not None
                      else line_of(c, "plan", "runs")):
            bar.add_task("searching the plans (fractions, arrays, D-optimal exchange)", total=None)
            cp = plan_campaign(c, budget, the_order, the_seed, degree, rnd, split)
    if out is not None:
        meta = artefact_text("plan", inputs, {"settings": cp.settings, "plan": cp.summary})
        write([(out, to_csv(cp.sheet.table)), (artefact_path(out), meta)], force, inputs.values())
        if augment is None:
            cp.summary["out"] = str(out)
    finish(as_json, cp.summary, lambda: show.print_augment(cp) if augment is not None
            else show.print_campaign_plan(cp, c.held_columns if c.held else {}), out)


@app.command()
def tank(
    campaign: Path = typer.Argument(..., help="Campaign file (TOML) with [hull] and [tank]."),
    plan_csv: Path = typer.Argument(..., help="Run sheet from `carene plan`."),
    out: Path = typer.Option(..., "--out", help="Write the measurements (CSV) here."),
    truth: Optional[Path] = typer.Option(None, "--truth", help="Also write the truth behind "
                                         "every run (true forces, faults applied)."),
    seed: Optional[int] = typer.Option(
        None, "--seed", min=0, help="Seed of the imperfections (default: virtual_tank.seed)."),
    perfect: bool = typer.Option(False, "--perfect", help="No noise, drift, bad runs or "
                                 "temperature changes: measure the truth itself."),
    force: bool = typer.Option(False, "--force", help="Overwrite outputs that exist."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """Test a run sheet in the virtual towing tank: a Delft (DSYHS) hull at model scale,
    semi-captive with heave free, with dynamometer noise, drift, temperature changes between
    days and the occasional bad run."""
    from carene.sanity import read_runs

    c = api.read_campaign(campaign)
    check_outputs([out, truth], [campaign, plan_csv], force)
    with blame(campaign):
        faults = api.tank_faults(c, seed, perfect)
    sheet = read_runs(plan_csv, c)
    with blame(campaign):
        measured, truth_frame = api.virtual_tank(c, sheet, faults=faults)
    write([(out, to_csv(measured)), (truth, to_csv(truth_frame) if truth is not None else None)],
          force, inputs=[campaign, plan_csv])
    summary = {**sim_summaries.tank_summary(measured, truth_frame, faults), "out": str(out),
               "truth": str(truth) if truth else None}
    finish(as_json, summary, lambda: show.print_tank(summary, measured))


@app.command()
def scale(
    campaign: Path = typer.Argument(..., help="Campaign file (TOML)."),
    measured_csv: Path = typer.Argument(..., help="Measurements (from a tank or `carene tank`)."),
    out: Path = typer.Option(..., "--out", help="Write both scales side by side (CSV) here."),
    ship_water: str = typer.Option("sea", "--ship-water", help="Full-scale water: sea or fresh."),
    ship_temp: float = typer.Option(15.0, "--ship-temp", help="Full-scale water temperature, °C "
                                    "(ITTC standard: 15)."),
    line: str = typer.Option("ittc1957", "--line", help="Friction line: ittc1957 or hughes."),
    roughness: bool = typer.Option(False, "--roughness", help="Add the ITTC-1978 roughness "
                                   "allowance at full scale."),
    fn_max: float = typer.Option(0.2, "--fn-max", help="Highest Froude number of the Prohaska "
                                 "points."),
    per_heel: bool = typer.Option(False, "--per-heel", help="Also fit one form factor per heel "
                                  "angle, where the runs allow."),
    form_factor: Optional[float] = typer.Option(None, "--form-factor", help="Use this 1 + k "
                                                "instead of Prohaska's."),
    convention: str = typer.Option("ittc", "--convention", help="Friction convention: ittc "
                                   "(ITTC-57 on LWL with 1 + k) or dsyhs (ITTC-57 on 0.7 LWL, "
                                   "k = 0, and Rr/(rho g V) beside the KK 2008 regression)."),
    force: bool = typer.Option(False, "--force", help="Overwrite --out if it exists."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """Reduce the measurements the ITTC way: flag the runs not to trust, find the form factor
    by Prohaska, and carry every run to full scale (CT with the form factor for drag,
    lambda^3 / lambda^4 for side force and moments)."""
    c = api.read_campaign(campaign)
    opt.reduction(ship_water, ship_temp, line, form_factor, convention)
    check_outputs([out, artefact_path(out)], [campaign, measured_csv], force)
    frame = api.read_measurements(measured_csv, c)
    with blame(measured_csv):
        red = api.reduce(c, frame, ship_water, ship_temp, line, roughness, fn_max, per_heel,
                         form_factor, convention)
    summary = {**red.summary_dict(), "out": str(out), "convention": convention}
    dsyhs = api.compare_dsyhs(red, c) if convention == "dsyhs" else None
    if dsyhs is not None:
        summary["rr_per_weight_vs_kk2008"] = dsyhs.to_dict(orient="records")
    meta = artefact_text("scale", {"campaign": campaign, "measurements": measured_csv},
                         {"settings": red.settings_dict(), "fn_max": fn_max,
                          "per_heel": per_heel, "reduction": summary})
    write([(out, to_csv(red.table)), (artefact_path(out), meta)], force,
          inputs=[campaign, measured_csv])
    finish(as_json, summary, lambda: show.print_reduction(red, summary, dsyhs, c.model.scale))


@app.command()
def fit(
    ctx: typer.Context,
    campaign: Path = typer.Argument(..., help="Campaign file (TOML)."),
    fullscale_csv: Path = typer.Argument(..., help="Reduced measurements (`carene scale`)."),
    out: Path = typer.Option(..., "--out", help="Write the fitted hull (JSON) here."),
    order: Optional[int] = typer.Option(None, "--order", help="Highest order of interactions: "
                                        "1, 2 or 3 (default: the campaign's plan.order)."),
    scale_: str = typer.Option("ship", "--scale", help="Fit at ship or model scale."),
    responses: Optional[str] = typer.Option(None, "--responses", help="Comma-separated "
                                            "responses (default: ct, forces and moments, sinkage)."),
    factors_opt: Optional[str] = typer.Option(None, "--factors", help="Comma-separated subset "
                                              "of speed, heel, trim, leeway, displacement."),
    folds: int = typer.Option(10, "--folds", help="Cross-validation folds (over configurations)."),
    aliased: bool = typer.Option(False, "--aliased", help="Fit even with fewer runs than "
                                 "parameters (the aliased contrasts are listed)."),
    order3_degree: Optional[int] = typer.Option(None, "--order3-degree", help="Smooth "
                                                "order-3 tables of this polynomial degree "
                                                "(default: plan.order3_degree; 0: full tables)."),
    keep_flagged: bool = typer.Option(False, "--keep-flagged", help="Fit the flagged runs too."),
    store: str = typer.Option("best", "--store", help="Which model each response keeps in the "
                              "file: 'best' (the order that cross-validates best) or 'asked'."),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of the cross-validation folds."),
    force: bool = typer.Option(False, "--force", help="Overwrite --out if it exists."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """Fit each response as mean + main effects + order-2 (+ order-3) interactions, each a
    table over the factor levels, and print the reference paper's error table by order, in
    sample and cross-validated."""
    c = api.read_campaign(campaign)
    the_order = opt.order(order, c)
    opt.one_of(scale_, ("ship", "model"), "--scale")
    opt.at_least(folds, 2, "--folds")
    opt.one_of(store, ("best", "asked"), "--store")
    check_outputs([out], [campaign, fullscale_csv], force)
    chosen = opt.subset(opt.names(factors_opt), [f.name for f in c.factors], "--factors")
    wanted = opt.names(responses)
    frame = api.read_reduction(fullscale_csv, c, wanted, scale_)
    degree = opt.order3_degree(order3_degree, c)
    with progress(as_json) as bar, blame(fullscale_csv):
        task = bar.add_task("fitting and cross-validating", total=None)
        hull = api.fit_hull(frame, c, fullscale_csv, order=the_order, responses=wanted,
                            factors=chosen, scale=scale_, folds=folds, seed=seed, store=store,
                            order3_degree=degree if degree else 0, keep_flagged=keep_flagged,
                            aliased=aliased, progress=lambda done, total, what: bar.update(
                                task, completed=done, total=total, description=what))
    write([(out, hull.dumps())], force)
    summary = {**hull.summary_dict(bool(c.plan.whole_plots)), "out": str(out)}
    from carene.fits.summaries import fit_notes

    folds_given = ctx.get_parameter_source("folds").name != "DEFAULT"
    summary["notes"] = summary.get("notes", []) + fit_notes(
        hull, folds, degree, folds_given, degree_given=order3_degree is not None)
    finish(as_json, summary, lambda: (show.print_fit(hull, summary.get("error_strata")),
                                      show.notes(summary["notes"])), out)


@app.command()
def vpp(
    boat_toml: Path = typer.Argument(..., help="Boat file (TOML, full scale)."),
    hull_json: Optional[Path] = typer.Option(None, "--hull", help="A fitted hull (from `carene "
                                             "fit`, ship scale) instead of the Delft hull."),
    tws: str = typer.Option("4:20:2", "--tws", help="True wind speeds, knots (a:b:step or a,b)."),
    twa: str = typer.Option("30:180:5", "--twa", help="True wind angles, degrees, 0 to 180."),
    out: Optional[Path] = typer.Option(None, "--out", help="Write the polar table (CSV) here."),
    polar_file: Optional[list[Path]] = typer.Option(
        None, "--polar-file", help="Also write the polar for routing tools, in the format its "
        "suffix names: .pol (OpenCPN, qtVlm: TWA x TWS with TWA 0 and TWS 0), .txt "
        "(Expedition), .csv (plain, one row a point with its flags); may be repeated."),
    allow_mismatch: bool = typer.Option(
        False, "--allow-mismatch", help="Sail a hull file whose ship LWL or tested displacements "
        "do not fit the boat (warned with the figures) instead of refusing it."),
    plot: Optional[Path] = typer.Option(None, "--plot", help="Write the polar diagram (PNG)."),
    accept_edited: bool = ACCEPT_EDITED,
    force: bool = typer.Option(False, "--force", help="Overwrite outputs that exist."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """Predict how the boat sails: for each true wind speed and angle, the steady state where
    the sails balance the hull (the boat's Delft hull, or the fitted hull given with --hull):
    speed, heel, leeway, rudder, reef, flat, crew and trim, with each point's convergence
    status; the best upwind and downwind VMG per wind speed."""
    from carene.reports.exports import POLAR_FORMATS, unsolved_blank, write_polar_file
    from carene.sim.vpp import VPP, best_vmg

    polar_files = opt.suffixes(polar_file or [], POLAR_FORMATS, "--polar-file")
    meta_out = artefact_path(out) if out is not None else None
    check_outputs([out, meta_out, *polar_files, plot], [boat_toml, hull_json], force)
    opt.png(plot)
    boat = api.read_boat(boat_toml)
    fitted = api.load_hull(hull_json, accept_edited, "ship") if hull_json else None
    tws_kn = opt.grid(tws, "--tws", *opt.TWS_KN, "kn")
    twa_deg = opt.grid(twa, "--twa", 0.0, 180.0, "deg")
    with progress(as_json) as bar:
        task = bar.add_task("tabulating the hull and building the VPP", total=None)
        with blame(hull_json):
            # from the cache of hull tables where this file and boat were sailed before
            table = api.cached_hull_table(boat, hull_json, accept_edited,
                                          "warn" if allow_mismatch else "refuse")
        solver = VPP(boat, table)
        bar.update(task, description=f"solving {len(tws_kn) * len(twa_deg)} points")
        polar = solver.polar(tws_kn, twa_deg)
    best = best_vmg(polar, solver)
    exported = [write_polar_file(polar, pf.suffix, boat.name) for pf in polar_files]
    meta = artefact_text("vpp", {"boat": boat_toml, "hull": hull_json},
                         {"boat_name": boat.name, "tws_kn": list(tws_kn),
                          "twa_deg": list(twa_deg), "converged": int(polar["converged"].sum()),
                          "points": int(len(polar)),
                          # a hull not tested for the boat, sailed with --allow-mismatch
                          "hull_mismatch": list(table.box.get("mismatch") or []),
                          # the solved beat and run, which the report shows (not the grid's)
                          "best_vmg": best.to_dict(orient="records")}) if out is not None else None
    write([(out, to_csv(unsolved_blank(polar)) if out is not None else None), (meta_out, meta),
           *[(pf, texts[0]) for pf, texts in zip(polar_files, exported)],
           (plot, figure(plot, "polar_diagram", polar))], force, inputs=[boat_toml, hull_json])
    summary = sim_summaries.polar_summary(polar, best, boat, fitted, "delft" if fitted is None
                                          else str(hull_json), table.box)
    summary["polar_file_points_interpolated"] = filled = max((n for _, n in exported), default=0)
    finish(as_json, summary, lambda: show.print_polar(summary, boat, polar, best, filled),
            out, *polar_files, plot)

@app.command()
def sweep(
    boats: list[Path] = typer.Argument(..., help="Boat files (TOML, full scale)."),
    hulls: Optional[list[Path]] = typer.Option(None, "--hull", help="Fitted hulls (ship "
                                               "scale); each boat sails each hull (default: "
                                               "its Delft hull)."),
    bootstrap: int = typer.Option(0, "--bootstrap", help="Replicas of the (one) fitted hull, "
                                  "refitted with its residuals drawn with replacement."),
    campaign: Optional[Path] = typer.Option(None, "--campaign", help="The campaign the hull "
                                            "was fitted on (for --bootstrap)."),
    fullscale_csv: Optional[Path] = typer.Option(None, "--fullscale", help="Its full-scale "
                                                 "measurements (for --bootstrap)."),
    tws: str = typer.Option("4:20:4", "--tws", help="True wind speeds, knots."),
    twa: str = typer.Option("30:180:10", "--twa", help="True wind angles, degrees."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Local processes (default: "
                                          "the cores)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="A Dask scheduler's "
                                            "address instead of local processes."),
    seed: int = typer.Option(0, "--seed", min=0, help="Seeds the bootstrap."),
    out: Path = typer.Option(..., "--out", help="Write every job's polar (CSV) here."),
    spread: Optional[Path] = typer.Option(None, "--spread", help="With --bootstrap: write the "
                                          "replicas' spread per TWS and TWA (CSV)."),
    allow_mismatch: bool = typer.Option(
        False, "--allow-mismatch", help="Sail hull files whose ship LWL or tested "
        "displacements do not fit a boat (warned with the figures) instead of refusing them."),
    accept_edited: bool = ACCEPT_EDITED,
    force: bool = typer.Option(False, "--force", help="Overwrite outputs that exist."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """Polars of many boats, many fitted hulls, or bootstrap replicas of one fit (the tank's
    uncertainty carried into the polar), in parallel on local processes or a Dask cluster."""
    from dataclasses import replace

    from carene.sim.sweep import mismatches, polar_spread, run_sweep, sweep_jobs
    from carene.sim.vpp import mismatch_refusal

    tws_kn = opt.grid(tws, "--tws", *opt.TWS_KN, "kn")
    twa_deg = opt.grid(twa, "--twa", 0.0, 180.0, "deg")
    if spread is not None and not bootstrap:
        fail("--spread needs --bootstrap (the spread is the replicas')")
    inputs = [*boats, *(hulls or []), campaign, fullscale_csv]
    check_outputs([out, spread], inputs, force)
    opt.at_least(workers, 1, "--workers")
    if bootstrap < 0:
        fail(f"--bootstrap must not be negative, got {bootstrap}")
    boat_objs = [(str(b), api.read_boat(b)) for b in boats]
    hull_objs = [(str(h), api.load_hull(h, accept_edited, "ship")) for h in (hulls or [])]
    # every boat x hull pair checked before any work (a refusal in a worker was a traceback)
    misfits = mismatches(boat_objs, hull_objs)
    if misfits and not allow_mismatch:
        b, h, problems = misfits[0]
        n = len(misfits) - 1
        more = f"; and {n} more boat and hull pair{'s' if n > 1 else ''}" if n else ""
        fail(mismatch_refusal(problems, api.ALLOW_MISMATCH).replace(
            "this boat", f"the boat {b}", 1) + more, h)
    if bootstrap:
        if len(hull_objs) != 1 or campaign is None or fullscale_csv is None:
            fail("--bootstrap needs exactly one --hull and its --campaign and --fullscale")
        jobs = api.bootstrap_jobs(boat_objs, *hull_objs[0], bootstrap, seed, tws_kn, twa_deg,
                                  campaign, fullscale_csv)
    else:
        jobs = sweep_jobs(boat_objs, hull_objs, tws_kn, twa_deg)
    if misfits:
        jobs = [replace(j, mismatch="warn") for j in jobs]
    with progress(as_json) as bar, blame(None, RuntimeError):
        task = bar.add_task(f"{len(jobs)} polar{'' if len(jobs) == 1 else 's'}",
                            total=len(jobs))
        polars = run_sweep(jobs, workers, scheduler, lambda _: bar.advance(task))
    sp = polar_spread(polars[polars["replica"] > 0]) if bootstrap else None
    write([(out, to_csv(polars)), (spread, to_csv(sp) if spread is not None else None)],
          force, inputs=inputs)
    summary = {**sim_summaries.sweep_summary(polars, len(jobs), sp, misfits), "out": str(out)}
    finish(as_json, summary, lambda: show.print_sweep(summary, bootstrap), out, spread)


@app.command()
def rehearse(
    campaign: Path = typer.Argument(..., help="Campaign file (TOML) with [hull] and [tank]."),
    plans: Optional[list[Path]] = typer.Option(None, "--plans", help="Run sheets (CSV) to "
                                               "rehearse beside the planner's candidates."),
    budgets: str = typer.Option("128,192,256,384,512", "--budgets", help="A ladder of "
                                "budgets (configurations), comma-separated; 'none' for none."),
    seeds: int = typer.Option(4, "--seeds", help="Seeds of the tank's faults per plan."),
    boat_toml: Optional[Path] = typer.Option(None, "--boat", help="Boat file (TOML) to sail "
                                             "the fitted hull and the truth's polars (default: "
                                             "no polar, CT errors only)."),
    target: float = typer.Option(1.0, "--target", help="The polar's 95th-percentile speed "
                                 "error to reach, % (with --boat; else the held-out CT's "
                                 "mean error)."),
    perturbed: bool = typer.Option(True, "--perturbed/--no-perturbed", help="Also rehearse on "
                                   "a perturbed truth (the Delft regression with its error "
                                   "on a real hull added)."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Local processes (default: "
                                          "the cores)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="A Dask scheduler's "
                                            "address instead of local processes."),
    cache: Optional[Path] = typer.Option(None, "--cache", help="Folder keeping each plan and "
                                         "seed's result (default: beside --out, "
                                         "<out>.cache); a re-run with more seeds adds to it."),
    out: Path = typer.Option(..., "--out", help="Write the per-plan table (CSV) here; the "
                                                "per-run records go beside it."),
    plot: Optional[Path] = typer.Option(None, "--plot", help="Write the trade-off figure (PNG)."),
    force: bool = typer.Option(False, "--force", help="Overwrite outputs that exist."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """Rehearse the campaign before booking the tank: for each candidate plan, the virtual
    tank with several seeds of its faults, the reduction and the fit, and the fitted hull's
    accuracy (CT at untested configurations, the polar against the truth's) per hour of
    tank time; the cheapest plan that meets the target named."""
    from carene.sim.rehearsal import (REHEARSAL_FOLDS, candidate_plans, pick_plan,
                                      rehearse as run_rehearsal)

    c = api.read_campaign(campaign)
    if c.tank is None:
        fail("the campaign has no [tank] section: a rehearsal needs the tank", str(campaign))
    opt.at_least(seeds, 1, "--seeds")
    opt.positive(target, "--target", "a positive percentage")
    ladder = opt.budgets(budgets)
    runs_out = out.with_name(out.stem + ".runs.csv")
    check_outputs([out, runs_out, artefact_path(out), plot], [campaign, boat_toml, *(plans or [])],
                  force)
    opt.png(plot)
    boat = None if boat_toml is None else api.read_boat(boat_toml)
    sheets = [(p.name, read_csv(p, keep_default_na=False)) for p in plans or []]
    with progress(as_json) as bar:
        task = bar.add_task("planning the candidates", total=None)
        with blame(None, (KeyError, ValueError), "a plan file does not match the campaign: "):
            cands, notes = candidate_plans(c, ladder, sheets)
        bar.update(task, description=f"rehearsing {len(cands)} plans x {seeds} seeds",
                   total=len(cands) * seeds * (2 if perturbed else 1), completed=0)
        result = run_rehearsal(c, cands, range(1, seeds + 1), boat, perturbed, workers,
                               scheduler, cache or out.with_name(out.stem + ".cache"),
                               lambda _: bar.advance(task))
    metric = "polar_p95 %" if boat is not None else "heldout_ct_mean %"
    picked = pick_plan(result.plans, metric, target)
    summary = {**sim_summaries.rehearsal_summary(result, metric, target, picked, seeds, notes),
               # the rehearsal's cross-validation: 5-fold, not carene fit's default 10 (the
               # two CV errors differed under one label: 10.9 % and 4.1 %; the newcomer)
               "folds": REHEARSAL_FOLDS,
               "out": str(out)}
    meta = artefact_text("rehearse", {"campaign": campaign, "boat": boat_toml},
                         {"rehearsal": summary})
    png = figure(plot, "rehearsal_tradeoff", result.plans, metric, target,
                  None if picked is None else picked["plan"])
    write([(out, to_csv(result.plans)), (runs_out, to_csv(result.runs)),
           (artefact_path(out), meta), (plot, png)], force, inputs=[campaign, boat_toml])
    finish(as_json, summary, lambda: show.print_rehearsal(result.plans, summary, boat is not None),
            out, runs_out, plot)


@simulate_app.command("race")
def simulate_race(
    ctx: typer.Context,
    boat_toml: Path = typer.Argument(..., help="Boat file (TOML, full scale, with [inertia])."),
    hull_json: Optional[Path] = typer.Option(None, "--hull", help="A fitted hull (ship scale) "
                                             "instead of the Delft hull."),
    tws: float = typer.Option(5.0, "--tws", help="True wind speed, knots."),
    duration: float = typer.Option(250.0, "--duration", help="Seconds to sail."),
    tack_at: str = typer.Option("125", "--tack-at", help="Times both boats tack (s, comma-"
                                "separated), or 'none'."),
    gain: float = typer.Option(2.0, "--gain", help="The helm's proportional gain on the "
                               "apparent wind angle (deg of rudder per deg)."),
    separation: float = typer.Option(2.0, "--separation", help="Crosswind separation at the "
                                     "start, in waterline lengths."),
    windward: float = typer.Option(4.0, "--windward", help="How far the left boat starts to "
                                   "windward (m)."),
    interaction: str = typer.Option("vortex", "--interaction", help="vortex, wake, both or none."),
    k: float = typer.Option(1.0, "--k", help="Tuning factor of the vortex's strength, "
                            "either model (1: as the model computes it)."),
    vortex_model: str = typer.Option("lifting_line", "--vortex-model", help="lifting_line "
                                     "(the rig and its image, its strength from the rig's "
                                     "geometry) or point (the paper's 2-D vortex)."),
    gz: str = typer.Option("auto", "--gz", help="Righting arm: linear (GM sin heel, as the "
                           "paper), wall_sided, curve (the boat file's), or auto (its curve "
                           "if it has one, else linear)."),
    out: Optional[Path] = typer.Option(None, "--out", help="Write both tracks (CSV) here."),
    plot: Optional[Path] = typer.Option(None, "--plot", help="Write the tracks and the gain (PNG)."),
    accept_edited: bool = ACCEPT_EDITED,
    force: bool = typer.Option(False, "--force", help="Overwrite outputs that exist."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """The reference paper's match race: two identical boats beat to windward from rest in a
    steady wind, each on a proportional helm at the best-VMG apparent wind angle, the left one
    a little to windward; prints the distance it gains to windward."""
    import time

    from carene.columns import columns_csv
    from carene.sim.control import SimulationError
    from carene.sim.race import paper_race

    inter = opt.interaction(interaction, k, separation, vortex_model)
    gz, tacks = opt.righting(gz), opt.times(tack_at, "--tack-at")
    meta_out = artefact_path(out) if out is not None else None
    check_outputs([out, meta_out, plot], [boat_toml, hull_json], force)
    opt.png(plot)
    opt.sailing(tws, duration, gain)
    # a tack given at -10 s or after the end was sailed as no tack at all; the default's
    # 125 s may fall after a short run's end, as no tack
    given = ctx.get_parameter_source("tack_at").name != "DEFAULT"
    for t in tacks:
        opt.tack_time(t, duration if given else float("inf"))
    from carene.sim.control import TURN_S

    opt.tacks_apart(tacks, TURN_S)
    with progress(as_json) as bar:
        boat, table, target = _sim_setup(boat_toml, hull_json, tws, bar, accept_edited,
                                         "--gain: ", gain)
        with blame(boat_toml, SimulationError):
            bar.update(bar.task_ids[0], description=f"sailing {duration:g} s")
            t0 = time.perf_counter()
            race = paper_race(boat, table, target, tws, duration, windward, separation, tacks,
                              inter, gain, gz=gz)
            wall = time.perf_counter() - t0
    meta = artefact_text("simulate race", {"boat": boat_toml, "hull": hull_json},
                         {"tws_kn": tws, "duration_s": duration, "windward_m": windward,
                          "separation": separation, "interaction": interaction, "k": k,
                          # the rest of what was asked (a point-vortex race could not be
                          # told from a lifting-line one; the newcomer)
                          "vortex_model": vortex_model, "gain": gain, "tacks_s": list(tacks),
                          "gz": gz or "auto",
                          "final_lead_m": race.final_lead_m}) if out is not None else None
    # the tracks' CSV from their columns (pandas' own bytes, without importing it: 0.19 s)
    tracks_csv = columns_csv(race.result.columns) if out is not None else None
    write([(out, tracks_csv), (meta_out, meta),
           (plot, None if plot is None else figure(plot, "race_tracks", race.result.tracks,
                                                    race.lead))],
          force, inputs=[boat_toml, hull_json])
    # the vortex's model said beside the mode: the lifting line and the paper's point vortex
    # give different leads
    mode = interaction if interaction in ("wake", "none") else f"{interaction}, {vortex_model}"
    summary = sim_summaries.race_summary(race, target, tws, mode, tacks, wall)
    finish(as_json, summary, lambda: show.print_race(summary, boat.name), out, plot)


@simulate_app.command("tack")
def simulate_tack(
    boat_toml: Path = typer.Argument(..., help="Boat file (TOML, full scale, with [inertia])."),
    hull_json: Optional[Path] = typer.Option(None, "--hull", help="A fitted hull (ship scale) "
                                             "instead of the Delft hull."),
    tws: float = typer.Option(8.0, "--tws", help="True wind speed, knots."),
    tack_at: float = typer.Option(20.0, "--tack-at", help="When to tack (s)."),
    duration: float = typer.Option(90.0, "--duration", help="Seconds to sail."),
    gain: float = typer.Option(1.0, "--gain", help="The helm's proportional gain."),
    integral_gain: float = typer.Option(0.2, "--integral-gain", help="Its integral gain (1/s)."),
    turn: float = typer.Option(8.0, "--turn", help="Seconds of heading hold through the tack."),
    gz: str = typer.Option("auto", "--gz", help="Righting arm: linear, wall_sided, curve or auto."),
    out: Optional[Path] = typer.Option(None, "--out", help="Write the track (CSV) here."),
    plot: Optional[Path] = typer.Option(None, "--plot", help="Write the tack's history (PNG)."),
    accept_edited: bool = ACCEPT_EDITED,
    force: bool = typer.Option(False, "--force", help="Overwrite outputs that exist."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """One tack from steady upwind sailing (the VPP's best VMG), against the same boat not
    tacking: the distance lost to windward and the time to regain the speed."""
    import pandas as pd

    from carene.sim.control import SimulationError
    from carene.sim.race import tack_test

    opt.tack_time(tack_at, duration, turn)
    if not turn > 0:
        fail(f"--turn must be positive, got {turn:g}")
    check_outputs([out, plot], [boat_toml, hull_json], force)
    opt.png(plot)
    gz = opt.righting(gz)
    opt.sailing(tws, duration, gain, integral_gain)
    with progress(as_json) as bar:
        boat, table, target = _sim_setup(boat_toml, hull_json, tws, bar, accept_edited,
                                         "--gain / --integral-gain: ", gain, integral_gain)
        with blame(boat_toml, SimulationError):
            bar.update(bar.task_ids[0], description="tacking")
            tk = tack_test(boat, table, target, tws, tack_at, duration, gain, turn, gz=gz,
                           integral_gain=integral_gain)
    track = None if out is None else to_csv(pd.concat([tk.result.tracks, tk.reference.tracks]))
    png = figure(plot, "tack_history", tk.result.boat("tacking"), tk.reference.boat("reference"),
                  tack_at)
    write([(out, track), (plot, png)], force, inputs=[boat_toml, hull_json])
    summary = sim_summaries.tack_summary(tk, target, tws)
    finish(as_json, summary, lambda: show.print_tack(summary, boat.name, tack_at), out, plot)


def _sim_setup(boat_toml, hull_json, tws, bar, accept_edited, gain_option, *gains):
    """Boat, hull table and upwind target (:func:`carene.api.start_upwind`), the helm's
    ``gains`` checked about it (a fault named as ``gain_option``)."""
    from carene.sim.control import SimulationError
    from carene.sim.race import check_helm

    task = bar.add_task("tabulating the hull", total=None)
    boat, table, target = api.start_upwind(boat_toml, hull_json, tws, accept_edited, lambda:
                                           bar.update(task, description="the VPP's best-VMG target"))
    with blame(None, SimulationError, gain_option):
        check_helm(boat, table, target, tws, *gains)
    return boat, table, target


@app.command()
def report(
    folder: Path = typer.Argument(..., help="Campaign folder (campaign.toml, plan.csv, "
                                  "measured.csv, fullscale.csv, hull.json)."),
    out: Path = typer.Option(..., "--out", help="Write the HTML report here."),
    force: bool = typer.Option(False, "--force", help="Overwrite --out if it exists."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
):
    """Write one self-contained HTML report of a campaign: the plan and its diagnostics, the
    run sheet, the form factor and the reduction, the effects model and its error tables,
    every figure inline, and the inputs with their hashes."""
    from carene.reports.html import build_report

    inputs = api.report_inputs(folder)   # the files it reads and their commands' artefacts
    check_outputs([out], inputs, force)
    with progress(as_json) as bar, blame(folder, (FileNotFoundError, ValueError), keep=InputError):
        bar.add_task("building the report", total=None)
        doc, summary = build_report(folder)
    write([(out, doc)], force, inputs)
    summary["out"] = str(out)
    finish(as_json, summary, lambda: console.print(
        f"report with {summary['figures']} figures: [bold]{out.resolve()}[/bold]"))


if __name__ == "__main__":
    run()
