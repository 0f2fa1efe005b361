"""The chain as a library (issue 15): the public API, the hull file v2, the report reading what
the commands computed, and the bugs found on the way (each test failed before its fix)."""

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def reduced(default_campaign):
    import carene

    runs = carene.read_measurements(ROOT / "data" / "measured.csv", default_campaign)
    return carene.reduce(default_campaign, runs)


def test_public_api_names_the_chain():
    import carene

    for name in ("read_campaign", "make_plan", "schedule", "virtual_tank", "read_measurements",
                 "reduce", "fit_hull", "load_hull", "read_boat", "sail", "race", "write_report",
                 "FittedHull", "Reduction", "Plan", "RunSheet", "Polar", "InputError"):
        assert callable(getattr(carene, name)), name
    with pytest.raises(AttributeError):
        carene.no_such_thing


def test_fits_package_docstring_is_current():
    import carene.fits

    assert "Not built yet" not in carene.fits.__doc__


def test_reduce_with_a_given_form_factor_needs_no_prohaska_runs(default_campaign):
    """The override is reached before the Prohaska check: a campaign without low-speed runs
    reduces with a given 1 + k (it raised 'add a [prohaska] section' before)."""
    import carene
    from carene.doe.schedule import in_block

    runs = carene.read_measurements(ROOT / "data" / "measured.csv", default_campaign)
    no_pro = runs[~in_block(runs["change"], "prohaska") & (runs["heel_deg"] > 0)]
    with pytest.raises(ValueError, match="Prohaska"):
        carene.reduce(default_campaign, no_pro)
    red = carene.reduce(default_campaign, no_pro, form_factor=1.08)
    assert red.prohaska is None and red.form_factor == 1.08
    assert (red.table["form_factor"] == 1.08).all()
    assert red.settings_dict()["form_factor_source"] == "given"


def test_fit_hull_equals_the_command_line(tmp_path, reduced, default_campaign, cli):
    """The library's fit and `carene fit` are one code path: the same tables to roundoff."""
    import carene
    from carene.fits.hull import FittedHull

    hull = carene.fit_hull(reduced, default_campaign, order=2, responses=["ct", "side_force_N"],
                           folds=3)
    csv = tmp_path / "full.csv"
    from carene.reports.cli import to_csv

    csv.write_text(to_csv(reduced.table))
    out = tmp_path / "hull.json"
    code, _, err = cli("fit", ROOT / "data" / "campaign.toml", csv, "--order", "2", "--folds", "3",
                       "--responses", "ct,side_force_N", "--out", out)
    assert code == 0, err
    back = FittedHull.load(out)
    for r in hull.models:
        # The CSV keeps six digits of the responses: agreement to a few parts in a million of
        # the response's size.
        g = hull.models[r].grid()
        np.testing.assert_allclose(back.models[r].grid(), g, rtol=0, atol=3e-5 * np.abs(g).max())
    assert "ct_ship" in hull.summary() and "<pre>" in hull._repr_html_()


def test_loaded_hull_reports_all_it_reported(tmp_path, reduced, default_campaign):
    """A hull file keeps its runs and residuals: summary, variance shares, residuals and the
    error tables come back the same (before, residuals were empty after load, summary said
    'residual rms nan', variance_shares raised TypeError and error tables were dicts)."""
    import carene
    from carene.fits.hull import ErrorTable

    hull = carene.fit_hull(reduced, default_campaign, order=2, folds=3)
    path = tmp_path / "hull.json"
    hull.save(path)
    back = carene.load_hull(path)
    assert back.summary() == hull.summary() and "nan" not in back.summary()
    for r, m in hull.models.items():
        b = back.models[r]
        assert b.variance_shares() == pytest.approx(m.variance_shares())
        np.testing.assert_allclose(b.residuals, m.residuals, atol=1e-12)
        assert isinstance(back.error_tables[r], ErrorTable)
        pd.testing.assert_frame_equal(back.error_tables[r].cross_validated,
                                      hull.error_tables[r].cross_validated)
        for o in hull.residuals[r]:
            np.testing.assert_allclose(back.residuals[r][o], hull.residuals[r][o])
    assert back.physics == hull.physics
    assert set(back.physics.tested_box) == {"speed", "heel", "trim", "leeway", "displacement"}
    # the plain data `carene fit --json` prints, the same from the loaded file
    import json

    from carene.artefacts import json_default

    assert json.dumps(back.summary_dict(), default=json_default) == \
        json.dumps(hull.summary_dict(), default=json_default)
    assert set(back.summary_dict()["responses"]) == set(hull.models)
    with pytest.raises(carene.InputError):     # saving over a file only when asked
        hull.save(path, force=False)


def test_sailed_polar_gives_the_solved_beat_and_run():
    """carene.sail's Polar gives the beat and run angles the VPP solved for (the TWA an
    unknown), as `carene vpp` prints them; a table alone gives the grid's best, and says so."""
    import carene
    from carene.sim.polar import Polar

    boat = carene.read_boat(Path(carene.__file__).resolve().parent.parent / "data" / "boat.toml")
    polar = carene.sail(boat, tws_kn=[8.0], twa_deg=[35.0, 40.0, 45.0, 50.0, 140.0, 150.0, 160.0])
    best = polar.best_vmg()
    assert bool(best["upwind_optimised"].iloc[0]) and bool(best["downwind_optimised"].iloc[0])
    assert best["upwind_twa_deg"].iloc[0] not in (35.0, 40.0, 45.0, 50.0)
    grid = Polar(polar.table, boat.name).best_vmg()
    assert not bool(grid["upwind_optimised"].iloc[0])
    assert grid["upwind_vmg_kn"].iloc[0] <= best["upwind_vmg_kn"].iloc[0] + 1e-9


def test_version_1_hull_files_still_load():
    """A hull file of schema version 1 (its form factor and LWL in the provenance) loads, and
    its physics comes from there."""
    from carene.fits.hull import FittedHull

    d = {"schema": "carene.fitted_hull", "schema_version": 1, "scale": "ship", "lambda": 2.5,
         "source": {"file": "f.csv", "sha256": "0" * 64, "form_factor": 1.07, "lwl_m": 7.1},
         "responses": {"ct_ship": {
             "unit": "", "symmetry": "none", "order": 1, "method": "averages", "mean": 0.005,
             "n_runs": 4, "n_parameters": 2, "rank": 2, "aliased": [],
             "factors": [{"name": "speed", "column": "speed_mps", "unit": "m/s",
                          "levels": [1.0, 2.0]}],
             "tables": [{"term": ["speed"], "values": [-0.001, 0.001]}]}}}
    hull = FittedHull.from_dict(d)
    assert hull.physics.form_factor == 1.07 and hull.physics.lwl_m == 7.1
    assert hull.friction == {"form_factor": 1.07, "friction_length_m": 7.1}
    # A ship-scale file of version 1 names its speed as the model's: read as version 3 does.
    assert hull.models["ct_ship"].factors[0].column == "speed_mps_ship"
    assert hull.predict({"speed_mps_ship": [1.5]})["ct_ship"][0] == pytest.approx(0.005)


def test_ship_levels_follow_the_reduction_waters(tmp_path, cli):
    """After `scale --ship-water fresh --ship-temp 20`, the hull file's ship displacement
    levels are the reduction's (fullscale.csv), not 15 °C sea water's: before, the fit
    assumed 15 °C sea water and stored 1604.5 kg where the reduction said about 1561 kg."""
    from carene.fits.hull import FittedHull

    camp = ROOT / "data" / "campaign.toml"
    full = tmp_path / "full.csv"
    code, _, err = cli("scale", camp, ROOT / "data" / "measured.csv", "--out", full,
                       "--ship-water", "fresh", "--ship-temp", "20")
    assert code == 0, err
    out = tmp_path / "hull.json"
    code, _, err = cli("fit", camp, full, "--order", "1", "--folds", "2", "--responses", "ct",
                       "--out", out)
    assert code == 0, err
    hull = FittedHull.load(out)
    table = pd.read_csv(full)
    levels = hull.models["ct_ship"].factors[4].levels
    for model_level, ship_level in zip(sorted(table["displacement_kg"].unique()), levels):
        at = table["displacement_kg"] == model_level
        assert ship_level == pytest.approx(table.loc[at, "displacement_kg_ship"].mean(), rel=1e-9)
    assert levels[0] < 1580                        # fresh water at 20 °C is lighter than sea
    assert hull.physics.ship_water == "fresh" and hull.physics.ship_temp_C == 20.0


def test_report_states_the_settings_actually_used(tmp_path, cli):
    """`plan --runs 300 --seed 3` and `scale --ship-water fresh --ship-temp 20`: the report
    states those settings and the form factor applied (it re-planned and re-reduced with the
    campaign's defaults before), and names the boat file behind the polar."""
    d = tmp_path
    shutil.copy(ROOT / "data" / "campaign.toml", d / "campaign.toml")
    assert cli("plan", d / "campaign.toml", "--runs", "300", "--seed", "3", "--order", "2",
               "--out", d / "plan.csv")[0] == 0
    shutil.copy(ROOT / "data" / "measured.csv", d / "measured.csv")
    code, out, err = cli("scale", d / "campaign.toml", d / "measured.csv", "--out",
                         d / "fullscale.csv", "--ship-water", "fresh", "--ship-temp", "20",
                         "--form-factor", "1.09", "--json")
    assert code == 0, err
    code, _, err = cli("report", d, "--out", d / "report.html")
    assert code == 0, err
    text = (d / "report.html").read_text()
    plan = json.loads((d / "plan.summary.json").read_text())
    assert plan["settings"]["runs"] == 300 and plan["settings"]["seed"] == 3
    assert "asked for: 300 configurations, order 2, seed 3" in text
    assert re.search(rf"<th>configurations</th>\s*<td>{plan['plan']['configurations']}</td>", text)
    assert "fresh water at 20 °C" in text
    assert "Form factor applied: 1 + k = 1.0900</b> (given)" in text
    assert "fit campaign.toml fullscale.csv" in text           # the missing hull is named
    assert "id=particulars" in text


def test_outputs_equal_to_inputs_or_each_other_are_refused(tmp_path, cli):
    """Even with --force: an output that is an input, or two outputs that are one file."""
    camp = ROOT / "data" / "campaign.toml"
    m = tmp_path / "m.csv"
    code, _, err = cli("tank", camp, ROOT / "data" / "plan.csv", "--out", m, "--truth", m,
                       "--force")
    assert code == 2 and "two outputs" in err and not m.exists()
    boat = tmp_path / "boat.toml"
    shutil.copy(ROOT / "data" / "boat.toml", boat)
    before = boat.read_text()
    code, _, err = cli("vpp", boat, "--tws", "6", "--twa", "40", "--out", boat, "--force")
    assert code == 2 and "input" in err and boat.read_text() == before
    # All outputs checked before any is written.
    existing = tmp_path / "t.csv"
    existing.write_text("keep")
    new = tmp_path / "new.csv"
    code, _, err = cli("tank", camp, ROOT / "data" / "plan.csv", "--out", new, "--truth", existing)
    assert code == 2 and "exists" in err and not new.exists()
    assert existing.read_text() == "keep"


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_python_blocks_run(tmp_path, monkeypatch):
    """The README's Python API script runs the whole chain (in a scratch folder)."""
    blocks = _python_blocks((ROOT / "README.md").read_text())
    assert blocks, "the README has a Python API section"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})


def test_chain_example_is_the_readme_script():
    """examples/chain.py is the README's script (run once, by the test above)."""
    text = (ROOT / "examples" / "chain.py").read_text()
    body = text.split('"""', 2)[2].lstrip("\n")
    assert body == _python_blocks((ROOT / "README.md").read_text())[0]


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "examples").glob("*.py")
                                          if p.name != "chain.py"))
def test_examples_run(script, tmp_path, monkeypatch):
    import runpy

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("sys.argv", [script, "--quick"])
    runpy.run_path(str(ROOT / "examples" / script), run_name="__main__")


def test_the_doe_packages_names_are_what_they_were():
    """``carene.doe``'s names load on first use (issue 20's start-up), and ``schedule`` is the
    run-sheet function whatever was imported before, as when the package imported it eagerly:
    the submodule of the same name, once imported, used to hide it (``from carene.doe import
    schedule`` gave the module). A fresh interpreter for each order of imports."""
    import subprocess
    import sys

    checks = ["from carene.doe import schedule",
              "import carene.doe.schedule\nfrom carene.doe import schedule",
              "from carene.doe import *",
              "import carene.doe.schedule\nimport carene.doe as d\nschedule = d.schedule"]
    for code in checks:
        out = subprocess.run([sys.executable, "-c", code + "\nimport carene.doe as d\n"
                              "from carene.doe.schedule import in_block\n"
                              "print(callable(schedule), schedule.__module__, "
                              "callable(d.Factor), d.make_plan.__name__)"],
                             capture_output=True, text=True, check=True).stdout.split()
        assert out == ["True", "carene.doe.schedule", "True", "make_plan"], (code, out)
