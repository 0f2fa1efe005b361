"""`carene simulate race` without pandas (:mod:`carene.columns`): its CSV the bytes pandas
writes, the embedded tables the numbers pandas reads, and no pandas imported on the way."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from carene.columns import columns_csv, read_data_columns
from carene.outputs import to_csv

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "data" / "boat.toml"
HULL_V2 = ROOT / "tests" / "data" / "hull_v2_ship.json"

#: The embedded tables the simulator's models read (sim/delft.py, sim/aero.py).
TABLES = ("dsyhs_kk2008_upright_rr_coefficients.csv", "dsyhs_ks1998_upright_rr_coefficients.csv",
          "dsyhs_ks1998_heel20_delta_rr_coefficients_x1e-3.csv",
          "dsyhs_ks1998_keel_rr_coefficients.csv",
          "dsyhs_ks1998_heeled_wetted_area_coefficients.csv",
          "dsyhs_ks1998_effective_draft_coefficients.csv",
          "orc_sail_coefficients_from_python_vpp.csv",
          "orc_spinnaker_coefficients_from_python_vpp.csv",
          "orc_effective_height_factor_from_python_vpp.csv", "orc_fcdmult_from_python_vpp.csv")


def _bits(a):
    return np.asarray(a, float).view(np.int64)


@pytest.mark.parametrize("name", TABLES)
def test_tables_read_as_pandas_reads_them(name):
    """Each column the same numbers, bit for bit, as pandas' read_csv (the reader the
    models used), or the same strings."""
    from carene.data import read_text
    import io

    theirs = pd.read_csv(io.StringIO(read_text(name)))
    ours = read_data_columns(name)
    assert list(ours) == list(theirs.columns)
    for c in theirs.columns:
        if theirs[c].dtype.kind in "if":
            assert ours[c].dtype == float
            np.testing.assert_array_equal(_bits(ours[c]), _bits(theirs[c].to_numpy(float)))
        else:
            assert list(ours[c]) == list(theirs[c])


@pytest.mark.parametrize("names", [["left", "a,b", 'say "hi"', "two\nlines", None, "", "é"],
                                   ["left", "right", None, "", "é", "x y"]])
def test_csv_is_pandas_csv_on_every_kind_of_cell(names):
    """Floats to six digits (rounding, exponents, negative zero, NaN empty, infinities),
    integers, booleans, strings that need quoting (or none that does), missing strings, a
    scalar column, and an exact column in full: the bytes of carene.outputs.to_csv of their
    DataFrame."""
    floats = np.array([0.0, -0.0, 0.5, 1 / 3, -2 / 3, 123456.5, 1234567.0, 1e-5, 1.5e-7,
                       -1e300, 5e-324, np.nan, np.inf, -np.inf, 0.1 + 0.2, 999999.5])
    n = len(floats)
    cols = {"time_s": np.arange(n) * 0.5, "x": floats, "n": np.arange(n, dtype=np.int64) - 3,
            "flag": np.arange(n) % 3 == 0,
            "name": np.array(names * 3, dtype=object)[:n],
            "speed_mps_ship": floats[::-1].copy(), "tag": "same"}
    frame = pd.DataFrame(cols)
    assert columns_csv(cols, exact=("speed_mps_ship",)) == to_csv(frame)
    one = {"name": cols["name"]}          # one column: an empty cell is quoted
    assert columns_csv(one) == to_csv(pd.DataFrame(one))


def test_csv_of_pandas_missing_values_and_refused_kinds():
    """pandas' NA in an object column is an empty cell as pandas writes it (it was
    "<NA>"); dates and durations, which pandas writes its own way, are refused rather than
    written otherwise (the review)."""
    col = {"name": np.array(["a", pd.NA, "b"], dtype=object)}
    assert columns_csv(col) == to_csv(pd.DataFrame(col))
    for bad in (np.array(["2026-12-15"], dtype="datetime64[ns]"),
                np.array([1], dtype="timedelta64[s]")):
        with pytest.raises(TypeError, match="numbers, booleans and strings"):
            columns_csv({"t": bad})


def test_the_sails_wrench_held_for_the_first_pass_is_the_rebuilt_one():
    """The interaction's first pass reuses the right-hand side's wrench of the sails: its
    graph is the one built afresh, node for node (on any numpy and CasADi, where the
    digests of the race's states are pinned to one; the review)."""
    import casadi as ca

    import carene
    from carene.api import read_boat
    from carene.sim.race import race_simulator

    boat = read_boat(BOAT)
    table, target = carene.upwind_start(boat, None)
    sim = race_simulator(boat, table, target, 5.0, 20.0, tacks_s=())
    assert sim._kinds
    for kind in sim._kinds.values():
        part, (x, p, air) = kind["part"], kind["symbols"]
        assert "sail_wrench" in part and part["sail_wrench"][0] is air

        def fn(d):
            return ca.Function("f", [x, p, air], [ca.vertcat(*d["flow"], d["lift"], d["drag"],
                                                             d["h_eff"])])

        held = fn(sim._sails_only(part, air, ca))
        rebuilt = fn(sim._sails_only({k: v for k, v in part.items() if k != "sail_wrench"},
                                     air, ca))
        assert held.serialize() == rebuilt.serialize()


@pytest.fixture(scope="module")
def race_without_pandas(tmp_path_factory):
    """`carene simulate race` on a fitted hull, in a process where importing pandas fails
    (an empty cache of hull tables: the hull file read and tabulated too)."""
    tmp = tmp_path_factory.mktemp("nopandas")
    out = tmp / "race.csv"
    script = textwrap.dedent(f"""
        import sys

        class NoPandas:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] == "pandas":
                    raise ImportError("pandas imported by simulate race")

        sys.meta_path.insert(0, NoPandas())
        from carene.reports.cli import main
        sys.exit(main(["simulate", "race", {str(BOAT)!r}, "--hull", {str(HULL_V2)!r},
                       "--duration", "30", "--tack-at", "15", "--out", {str(out)!r}]))
    """)
    env = {"CARENE_CACHE_DIR": str(tmp / "cache"), "PATH": "/usr/bin:/bin",
           "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return out


def test_race_csv_without_pandas_is_the_pandas_csv(race_without_pandas):
    """The tracks the command wrote without pandas are, byte for byte, pandas' CSV of the
    tracks' DataFrame (the same race sailed here through the library), and its summary's
    lead is the race's."""
    import carene
    from carene.api import read_boat
    from carene.sim.race import paper_race, windward_lead_from_tracks

    boat = read_boat(BOAT)
    table, target = carene.upwind_start(boat, carene.load_hull(HULL_V2))
    race = paper_race(boat, table, target, 5.0, 30.0, tacks_s=(15.0,))
    assert race_without_pandas.read_text() == to_csv(race.result.tracks)
    meta = json.loads(race_without_pandas.with_name("race.summary.json").read_text())
    assert meta["final_lead_m"] == race.final_lead_m
    # the lead's DataFrame is the one windward_lead makes of the tracks
    pd.testing.assert_frame_equal(race.lead, windward_lead_from_tracks(race.result.tracks,
                                                                       "left", "right"))
    assert race.start_lead_m == race.lead["lead_m"].iloc[0]


def test_hull_file_tables_are_dataframes_when_read():
    """A hull file's runs and error tables read as the DataFrames pandas makes of the file's
    columns (made when first read), and a malformed table is refused on reading, as it
    was."""
    import carene.fits.hull as fh

    d = json.loads(HULL_V2.read_text())
    hull = fh.FittedHull.from_dict(d)
    name = next(iter(hull.error_tables))
    pd.testing.assert_frame_equal(hull.error_tables[name].in_sample,
                                  pd.DataFrame(d["responses"][name]["error_table"]["in_sample"]))
    if "runs" in d:
        rename = fh.SHIP_COLUMNS if d["schema_version"] < 3 and d["scale"] == "ship" else {}
        pd.testing.assert_frame_equal(hull.runs, pd.DataFrame(
            {rename.get(k, k): np.asarray(v, float) for k, v in d["runs"].items()}))
    with pytest.raises(ValueError):
        fh._columns({"a": [1.0, 2.0], "b": [1.0]})
    # a file that stores no runs ({}) loads as it did before the columns (it was refused:
    # "the truth value of a DataFrame is ambiguous"; the review)
    d.pop("content_sha256", None)
    d["runs"] = {}
    assert len(fh.FittedHull.from_dict(d).runs) == 0


def test_upwind_scan_rows_are_the_polars_rows():
    """The race's upwind scan takes the polar's rows before they are made a table
    (:meth:`VPP.polar_rows`): the table's rows, the same points solved the same way. (It
    used to stand in for the VPP's ``_frame`` on the instance: a polar that failed was solved
    twice, and a caller's own ``_frame`` was deleted; the review.)"""
    from carene.sim.boat import delft_hull, read_boat
    from carene.sim.vpp import VPP, tabulate_delft

    boat = read_boat(BOAT)
    table = tabulate_delft(delft_hull(boat), boat.mass.displacement_kg)
    angles = np.arange(30.0, 61.0, 10.0)
    rows = VPP(boat, table, spinnaker=False).polar_rows([5.0], angles)
    theirs = VPP(boat, table, spinnaker=False).polar([5.0], angles).to_dict("records")
    assert [{k: r[k] for k in t} for r, t in zip(rows, theirs)] == theirs
    assert all(set(r) == set(theirs[0]) | {"_x"} for r in rows)
