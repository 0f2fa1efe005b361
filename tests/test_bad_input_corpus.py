"""A corpus of bad inputs and faults over every command and input kind (issue 19).

Each case is what a new user makes: a damaged or absurd file, a NaN or a backwards range on
the command line, an output equal to an input, a folder that cannot hold the output. Every
one must end in exactly one ``error:`` line on stderr (a JSON object on stdout under
``--json``), status 2, and leave the folder as it was: nothing created, nothing changed.
The physical checks are judged against bands with sources (carene/sanity.py); the faults
the issue lists (scale 1e9, lwl 1e6, drag in mN, Prohaska speeds in km/h, a 40 m/s row,
CT x 10 edited in a hull file, a 1.8e7 kg boat, max_heel_deg 400, a masthead below the
centre of effort, --windward nan, --form-factor nan, --tws nan) each have their case.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "data"
CAMPAIGN = (DATA / "campaign.toml").read_text()
BOAT = (DATA / "boat.toml").read_text()


# ------------------------------------------------------------ the folder each case starts from

@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """campaign.toml, boat.toml, plan.csv, measured.csv, fullscale.csv (+ its summary) and an
    order-1 hull.json, made once by the command line itself."""
    from carene.reports.cli import main

    d = tmp_path_factory.mktemp("corpus_base")
    assert main(["init", str(d)]) == 0
    shutil.copy(DATA / "plan.csv", d / "plan.csv")
    shutil.copy(DATA / "measured.csv", d / "measured.csv")
    assert main(["scale", str(d / "campaign.toml"), str(d / "measured.csv"), "--out",
                 str(d / "fullscale.csv"), "--json"]) == 0
    assert main(["fit", str(d / "campaign.toml"), str(d / "fullscale.csv"), "--order", "1",
                 "--folds", "2", "--out", str(d / "hull.json"), "--json"]) == 0
    (d / "polar.pol").write_text("existing routing table\n")
    (d / "existing.csv").write_text("a user's file\n")
    return d


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (hashlib.sha256(p.read_bytes()).hexdigest()
                                         if p.is_file() else "dir")
            for p in sorted(folder.rglob("*"))}


# ------------------------------------------------------------------ damage of the files

def replace(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


def campaign_edit(old, new):
    return lambda d: (d / "campaign.toml").write_text(replace(CAMPAIGN, old, new))


def boat_edit(old, new):
    return lambda d: (d / "boat.toml").write_text(replace(BOAT, old, new))


def write(name, text):
    def setup(d):
        (d / name).write_bytes(text if isinstance(text, bytes) else text.encode())
    return setup


def csv_edit(name, fn):
    """Edit a CSV of the folder through pandas (``fn(frame) -> frame``)."""
    def setup(d):
        import pandas as pd

        frame = pd.read_csv(d / name, keep_default_na=False)
        fn(frame).to_csv(d / name, index=False)
    return setup


def hull_edit(fn, rehash=False):
    """Edit hull.json's object (``fn(d) -> d``); ``rehash``: write a matching checksum, so
    that what is tested is the check of physical sense, not the checksum."""
    def setup(d):
        from carene.fits.hull import CHECKSUM_KEY, content_sha256

        doc = json.loads((d / "hull.json").read_text())
        doc = fn(doc)
        if rehash and isinstance(doc, dict):
            doc[CHECKSUM_KEY] = content_sha256(doc)
        (d / "hull.json").write_text(json.dumps(doc))
    return setup


def _set(path, value):
    def fn(doc):
        node = doc
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
        return doc
    return fn


def _drop(path):
    def fn(doc):
        node = doc
        for k in path[:-1]:
            node = node[k]
        del node[path[-1]]
        return doc
    return fn


def _scale_ct(factor):
    def fn(doc):
        r = doc["responses"]["ct_ship"]
        r["mean"] *= factor
        for t in r["tables"]:
            t["values"] = (__import__("numpy").asarray(t["values"]) * factor).tolist()
        if "observed" in r:
            r["observed"] = [v * factor for v in r["observed"]]
        return doc
    return fn


def _short_table(doc):
    t = doc["responses"]["ct_ship"]["tables"][0]
    t["values"] = t["values"][:-1]
    return doc


def _rows(mask_fn, col, fn):
    def edit(frame):
        import numpy as np

        frame = frame.copy()
        m = np.asarray(mask_fn(frame))
        frame[col] = frame[col].astype(object)
        frame.loc[m, col] = [fn(v) for v in frame.loc[m, col]]
        return frame
    return edit


def _prohaska(frame):
    return frame["change"].astype(str).str.startswith("prohaska")


def _block(frame, name):
    from carene.doe.schedule import in_block

    return in_block(frame, name)


def _first(frame):
    import numpy as np

    m = np.zeros(len(frame), bool)
    m[0] = True
    return m


def _all(frame):
    import numpy as np

    return np.ones(len(frame), bool)


def _dup_run(frame):
    frame = frame.copy()
    frame.loc[5, "run"] = frame.loc[4, "run"]
    return frame


# Campaign faults: each also read by tank, scale and fit (every command that reads it).
CAMPAIGN_CASES = [
    ("scale 1e9", "scale = 2.5 ", "scale = 1e9 ", "model.scale"),
    ("scale below 1", "scale = 2.5 ", "scale = 0.5 ", "model.scale"),
    ("lwl 1e6", "lwl_m = 2.84 ", "lwl_m = 1e6 ", "model.lwl_m"),
    ("lwl 1 cm", "lwl_m = 2.84 ", "lwl_m = 0.01 ", "model.lwl_m"),
    ("wetted area 1e-9", "wetted_area_m2 = 1.70", "wetted_area_m2 = 1e-9", "wetted area"),
    ("wetted area 100", "wetted_area_m2 = 1.70", "wetted_area_m2 = 100.0", "wetted area"),
    ("model displacement 1.8e7", "displacement_kg = 112.0", "displacement_kg = 1.8e7",
     "block coefficient"),
    ("model displacement 1 kg", "displacement_kg = 112.0", "displacement_kg = 1.0",
     "block coefficient"),
    ("displacement level 1e5", "displacement_kg = [100.0, 125.0]",
     "displacement_kg = [100.0, 1e5]", "block coefficient"),
    ("beam 100 m", "bwl_m = 0.84 ", "bwl_m = 100.0 ", "block coefficient"),
    ("draft 0.1 mm", "tc_m = 0.132 ", "tc_m = 0.0001 ", "block coefficient"),
    ("speeds in km/h", "speed_mps = [1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0]",
     "speed_mps = [3.6, 4.5, 5.4, 6.3, 7.2, 8.1, 9.0, 9.9, 10.8]", "m"),
    ("speed 0.01 m/s", "speed_mps = [1.0, 1.25,", "speed_mps = [0.01, 1.25,", "Fn"),
    ("prohaska at 40 m/s", "speeds_mps = [0.40, 0.45,", "speeds_mps = [40.0, 0.45,", "Fn"),
    ("scale nan", "scale = 2.5 ", "scale = nan ", "finite"),
    ("lwl inf", "lwl_m = 2.84 ", "lwl_m = inf ", "finite"),
    ("scale as text", "scale = 2.5 ", 'scale = "2.5" ', "number"),
    ("TOML syntax", "[plan]", "[plan", "TOML"),
    ("duplicate key", "scale = 2.5 ", "scale = 2.5\nscale = 3.0\n", "TOML"),
    ("unknown key", "scale = 2.5 ", "scael = 2.5\nscale = 2.5 ", "unknown key"),
    ("order 4", "order = 3 ", "order = 4 ", "plan.order"),
    ("plan seed -1", "seed = 1            #", "seed = -1            #", "seed"),
    ("tank 10 m", "length_m = 140.0", "length_m = 10.0", "tank"),
    ("tank measuring longer", "measuring_length_m = 40.0", "measuring_length_m = 400.0",
     "measuring_length_m"),
    ("noise negative", "noise_rel = 0.005", "noise_rel = -0.005", "noise_rel"),
    ("bad-run probability 2", "bad_run_probability = 0.02", "bad_run_probability = 2.0",
     "bad_run_probability"),
    ("heel 95", "heel_deg = [0.0, 10.0, 20.0, 30.0]", "heel_deg = [0.0, 10.0, 20.0, 95.0]",
     "90"),
    ("displacement level negative", "displacement_kg = [100.0, 125.0]",
     "displacement_kg = [-100.0, 125.0]", "positive"),
    ("prohaska empty", "speeds_mps = [0.40, 0.45, 0.50, 0.55, 0.60, 0.65, 0.70, 0.75]",
     "speeds_mps = []", "speeds_mps"),
    ("upright curve ballast", "displacement_kg = 100.0\nrepeats = 2",
     "displacement_kg = 125.0\nrepeats = 2", "upright_curve"),
]


def _campaign_cases():
    cases = []
    for label, old, new, word in CAMPAIGN_CASES:
        setup = campaign_edit(old, new)
        cases += [
            (f"plan: {label}", setup, ["plan", "{d}/campaign.toml", "--out", "{d}/new.csv"], word),
            (f"tank: {label}", setup, ["tank", "{d}/campaign.toml", "{d}/plan.csv", "--out",
                                       "{d}/new.csv"], word),
            (f"scale: {label}", setup, ["scale", "{d}/campaign.toml", "{d}/measured.csv",
                                        "--out", "{d}/new.csv"], word),
            (f"fit: {label}", setup, ["fit", "{d}/campaign.toml", "{d}/fullscale.csv", "--order",
                                      "1", "--out", "{d}/new.json"], word),
        ]
    for label, setup, word in [
        ("empty file", write("campaign.toml", ""), "missing section"),
        ("not UTF-8", write("campaign.toml", b"\xff\xfe\x00garbage\x9c"), "cannot read"),
        ("a folder", lambda d: ((d / "campaign.toml").unlink(), (d / "campaign.toml").mkdir()),
         "folder"),
        ("missing", lambda d: (d / "campaign.toml").unlink(), "no such file"),
    ]:
        cases.append((f"plan: {label}", setup, ["plan", "{d}/campaign.toml"], word))
    return cases


BOAT_CASES = [
    ("displacement 1.8e7", "displacement_kg = 1800.0", "displacement_kg = 1.8e7",
     "block coefficient"),
    ("displacement 10 kg", "displacement_kg = 1800.0", "displacement_kg = 10.0",
     "block coefficient"),
    ("max heel 400", "max_heel_deg = 30.0", "max_heel_deg = 400.0", "max_heel_deg"),
    ("max heel 1", "max_heel_deg = 30.0", "max_heel_deg = 1.0", "max_heel_deg"),
    ("masthead below CE", "mast_height_m = 11.0", "mast_height_m = 2.0", "mast_height_m"),
    ("lwl 1e4", "lwl_m = 7.10", "lwl_m = 1e4", "lwl_m"),
    ("wetted area 1000", "wetted_area_m2 = 10.63", "wetted_area_m2 = 1000.0", "wetted area"),
    ("gm nan", "gm_m = 1.0 ", "gm_m = nan ", "finite"),
    ("cp 1.5", "cp = 0.55", "cp = 1.5", "cp"),
    ("boom above CE", "boom_height_m = 1.6", "boom_height_m = 6.0", "boom_height_m"),
    ("unknown section", "[steering]", "[stearing]", "unknown section"),
    ("no sails", "[sails]", "[sailz]", "unknown section"),
    ("no lwl", "lwl_m = 7.10\n", "", "lwl_m"),
    ("TOML syntax", "[mass]", "[mass", "TOML"),
    ("crew lists", "crew_mass_kg = 320.0 ",
     "crew_masses_kg = [160.0, 160.0]\ncrew_arms_m = [1.0]\n#", "crew"),
    ("GZ curve short", "gm_m = 1.0 ",
     "gm_m = 1.0\ngz_heel_deg = [0.0, 30.0]\ngz_m = [0.0, 0.5]\n#", "GZ"),
    ("added mass 5", "added_mass = [0.05, 0.8, 1.0, 0.3, 1.0, 0.6]",
     "added_mass = [0.05, 0.8, 1.0, 0.3, 1.0]", "added_mass"),
    ("keel sweep 100", "keel_sweep_deg = 8.0", "keel_sweep_deg = 100.0", "keel_sweep_deg"),
    ("main area negative", "main_area_m2 = 20.3", "main_area_m2 = -20.3", "main_area_m2"),
    ("sails model", "wind_gradient = true", 'wind_gradient = true\nmodel = "magic"', "model"),
]


def _boat_cases():
    cases = []
    for label, old, new, word in BOAT_CASES:
        setup = boat_edit(old, new)
        cases += [
            (f"vpp: {label}", setup, ["vpp", "{d}/boat.toml", "--tws", "6", "--twa", "40",
                                      "--out", "{d}/new.csv"], word),
            (f"race: {label}", setup, ["simulate", "race", "{d}/boat.toml", "--duration", "5",
                                       "--out", "{d}/new.csv"], word),
            (f"tack: {label}", setup, ["simulate", "tack", "{d}/boat.toml", "--out",
                                       "{d}/new.csv"], word),
            (f"sweep: {label}", setup, ["sweep", "{d}/boat.toml", "--tws", "6", "--twa", "40",
                                        "--workers", "1", "--out", "{d}/new.csv"], word),
        ]
    cases.append(("vpp: empty boat file", write("boat.toml", ""), ["vpp", "{d}/boat.toml"],
                  "sails"))
    return cases


MEASURED_CASES = [
    ("drag in mN", csv_edit("measured.csv", _rows(_all, "drag_N", lambda v: float(v) * 1000)),
     "drag_N"),
    ("drag in kN", csv_edit("measured.csv", _rows(_all, "drag_N", lambda v: float(v) / 1000)),
     "drag_N"),
    ("drag negative", csv_edit("measured.csv", _rows(_all, "drag_N", lambda v: -float(v))),
     "drag_N"),
    ("prohaska speeds in km/h",
     csv_edit("measured.csv", _rows(_prohaska, "speed_mps", lambda v: float(v) * 3.6)),
     "prohaska"),
    ("prohaska row at 40 m/s",
     csv_edit("measured.csv", _rows(lambda f: _prohaska(f) & (f.index == f.index[_prohaska(f)][0]),
                                    "speed_mps", lambda v: 40.0)), "Fn"),
    # an upright run towed at 7 deg of heel was taken into the upright curve (or left out
    # of the upright table) without a word
    ("upright-curve run heeled",
     csv_edit("measured.csv", _rows(lambda f: _block(f, "upright curve")
                                    & (f.index == f.index[_block(f, "upright curve")][0]),
                                    "heel_deg", lambda v: 7.0)), "not upright"),
    ("prohaska run at leeway",
     csv_edit("measured.csv", _rows(lambda f: _prohaska(f) & (f.index == f.index[_prohaska(f)][0]),
                                    "leeway_deg", lambda v: 2.0)), "not upright"),
    ("duplicated run id", csv_edit("measured.csv", _dup_run), "appears 2 times"),
    ("no drag column", csv_edit("measured.csv", lambda f: f.drop(columns="drag_N")),
     "missing columns"),
    ("drag NaN", csv_edit("measured.csv", _rows(_first, "drag_N", lambda v: "nan")),
     "not a number"),
    ("drag text", csv_edit("measured.csv", _rows(_first, "drag_N", lambda v: "12,5")),
     "not a number"),
    ("heel not a level", csv_edit("measured.csv", _rows(_first, "heel_deg", lambda v: 15.0)),
     "not a level"),
    ("water 80 C", csv_edit("measured.csv", _rows(_all, "water_temp_C", lambda v: 80.0)),
     "water_temp_C"),
    ("empty file", write("measured.csv", ""), "CSV"),
    ("header only", write("measured.csv", (DATA / "measured.csv").read_text().splitlines()[0]
                          + "\n"), "no runs"),
    ("ragged rows", write("measured.csv", "a,b\n1,2,3,4\n5\n"), "CSV"),
    ("binary", write("measured.csv", bytes(range(256)) * 4), "CSV"),
]

PLAN_CASES = [
    ("duplicated run id", csv_edit("plan.csv", _dup_run), "appears 2 times"),
    ("no speed column", csv_edit("plan.csv", lambda f: f.drop(columns="speed_mps")),
     "missing columns"),
    ("speed not a level", csv_edit("plan.csv", _rows(_first, "speed_mps", lambda v: 1.1)),
     "not a level"),
    ("prohaska row at 40 m/s",
     csv_edit("plan.csv", _rows(lambda f: _prohaska(f) & (f.index == f.index[_prohaska(f)][0]),
                                "speed_mps", lambda v: 40.0)), "Fn"),
    ("prohaska speeds in km/h",
     csv_edit("plan.csv", _rows(_prohaska, "speed_mps", lambda v: float(v) * 3.6)), "prohaska"),
    ("empty", write("plan.csv", ""), "CSV"),
]

FULLSCALE_CASES = [
    ("duplicated run id", csv_edit("fullscale.csv", _dup_run), "appears 2 times"),
    ("no ct_ship", csv_edit("fullscale.csv", lambda f: f.drop(columns="ct_ship")), "ct_ship"),
    ("ct NaN", csv_edit("fullscale.csv", _rows(_first, "ct_ship", lambda v: "nan")),
     "not a number"),
]


def _table_cases():
    cases = []
    for label, setup, word in MEASURED_CASES:
        cases.append((f"scale: measured {label}", setup,
                      ["scale", "{d}/campaign.toml", "{d}/measured.csv", "--out", "{d}/new.csv"],
                      word))
    for label, setup, word in PLAN_CASES:
        cases.append((f"tank: plan {label}", setup,
                      ["tank", "{d}/campaign.toml", "{d}/plan.csv", "--out", "{d}/new.csv"], word))
    for label, setup, word in FULLSCALE_CASES:
        cases.append((f"fit: fullscale {label}", setup,
                      ["fit", "{d}/campaign.toml", "{d}/fullscale.csv", "--order", "1", "--out",
                       "{d}/new.json"], word))
    return cases


HULL_CASES = [
    ("a JSON list", write("hull.json", "[1, 2, 3]"), "not a carene fitted hull"),
    ("not JSON", write("hull.json", "{\"schema\": "), "not JSON"),
    ("empty", write("hull.json", ""), "not JSON"),
    ("schema", hull_edit(_set(["schema"], "something.else")), "not a carene fitted hull"),
    ("version 4", hull_edit(_set(["schema_version"], 4)), "version"),
    ("no responses", hull_edit(_drop(["responses"]), rehash=True), "no responses"),
    ("response without factors", hull_edit(_drop(["responses", "ct_ship", "factors"]),
                                           rehash=True), "ct_ship"),
    ("lambda -2.5", hull_edit(_set(["lambda"], -2.5), rehash=True), "lambda"),
    ("lambda NaN", hull_edit(_set(["lambda"], float("nan")), rehash=True), "lambda"),
    ("CT x 10 edited in", hull_edit(_scale_ct(10.0)), "changed after carene wrote it"),
    ("every CT negative", hull_edit(_scale_ct(-1.0), rehash=True), "not positive"),
    ("table one level short", hull_edit(_short_table, rehash=True), "expected"),
    ("mean NaN", hull_edit(_set(["responses", "ct_ship", "mean"], float("nan")), rehash=True),
     "responses.ct_ship.mean"),
    ("friction length 0", hull_edit(_set(["physics", "lwl_m"], 0.0), rehash=True),
     "physics.lwl_m"),
    ("form factor 50", hull_edit(_set(["physics", "form_factor"], 50.0), rehash=True),
     "physics.form_factor"),
    ("model scale", hull_edit(_set(["scale"], "model"), rehash=True), "model scale"),
    ("upright curve malformed", hull_edit(_set(["upright_curve"], {"speed_mps": [1.0]}),
                                          rehash=True), "upright_curve"),
    ("levels missing", hull_edit(_set(["responses", "ct_ship", "factors", 0, "levels"], []),
                                 rehash=True), "levels"),
    ("a folder", lambda d: ((d / "hull.json").unlink(), (d / "hull.json").mkdir()), "folder"),
]


def _hull_cases():
    cases = []
    for label, setup, word in HULL_CASES:
        cases += [
            (f"vpp: hull {label}", setup, ["vpp", "{d}/boat.toml", "--hull", "{d}/hull.json",
                                           "--tws", "6", "--twa", "40", "--out", "{d}/new.csv"],
             word),
            (f"race: hull {label}", setup, ["simulate", "race", "{d}/boat.toml", "--hull",
                                            "{d}/hull.json", "--out", "{d}/new.csv"], word),
            (f"sweep: hull {label}", setup, ["sweep", "{d}/boat.toml", "--hull", "{d}/hull.json",
                                             "--workers", "1", "--out", "{d}/new.csv"], word),
        ]
    return cases


def _none(d):
    return None


def _option_cases():
    c, b, m, f, h = ("{d}/campaign.toml", "{d}/boat.toml", "{d}/measured.csv",
                     "{d}/fullscale.csv", "{d}/hull.json")
    rows = [
        ("vpp", ["vpp", b, "--tws", "nan"], "finite"),
        ("vpp", ["vpp", b, "--tws", "4,inf"], "finite"),
        ("vpp", ["vpp", b, "--twa", "nan"], "finite"),
        ("vpp", ["vpp", b, "--tws", "20:4:2"], "backwards"),
        ("vpp", ["vpp", b, "--tws", "4:20:0"], "step"),
        ("vpp", ["vpp", b, "--tws", "abc"], "start:stop:step"),
        ("vpp", ["vpp", b, "--twa", "200"], "0 to 180"),
        ("vpp", ["vpp", b, "--tws", "100"], "0.5 to 40"),
        ("vpp", ["vpp", b, "--tws", "4:50:2"], "0.5 to 40 kn"),   # as the simulations (was 60)
        # a wind speed or an angle listed twice was solved twice (the newcomer)
        ("vpp", ["vpp", b, "--tws", "40,40"], "lists 40 more than once"),
        ("sweep", ["sweep", b, "--out", "{d}/n.csv", "--twa", "40,50,40"],
         "lists 40 more than once"),
        ("scale", ["scale", c, m, "--out", "{d}/n.csv", "--form-factor", "nan"], "finite"),
        ("scale", ["scale", c, m, "--out", "{d}/n.csv", "--form-factor", "5"], "0.8 and 2"),
        # a 1 + k of 0.5 was accepted and applied; held now to the measured one's band
        ("scale", ["scale", c, m, "--out", "{d}/n.csv", "--form-factor", "0.5"], "0.8 and 2"),
        ("scale", ["scale", c, m, "--out", "{d}/n.csv", "--ship-temp", "nan"], "finite"),
        ("scale", ["scale", c, m, "--out", "{d}/n.csv", "--ship-temp", "80"], "range"),
        ("scale", ["scale", c, m, "--out", "{d}/n.csv", "--line", "blasius"], "--line"),
        ("scale", ["scale", c, m, "--out", "{d}/n.csv", "--ship-water", "brine"], "--ship-water"),
        ("scale", ["scale", c, m, "--out", "{d}/n.csv", "--fn-max=inf"], "finite"),
        ("fit", ["fit", c, f, "--out", "{d}/n.json", "--order", "4"], "--order"),
        ("fit", ["fit", c, f, "--out", "{d}/n.json", "--scale", "huge"], "--scale"),
        ("fit", ["fit", c, f, "--out", "{d}/n.json", "--folds", "1"], "--folds"),
        ("fit", ["fit", c, f, "--out", "{d}/n.json", "--factors", "colour"], "--factors"),
        ("fit", ["fit", c, f, "--out", "{d}/n.json", "--seed", "-1"], "--seed"),
        ("plan", ["plan", c, "--seed", "-1"], "--seed"),
        ("plan", ["plan", c, "--runs", "0"], "--runs"),
        ("plan", ["plan", c, "--order", "5"], "--order"),
        ("plan", ["plan", c, "--runs", "many"], "--runs"),
        ("tank", ["tank", c, "{d}/plan.csv", "--out", "{d}/n.csv", "--seed", "-1"], "--seed"),
        ("race", ["simulate", "race", b, "--windward", "nan"], "--windward"),
        ("race", ["simulate", "race", b, "--tws", "nan"], "finite"),
        ("race", ["simulate", "race", b, "--tws", "100"], "--tws"),
        ("race", ["simulate", "race", b, "--duration", "-1"], "--duration"),
        ("race", ["simulate", "race", b, "--gain", "-1"], "--gain"),
        ("race", ["simulate", "race", b, "--interaction", "magnets"], "--interaction"),
        ("race", ["simulate", "race", b, "--tack-at", "soon"], "--tack-at"),
        ("race", ["simulate", "race", b, "--gz", "steep"], "--gz"),
        ("race", ["simulate", "race", b, "--k", "-1"], "--k must not be negative"),
        ("race", ["simulate", "race", b, "--separation", "0"], "--separation must be positive"),
        # a tack before the start or after the end was sailed as no tack at all
        ("race", ["simulate", "race", b, "--tack-at", "-10"], "--tack-at must be positive"),
        ("race", ["simulate", "race", b, "--tack-at", "100,300", "--duration", "250"],
         "before the end of the run"),
        ("race", ["simulate", "race", b, "--separation", "inf"], "finite"),
        ("tack", ["simulate", "tack", b, "--tack-at", "-1"], "--tack-at"),
        ("tack", ["simulate", "tack", b, "--tack-at", "200"], "--duration"),
        ("tack", ["simulate", "tack", b, "--tws", "nan"], "finite"),
        # said of the options, before any work (they were blamed on the boat file)
        ("tack", ["simulate", "tack", b, "--tack-at", "85"], "--tack-at 85 s and its 8 s turn"),
        ("tack", ["simulate", "tack", b, "--turn", "0"], "--turn must be positive"),
        ("race", ["simulate", "race", b, "--tack-at", "100,101"],
         "--tack-at 100 and 101 s are closer than a tack's turn"),
        ("tack", ["simulate", "tack", b, "--gain", "-1"], "--gain"),
        ("sweep", ["sweep", b, "--out", "{d}/n.csv", "--workers", "0"], "--workers"),
        ("sweep", ["sweep", b, "--out", "{d}/n.csv", "--bootstrap", "-1"], "--bootstrap"),
        ("sweep", ["sweep", b, "--out", "{d}/n.csv", "--spread", "{d}/s.csv"], "--bootstrap"),
        ("sweep", ["sweep", b, "--out", "{d}/n.csv", "--bootstrap", "2", "--hull", h],
         "--campaign"),
        ("sweep", ["sweep", b, "--out", "{d}/n.csv", "--tws", "nan"], "finite"),
        ("report", ["report", "{d}/nothere", "--out", "{d}/r.html"], "folder"),
        ("report", ["report", "{d}/campaign.toml", "--out", "{d}/r.html"], "folder"),
        ("usage", ["vpp", b, "--colour", "red"], "--colour"),
        ("usage", ["vpp"], "BOAT_TOML"),
        ("usage", ["sail", b], "sail"),
        ("usage", ["fit", c, f, "--out", "{d}/n.json", "--order", "three"], "--order"),
    ]
    return [(f"{cmd} {i}: {' '.join(a for a in args[1:] if not a.startswith('{d}'))}", _none,
             args, word) for i, (cmd, args, word) in enumerate(rows)]


def _output_cases():
    c, b, p, m, f, h = ("{d}/campaign.toml", "{d}/boat.toml", "{d}/plan.csv",
                        "{d}/measured.csv", "{d}/fullscale.csv", "{d}/hull.json")
    e = "{d}/existing.csv"

    def report_folder(d):
        (d / "rep").mkdir()
        shutil.copy(d / "campaign.toml", d / "rep" / "campaign.toml")
        shutil.copy(d / "plan.csv", d / "rep" / "plan.csv")

    def report_bad_hull(d):
        report_folder(d)
        (d / "rep" / "hull.json").write_text("[1, 2]")

    special = [("report: a bad hull file is named, not its folder", report_bad_hull,
                ["report", "{d}/rep", "--out", "{d}/r.html"], "rep/hull.json"),
               ("outputs: init into a folder holding only boat.toml",
                lambda d: (d / "campaign.toml").unlink(), ["init", "{d}"], "boat.toml")]
    rows = [
        ("plan --out the campaign", ["plan", c, "--out", c, "--force"], "input"),
        ("plan --out existing", ["plan", c, "--out", e], "exists"),
        ("tank --out m --truth m", ["tank", c, p, "--out", "{d}/m.csv", "--truth", "{d}/m.csv",
                                    "--force"], "two outputs"),
        ("tank --truth existing", ["tank", c, p, "--out", "{d}/new.csv", "--truth", e], "exists"),
        ("tank --out the plan", ["tank", c, p, "--out", p, "--force"], "input"),
        ("scale --out the measurements", ["scale", c, m, "--out", m, "--force"], "input"),
        ("scale --out the campaign", ["scale", c, m, "--out", c, "--force"], "input"),
        ("fit --out the full-scale table", ["fit", c, f, "--out", f, "--force"], "input"),
        ("vpp --out p --polar-file p", ["vpp", b, "--out", "{d}/p.csv", "--polar-file",
                                        "{d}/p.csv", "--force"], "two outputs"),
        ("vpp --out the boat", ["vpp", b, "--out", b, "--force"], "input"),
        ("vpp --out the hull", ["vpp", b, "--hull", h, "--out", h, "--force"], "input"),
        ("vpp --polar-file existing", ["vpp", b, "--out", "{d}/new.csv", "--polar-file",
                                       "{d}/polar.pol"], "exists"),
        ("vpp --out a folder", ["vpp", b, "--out", "{d}"], "folder"),
        ("vpp --out under a file", ["vpp", b, "--out", "{d}/boat.toml/p.csv"], "not a folder"),
        ("vpp --out in /proc", ["vpp", b, "--out", "/proc/carene-corpus/p.csv"], "cannot be"),
        ("sweep --out the boat", ["sweep", b, "--out", b, "--force"], "input"),
        ("sweep --out existing", ["sweep", b, "--out", e], "exists"),
        ("sweep --out s --spread s", ["sweep", b, "--hull", h, "--bootstrap", "2", "--campaign",
                                      c, "--fullscale", f, "--out", "{d}/s.csv", "--spread",
                                      "{d}/s.csv"], "two outputs"),
        ("race --out the boat", ["simulate", "race", b, "--out", b, "--force"], "input"),
        ("race --out t --plot t", ["simulate", "race", b, "--out", "{d}/t.csv", "--plot",
                                   "{d}/t.csv", "--force"], "two outputs"),
        ("tack --out the boat", ["simulate", "tack", b, "--out", b, "--force"], "input"),
        ("tack --out x --plot x", ["simulate", "tack", b, "--out", "{d}/x.csv", "--plot",
                                   "{d}/x.csv", "--force"], "two outputs"),
        ("tack --out existing", ["simulate", "tack", b, "--out", e], "exists"),
        ("report --out its campaign", ["report", "{d}/rep", "--out", "{d}/rep/campaign.toml",
                                       "--force"], "input"),
        ("report --out existing", ["report", "{d}/rep", "--out", e], "exists"),
        ("init over boat.toml", ["init", "{d}"], "exists"),
    ]
    return special + [(f"outputs: {label}", report_folder if args[0] == "report" else _none,
                       args, word) for label, args, word in rows]


CASES = (_campaign_cases() + _boat_cases() + _table_cases() + _hull_cases() + _option_cases()
         + _output_cases())


def test_the_corpus_is_large_and_covers_every_command():
    assert len(CASES) >= 150, len(CASES)
    commands = {args[0] if args[0] != "simulate" else " ".join(args[:2]) for _, _, args, _ in CASES}
    assert commands >= {"init", "plan", "tank", "scale", "fit", "vpp", "sweep", "simulate race",
                        "simulate tack", "report"}, commands
    assert len({label for label, *_ in CASES}) == len(CASES)


@pytest.fixture
def folder(base, tmp_path):
    d = tmp_path / "w"
    shutil.copytree(base, d)
    return d


@pytest.mark.parametrize("label, setup, args, word", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_error_line_and_changes_nothing(label, setup, args, word, folder,
                                                         capsys):
    from carene.reports.cli import main

    setup(folder)
    before = snapshot(folder)
    argv = [a.replace("{d}", str(folder)) for a in args]
    code = main(argv)
    out = capsys.readouterr()
    assert code == 2, (label, out.err, out.out[-500:])
    assert out.err.count("\n") == 1 and out.err.startswith("error: "), out.err
    assert "Traceback" not in out.err and "np.float64" not in out.err
    assert word.lower() in out.err.lower(), (word, out.err)
    assert snapshot(folder) == before, label
    # The same under --json: one JSON object on stdout naming what is wrong, nothing on stderr.
    code = main(argv + ["--json"])
    out = capsys.readouterr()
    assert code == 2
    obj = json.loads(out.out)
    assert set(obj) == {"error", "file", "row"} and word.lower() in (
        obj["error"] + str(obj["file"])).lower(), obj
    assert out.err == ""
    assert snapshot(folder) == before, label


# ------------------------------------------------------------------ what must still be accepted

def test_a_byte_order_mark_is_not_a_fault(folder, cli):
    (folder / "campaign.toml").write_bytes(b"\xef\xbb\xbf" + CAMPAIGN.encode())
    (folder / "boat.toml").write_bytes(b"\xef\xbb\xbf" + BOAT.encode())
    from carene.doe.campaign import read_campaign
    from carene.sim.boat import read_boat

    assert read_campaign(folder / "campaign.toml").model.scale == 2.5
    assert read_boat(folder / "boat.toml").mass.displacement_kg == 1800.0


def test_edited_hull_sails_when_asked(folder, cli):
    """The checksum's explicit override: the edited file is used as it is."""
    hull_edit(_scale_ct(1.0 + 1e-9))(folder)
    code, _, err = cli("vpp", folder / "boat.toml", "--hull", folder / "hull.json", "--tws",
                       "6", "--twa", "40")
    assert code == 2 and "changed after carene wrote it" in err
    code, _, err = cli("vpp", folder / "boat.toml", "--hull", folder / "hull.json", "--tws",
                       "6", "--twa", "40", "--accept-edited-hull")
    assert code == 0, err


def test_hull_checksum_survives_a_load_and_save(base, tmp_path):
    from carene.fits.hull import CHECKSUM_KEY, FittedHull

    hull = FittedHull.load(base / "hull.json")
    text = hull.dumps()
    assert json.loads(text)[CHECKSUM_KEY] == json.loads((base / "hull.json").read_text())[
        CHECKSUM_KEY]
    # A file without a checksum (older version 2, version 1) still loads.
    d = json.loads(text)
    del d[CHECKSUM_KEY]
    assert FittedHull.from_dict(d).models.keys() == hull.models.keys()


def test_a_plausible_form_factor_band_warns(folder):
    from carene.sanity import form_factor_verdict

    assert form_factor_verdict(1.08) == (None, None)
    err, warn = form_factor_verdict(1.7)
    assert err is None and "1.0 to 1.5" in warn.replace("1 to 1.5", "1.0 to 1.5")
    err, warn = form_factor_verdict(1073.6)      # drag in mN (issue 19)
    assert err is not None and "0.8 to 2" in err
    err, _ = form_factor_verdict(float("nan"))
    assert err is not None


def test_vpp_with_no_point_converged_is_said_not_a_traceback(folder, cli, monkeypatch):
    """A polar where no point converges: written, said, no TypeError on the residual."""
    import carene.sim.vpp as vpp_mod

    real = vpp_mod.VPP.polar

    def none_converged(self, *a, **k):
        polar = real(self, *a, **k)
        polar["converged"] = False
        return polar

    monkeypatch.setattr(vpp_mod.VPP, "polar", none_converged)
    code, out, err = cli("vpp", folder / "boat.toml", "--tws", "6", "--twa", "40")
    assert code == 0, err
    assert "0 of 1 points converged" in out and "no point" in out


def test_concurrent_writers_leave_one_whole_file(folder):
    """Two commands writing one output at once (--force): the file is one of the two whole
    outputs, never a mix, and no temporary file is left (each write is a rename)."""
    import subprocess
    import sys

    out = folder / "polar.csv"
    cmd = [sys.executable, "-c", "from carene.reports.cli import run; run()", "vpp",
           str(folder / "boat.toml"), "--tws", "6", "--out", str(out), "--force", "--json"]
    procs = [subprocess.Popen(cmd + ["--twa", twa], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE) for twa in ("40,90", "60,120,150")]
    for p in procs:
        p.communicate(timeout=120)
        assert p.returncode == 0
    import pandas as pd

    polar = pd.read_csv(out)
    assert sorted(polar["twa_deg"]) in ([40, 90], [60, 120, 150])
    assert not list(folder.glob(".polar.csv.*"))


@pytest.mark.parametrize("cb, accepted", [(0.19, False), (0.21, True), (0.79, True),
                                          (0.81, False)])
def test_block_coefficient_band_edges(cb, accepted):
    """The model's displacement for a block coefficient by hand: C_B LWL BWL Tc rho (fresh
    water 999.1 kg/m3 at 15 °C), on the default campaign's 2.84 x 0.84 x 0.132 m hull; the
    wetted area scaled to keep S / sqrt(volume LWL) at the default's 3.0."""
    import math

    from carene.doe.campaign import parse_campaign

    disp = cb * 2.84 * 0.84 * 0.132 * 999.1
    area = 3.0 * math.sqrt(disp / 999.1 * 2.84)
    text = replace(CAMPAIGN, "displacement_kg = 112.0", f"displacement_kg = {disp!r}")
    text = replace(text, "wetted_area_m2 = 1.70", f"wetted_area_m2 = {area!r}")
    text = replace(text, "displacement_kg = [100.0, 125.0]",
                   f"displacement_kg = [{disp!r}, {disp * 1.0001!r}]")
    text = text.replace("displacement_kg = 100.0", f"displacement_kg = {disp!r}")
    if accepted:
        assert parse_campaign(text, "c.toml").model.displacement_kg == disp
    else:
        from carene.inputs import InputError

        with pytest.raises(InputError, match=f"block coefficient of {cb:g}"):
            parse_campaign(text, "c.toml")


def test_report_on_a_plan_without_start_h(folder, cli):
    """A run sheet from elsewhere, without the time columns: the report says less, and no
    KeyError (issue 19)."""
    import pandas as pd

    rep = folder / "rep"
    rep.mkdir()
    shutil.copy(folder / "campaign.toml", rep / "campaign.toml")
    pd.read_csv(folder / "plan.csv").drop(columns=["start_h"]).to_csv(rep / "plan.csv",
                                                                        index=False)
    code, _, err = cli("report", rep, "--out", folder / "r.html")
    assert code == 0, err
    assert (folder / "r.html").read_text().startswith("<!")


def test_vpp_from_the_cache_of_hull_tables_checks_as_before(folder, cli):
    """`carene vpp` takes the hull's table from the cache of hull tables where the same file
    and boat were sailed before: a hull refused for the boat is refused again, a mismatch
    sailed with --allow-mismatch is warned of again, and an edited hull accepted once with
    --accept-edited-hull is not accepted without it (the cache's key holds the flag)."""
    boat = folder / "boat.toml"
    boat.write_text(replace(boat.read_text(), "lwl_m = 7.10", "lwl_m = 7.90"))
    hull = folder / "hull.json"
    grid = ("--tws", "6", "--twa", "40")
    for _ in range(2):
        code, _, err = cli("vpp", boat, "--hull", hull, *grid)
        assert code == 2 and "LWL" in err and err.count("\n") == 1
    for _ in range(2):
        code, out, err = cli("vpp", boat, "--hull", hull, *grid, "--allow-mismatch")
        assert code == 0, err
        assert "warning" in out and "--allow-mismatch" in out
    boat.write_text(BOAT)
    hull_edit(_scale_ct(1.0 + 1e-9))(folder)
    code, _, err = cli("vpp", boat, "--hull", hull, *grid, "--accept-edited-hull")
    assert code == 0, err
    code, _, err = cli("vpp", boat, "--hull", hull, *grid)
    assert code == 2 and "changed after carene wrote it" in err
    # `carene simulate` reads the hull only through the cache: the flag must be in its key
    tack = ("simulate", "tack", boat, "--hull", hull, "--tws", "6", "--duration", "30")
    code, _, err = cli(*tack, "--accept-edited-hull")
    assert code == 0, err
    code, _, err = cli(*tack)
    assert code == 2 and "changed after carene wrote it" in err


def test_a_plot_is_a_png_and_a_race_has_no_integral_gain(folder, cli):
    """--plot writes a PNG: another suffix is refused before the work (a race's figure went
    as PNG bytes into race.txt); the race's gain error names --gain alone (it named an
    --integral-gain the race does not have)."""
    boat = folder / "boat.toml"
    code, _, err = cli("simulate", "race", boat, "--duration", "10", "--plot", folder / "r.txt")
    assert code == 2 and "ending in .png" in err and not (folder / "r.txt").exists()
    code, _, err = cli("vpp", boat, "--tws", "6", "--twa", "40", "--plot", folder / "p.jpg")
    assert code == 2 and "ending in .png" in err
    code, _, err = cli("simulate", "race", boat, "--gain", "-1")
    assert code == 2 and "--gain" in err and "integral" not in err
    code, _, err = cli("simulate", "tack", boat, "--integral-gain", "-1")
    assert code == 2 and "--integral-gain" in err
