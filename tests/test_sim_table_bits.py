"""The hull tables tabulated faster for issue 20 are the same tables, to the bit.

Two checks: the Delft hull's forces computed on a grid's two parts (what the rudder does not
change once per rudder-free point, ``force_columns(expand=False)``) equal its forces at every
point of the grid, bit for bit (an independent path: the plain computation); and the tables
the simulator sails (the embedded boat's Delft hull, and a fitted hull on it) hash to the
digests the code before the speed-up computed (commit e33ec25, `carene simulate race`
taking 1.2 s cold), so that any change of a single bit of a knot, a coefficient or the box
shows. The digests depend on the arithmetic of numpy and its BLAS (the splines' solves):
they were computed with numpy 2.4.6 on this project's machine, and are only compared with
that numpy.
"""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from carene.api import hull_table, load_hull, read_boat
from carene.sim.boat import delft_hull
from carene.sim.vpp import _grid, _rudder_grid_forces, _HULL_COLUMNS

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "data" / "boat.toml"
HULL_V2 = ROOT / "tests" / "data" / "hull_v2_ship.json"

#: sha256 of the tables (knots, coefficients, box) as the code of commit e33ec25 made them
DIGESTS_E33EC25 = {
    "delft": "2e464171b8652e68e87ce826e2a1343d898c7e57200f44decf1df7cb8b98f3e3",
    "fitted_v2": "f89b6dd42bbb375cb0ee9fb6f6e468cb54faaf94bbc291e6ccfd4bf067e37006",
}
DIGEST_NUMPY = "2.4.6"


def table_digest(table) -> str:
    h = hashlib.sha256()
    for part in sorted(table.splines):
        knots, flat = table.splines[part]
        for k in knots:
            h.update(np.asarray(k, float).tobytes())
        h.update(np.asarray(flat, float).tobytes())
    h.update(json.dumps(table.box, sort_keys=True, default=float).encode())
    return h.hexdigest()


def _bits(a):
    return np.ascontiguousarray(a, float).view(np.int64)


@pytest.fixture(scope="module")
def boat():
    return read_boat(BOAT)


@pytest.mark.parametrize("trim", [0.0, 2.5])
def test_forces_on_the_grid_parts_are_the_forces_at_every_point(boat, trim):
    from carene.fits.water import water

    delft, sea = delft_hull(boat), water(15.0, "sea")
    axes, pts, shape = _grid(None, None, None, None, delft.geometry.lwl_m)
    fast = _rudder_grid_forces(delft, pts, trim, len(axes[3]), boat.mass.displacement_kg, sea)
    plain = delft.force_columns(pts["speed_mps"], pts["heel_deg"], trim, pts["leeway_deg"],
                                boat.mass.displacement_kg, sea, pts["rudder_deg"])
    for c in _HULL_COLUMNS:
        assert fast[c].shape == plain[c].shape
        np.testing.assert_array_equal(_bits(fast[c]), _bits(plain[c]), err_msg=c)
    # and the DataFrame of forces() holds the same numbers as force_columns()
    frame = delft.forces(pts["speed_mps"][:50], pts["heel_deg"][:50], trim,
                         pts["leeway_deg"][:50], boat.mass.displacement_kg, sea,
                         pts["rudder_deg"][:50])
    for c in frame.columns:
        np.testing.assert_array_equal(_bits(frame[c].to_numpy()), _bits(plain[c][:50]))


@pytest.mark.skipif(np.__version__ != DIGEST_NUMPY,
                    reason=f"the digests were computed with numpy {DIGEST_NUMPY}")
@pytest.mark.parametrize("which", sorted(DIGESTS_E33EC25))
def test_tables_are_the_old_codes_to_the_bit(boat, which):
    table = hull_table(boat) if which == "delft" else hull_table(boat, load_hull(HULL_V2))
    assert table_digest(table) == DIGESTS_E33EC25[which]


def test_distinct_coding_is_numpys_unique():
    """The tabulation's coding of distinct points gives what np.unique gives: the distinct
    values, each value's place among them, each code's first place and rank (so the
    distinct points and the predictions are the same)."""
    from carene.sim.vpp import _first_and_inverse, _unique_inverse

    rng = np.random.default_rng(7)
    for n in (1, 2, 17, 1000, 50000):
        values = rng.choice([-0.0, 0.0, 1.5, -3.25, 1e-300, 2.0, 7.0], n) + \
            (rng.random(n) < 0.1) * rng.normal(size=n)
        ref, index = np.unique(values, return_inverse=True)
        got, got_index = _unique_inverse(values)
        # equal values (of -0 and +0, either may stand for both: the codes are the same)
        np.testing.assert_array_equal(got, ref)
        np.testing.assert_array_equal(got_index, index.ravel())
        code = rng.integers(0, max(2, n // 3), n)
        _, first, inverse = np.unique(code, return_index=True, return_inverse=True)
        got_first, got_inverse = _first_and_inverse(code)
        np.testing.assert_array_equal(got_first, first)
        np.testing.assert_array_equal(got_inverse, inverse.ravel())
    with_nan = np.array([1.0, np.nan, 1.0, np.nan])
    np.testing.assert_array_equal(_unique_inverse(with_nan)[1],
                                  np.unique(with_nan, return_inverse=True)[1].ravel())
