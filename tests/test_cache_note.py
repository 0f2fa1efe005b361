"""A cache of hull tables that cannot be written (a file where its folder should be, a path
under a file): the command goes on, and says so in one note (it said nothing)."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "data" / "boat.toml"
GRID = ("--tws", "8", "--twa", "40")


@pytest.mark.parametrize("under", ["", "sub"])
def test_an_unusable_cache_is_said_in_one_note(tmp_path, monkeypatch, cli, under):
    blocker = tmp_path / "cache"
    blocker.write_text("not a folder")
    monkeypatch.setenv("CARENE_CACHE_DIR", str(blocker / under if under else blocker))
    code, out, err = cli("vpp", BOAT, *GRID)
    assert code == 0, err
    (line,) = [x for x in out.splitlines() if "cache of hull tables" in x]
    assert line.startswith("note: the cache of hull tables cannot be written")
    assert f"{blocker} is a file, not a folder" in out if under else \
        "a file, not a folder" in out
    assert "best VMG" in out and blocker.read_text() == "not a folder"
    # under --json: the JSON whole on stdout, the note on stderr
    code, out, err = cli("vpp", BOAT, *GRID, "--json")
    assert code == 0 and json.loads(out)["points"] == 1
    assert err.count("\n") == 1 and err.startswith("note: the cache of hull tables")


def test_a_usable_cache_says_nothing(tmp_path, monkeypatch, cli):
    monkeypatch.setenv("CARENE_CACHE_DIR", str(tmp_path / "fresh" / "cache"))
    for _ in range(2):          # stored, then read
        code, out, err = cli("vpp", BOAT, *GRID)
        assert code == 0 and "cache" not in out and "cache" not in err
    assert list((tmp_path / "fresh" / "cache").glob("hull-table-*.npz"))
