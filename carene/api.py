"""The chain as a library: plan, tank, reduce, fit, sail, race and report, in the field's words.

Each function is what one ``carene`` command does between reading its inputs and printing,
so that a notebook and the command line go through the same objects::

    import carene
    campaign = carene.read_campaign("campaign.toml")
    plan = carene.make_plan(campaign)                  # Plan: .summary(), .design
    sheet = carene.schedule(plan, campaign)            # RunSheet: .table, .total_h
    runs, truth = carene.virtual_tank(campaign, sheet) # or carene.read_measurements(...)
    red = carene.reduce(campaign, runs)                # Reduction: .form_factor, .table
    hull = carene.fit_hull(red, campaign, order=3)     # FittedHull: .summary(), .save()
    polar = carene.sail(carene.read_boat("boat.toml"), hull)   # Polar: .table, .best_vmg()

Nothing here prints or writes unless asked (``FittedHull.save``, :func:`write_report`).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["read_campaign", "make_plan", "schedule", "virtual_tank", "read_measurements",
           "reduce", "fit_hull", "load_hull", "read_boat", "hull_table", "sail", "race",
           "write_report", "compare_dsyhs", "upwind_start", "tank_faults", "report_inputs",
           "read_reduction", "start_upwind", "bootstrap_jobs"]


def read_campaign(path):
    """A campaign file (TOML) as a :class:`~carene.doe.campaign.Campaign`."""
    from carene.doe.campaign import read_campaign as _read

    return _read(path)


def make_plan(campaign, runs: int | None = None, order: int | None = None,
              seed: int | None = None, order3_degree: int | None = None):
    """The best plan within the budget (:func:`carene.doe.planner.make_plan`), the
    campaign's ``[plan]`` settings where an argument is not given (``order3_degree=0``:
    full order-3 tables)."""
    from carene.doe.planner import make_plan as _make

    p = campaign.plan
    degree = p.order3_degree if order3_degree is None else (order3_degree or None)
    return _make(campaign.factors, p.runs if runs is None else runs,
                 p.order if order is None else order, p.seed if seed is None else seed,
                 order3_degree=degree)


def schedule(plan, campaign, randomise: bool | None = None, seed: int | None = None):
    """The run sheet of a plan in the campaign's tank, with its Prohaska and upright-curve
    blocks and daily reference runs (:func:`carene.doe.schedule.schedule`)."""
    from carene.doe.schedule import schedule as _schedule

    if campaign.tank is None:
        raise ValueError("the campaign has no [tank] section: a run sheet needs the tank's times")
    p = campaign.plan
    return _schedule(plan, campaign.tank, randomise=p.randomise if randomise is None else randomise,
                     seed=p.seed if seed is None else seed, reference_runs=p.reference_runs,
                     prohaska=campaign.prohaska, upright_curve=campaign.upright_curve,
                     held=campaign.held_columns)


def tank_faults(campaign, seed: int | None = None, perfect: bool = False):
    """The virtual tank's imperfections (:class:`~carene.sim.tank.TankFaults`): the
    campaign's ``[virtual_tank]`` in its tank's water, seeded (``seed`` None: the campaign's
    ``virtual_tank.seed``); ``perfect``: none, at the campaign's water temperature."""
    from carene.sim.tank import TankFaults

    if campaign.tank is None:
        raise ValueError("the campaign has no [tank] section: the virtual tank needs the tank")
    vt = campaign.virtual_tank
    if perfect:
        return TankFaults.perfect(vt.get("water_temp_C", 15.0), campaign.tank.water)
    return TankFaults.from_campaign({**vt, "water": campaign.tank.water}, seed)


def virtual_tank(campaign, sheet, seed: int | None = None, perfect: bool = False,
                 faults=None):
    """Test a run sheet (a RunSheet or its table) in the virtual tank: the campaign's Delft
    hull at model scale with the tank's faults (``faults``, else :func:`tank_faults` of
    ``seed`` and ``perfect``). Returns ``(measured, truth)`` DataFrames."""
    from carene.sim.delft import DelftHull
    from carene.sim.tank import BoundaryLayer, tow_run_sheet

    if faults is None:
        faults = tank_faults(campaign, seed, perfect)
    table = getattr(sheet, "table", sheet)
    hull = DelftHull.from_particulars(campaign.model)
    # the model's boundary layer as the campaign declares its turbulence stimulation
    return tow_run_sheet(table, hull, faults, BoundaryLayer.from_campaign(campaign))


def read_measurements(path, campaign):
    """A measurement file checked against the campaign's factors: carene's columns, or the
    tank's own through the campaign's ``[measurements]`` section
    (:mod:`carene.fits.tankfile`); every fault is an :class:`~carene.inputs.InputError`
    with the file and line."""
    from carene.fits.components import MEASUREMENT_COLUMNS
    from carene.sanity import check_reduction_inputs, read_runs

    frame = read_runs(path, campaign, MEASUREMENT_COLUMNS, measured=True)
    check_reduction_inputs(frame, str(path))
    return frame


def reduce(campaign, runs, ship_water: str = "sea", ship_temp_C: float = 15.0,
           line: str = "ittc1957", roughness: bool = False, fn_max: float = 0.2,
           per_heel: bool = False, form_factor: float | None = None,
           convention: str = "ittc"):
    """Reduce the measurements the ITTC way (:func:`carene.fits.reduction.reduce_measurements`):
    flags, Prohaska's form factor (or the one given), both scales. Returns a Reduction.

    ``convention``: ``"ittc"`` (ITTC-57 on LWL with 1 + k) or ``"dsyhs"`` (ITTC-57 on 0.7 LWL
    and k = 0, :data:`carene.fits.scaling.CONVENTIONS`; a form factor given with it is a
    ValueError)."""
    from carene.fits.reduction import foil_chords, reduce_measurements
    from carene.fits.scaling import CONVENTIONS, ScaleSettings

    if convention not in CONVENTIONS:
        raise ValueError(f"no friction convention {convention!r}; expected "
                         + " or ".join(CONVENTIONS))
    fraction, fixed_k = CONVENTIONS[convention]
    if fixed_k is not None:
        if form_factor is not None:
            raise ValueError(f"the {convention} convention fixes 1 + k = {fixed_k:g}")
        form_factor = fixed_k
    m = campaign.model
    settings = ScaleSettings(m.scale, m.lwl_m, m.wetted_area_m2,
                             model_water=campaign.tank.water if campaign.tank else "fresh",
                             ship_water=ship_water, ship_temp_C=ship_temp_C, line=line,
                             roughness=roughness, friction_fraction=fraction)
    pro = campaign.prohaska
    return reduce_measurements(runs, settings, campaign.factors,
                               prohaska_trim_deg=pro.trim_deg if pro
                               else campaign.held_value("trim"),
                               prohaska_displacement_kg=pro.displacement_kg if pro
                               else campaign.held_value("displacement"),
                               fn_max=fn_max, per_heel=per_heel, form_factor=form_factor,
                               stimulation=m.turbulence_stimulation,
                               foil_chords_m=foil_chords(m))


def read_reduction(path, campaign, responses=None, scale: str = "ship"):
    """A reduced table (``carene scale``'s CSV) checked for fitting: the columns of the
    ``responses`` at ``scale`` (:func:`carene.fits.fitting.response_columns`), then row by row
    as any run sheet (factor levels, numbers) and against physics
    (:func:`carene.sanity.check_runs`); every fault an
    :class:`~carene.inputs.InputError` with the file and line."""
    from carene.doe.schedule import validate_run_sheet
    from carene.fits.fitting import response_columns
    from carene.inputs import InputError, read_csv
    from carene.sanity import check_runs

    frame = read_csv(path)
    cols = response_columns(responses, scale, frame.columns)
    for col in cols:
        if col not in frame.columns:
            hint = " (a reduced file: `carene scale` writes the ship-scale columns)" \
                if col.endswith("_ship") and not any(c.endswith("_ship") for c in frame.columns) \
                else ""
            raise InputError(f"missing response column {col!r}{hint}", str(path))
    frame = validate_run_sheet(frame, campaign.factors, str(path), extra_columns=cols,
                               held=campaign.held_columns)
    check_runs(frame, campaign, str(path))
    return frame


def fit_hull(table, campaign, source=None, **kwargs):
    """Fit every response (:func:`carene.fits.fitting.fit_hull`). Returns a FittedHull.

    ``source``: the reduced file the table was read from; the hull then names it with its
    SHA-256, and keeps the reduction's settings its artefact holds
    (``fullscale.summary.json``, :mod:`carene.artefacts`)."""
    from carene.fits.fitting import fit_hull as _fit

    if source is not None:
        import hashlib

        from carene.artefacts import read_artefact

        source = Path(source)
        kwargs.setdefault("source_file", source.name)
        kwargs.setdefault("source_sha256", hashlib.sha256(source.read_bytes()).hexdigest())
        kwargs.setdefault("reduction_settings", (read_artefact(source) or {}).get("settings"))
    return _fit(table, campaign, **kwargs)


def compare_dsyhs(reduction, campaign):
    """The upright runs' Rr/(rho g V) beside the Keuning & Katgert (2008) regression for the
    campaign's hull (:func:`carene.sim.delft.upright_residuary` on its ``[hull]`` form
    particulars), as ``carene scale --convention dsyhs`` prints it; None when the hull lacks
    the particulars or the runs hold no upright run.

    Returns a DataFrame: ``speed_mps`` (model), ``froude``, ``measured_x1000``,
    ``kk2008_x1000`` and ``difference_pct`` (NaN below Fn 0.15, where the regression's table
    starts)."""
    import numpy as np
    import pandas as pd

    from carene.sim.delft import upright_residuary

    table, h = getattr(reduction, "table", reduction), campaign.model.hull
    need = ("bwl_m", "tc_m", "cp", "cm", "lcb_fraction", "lcf_fraction", "waterplane_area_m2")
    if not all(k in h for k in need):
        return None
    up = table[(pd.to_numeric(table["heel_deg"]) == 0) & (pd.to_numeric(table["leeway_deg"]) == 0)]
    if up.empty:
        return None
    rho = up["rho_model"].to_numpy(float)
    vc = up["displacement_kg"].to_numpy(float) / rho
    fn = up["froude"].to_numpy(float)
    kk = upright_residuary(fn, campaign.model.lwl_m, h["bwl_m"], h["tc_m"], vc, h["cp"],
                           h["cm"], h["lcb_fraction"], h["lcf_fraction"],
                           h["waterplane_area_m2"], campaign.model.wetted_area_m2, "kk2008")
    measured = up["rr_per_weight"].to_numpy(float)
    inside = fn >= 0.15 - 1e-3
    diff = np.where(inside & (kk > 0), 100 * (measured / np.where(kk > 0, kk, 1) - 1), np.nan)
    return pd.DataFrame({"speed_mps": pd.to_numeric(up["speed_mps"]).to_numpy(float),
                         "froude": fn, "measured_x1000": 1000 * measured,
                         "kk2008_x1000": np.where(inside, 1000 * kk, np.nan),
                         "difference_pct": diff})


def load_hull(path, accept_edited: bool = False, scale: str | None = None,
              data: bytes | None = None):
    """A hull file (JSON, version 1 or 2) as a FittedHull. Every fault, and a hull at
    another scale than ``scale`` when given ("ship": what the VPP sails), is an
    :class:`~carene.inputs.InputError` naming the file; ``accept_edited`` takes a file
    changed since carene wrote it (its checksum no longer matching). ``data``: the file's
    bytes, already read (then ``path`` only names it)."""
    from carene.fits.hull import FittedHull
    from carene.inputs import InputError, read_input_text

    try:
        if data is None:
            text = read_input_text(path)
        else:
            try:   # as read_input_text decodes it
                text = data.decode("utf-8-sig")
            except UnicodeDecodeError as e:
                raise InputError(f"cannot read: {e}", str(path)) from None
        hull = FittedHull.loads(text, accept_edited)
    except InputError:
        raise
    except ValueError as e:
        raise InputError(str(e), str(path)) from None
    if scale is not None and hull.scale != scale:
        raise InputError(f"the fitted hull is at {hull.scale} scale; the VPP sails the {scale} "
                         f"(fit with --scale {scale})", str(path))
    return hull


def read_boat(path):
    """A boat file (TOML, full scale) as a :class:`~carene.sim.boat.Boat`."""
    from carene.sim.boat import read_boat as _read

    return _read(path)


def hull_table(boat, hull=None, mismatch: str = "refuse"):
    """What the VPP and the simulator sail: the fitted hull (ship scale) tabulated with the
    boat's rudder, or the boat's own Delft hull when ``hull`` is None. A fitted hull not
    tested for the boat (its ship LWL, its displacements) is a ValueError unless
    ``mismatch="warn"`` (the table's ``box["mismatch"]`` then says how)."""
    from carene.sim.boat import delft_hull
    from carene.sim.vpp import tabulate_delft, tabulate_fitted

    delft = delft_hull(boat)
    if hull is None:
        return tabulate_delft(delft, boat.mass.displacement_kg)
    if hull.scale != "ship":
        raise ValueError(f"the fitted hull is at {hull.scale} scale; the VPP sails the ship")
    return tabulate_fitted(hull, delft, boat.mass.displacement_kg, mismatch=mismatch)


#: How a command sails a hull file not tested for the boat (the refusal's last words).
ALLOW_MISMATCH = "sail it anyway with --allow-mismatch"
#: ... and why ``carene simulate`` cannot.
SIMULATE_MISMATCH = ("carene simulate cannot sail it anyway: give it a hull file tested for "
                     "this boat, or no --hull for the boat's Delft hull")


def cached_hull_table(boat, hull_path=None, accept_edited: bool = False,
                      mismatch: str = "refuse", anyway: str = ALLOW_MISMATCH):
    """:func:`hull_table` of the boat on the hull file ``hull_path`` (ship scale; None: the
    boat's Delft hull), from the cache of hull tables where this file, boat and code were
    tabulated before (:mod:`carene.hull_cache`, the same table to the bit), else tabulated
    and stored. A fault of the hull file, or a hull not tested for the boat, is an
    :class:`~carene.inputs.InputError` naming the file, as without the cache; a hull not
    tested for the boat says how to sail it anyway: ``anyway`` (the caller's way)."""
    from carene import hull_cache
    from carene.inputs import InputError
    from carene.sim.boat import delft_hull

    data = None
    if hull_path is not None:
        try:
            data = Path(hull_path).read_bytes()
        except OSError:
            data = None         # load_hull says what is wrong with it
    # what the table is made of besides the file: hull_table's arguments (the checks an
    # entry passed are the same for the same bytes, but a file accepted as edited is not
    # accepted so without --accept-edited: the flag is part of the key)
    arguments = ("hull_table", delft_hull(boat), float(boat.mass.displacement_kg), mismatch,
                 hull_path is not None and accept_edited)

    def tabulate():
        from carene.sim.vpp import HullMismatch, mismatch_refusal

        # the bytes the key was made of, not the file read again (it may have changed)
        hull = None if hull_path is None else load_hull(hull_path, accept_edited, "ship", data)
        try:
            return hull_table(boat, hull, mismatch)
        except HullMismatch as e:       # worded with the caller's way to sail it anyway
            raise InputError(mismatch_refusal(e.problems, anyway), str(hull_path)) from None
        except ValueError as e:
            raise InputError(str(e), str(hull_path)) from None

    if hull_path is not None and data is None:
        return tabulate()
    return hull_cache.cached_table(data, arguments, tabulate)[0]


def sail(boat, hull=None, tws_kn=None, twa_deg=None):
    """The VPP's polar of a boat on a fitted hull (or its Delft hull), with its best VMG
    solved for (beat and run angles as unknowns, as ``carene vpp`` prints them). Returns a
    Polar."""
    import numpy as np

    from carene.sim.polar import Polar
    from carene.sim.vpp import VPP, best_vmg

    tws_kn = list(np.arange(4.0, 20.0 + 1e-9, 2.0)) if tws_kn is None else list(tws_kn)
    twa_deg = list(np.arange(30.0, 180.0 + 1e-9, 5.0)) if twa_deg is None else list(twa_deg)
    vpp = VPP(boat, hull_table(boat, hull))
    table = vpp.polar(tws_kn, twa_deg)
    return Polar(table, boat.name, best_vmg(table, vpp))


def race(boat, hull=None, tws_kn: float = 5.0, duration_s: float = 250.0, **kwargs):
    """The reference paper's two-boat race (:func:`carene.sim.race.paper_race`) at the VPP's
    best-VMG apparent wind angle. Returns a RaceResult (``.result.tracks``, ``.lead``)."""
    from carene.sim.race import paper_race

    table, target = upwind_start(boat, hull, tws_kn)
    return paper_race(boat, table, target, tws_kn, duration_s, **kwargs)


def start_upwind(boat_path, hull_path=None, tws_kn: float = 5.0, accept_edited: bool = False,
                 on_target=None):
    """Read a boat file (with ``[inertia]``) and, when given, a fitted hull file (ship scale),
    and find where a simulation starts (:func:`upwind_start`). Every fault is an
    :class:`~carene.inputs.InputError` naming its file: the boat's for a boat that cannot be
    simulated or a VPP that finds no upwind point, the hull's for a hull not tested for the
    boat. ``on_target()`` is called before the VPP's search (a progress bar's step).

    Returns ``(boat, table, target)``."""
    from carene.inputs import InputError

    boat = read_boat(boat_path)
    if boat.inertia is None:
        raise InputError(NO_INERTIA, str(boat_path))
    table = cached_hull_table(boat, hull_path, accept_edited, anyway=SIMULATE_MISMATCH)
    if on_target is not None:
        on_target()
    try:
        _, target = upwind_start(boat, tws_kn=tws_kn, table=table)
    except ValueError as e:
        raise InputError(str(e), str(boat_path)) from None
    return boat, table, target


def bootstrap_jobs(boats, hull_label: str, hull, n: int, seed: int, tws_kn, twa_deg,
                   campaign_path=None, fullscale_path=None):
    """Each boat (label, Boat) on a fitted hull and on ``n`` bootstrap replicas of it
    (:func:`carene.sim.sweep.bootstrap_jobs`). A version-1 hull file does not keep its runs:
    they are then read from its campaign file and its reduced measurements (``carene
    scale``'s CSV), a fault in them an :class:`~carene.inputs.InputError` naming the
    latter."""
    from carene.inputs import InputError, read_csv
    from carene.sim.sweep import bootstrap_jobs as _jobs

    try:
        return _jobs(boats, hull_label, hull, n, seed, tws_kn, twa_deg)
    except ValueError:
        if campaign_path is None or fullscale_path is None:
            raise
    factors, table = read_campaign(campaign_path).factors, read_csv(fullscale_path)
    try:
        return _jobs(boats, hull_label, hull, n, seed, tws_kn, twa_deg, factors, table)
    except ValueError as e:
        raise InputError(str(e), str(fullscale_path)) from None


#: A boat file without radii of gyration cannot be simulated.
NO_INERTIA = ("has no [inertia] section: the simulator needs kxx_m, kyy_m, kzz_m (radii of "
              "gyration, m)")


def upwind_start(boat, hull=None, tws_kn: float = 5.0, table=None):
    """What a simulation starts from: the hull table (``table``, else :func:`hull_table` of
    ``hull``) and the VPP's best-VMG upwind point at ``tws_kn``
    (:func:`carene.sim.race.upwind_target`). A boat without radii of gyration is a
    ValueError (:data:`NO_INERTIA`); a VPP that finds no upwind point raises
    :class:`~carene.sim.control.SimulationError`."""
    from carene.sim.race import upwind_target
    from carene.sim.vpp import VPP

    if boat.inertia is None:
        raise ValueError(NO_INERTIA)
    table = hull_table(boat, hull) if table is None else table
    # The simulator sails main and jib: the target is theirs, and the scan's last angle (60
    # deg) does not build the spinnaker's NLP (0.05-0.08 s) for a set the race never hoists.
    return table, upwind_target(VPP(boat, table, spinnaker=False), tws_kn)


def report_inputs(folder) -> list[Path]:
    """The files of ``folder`` the report reads (:data:`carene.reports.html.REPORT_FILES`),
    and the artefacts their commands left beside them (:mod:`carene.artefacts`), those that
    exist. A folder that is none, or holds no ``campaign.toml``, is an
    :class:`~carene.inputs.InputError`."""
    from carene.artefacts import artefact_path
    from carene.inputs import InputError
    from carene.reports.html import REPORT_FILES

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("is not a folder; give the campaign's folder", str(folder))
    if not (folder / "campaign.toml").exists():
        raise InputError("no campaign.toml in this folder", str(folder))
    paths = [folder / n for n in REPORT_FILES] + [artefact_path(folder / n)
                                                  for n in REPORT_FILES]
    return [p for p in paths if p.exists()]


def write_report(folder, out=None, force: bool = True) -> Path:
    """The HTML report of a campaign folder (what ``carene report`` writes), written
    atomically (:mod:`carene.outputs`: never over one of its inputs; over an existing file
    only with ``force``). Returns its path."""
    from carene.outputs import check_outputs, write_outputs
    from carene.reports.html import build_report

    folder = Path(folder)
    out = Path(out) if out is not None else folder / "report.html"
    inputs = report_inputs(folder)
    check_outputs([out], inputs, force)   # before the report's work
    doc, _ = build_report(folder)
    write_outputs([(out, doc)], force, inputs)
    return out
