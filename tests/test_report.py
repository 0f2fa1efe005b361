"""The figures and the HTML report of the default campaign, opened in headless Chromium."""

import base64
import html
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from carene.doe.schedule import outside_plan
from carene.reports import figures as F

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A campaign folder as `make demo` leaves it."""
    from carene.reports.cli import main

    d = tmp_path_factory.mktemp("demo")
    shutil.copy(ROOT / "data" / "campaign.toml", d / "campaign.toml")
    shutil.copy(ROOT / "data" / "boat.toml", d / "boat.toml")
    # The plan through the command, so that its summary lies beside it for the report (the
    # embedded measurements were made on this very run sheet).
    assert main(["plan", str(d / "campaign.toml"), "--out", str(d / "plan.csv")]) == 0
    assert (d / "plan.csv").read_text() == (ROOT / "data" / "plan.csv").read_text()
    shutil.copy(ROOT / "data" / "measured.csv", d / "measured.csv")
    assert main(["scale", str(d / "campaign.toml"), str(d / "measured.csv"), "--out", str(d / "fullscale.csv")]) == 0
    assert main(["fit", str(d / "campaign.toml"), str(d / "fullscale.csv"), "--order", "3", "--folds", "4",
                 "--responses", "ct,side_force_N", "--out", str(d / "hull.json")]) == 0
    _short_race().tracks.to_csv(d / "race.csv", index=False)
    polar = _polar()
    polar["status"] = "given"
    polar.to_csv(d / "polar.csv", index=False)
    return d


def _short_race():
    """A minute of the paper's race on the Delft hull, from a best-VMG point given by hand
    (the VPP's at 5 kn, rounded), to keep the fixture quick."""
    from carene.sim.boat import delft_hull, read_boat
    from carene.sim.race import paper_race
    from carene.sim.vpp import tabulate_delft

    boat = read_boat(ROOT / "data" / "boat.toml")
    table = tabulate_delft(delft_hull(boat), boat.mass.displacement_kg)
    target = {"twa_deg": 42.0, "leeway_deg": 4.7, "instrument_awa_deg": 19.0, "reef": 1.0,
              "flat": 1.0, "crew": 1.0}
    return paper_race(boat, table, target, duration_s=60.0, tacks_s=(30.0,)).result


def _save(fig, path):
    fig.savefig(path, dpi=50)
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 2000
    return data


def test_every_figure_renders(folder, tmp_path, default_plan, default_campaign):
    from carene.fits.hull import FittedHull
    from carene.fits.reduction import reduce_measurements
    from carene.fits.scaling import ScaleSettings

    c = default_campaign
    hull = FittedHull.loads((folder / "hull.json").read_text())
    ct = hull.models["ct_ship"]
    red = reduce_measurements(pd.read_csv(folder / "measured.csv"),
                              ScaleSettings(c.model.scale, c.model.lwl_m, c.model.wetted_area_m2),
                              c.factors, 0.0, 100.0)
    figs = {
        "projections": F.plan_projections(default_plan.factors, default_plan.codes, "plan"),
        "timeline": F.run_sheet_timeline(pd.read_csv(folder / "plan.csv")),
        "prohaska": F.prohaska_plot(red.settings_dict()["prohaska"]),
        "main": F.main_effects(ct),
        "surface": F.interaction_surface(ct, ("heel", "trim")),
        "heel_trim": F.heel_trim_at_speeds(ct),
        "speed_trim": F.speed_trim_interaction(ct),
        "residuals": F.residual_histograms({1: np.random.default_rng(0).normal(0, 0.05, 100)}, "ct"),
        # A loaded hull (file version 2) keeps its runs: no refit.
        "fitted": F.predicted_vs_measured(hull.models["side_force_N_ship"], "N"),
        "polar": F.polar_diagram(_polar()),
        "vmg": F.vmg_against_tws(_best()),
        "heel_leeway": F.heel_and_leeway(_polar()),
        "upright_curve": F.upright_curve_plot(hull),
    }
    from carene.sim.race import windward_lead_from_tracks

    tracks = pd.read_csv(folder / "race.csv")
    figs["race"] = F.race_tracks(tracks, windward_lead_from_tracks(tracks, "left", "right"))
    figs["tack"] = F.tack_history(tracks[tracks["boat"] == "left"],
                                  tracks[tracks["boat"] == "right"], 30.0)
    full = pd.read_csv(folder / "fullscale.csv", keep_default_na=False)
    upright = full[full["change"].str.startswith(("upright curve", "prohaska"))]
    figs["resistance"] = F.resistance_curves(upright, "upright curve")
    for name, fig in figs.items():
        _assert_axes_named_with_units(fig, name)
        _save(fig, tmp_path / f"{name}.png")


def _assert_axes_named_with_units(fig, name):
    """Every visible axis of every (non-polar) panel has a name with its unit in brackets."""
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison or ax.name == "polar":
            continue
        for axis, label in ((ax.xaxis, ax.get_xlabel()), (ax.yaxis, ax.get_ylabel())):
            if not axis.get_visible() or (ax.get_label() == "<colorbar>" and not label):
                continue
            assert re.search(r"\S.*\(.+\)", label), f"{name}: axis label {label!r} lacks its unit"


def _polar():
    tws, twa = np.meshgrid([6.0, 10.0], np.arange(30, 181, 10), indexing="ij")
    speed = np.sqrt(tws) * 2 * np.sin(np.radians(twa) / 1.5)
    return pd.DataFrame({"tws_kn": tws.ravel(), "twa_deg": twa.ravel(), "speed_kn": speed.ravel(),
                         "vmg_kn": (speed * np.cos(np.radians(twa))).ravel(), "converged": True,
                         "heel_deg": (tws * np.sin(np.radians(twa))).ravel(),
                         "leeway_deg": (4 * np.cos(np.radians(twa / 2))).ravel(),
                         # the light wind's close-hauled points extrapolated
                         "outside_tested_box": ((tws < 8) & (twa < 45)).ravel()})


def _best():
    from carene.sim.vpp import best_vmg

    return best_vmg(_polar())


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack, self.imgs, self.tables, self.h2 = [], [], 0, []
        self.errors = []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.imgs.append(dict(attrs))
        elif tag == "table":
            self.tables += 1
        if tag not in ("img", "meta", "br", "link"):
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if tag in ("img", "meta", "br", "link"):
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"unbalanced </{tag}>")
        else:
            self.stack.pop()

    def handle_data(self, data):
        if self.stack and self.stack[-1] == "h2":
            self.h2.append(data)


@pytest.fixture(scope="module")
def report(folder, tmp_path_factory):
    """`carene report` on the folder, run once for the tests that read it: (the HTML file,
    the command's JSON)."""
    import contextlib
    import io
    import json

    from carene.reports.cli import main

    out = tmp_path_factory.mktemp("report") / "report.html"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        assert main(["report", str(folder), "--out", str(out), "--json"]) == 0
    return out, json.loads(stdout.getvalue())


def test_report_is_valid_html_with_every_figure_and_table(folder, report):
    out, summary = report
    text = out.read_text()
    p = _Collect()
    p.feed(text)
    assert text.startswith("<!DOCTYPE html>") and not p.errors and not p.stack
    assert p.h2 == ["Particulars", "Provenance", "Plan", "Reduction and scaling", "Effects model", "Polar and race"]
    import json

    assert len(p.imgs) == summary["figures"] >= 11 and p.tables >= 8
    assert "The reference paper's race" in text
    for img in p.imgs:
        m = re.match(r"data:image/png;base64,(.*)$", img["src"])
        assert m and base64.b64decode(m.group(1))[:4] == b"\x89PNG"
    assert "1 + k =" in text and "Error table" in text
    for name in ("campaign.toml", "measured.csv", "hull.json"):
        assert name in text
    assert re.search(r"[0-9a-f]{64}", text)                  # input hashes
    # the alias column whole: every term's aliases as the plan's summary lists them
    plan = json.loads((folder / "plan.summary.json").read_text())["plan"]
    for t in plan["diagnostics"]["terms"]:
        assert html.escape(", ".join(u["term"] for u in t["aliased_with"])) in text
    box = text[text.index("<div id=particulars>"):text.index("</div>")]
    for what in ("scale (lambda)", "LWL model / ship (m)", "displacement levels (kg)",
                 "sails (m²)", "tested displacement (ship)", "The files behind each part",
                 "carene scale", "fullscale.csv"):
        assert what in box, what


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                    reason="Debian's chromium is not installed here (.ci/run installs it)")
def test_report_renders_in_headless_chromium(report, tmp_path):
    assert CHROMIUM, "CI must have Chromium (.ci/run installs Debian's package)"
    out = report[0]
    n_img = out.read_text().count("<img ")
    dom = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", "--dump-dom",
         out.resolve().as_uri()],
        capture_output=True, text=True, timeout=120).stdout
    m = re.search(r'data-images="(\d+)/(\d+)"', dom)
    assert m, "the report's load script did not run"
    assert int(m.group(2)) == n_img and int(m.group(1)) == n_img      # no missing image
    assert 'id="particulars"' in dom and 'id="certificate"' in dom
    shown = set(re.findall(r'data-figure="([^"]+)"', dom))
    for resp in ("ct_ship", "side_force_N_ship"):
        assert {f"{resp} residuals", f"{resp} fitted", f"{resp} main effects"} <= shown
    assert {"plan projections", "run sheet timeline", "Prohaska plot", "resistance curves",
            "ct_ship heel and trim", "ct_ship speed and trim", "upright resistance curve",
            "polar diagram", "best VMG", "heel and leeway", "race tracks and gain"} <= shown
    cert = dom[dom.index('id="certificate"'):]
    cert = cert[:cert.index("</table>")]
    for row in ("beat angle (deg)", "beat VMG (kn)", "52°", "150°", "run VMG (kn)",
                "gybe angle (deg)"):
        assert row in cert, row


# ------------------------------------------------------------------ what each figure must show

@pytest.fixture(scope="module")
def hull(folder):
    from carene.fits.hull import FittedHull

    return FittedHull.loads((folder / "hull.json").read_text())


def _quadrant_range(model):
    """Lowest and highest value of the model over every level combination of the tested
    quadrant (heel, leeway >= 0), by prediction at the levels."""
    axes = [np.asarray(f.levels, float) for f in model.factors]
    axes = [a[a >= 0] if f.name in ("heel", "leeway") else a for f, a in zip(model.factors, axes)]
    grid = np.meshgrid(*axes, indexing="ij")
    v = model.predict(np.column_stack([g.ravel() for g in grid]))
    return v.min(), v.max()


def _light(model):
    return min(model.factors[model.names.index("displacement")].levels)


def test_heel_trim_figure_is_the_full_model_with_its_minimum(hull):
    """The paper's figure from the full model at leeway 0 and the light displacement: at each
    speed the star sits where the full model is least over the tested heels and trims (the
    truncated model put it at 20° of heel at the slowest speed, where the full model is least
    upright), and no colour lies outside the model's range on the tested quadrant."""
    m = hull.models["ct_ship"]
    fig = F.heel_trim_at_speeds(m)
    lo, hi = _quadrant_range(m)
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(panels) == 4
    heels = [h for h in m.factors[1].levels if h >= 0]
    trims = list(m.factors[2].levels)
    for ax in panels:
        v = float(re.match(r"speed ([0-9.]+)", ax.get_title()).group(1))
        star = [ln for ln in ax.lines if ln.get_marker() == "*"][0]
        best = min(((h, t) for h in heels for t in trims), key=lambda ht: m.predict(
            {"speed": v, "heel": ht[0], "trim": ht[1], "leeway": 0.0, "displacement": _light(m)})[0])
        assert (star.get_xdata()[0], star.get_ydata()[0]) == pytest.approx(best, abs=1e-9)
        cs = ax.collections[0]
        assert lo * 1e3 - 1e-9 <= cs.get_array().min() and cs.get_array().max() <= hi * 1e3 + 1e-9
        assert "(deg" in ax.get_xlabel() and "(deg" in ax.get_ylabel()
    assert "leeway 0 deg" in fig._suptitle.get_text()


@pytest.mark.parametrize("response", ["ct_ship", "side_force_N_ship"])
def test_main_effects_are_slices_of_the_full_model_within_its_range(hull, response):
    """Each panel is the full model along one factor with the others at the stated reference
    condition; no value leaves the model's range on the tested quadrant (the marginal
    averages ran over heel and leeway of opposite signs), and the side force is not flat."""
    m = hull.models[response]
    fig = F.main_effects(m, unit=hull.units[response])
    ref = F.reference_conditions(m)
    k = 1e3 if response.startswith("ct") else 1.0
    lo, hi = _quadrant_range(m)
    for ax, f in zip(fig.axes, m.factors):
        line = ax.lines[1]                        # the markers at the tested levels
        x, y = line.get_xdata(), line.get_ydata()
        assert np.all(x >= (0 if f.name in ("heel", "leeway") else -np.inf))
        pts = {**{n: np.full(len(x), ref[n]) for n in ref}, f.name: x}
        np.testing.assert_allclose(y, k * m.predict(pts, square_axes=("leeway",) if m.symmetry == "even" else ()),
                                   rtol=1e-12)
        assert np.all(y >= k * lo - 1e-9) and np.all(y <= k * hi + 1e-9)
    speed_panel = fig.axes[0].lines[1].get_ydata()
    assert np.ptp(speed_panel) > 0.1 * np.abs(speed_panel).max()


def test_residual_histograms_each_order_on_its_own_range():
    rng = np.random.default_rng(1)
    fig = F.residual_histograms({1: rng.normal(0, 2.0, 200), 3: rng.normal(0, 0.02, 200)}, "ct")
    a1, a3 = fig.axes
    w1, w3 = np.ptp(a1.get_xlim()), np.ptp(a3.get_xlim())
    assert w3 < w1 / 20            # one shared axis would squash order 3 into a bar


def test_plan_projections_explain_size_and_colour(default_plan):
    fig = F.plan_projections(default_plan.factors, default_plan.codes, "plan")
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert bars and "configurations" in bars[0].get_ylabel()
    assert fig.legends and "dot size" in fig.legends[0].get_title().get_text()


def test_run_sheet_legend_hides_no_upright_curve_run(folder):
    from carene.doe.schedule import in_block

    sheet = pd.read_csv(folder / "plan.csv", keep_default_na=False)
    fig = F.run_sheet_timeline(sheet)
    fig.canvas.draw()
    ax = fig.axes[0]
    legend = ax.get_legend()
    assert "upright-curve runs" in [t.get_text() for t in legend.get_texts()]
    box = legend.get_window_extent()
    curve = sheet[in_block(sheet["change"], "upright curve")]
    pts = ax.transData.transform(np.column_stack([curve["start_h"], curve["speed_mps"]]))
    assert len(pts) and not any(box.contains(x, y) for x, y in pts)


def test_resistance_curves_by_the_ittc_line(folder):
    """CF is the ITTC-1957 line at each run's Reynolds number (computed here), (1 + k)·CF
    the form factor times it, CR = CT - (1 + k)·CF, PE = RT·V."""
    full = pd.read_csv(folder / "fullscale.csv", keep_default_na=False)
    runs = full[full["change"].str.startswith("upright curve")]
    fig = F.resistance_curves(runs)
    t = runs.groupby("speed_mps").mean(numeric_only=True).sort_index()
    ff = float(t["form_factor"].iloc[0])
    for ax, sfx in ((fig.axes[0], "_model"), (fig.axes[1], "_ship")):
        lines = {ln.get_label(): ln.get_ydata() for ln in ax.lines}
        cf = 0.075 / (np.log10(t["re" + sfx].to_numpy()) - 2) ** 2
        np.testing.assert_allclose(lines["$C_F$ ITTC-1957"], 1e3 * cf, rtol=1e-4)
        ffcf = [v for k, v in lines.items() if k.startswith("$(1+k)")][0]
        np.testing.assert_allclose(ffcf, 1e3 * ff * cf, rtol=1e-4)
        ct = [v for k, v in lines.items() if k.startswith("$C_T")][0]
        cr = [v for k, v in lines.items() if k.startswith("$C_R")][0]
        np.testing.assert_allclose(cr, ct - ffcf, atol=2e-3)
    pe = [ln for ax in fig.axes for ln in ax.lines if ln.get_label() == "$P_E = R_T V$"][0]
    np.testing.assert_allclose(pe.get_ydata(), t["drag_N_ship"] * t["speed_mps_ship"] / 1e3)
    np.testing.assert_allclose(pe.get_xdata(), t["speed_mps_ship"] / 0.514444)


def test_polar_diagram_marks_vmg_and_extrapolated_points():
    polar = _polar()
    best = _best()
    fig = F.polar_diagram(polar, best)
    ax = fig.axes[0]
    up = [ln for ln in ax.lines if ln.get_marker() == "^"][0]
    np.testing.assert_allclose(up.get_xdata(), np.radians(best["upwind_twa_deg"]))
    np.testing.assert_allclose(up.get_ydata(), best["upwind_speed_kn"])
    hollow = [ln for ln in ax.lines if ln.get_marker() == "o" and ln.get_mfc() == "none"][0]
    assert len(hollow.get_xdata()) == int(polar["outside_tested_box"].sum()) > 0


def _copy_folder(folder, tmp_path):
    d = tmp_path / "demo"
    shutil.copytree(folder, d)
    return d


def _cells(text, table_id):
    """The text of the cells of the HTML table ``table_id``."""
    start = text.index(f'id="{table_id}"')
    return [c.strip() for c in re.findall(r"<td[^>]*>([^<]*)</td>",
                                          text[start:text.index("</table>", start)])]


def test_report_takes_its_figures_from_the_commands_artefacts(folder, tmp_path, default_plan,
                                                              default_campaign):
    """The report's numbers are the commands' (two builds, each ~5 s: one test).

    Best VMG: the polar's artefact holds the best VMG carene vpp solved (the TWA an unknown,
    given here by hand between the grid's angles): the certificate shows it, not the grid's
    best point, which the report does not recompute (was: the grid's, 40° where the terminal
    said 38.7°); without it, the grid's best, said to be the grid's.
    Tank time: the total carene plan printed (plan.summary.json's total_h, the last run
    included, rounded as the plan rounds it), not the last run's start (was 168.7 h against
    the plan's 169.0 h); without the plan's summary, the start said to be the last run's."""

    from carene.artefacts import artefact_text
    from carene.reports.html import build_report
    from carene.sim.vpp import best_vmg

    d = _copy_folder(folder, tmp_path)
    polar = pd.read_csv(d / "polar.csv")
    grid = best_vmg(polar)
    solved = grid.copy()
    solved["upwind_twa_deg"] = [37.2, 41.6]         # between the grid's 30, 40, 50°
    solved["upwind_vmg_kn"] = grid["upwind_vmg_kn"] + 0.013
    solved["downwind_twa_deg"] = [163.4, 171.8]
    solved["upwind_optimised"] = solved["downwind_optimised"] = True
    (d / "polar.summary.json").write_text(artefact_text(
        "vpp", {"boat": d / "boat.toml"}, {"best_vmg": solved.to_dict(orient="records")}))
    # the tank time as carene plan prints it (reports.console.print_plan): the run sheet's
    # total to one decimal, 169.0 (168.950 h); its summary keeps 168.95
    from carene import api

    sheet = api.schedule(default_plan, default_campaign)
    assert len(sheet.table) == len(pd.read_csv(d / "plan.csv"))
    total = f"{sheet.total_h:.1f}"
    last = pd.read_csv(d / "plan.csv")["start_h"].max()
    assert total != f"{last:.1f}"

    doc, _ = build_report(d)
    cert = _cells(doc, "certificate")
    for v in (37.2, 41.6, 163.4, 171.8):
        assert f"{v:.0f}" in cert
    for v in solved["upwind_vmg_kn"]:
        assert f"{v:.2f}" in cert
    assert "as carene vpp solved it" in doc and "TWA grid" not in doc
    assert f"carriage runs, {total} h of tank time over" in doc

    (d / "polar.summary.json").unlink()
    (d / "plan.summary.json").unlink()
    doc, _ = build_report(d)
    cert = _cells(doc, "certificate")
    assert f"{grid['upwind_twa_deg'].iloc[0]:.0f}" in cert and "37" not in cert
    assert "the best converged points of the polar's TWA grid" in doc
    assert f"the last starting after {last:.1f} h of tank time" in doc


def test_the_files_behind_say_which_are_absent(tmp_path):
    """The table of the files behind each part listed a polar and a race that were not in
    the folder as "(no summary)" (the newcomer): an absent file is said to be absent."""
    from carene.reports.html import _behind

    (tmp_path / "plan.csv").write_text("run\n1\n")          # here, without its summary
    table = _behind({"plan.csv": None, "polar.csv": None}, None, tmp_path)
    assert table.loc["plan and run sheet", "made by"] == "(no summary)"
    assert table.loc["polar", "made by"] == "(not in this folder)"
