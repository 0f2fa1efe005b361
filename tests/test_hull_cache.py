"""The cache of hull tables (issue 20, :mod:`carene.hull_cache`): a hit is the tabulated
table to the bit; a changed hull file, boat or code misses; a corrupt entry is rebuilt; the
cache writes in its own folder only, and nothing partial is left by a failed write."""

import io
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
HULL_V2 = ROOT / "tests" / "data" / "hull_v2_ship.json"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache folder of the test's own."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("CARENE_CACHE_DIR", str(folder))
    return folder


@pytest.fixture(scope="module")
def boat():
    from carene.sim.boat import read_boat

    return read_boat(ROOT / "data" / "boat.toml")


@pytest.fixture
def hull_file(tmp_path):
    path = tmp_path / "hull.json"
    shutil.copy(HULL_V2, path)
    return path


def _same_table(a, b):
    """The two tables' functions give the same values and Jacobians, to the bit, at random
    points of their box; the boxes are equal, with the same types."""
    import casadi as ca

    assert repr(a.box) == repr(b.box) and a.box == b.box
    keys = ("speed_mps", "heel_deg", "leeway_deg", "rudder_deg", "trim_deg")
    rng = np.random.default_rng(3)
    pts = rng.uniform([a.box[k][0] for k in keys], [a.box[k][1] for k in keys], (400, 5)).T
    x = ca.MX.sym("x", 5)
    for fa, fb in ((a.function, b.function),
                   (ca.Function("ja", [x], [ca.jacobian(a.function(x), x)]),
                    ca.Function("jb", [x], [ca.jacobian(b.function(x), x)]))):
        np.testing.assert_array_equal(np.array(fa.map(400)(pts)), np.array(fb.map(400)(pts)))


def test_a_hit_is_the_tabulated_table_to_the_bit(cache, boat, hull_file):
    from carene.api import cached_hull_table, hull_table, load_hull
    from carene.hull_cache import cached_table

    first = cached_hull_table(boat, hull_file)
    assert len(list(cache.glob("hull-table-*.npz"))) == 1
    again = cached_hull_table(boat, hull_file)
    fresh = hull_table(boat, load_hull(hull_file))
    _same_table(again, fresh)
    _same_table(first, fresh)
    # and the boat's own Delft hull
    delft = cached_hull_table(boat)
    _same_table(cached_hull_table(boat), hull_table(boat))
    assert delft.box["trim_solved"]
    hit = cached_table(hull_file.read_bytes(), ("hull_table",), lambda: first)[1]
    assert not hit and len(list(cache.glob("*.npz"))) == 3


def test_a_changed_hull_file_boat_or_code_misses(cache, boat, hull_file, monkeypatch):
    import carene.sim.rehearsal as rehearsal
    from carene import hull_cache
    from carene.api import cached_hull_table

    calls = []
    tabulate = lambda: calls.append(1) or "table"  # noqa: E731
    data = hull_file.read_bytes()
    args = ("hull_table", boat.mass.displacement_kg)
    monkeypatch.setattr(hull_cache, "store_table", lambda key, table: True)
    monkeypatch.setattr(hull_cache, "load_table", lambda key: "table" if key in seen else None)
    seen = {hull_cache.table_key(data, args)}
    assert hull_cache.cached_table(data, args, tabulate) == ("table", True) and not calls
    # one byte of the file, an argument, carene's own source: each another key
    assert hull_cache.cached_table(data + b" ", args, tabulate)[1] is False
    assert hull_cache.cached_table(data, args[:1] + (1.0,), tabulate)[1] is False
    assert hull_cache._source_digest() == rehearsal._code_digest()
    monkeypatch.setattr(hull_cache, "_source_digest", lambda: "other code")
    assert hull_cache.cached_table(data, args, tabulate)[1] is False
    assert len(calls) == 3
    monkeypatch.undo()
    # another numpy (its LAPACK rounds the splines' coefficients): another key
    import numpy as np

    key = hull_cache.table_key(data, args)
    monkeypatch.setattr(np, "__version__", np.__version__ + ".other")
    assert hull_cache.table_key(data, args) != key
    monkeypatch.undo()

    # through the command line's path: a heavier boat is another table
    monkeypatch.setenv("CARENE_CACHE_DIR", str(cache))
    cached_hull_table(boat, hull_file)
    heavy = replace(boat, mass=replace(boat.mass, displacement_kg=boat.mass.displacement_kg + 20))
    cached_hull_table(heavy, hull_file)
    hull_file.write_bytes(hull_file.read_bytes() + b"\n")
    cached_hull_table(boat, hull_file, accept_edited=True)
    assert len(list(cache.glob("hull-table-*.npz"))) == 3


def test_a_corrupt_or_foreign_entry_is_rebuilt(cache, boat, hull_file):
    from carene.api import cached_hull_table, hull_table, load_hull
    from carene.hull_cache import load_table

    cached_hull_table(boat, hull_file)
    (entry,) = cache.glob("hull-table-*.npz")
    key = entry.stem.removeprefix("hull-table-")
    fresh = hull_table(boat, load_hull(hull_file))
    good = entry.read_bytes()
    foreign = io.BytesIO()
    with np.load(entry) as z:       # another format's entry, otherwise whole
        np.savez(foreign, **{**{k: z[k] for k in z.files}, "format": np.array("other-1")})
    for k, damage in enumerate((good[: len(good) // 2], b"not a zip", b"", foreign.getvalue())):
        entry.write_bytes(damage)
        assert load_table(key) is None
        if k in (0, 3):
            _same_table(cached_hull_table(boat, hull_file), fresh)
            assert load_table(key) is not None          # written again, whole


def test_an_entry_under_another_name_is_not_used(cache, boat, hull_file):
    """An entry holds its own key: one copied under another entry's name (the Delft hull's
    table where the fitted hull's should be) is not used (a newcomer's tampering sailed the
    race on the wrong table, lead 41.7 m instead of 41.5 m)."""
    from carene.api import cached_hull_table, hull_table, load_hull
    from carene.hull_cache import load_table

    cached_hull_table(boat, hull_file)
    (fitted,) = cache.glob("hull-table-*.npz")
    cached_hull_table(boat)
    (delft,) = set(cache.glob("hull-table-*.npz")) - {fitted}
    fitted.write_bytes(delft.read_bytes())
    assert load_table(fitted.stem.removeprefix("hull-table-")) is None
    _same_table(cached_hull_table(boat, hull_file), hull_table(boat, load_hull(hull_file)))


def test_a_read_only_cache_is_read(cache, boat, hull_file, monkeypatch):
    """An entry that can be read but not touched (a read-only or shared cache: utime
    refused) is used: it counted as missing, and the table was tabulated every time."""
    import os

    from carene.hull_cache import load_table

    cached_hull_table = __import__("carene.api", fromlist=["x"]).cached_hull_table
    cached_hull_table(boat, hull_file)
    (entry,) = cache.glob("hull-table-*.npz")

    def refused(*a, **k):
        raise PermissionError(30, "Read-only file system")

    monkeypatch.setattr(os, "utime", refused)
    assert load_table(entry.stem.removeprefix("hull-table-")) is not None


def test_the_cache_writes_only_in_its_folder_and_leaves_nothing_partial(cache, boat,
                                                                         hull_file, monkeypatch):
    import os

    from carene import hull_cache
    from carene.api import cached_hull_table

    with pytest.raises(ValueError, match="not a cache key"):
        hull_cache.load_table("../" + "0" * 61)
    table = cached_hull_table(boat, hull_file)
    before = {p for p in cache.parent.rglob("*")}

    def broken(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken)
    assert hull_cache.store_table("a" * 64, table) is False
    monkeypatch.undo()
    monkeypatch.setenv("CARENE_CACHE_DIR", str(cache))
    after = {p for p in cache.parent.rglob("*")}
    assert after == before                            # no temporary file, no entry
    assert all(cache in p.parents for p in after if p.suffix == ".npz")
    # a cache that cannot be written costs the table's time, never the command
    blocked = cache.parent / "a_file"
    blocked.write_text("")
    monkeypatch.setenv("CARENE_CACHE_DIR", str(blocked / "cache"))
    _same_table(cached_hull_table(boat, hull_file), table)


def test_old_entries_are_pruned(cache):
    from carene import hull_cache

    cache.mkdir()
    for i in range(hull_cache.MAX_ENTRIES + 3):
        f = cache / f"hull-table-{i:064x}.npz"
        f.write_bytes(b"x")
        os_time = 1_000_000 + i
        import os

        os.utime(f, (os_time, os_time))
    (cache / "other.txt").write_text("not ours")
    hull_cache._prune()
    left = sorted(p.name for p in cache.glob("hull-table-*.npz"))
    assert len(left) == hull_cache.MAX_ENTRIES and left[0] == f"hull-table-{3:064x}.npz"
    assert (cache / "other.txt").exists()


def test_a_table_without_trim_is_stored_and_read_whole(cache):
    """A table over speed, heel, leeway and rudder alone (a hull whose tank held the trim)."""
    from carene import hull_cache
    from carene.sim.vpp import _HULL_COLUMNS, _grid, _hull_table

    axes, pts, shape = _grid(np.linspace(0.2, 4.0, 6), np.linspace(0.0, 30.0, 4),
                             np.linspace(-6.0, 6.0, 5), np.linspace(-10.0, 10.0, 5))
    values = {c: (k + 1) * pts["speed_mps"] ** 2 * (1 + 0.01 * pts["heel_deg"])
              + pts["leeway_deg"] * pts["rudder_deg"] for k, c in enumerate(_HULL_COLUMNS)}
    table = _hull_table("held", values, axes, shape, tested={"speed": (1.0, 3.0)}, trim_ref=1.5)
    assert table.parts[1] is None
    assert hull_cache.store_table("b" * 64, table)
    again = hull_cache.load_table("b" * 64)
    assert again.parts[1] is None and again.name == "held"
    _same_table(again, table)
