"""One self-contained HTML report of a campaign folder: figures inline, tables, provenance.

The folder is what ``make demo`` writes: ``campaign.toml``, ``plan.csv``, ``measured.csv``,
``fullscale.csv``, ``hull.json``; a missing file leaves its section saying so. Images are PNG
inside ``data:`` URIs, so the file opens anywhere without a server; a few lines of script
mark the body with the number of images that loaded, which the browser test reads.
"""

from __future__ import annotations

import base64
import hashlib
import html
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["build_report", "REPORT_FILES"]

REPORT_FILES = ["campaign.toml", "plan.csv", "measured.csv", "fullscale.csv", "hull.json", "race.csv",
                "boat.toml", "polar.csv"]

_STYLE = """
body{font-family:system-ui,sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;color:#222}
h1{margin-bottom:0} h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0;font-size:.88em}
td,th{border:1px solid #ccc;padding:.25em .55em;text-align:right}
th{background:#f3f3f3} td:first-child,th:first-child{text-align:left}
img{max-width:100%;display:block;margin:.8em 0} .warn{color:#a33} .note{color:#555}
code{background:#f5f5f5;padding:0 .2em}
"""

_SCRIPT = """
<script>
window.addEventListener('load', function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) {
    if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++;
  }
  document.body.setAttribute('data-images', ok + '/' + imgs.length);
});
</script>
"""


def _png(fig) -> str:
    from .figures import png_bytes

    return "data:image/png;base64," + base64.b64encode(png_bytes(fig, 90)).decode("ascii")


def _img(fig, alt: str) -> str:
    return (f'<img alt="{html.escape(alt)}" data-figure="{html.escape(alt)}" '
            f'src="{_png(fig)}">')


def _table(frame: pd.DataFrame, floatfmt: str = "{:.4g}", id_: str | None = None) -> str:
    # pandas cuts long cells to display.max_colwidth with "..." (the alias column): never here
    with pd.option_context("display.max_colwidth", None):
        text = frame.to_html(index=True, float_format=lambda v: floatfmt.format(v), border=0,
                             classes="t", escape=True, table_id=id_)
    return text


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _stored_best_vmg(artefact: dict | None, polar: pd.DataFrame):
    """The best VMG ``carene vpp`` solved and stored in the polar's artefact (its
    ``best_vmg`` records, :func:`carene.sim.summaries.polar_summary`'s), and True; or
    ``(None, False)`` where the artefact lacks it or holds other wind speeds than the
    polar's."""
    records = (artefact or {}).get("best_vmg")
    if not records:
        return None, False
    best = pd.DataFrame(records)
    need = {"tws_kn", "upwind_twa_deg", "upwind_vmg_kn", "upwind_speed_kn",
            "downwind_twa_deg", "downwind_vmg_kn", "downwind_speed_kn"}
    ok_tws = set(polar.loc[polar["converged"].astype(bool), "tws_kn"].astype(float))
    if not need <= set(best.columns) or set(best["tws_kn"].astype(float)) != ok_tws:
        return None, False
    # the artefact does not hash polar.csv: a solved optimum is at least the grid's best
    # point and not far above it, else the two are of different polars (a copied file)
    ok = polar[polar["converged"].astype(bool)]
    for r in best.itertuples():
        at = ok[ok["tws_kn"].astype(float) == float(r.tws_kn)]
        up = at.loc[at["twa_deg"] < 90.0, "vmg_kn"]
        down = -at.loc[at["twa_deg"] > 90.0, "vmg_kn"]
        for solved, grid in ((r.upwind_vmg_kn, up), (abs(r.downwind_vmg_kn), down)):
            if len(grid) and not grid.max() * (1 - 1e-3) - 1e-6 <= solved <= grid.max() * 1.05 + 1e-6:
                return None, False
    return best, True


def _artefact(path: Path) -> dict | None:
    """What a command left beside its output (``plan.summary.json`` beside ``plan.csv``)."""
    from carene.artefacts import read_artefact

    return read_artefact(path)


def _missing(what: str, command: str) -> str:
    return (f"<p class=warn>{html.escape(what)} is not in this folder: run <code>"
            f"{html.escape(command)}</code> (the report reads what the commands computed; it "
            "does not compute it again).</p>")


def _sail_areas(sails) -> str:
    """Every sail area of a boat's sail set (``*_area_m2`` fields), m²."""
    from dataclasses import fields

    areas = [(f.name[:-len("_area_m2")], getattr(sails, f.name)) for f in fields(sails)
             if f.name.endswith("_area_m2")]
    return ", ".join(f"{n} {a:g}" for n, a in areas if a)


def _particulars(c, boat_path: Path | None, hull=None) -> pd.DataFrame:
    """The campaign's model at both scales, its factors and levels, the hull file's tested
    box and form factor and, where known, the boat and its sails."""
    m = c.model
    lam = m.scale
    rows = {"model": m.name, "scale (lambda)": f"{lam:g}",
            "LWL model / ship (m)": f"{m.lwl_m:g} / {m.lwl_m * lam:.3f}",
            "wetted area model / ship (m²)": f"{m.wetted_area_m2:g} / "
                                             f"{m.wetted_area_m2 * lam ** 2:.2f}",
            "design displacement model (kg)": f"{m.displacement_kg:g}"}
    for f in c.factors:
        rows[f"{f.name} levels ({f.unit})"] = ", ".join(f"{v:g}" for v in f.levels)
    ph = getattr(hull, "physics", None)
    if ph is not None:
        rows["hull file: scale, ship LWL (m)"] = f"{hull.scale}, {ph.lwl_m:.3f}"
        if ph.form_factor is not None:
            rows["form factor applied (1 + k)"] = f"{ph.form_factor:.4f}"
        for k, (lo, hi) in ph.tested_box.items():
            rows[f"tested {k} ({hull.scale})"] = f"{lo:.4g} to {hi:.4g}"
    if boat_path is not None and boat_path.exists():
        try:
            from carene.sim.boat import read_boat

            boat = read_boat(boat_path)
            rows["boat"] = f"{boat.name} ({boat_path.name})"
            rows["boat LWL (m)"] = f"{boat.hull['lwl_m']:g}"
            rows["boat displacement (kg)"] = f"{boat.mass.displacement_kg:g}"
            rows["sails (m²)"] = _sail_areas(boat.sails)
        except Exception as e:  # noqa: BLE001 - a report names what it could not read
            rows["boat"] = f"{boat_path.name}: unreadable ({e})"
    return pd.DataFrame({"value": rows})


def _behind(arte: dict, hull, folder: Path | None = None) -> pd.DataFrame:
    """The files behind each part of the report, as the commands recorded them (a file
    not in ``folder`` said to be absent, not to lack its summary)."""
    rows = []
    what = {"plan.csv": "plan and run sheet", "fullscale.csv": "reduction and scaling",
            "polar.csv": "polar", "race.csv": "race"}
    for out, a in arte.items():
        if a is None:
            absent = folder is not None and not (folder / out).exists()
            rows.append({"part": what.get(out, out), "file": out,
                         "made by": "(not in this folder)" if absent else "(no summary)",
                         "from": ""})
            continue
        rows.append({"part": what.get(out, out), "file": out,
                     "made by": f"carene {a.get('command', '?')} {a.get('carene_version', '')}",
                     "from": ", ".join(f"{role}: {v.get('name', '?')} "
                                       f"({str(v.get('sha256', ''))[:12]}…)"
                                       for role, v in a.get("inputs", {}).items())})
    if hull is not None:
        src = hull.source or {}
        rows.insert(2, {"part": "effects model", "file": "hull.json",
                        "made by": f"carene fit {hull.carene_version}",
                        "from": f"{src.get('file', '?')} ({str(src.get('sha256', ''))[:12]}…)"})
    return pd.DataFrame(rows).set_index("part")


def _upright_runs(frame: pd.DataFrame, condition: dict | None) -> tuple[pd.DataFrame, str]:
    """The unflagged upright runs (heel and leeway 0) of a reduced table at one condition
    (the one ``carene scale`` reported, else the upright curve's), and that condition."""
    from carene.fits.checks import unflagged

    t = frame[unflagged(frame)]
    t = t[np.isclose(t["heel_deg"].astype(float), 0) & np.isclose(t["leeway_deg"].astype(float), 0)]
    if not len(t):
        return t, ""
    if condition and condition.get("trim_deg") is not None:
        trim, disp = condition["trim_deg"], condition["displacement_kg"]
    else:
        curve = t[t["change"].astype(str).str.startswith("upright curve")]
        first = curve if len(curve) else t
        trim, disp = float(first["trim_deg"].iloc[0]), float(first["displacement_kg"].iloc[0])
    t = t[np.isclose(t["trim_deg"].astype(float), trim)
          & np.isclose(t["displacement_kg"].astype(float), disp)]
    return t, f"heel and leeway 0, trim {trim:g}°, {disp:g} kg model"


def build_report(folder) -> tuple[str, dict]:
    """The report's HTML and a summary (sections, figures, inputs) of what it holds.

    The report reads what the commands left in the folder (their outputs and the
    ``*.summary.json`` artefacts beside them: the plan's settings and diagnostics, the
    reduction's settings and form factor, the boat behind a polar) and never recomputes with
    defaults; a part that is missing says so and names the command that makes it.
    """
    import carene
    from carene.doe.campaign import read_campaign
    from carene.doe.schedule import outside_plan
    from carene.fits.hull import FittedHull

    from . import figures as F

    folder = Path(folder)
    campaign = read_campaign(folder / "campaign.toml")
    c = campaign
    parts = [f"<h1>carene campaign report</h1><p class=note>{html.escape(campaign.model.name)}"
             f" — carene {html.escape(carene.__version__)}</p>"]
    n_fig = 0
    sections = []

    def section(title):
        sections.append(title)
        parts.append(f"<h2>{html.escape(title)}</h2>")

    arte = {name: _artefact(folder / name) for name in ("plan.csv", "fullscale.csv",
                                                         "polar.csv", "race.csv")}
    polar_boat = None
    if arte["polar.csv"] and "boat" in arte["polar.csv"].get("inputs", {}):
        polar_boat = Path(arte["polar.csv"]["inputs"]["boat"]["file"])
        if not polar_boat.is_absolute() and not polar_boat.exists():
            polar_boat = folder / polar_boat.name

    hull_path = folder / "hull.json"
    hull = None
    if hull_path.exists():
        try:
            hull = FittedHull.load(hull_path)
        except (ValueError, OSError) as e:   # the hull file named, not the folder
            from carene.inputs import InputError

            raise InputError(str(e), str(hull_path)) from None

    # --- particulars and provenance
    section("Particulars")
    parts.append("<div id=particulars>"
                 + _table(_particulars(c, polar_boat or folder / "boat.toml", hull))
                 + "<p>The files behind each part:</p>" + _table(_behind(arte, hull, folder), id_="behind")
                 + "</div>")
    section("Provenance")
    rows = []
    for name in REPORT_FILES:
        p = folder / name
        rows.append({"file": name, "sha256": _sha(p) if p.exists() else "(absent)",
                     "bytes": p.stat().st_size if p.exists() else 0, "made from": ""})
    for out, a in arte.items():
        if a is None:
            continue
        used = ", ".join(f"{role} {v['name']} ({v['sha256'][:12]}…)"
                         for role, v in a.get("inputs", {}).items())
        for r in rows:
            if r["file"] == out:
                r["made from"] = f"carene {a.get('command', '?')}: {used}"
    parts.append(_table(pd.DataFrame(rows).set_index("file")))

    # --- plan
    section("Plan")
    pa = arte["plan.csv"]
    if pa is None:
        parts.append(_missing("The plan's summary (plan.summary.json)",
                              "carene plan campaign.toml --out plan.csv"))
    else:
        plan, st = pa["plan"], pa["settings"]
        d = plan["diagnostics"]
        parts.append(f"<p><b>{html.escape(plan['kind'])}</b>"
                     f"{'' if plan['orthogonal'] else ' (NOT orthogonal)'}: "
                     f"{html.escape(plan['description'])}</p>"
                     f"<p class=note>asked for: {st['runs']} configurations, order "
                     f"{st['order']}, seed {st['seed']}"
                     + (f", order-3 tables of degree {st['order3_degree']}"
                        if st.get("order3_degree") else "") + "</p><ul>"
                     + "".join(f"<li>{html.escape(r)}</li>" for r in plan["reasons"]) + "</ul>")
        if plan["alternatives"]:
            parts.append("<p>Alternatives:</p><ul>" + "".join(
                f"<li>{html.escape(a)}</li>" for a in plan["alternatives"]) + "</ul>")

        def eff(v, estimable):
            return f"{v:.3f}" if estimable and v else "0 (not estimable)"

        diag = pd.DataFrame({"value": {
            "configurations": d["runs"], "strength": d["strength"],
            "GWLP (A1..)": ", ".join(f"{x:g}" for x in d["gwlp"][1:]),
            "D-efficiency, main effects": eff(d["d_efficiency_main_effects"],
                                              d.get("main_effects_estimable", True)),
            "D-efficiency, order 2": eff(d["d_efficiency_order2"],
                                         d.get("order2_estimable", True)),
            f"parameters of the order-{d['order']} model"
            + (f" (order-3 tables of degree {d['order3_degree']})" if d["order3_degree"] else ""):
                d["parameters"],
            "rank of its model matrix": d["rank"]}})
        parts.append(_table(diag))
        alias = pd.DataFrame([{
            "term": t["term"], "df": t["df"],
            "status": "clear" if t["clear"] else ("estimable" if t["estimable"] else
                                                  "not estimable"),
            "aliased with": ", ".join(u["term"] for u in t["aliased_with"])}
            for t in d["terms"]]).set_index("term")
        parts.append(_table(alias, id_="aliases"))
    if (folder / "plan.csv").exists():
        sheet = pd.read_csv(folder / "plan.csv", keep_default_na=False)
        planned = sheet[~outside_plan(sheet["change"])]
        configs = planned.drop_duplicates("config")
        try:
            codes = np.column_stack([f.codes(configs[f.column].to_numpy(float))
                                     for f in c.factors])
            strength = pa["plan"]["diagnostics"]["strength"] if pa else "?"
            title = (f"{pa['plan']['kind'] if pa else 'plan'}, {len(codes)} configurations: runs "
                     f"per level pair (strength {strength})")
            parts.append(_img(F.plan_projections(c.factors, codes, title), "plan projections"))
            n_fig += 1
        except (KeyError, ValueError) as e:
            parts.append(f"<p class=warn>plan.csv does not match the campaign's factors: "
                         f"{html.escape(str(e))}</p>")
        if "start_h" in sheet.columns and "day" in sheet.columns:
            # the tank time carene plan printed (the sheet's total, its last run included),
            # where the plan's summary is of this sheet; else the last run's start, said so
            rs = (pa or {}).get("plan", {}).get("run_sheet") or {}
            if rs.get("total_h") is not None and rs.get("carriage_runs") == len(sheet):
                # the summary keeps 2 decimals (168.95): rounded half up to carene plan's
                # one, 169.0 (the float 168.95 is 168.9499..., which :.1f makes 168.9)
                from decimal import ROUND_HALF_UP, Decimal

                total = Decimal(str(rs["total_h"])).quantize(Decimal("0.1"), ROUND_HALF_UP)
                hours = f"{total} h of tank time"
            else:
                hours = (f"the last starting after {pd.to_numeric(sheet['start_h']).max():.1f} h "
                         "of tank time")
            parts.append(f"<p>Run sheet: {len(sheet)} carriage runs, {hours} over "
                         f"{pd.to_numeric(sheet['day']).max()} days.</p>")
            parts.append(_img(F.run_sheet_timeline(sheet), "run sheet timeline"))
            n_fig += 1

    # --- reduction
    section("Reduction and scaling")
    ra = arte["fullscale.csv"]
    if ra is None:
        parts.append(_missing("The reduction's summary (fullscale.summary.json)",
                              "carene scale campaign.toml measured.csv --out fullscale.csv"))
    else:
        st, red = ra["settings"], ra["reduction"]
        on = "LWL" if st.get("friction_fraction", 1.0) == 1.0 else \
            f"{st['friction_fraction']:g} LWL (the DSYHS convention, k = 0)"
        parts.append(f"<p class=note>reduced with: {html.escape(st['line'])} friction on {on}, LWL "
                     f"{st['lwl_m']:g} m (ship {st['friction_length_m']:.3f} m), "
                     f"{html.escape(st['model_water'])} water in the tank, "
                     f"{html.escape(st['ship_water'])} water at {st['ship_temp_C']:g} °C at full "
                     "scale" + (", ITTC-1978 roughness allowance" if st["roughness"] else "")
                     + f"; Prohaska points up to Fn {ra.get('fn_max', 0.2):g}</p>")
        pr = st.get("prohaska")
        if pr is not None:
            parts.append(f"<p>Form factor (Prohaska): 1 + k = {pr['form_factor']:.4f} ± "
                         f"{pr['form_factor_se']:.4f} (standard error), {pr['points']} points, "
                         f"Fn {min(pr['froude']):.3f} to {max(pr['froude']):.3f}.</p>")
            for w in pr["warnings"]:
                parts.append(f"<p class=warn>warning: {html.escape(w)}</p>")
            if pr.get("fn4_over_cf"):
                parts.append(_img(F.prohaska_plot(pr), "Prohaska plot"))
                n_fig += 1
        parts.append(f"<p><b>Form factor applied: 1 + k = {st['form_factor']:.4f}</b> "
                     f"({html.escape(st['form_factor_source'])}).</p>")
        for n in red.get("notes", []):
            parts.append(f"<p class=note>note: {html.escape(n)}</p>")
        flagged = pd.DataFrame(red["flagged"])
        parts.append(f"<p>Flagged runs (kept, left out of the fits): {len(flagged)}; outliers "
                     f"are drag errors over {100 * red['outlier_resolution']:.0f} %.</p>")
        if len(flagged):
            parts.append(_table(flagged.set_index("run")))
        cond = red.get("drag_by_speed_condition")
        if red.get("drag_by_speed"):
            parts.append("<p>Extrapolated upright drag by speed"
                         + (f" (heel and leeway 0, trim {cond['trim_deg']:g}°, "
                            f"{cond['displacement_kg']:g} kg model)" if cond else "") + ":</p>")
            parts.append(_table(pd.DataFrame(red["drag_by_speed"]).set_index("speed_mps")))
        if (folder / "fullscale.csv").exists():
            frame = pd.read_csv(folder / "fullscale.csv", keep_default_na=False,
                                na_values={"speed_mps": [""]})
            upright, label = _upright_runs(frame, cond)
            if len(upright) >= 3:
                parts.append(_img(F.resistance_curves(upright, label), "resistance curves"))
                n_fig += 1
        if red.get("rr_per_weight_vs_kk2008"):
            parts.append("<p>Upright residuary resistance per unit weight, Rr/(rho g V) x 1000, "
                         "beside the Keuning &amp; Katgert (2008) regression for this hull "
                         "(from Fn 0.15):</p>")
            parts.append(_table(pd.DataFrame(red["rr_per_weight_vs_kk2008"]).set_index(
                "speed_mps")))

    # --- fit
    section("Effects model")
    if hull is not None:
        ph = hull.physics
        if ph is not None and ph.form_factor is not None:
            parts.append(f"<p class=note>fitted on {html.escape(hull.source.get('file', '?'))}"
                         f" at {hull.scale} scale; its reduction: 1 + k = {ph.form_factor:.4f},"
                         f" {html.escape(ph.ship_water)} water at {ph.ship_temp_C:g} °C</p>")
        for resp, model in hull.models.items():
            et = hull.error_tables.get(resp)
            unit = hull.units.get(resp, "")
            parts.append(f"<h3>{html.escape(resp)}</h3><p class=note>order {model.order}, "
                         f"{html.escape(model.method)}, symmetry {model.symmetry}"
                         + (f"; aliased: {html.escape(', '.join(model.aliased))}"
                            if model.aliased else "") + "</p>")
            if et is not None:
                norm = "relative" if et.normalisation == "relative" else "of the range"
                parts.append(f"<p>Error table ({norm}; in sample, then {et.folds}-fold "
                             f"cross-validated; best order {et.best_order}):</p>")
                parts.append(_table(et.in_sample))
                parts.append(_table(et.cross_validated))
            res = hull.residuals.get(resp)
            if res and et is not None:
                y = model.observed
                denom = np.abs(y) if et.normalisation == "relative" else et.range_
                of = "measured value" if et.normalisation == "relative" else "response range"
                parts.append(_img(F.residual_histograms({o: r / denom for o, r in res.items()},
                                                        resp, of), f"{resp} residuals"))
                n_fig += 1
            else:
                parts.append("<p class=note>This hull file keeps no residuals (version 1): fit "
                             "again to see them.</p>")
            if len(model.observed) and len(model.fitted) == len(model.observed):
                parts.append(_img(F.predicted_vs_measured(model, unit), f"{resp} fitted"))
                n_fig += 1
            ref = F.reference_conditions(model)
            lo, hi = F.tested_range(model)
            parts.append(f"<p class=note>Figures: the full fitted model sliced at "
                         f"{html.escape(F._state(ref, model))} (unless a figure says "
                         f"otherwise), over the tested quadrant, where it spans {lo:.4g} to "
                         f"{hi:.4g} {html.escape(unit)}.</p>")
            parts.append(_img(F.main_effects(model, unit=unit), f"{resp} main effects"))
            n_fig += 1
            if resp.startswith(("ct", "drag")) and {"speed", "heel", "trim"} <= set(model.names):
                parts.append(_img(F.heel_trim_at_speeds(model, unit=unit), f"{resp} heel and trim"))
                parts.append(_img(F.speed_trim_interaction(model, unit=unit),
                                  f"{resp} speed and trim"))
                n_fig += 2
        if hull.upright_curve and "ct_ship" in hull.models:
            parts.append("<h3>Upright resistance curve</h3><p class=note>measured on a finer "
                         "speed grid than the plan's levels; the VPP takes the upright CT's "
                         "shape from it and averages it with the model at the levels</p>")
            parts.append(_img(F.upright_curve_plot(hull), "upright resistance curve"))
            n_fig += 1
    else:
        parts.append(_missing("A fitted hull (hull.json)",
                              "carene fit campaign.toml fullscale.csv --out hull.json"))

    section("Polar and race")
    if (folder / "polar.csv").exists():
        from carene.sim.vpp import best_vmg

        polar = pd.read_csv(folder / "polar.csv")
        n_ok = int(polar["converged"].sum())
        outside = int(polar.get("outside_tested_box", pd.Series(False, index=polar.index)).sum())
        at_bound = int(polar["at_table_bound"].sum()) if "at_table_bound" in polar else None
        boat_name = polar_boat.name if polar_boat is not None else "(boat file not recorded)"
        parts.append(f"<p>VPP of <code>{html.escape(boat_name)}</code>: {n_ok} of {len(polar)} points "
                     f"converged; {outside} sail outside the box the hull was tested in "
                     "(extrapolated, hollow circles in the diagram)"
                     + (f"; {at_bound} sit at a bound of the hull table (crosses)"
                        if at_bound is not None else "")
                     + (f"; sails: {html.escape(', '.join(map(str, dict.fromkeys(polar['sails']))))}"
                        if "sails" in polar else "") + ".</p>")
        bad = polar[~polar["converged"]]
        if len(bad):
            parts.append(_table(bad[["tws_kn", "twa_deg", "status"]].set_index("tws_kn")))
        from .exports import certificate_table

        best, solved = _stored_best_vmg(arte["polar.csv"], polar)
        if solved:
            parts.append("<p class=note>Best VMG as carene vpp solved it (the true wind angle "
                         "an unknown; polar.summary.json), as the terminal printed it.</p>")
        else:
            best = best_vmg(polar)
            parts.append("<p class=warn>Best VMG: the best converged points of the polar's "
                         "TWA grid (polar.summary.json does not hold carene vpp's solved best "
                         "VMG); carene vpp's solved optimum may lie between the grid's angles.</p>")
        values, marks = certificate_table(polar, best)
        cert = values.copy().astype(object)
        for r in cert.index:
            for t in cert.columns:
                v = values.loc[r, t]
                cert.loc[r, t] = "" if pd.isna(v) else (
                    f"{v:.0f}" if "angle" in r else f"{v:.2f}") + marks.loc[r, t]
        parts.append("<p>Certificate-style table (boat speeds and VMG in knots, angles in "
                     "degrees; * rests on an extrapolated point, † on one at a bound of the "
                     "hull table):</p>" + _table(cert, id_="certificate"))
        parts.append(_table(best.set_index("tws_kn"), "{:.2f}"))
        parts.append(_img(F.polar_diagram(polar, best), "polar diagram"))
        parts.append(_img(F.vmg_against_tws(best), "best VMG"))
        parts.append(_img(F.heel_and_leeway(polar), "heel and leeway"))
        n_fig += 3
        wide = polar.pivot(index="twa_deg", columns="tws_kn", values="speed_kn")
        parts.append("<p>Boat speed (kn), TWA rows and TWS columns:</p>" + _table(wide, "{:.2f}"))
    else:
        parts.append("<p class=note>No polar in this folder (<code>carene vpp</code>).</p>")
    race_path = folder / "race.csv"
    if race_path.exists():
        from carene.sim.race import windward_lead_from_tracks

        tracks = pd.read_csv(race_path)
        boats = list(dict.fromkeys(tracks["boat"]))
        if len(boats) == 2:
            lead = windward_lead_from_tracks(tracks, boats[0], boats[1])
            end = float(tracks["time_s"].max())
            outside = int(tracks["outside_hull_model"].sum()) if "outside_hull_model" in tracks else 0
            parts.append(f"<p>The reference paper's race (<code>carene simulate race</code>): "
                         f"{html.escape(boats[0])} leads {html.escape(boats[1])} to windward by "
                         f"{lead['lead_m'].iloc[0]:.1f} m at the start and <b>"
                         f"{lead['lead_m'].iloc[-1]:.1f} m</b> after {end:g} s; "
                         f"{outside} {'sample sails' if outside == 1 else 'samples sail'} "
                         "beyond a bound of the hull table (held at its edge).</p>")
            parts.append(_img(F.race_tracks(tracks, lead), "race tracks and gain"))
            n_fig += 1
            mid = tracks[np.isclose(tracks["time_s"], round(end / 2))]
            if len(mid):
                parts.append(_table(mid.set_index("boat")[["speed_mps", "heel_deg", "leeway_deg",
                                                           "rudder_deg", "awa_deg", "twa_deg",
                                                           "tws_local_mps"]], "{:.2f}"))
    else:
        parts.append("<p class=note>No race in this folder (<code>carene simulate race "
                     "... --out race.csv</code>).</p>")
    reh = _artefact(folder / "rehearsal.csv")
    if reh is not None and (folder / "rehearsal.csv").exists():
        section("Rehearsal")
        r = reh["rehearsal"]
        plans = pd.read_csv(folder / "rehearsal.csv")
        parts.append(f"<p class=warn>{html.escape(r['caveat'])}.</p>"
                     f"<p>Command: <code>carene rehearse campaign.toml --seeds {r['seeds']} "
                     f"... --out rehearsal.csv</code>; medians over {r['seeds']} seeds of the "
                     f"tank's faults. Target: {html.escape(r['metric'])} at most "
                     f"{r['target']:g} %.</p>")
        if r.get("picked"):
            pk = r["picked"]
            parts.append(f"<p><b>Pick: {html.escape(pk['plan'])}</b>, {pk['hours']:.1f} h over "
                         f"{pk['days']:.0f} days.</p>")
        keep = [c for c in ("plan", "truth", "hours", "days", "configurations",
                            "heldout_ct_mean %", "ct_ship cv %", "polar_mean %", "polar_p95 %",
                            "polar_max %", "rank", "pareto") if c in plans.columns]
        parts.append(_table(plans[keep].set_index("plan"), "{:.3g}"))
        parts.append(_img(F.rehearsal_tradeoff(plans, r["metric"], r["target"],
                                               r["picked"]["plan"] if r.get("picked") else None),
                          "rehearsal trade-off"))
        n_fig += 1
    doc = ("<!DOCTYPE html><html lang=en><head><meta charset=utf-8>"
           f"<title>carene report: {html.escape(c.model.name)}</title><style>{_STYLE}</style>"
           f"</head><body>{''.join(parts)}{_SCRIPT}</body></html>")
    return doc, {"sections": sections, "figures": n_fig,
                 "inputs": {r["file"]: r["sha256"] for r in rows}}
