"""The command line: init, plan, --json, atomic outputs, and one-line errors with exit 2."""

import json
import re
from pathlib import Path

import pandas as pd
import pytest


ROOT = Path(__file__).resolve().parent.parent
DEFAULT = (ROOT / "data" / "campaign.toml").read_text()
SPEEDS = "speed_mps = [1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0]"
#: The paper's campaign: four speeds, 128 configurations.
PAPER = DEFAULT.replace(SPEEDS, "speed_mps = [1.0, 1.5, 2.0, 2.5]").replace("runs = 512", "runs = 128")



def test_init_writes_commented_campaign_and_refuses_overwrite(tmp_path, cli):
    code, out, _ = cli("init", tmp_path / "c")
    assert code == 0
    text = (tmp_path / "c" / "campaign.toml").read_text()
    assert text.startswith("#") and "[factors]" in text
    code, _, err = cli("init", tmp_path / "c")
    assert code == 2 and "--force" in err and err.count("\n") == 1


def test_plan_writes_run_sheet_and_json(tmp_path, cli):
    out_csv = tmp_path / "plan.csv"
    paper = tmp_path / "paper.toml"
    paper.write_text(PAPER)
    code, out, err = cli("plan", paper, "--out", out_csv, "--json", "--order", "2")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["configurations"] == 128 and summary["diagnostics"]["strength"] == 3
    assert summary["diagnostics"]["order3_degree"] is None      # order 2: no order-3 tables
    sheet = pd.read_csv(out_csv)
    assert list(sheet.columns) == ["run", "config", "speed_mps", "heel_deg", "trim_deg",
                                   "leeway_deg", "displacement_kg", "block", "change", "start_h",
                                   "day"]
    pro = sheet["change"].str.startswith("prohaska")
    cur = sheet["change"].str.startswith("upright curve")
    assert sheet.loc[~pro & ~cur, "config"].nunique() == 128
    # The campaign's Prohaska runs: upright, one run each, numbered after the plan; then the
    # upright curve's 21 speeds, twice each.
    assert sorted(sheet.loc[pro, "config"]) == list(range(129, 137))
    assert sorted(set(sheet.loc[cur, "config"])) == list(range(137, 158))
    assert (sheet.loc[pro | cur, ["heel_deg", "leeway_deg"]] == 0).all().all()
    assert summary["run_sheet"]["carriage_runs"] == len(sheet)
    # No overwrite without --force; nothing left behind by the refused write.
    before = out_csv.read_bytes()
    code, _, err = cli("plan", paper, "--out", out_csv)
    assert code == 2 and out_csv.read_bytes() == before
    assert not list(tmp_path.glob(".plan.csv.*"))


def test_plan_human_summary(cli, tmp_path):
    code, out, _ = cli("plan", ROOT / "data" / "campaign.toml")
    assert code == 0
    assert "why this plan" in out and "ordering saves" in out
    assert "order-3 tables of degree 2: 191 parameters, rank 191" in out
    # a newcomer read "strength: 0" as a fault and "1 ballast changes" as a typo: the D-optimal
    # plan's levels are not balanced (77/51/.../78 speed runs), and one change is singular
    assert "strength: 0 (levels not balanced)" in out
    assert " 1 ballast change, " in " ".join(out.split())
    paper = tmp_path / "paper.toml"
    paper.write_text(PAPER)
    code, out, _ = cli("plan", paper, "--order", "2")
    assert code == 0 and "strength: 3" in out
    # Full tables asked: the 242 parameters of the order-3 model do not fit 128 runs.
    code, _, err = cli("plan", paper, "--order3-degree", "0")
    assert code == 2 and "below the 242 parameters" in err


def edit(old, new):
    assert old in DEFAULT, old
    return DEFAULT.replace(old, new, 1)


def line_of(text, needle):
    return next(i for i, l in enumerate(text.splitlines(), 1) if needle in l)


BAD = [
    ("missing speed", lambda: edit(SPEEDS + "  # model: Fn 0.19 to 0.57\n", ""),
     "missing factor 'speed_mps'", "[factors]"),
    ("every factor held", lambda: edit(SPEEDS, "speed_mps = 1.5").replace(
        "heel_deg = [0.0, 10.0, 20.0, 30.0]", "heel_deg = 0.0").replace(
        "trim_deg = [-1.0, 0.0, 1.0, 2.0]", "trim_deg = [0.0]").replace(
        "leeway_deg = [0.0, 2.0, 4.0, 6.0]", "").replace(
        "displacement_kg = [100.0, 125.0]", ""), "every factor is held", "[factors]"),
    ("duplicated levels", lambda: edit("heel_deg = [0.0, 10.0, 20.0, 30.0]", "heel_deg = [0.0, 10.0, 10.0, 30.0]"),
     "duplicated levels", "heel_deg ="),
    ("unsorted levels", lambda: edit("heel_deg = [0.0, 10.0, 20.0, 30.0]", "heel_deg = [0.0, 20.0, 10.0, 30.0]"),
     "ascending", "heel_deg ="),
    ("negative speed", lambda: edit(SPEEDS, "speed_mps = [-1.0, 1.5, 2.0, 2.5]"),
     "must be positive", "speed_mps ="),
    ("budget below parameters", lambda: edit("runs = 512", "runs = 64"),
     "below the 191 parameters", "runs = 64"),
    ("order-3 degree below 1", lambda: edit("order3_degree = 2", "order3_degree = 0"),
     "order3_degree must be at least 1", "order3_degree ="),
    ("unknown key", lambda: edit("seed = 1 ", "sead = 1 "), "unknown key 'sead'", "sead ="),
    ("non-numeric", lambda: edit("leeway_deg = [0.0, 2.0, 4.0, 6.0]", 'leeway_deg = [0.0, "two", 4.0, 6.0]'),
     "non-numeric level", "leeway_deg ="),
    ("missing lambda", lambda: edit("scale = 2.5 ", "# scale = 2.5 "), "lacks 'scale'", "[model]"),
    ("not toml", lambda: edit("[plan]", "[plan"), "not valid TOML", "[plan"),
    ("speed too high for tank", lambda: edit("length_m = 140.0", "length_m = 45.0"),
     "needs", "speed_mps ="),
    ("upright-curve repeats below 1", lambda: edit("repeats = 2", "repeats = 0"),
     "upright_curve.repeats must be at least 1", "repeats ="),
    ("upright curve in another ballast",
     lambda: edit("displacement_kg = 100.0\nrepeats = 2", "displacement_kg = 125.0\nrepeats = 2"),
     "must be prohaska's (100)", "displacement_kg = 125.0"),
    ("upright-curve speeds repeated", lambda: edit("speeds_mps = [0.8, 0.85", "speeds_mps = [0.8, 0.8"),
     "upright_curve.speeds_mps must be distinct", "speeds_mps = [0.8, 0.8"),
]


@pytest.mark.parametrize("name,make,message,where", BAD, ids=[b[0] for b in BAD])
def test_bad_campaigns_get_one_line_and_status_2(tmp_path, cli, name, make, message, where):
    text = make()
    path = tmp_path / "campaign.toml"
    path.write_text(text)
    code, out, err = cli("plan", path)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    m = re.match(rf"error: {re.escape(str(path))}:(\d+): (.*)$", err.strip())
    assert m, err
    assert message in m.group(2)
    assert int(m.group(1)) == line_of(text, where)


def test_missing_file_and_bad_option(tmp_path, cli):
    code, _, err = cli("plan", tmp_path / "nope.toml")
    assert code == 2 and err.startswith("error: ") and "no such file" in err
    code, _, err = cli("plan", ROOT / "data" / "campaign.toml", "--order", "4")
    assert code == 2 and "order" in err


def test_negative_heel_gets_the_quarter_space_note(tmp_path, cli):
    path = tmp_path / "campaign.toml"
    path.write_text(edit("heel_deg = [0.0, 10.0, 20.0, 30.0]", "heel_deg = [-10.0, 0.0, 10.0, 20.0]"))
    code, out, _ = cli("plan", path, "--json")
    assert code == 0
    assert any("heel_deg has negative levels" in n for n in json.loads(out)["notes"])


@pytest.mark.parametrize("args, expected", [
    ((), 0),                                            # alone: the help, status 0
    (("simulate",), 0),                 # a group alone: its help (was an "error" of 10 lines)
    (("--version",), 0),
    (("plan",), 2),                                     # missing argument
    (("plan", "data/campaign.toml", "--run", "40"), 2),  # a typo of --runs
    (("plan", "data/campaign.toml", "--runs", "abc"), 2),
    (("vpp", "data/boat.toml", "--tw", "8", "--json"), 2),
])
def test_usage_errors_are_one_line_and_status_2(args, expected, capsys):
    """typer raises its own copies of click's exceptions, which escaped main() before
    (tracebacks, status 1)."""
    from carene.reports.cli import main

    code = main(list(args))
    out = capsys.readouterr()
    assert code == expected
    if expected == 2:
        lines = (out.out if "--json" in args else out.err).strip().splitlines()
        assert len(lines) == 1
        if "--json" in args:
            import json

            d = json.loads(lines[0])
            assert set(d) == {"error", "file", "row"} and d["error"]
        else:
            assert lines[0].startswith("error: carene")
    elif args == ("--version",):
        assert out.out.startswith("carene ")
    else:
        assert "Usage" in out.out and not out.err
        if args == ("simulate",):
            assert "race" in out.out and "tack" in out.out


def test_help_texts_render_as_written(capsys):
    """Bracketed words and a:b:step survive the terminal markup (they were lost)."""
    from carene.reports.cli import main

    main(["tank", "--help"])
    assert "with [hull] and [tank]" in " ".join(capsys.readouterr().out.split())
    main(["vpp", "--help"])
    assert "a:b:step" in capsys.readouterr().out


def test_paper_plan_says_its_order2_model_is_not_estimable(tmp_path, cli):
    """Issue 22: the JSON and the console say "not estimable" with the confounded pairs, and
    the D-efficiency is 0, not a roundoff figure."""
    paper = tmp_path / "paper.toml"
    paper.write_text(PAPER)
    code, out, err = cli("plan", paper, "--order", "2", "--json")
    assert code == 0, err
    d = json.loads(out)["diagnostics"]
    assert d["d_efficiency_order2"] == 0.0 and d["order2_estimable"] is False
    assert d["main_effects_estimable"] is True and d["d_efficiency_main_effects"] == 1.0
    assert {"term": "speed×heel", "aliased_with": ["trim×leeway"]} in d["order2_not_estimable"]
    assert len(d["order2_not_estimable"]) == 6
    code, out, _ = cli("plan", paper, "--order", "2")
    assert code == 0
    assert "order 2 0 (not estimable)" in out
    assert "speed×heel aliased with trim×leeway" in out


def _commands():
    from carene.reports.cli import app

    import typer.main

    group = typer.main.get_command(app)
    out = []
    for name, cmd in group.commands.items():
        if hasattr(cmd, "commands"):
            out += [((name, sub), c) for sub, c in cmd.commands.items()]
        else:
            out.append(((name,), cmd))
    return out


@pytest.mark.parametrize("path, cmd", _commands(), ids=lambda v: " ".join(v) if isinstance(v, tuple) else "")
def test_every_help_text_renders_as_written(path, cmd, capsys):
    """Every option's and argument's help, and the command's own text, appear in its --help
    with no word lost to the terminal's markup (brackets, a:b:step)."""
    from carene.reports.cli import main

    assert main([*path, "--help"]) == 0
    # (a line wrapped at a hyphen rejoined)
    shown = " ".join(capsys.readouterr().out.split()).replace("- ", "-")
    texts = [getattr(p, "help", None) and p.help.replace("- ", "-") for p in cmd.params]
    for text in [t for t in texts if t]:
        words = " ".join(text.split())
        assert words in shown, (path, words)


def test_a_grid_stops_at_its_stop():
    """``start:stop:step`` never goes past stop (``--tws 4:21:3`` sailed 22 kn and ``--twa
    30:178:10`` 180 degrees; ``--twa 30:180:40`` was refused as outside 0 to 180 for the 190
    it made); on a stop the steps reach it is kept, as before."""
    from carene.reports.options import grid

    assert grid("4:21:3", "--tws", 0.5, 60.0) == [4.0, 7.0, 10.0, 13.0, 16.0, 19.0]
    assert grid("30:178:10", "--twa", 0.0, 180.0)[-1] == 170.0
    assert grid("30:180:40", "--twa", 0.0, 180.0) == [30.0, 70.0, 110.0, 150.0]
    assert grid("4:20:2", "--tws", 0.5, 60.0) == [4.0 + 2 * i for i in range(9)]
    fine = grid("30:180:0.5", "--twa", 0.0, 180.0)
    assert len(fine) == 301 and fine[-1] == 180.0
    assert grid("0.1:0.3:0.1", "--x", 0.0, 1.0) == list(__import__("numpy").arange(0.1, 0.35, 0.1))
