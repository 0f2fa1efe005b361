"""Issue 20's speed-ups of `carene fit` leave its answers as they were.

- The hull files `carene fit` writes for the demo (the embedded campaign and measurements,
  orders 2 and 3) are byte for byte the files of the code before the speed-ups.
- The error tables and the fitted models equal, to 1e-10, a slow reference path: each
  response fitted on its own (:func:`fit_effects`), in sample and on every fold.
- The pieces changed give the very bits of what they replaced (the tables' contractions,
  the cached contrasts).
"""

import hashlib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGN = ROOT / "data" / "campaign.toml"

#: SHA-256 of the hull files of `carene fit data/campaign.toml fullscale.csv --order N` where
#: fullscale.csv is `carene scale data/campaign.toml data/measured.csv` (the demo's own files:
#: `make demo` writes the same). Established from main's code before issue 20's start-up work
#: (commit 1550cfc, whose fit is main's 175c6f8), on this project's 2-core machine (numpy
#: 2.4.6 and its OpenBLAS): the least squares' last bits may differ with another BLAS or
#: processor, where the reference test below still holds.
HULL_SHA256 = {2: "8187090823c3f06c0dda74533f7ff43de01c0481b8c657558fabc1a5a0e60a59",
               3: "9d6fe7e578e22d5a5d157ee92d1ec8d33e66919abfd65bd4f7b756164be02cdc"}


@pytest.fixture(scope="module")
def fullscale(tmp_path_factory):
    from carene.reports.cli import main

    out = tmp_path_factory.mktemp("unchanged") / "fullscale.csv"
    assert main(["scale", str(CAMPAIGN), str(ROOT / "data" / "measured.csv"), "--out",
                 str(out)]) == 0
    return out


@pytest.mark.parametrize("order", [2, 3])
def test_the_demo_hull_files_are_byte_for_byte_unchanged(tmp_path, cli, fullscale, order):
    out = tmp_path / f"h{order}.json"
    code, _, err = cli("fit", CAMPAIGN, fullscale, "--order", order, "--out", out)
    assert code == 0, err
    assert hashlib.sha256(out.read_bytes()).hexdigest() == HULL_SHA256[order]


def _reference(factors, x, y, order, symmetry, fold, degree):
    """Each order fitted on its own, in sample and held out fold by fold (one response)."""
    from carene.fits.effects import fit_effects

    fits, preds = {}, {}
    for o in range(1, order + 1):
        fits[o] = fit_effects(factors, x, y, o, symmetry, order3_degree=degree)
        pred = np.empty_like(y)
        for f in np.unique(fold):
            test = fold == f
            pred[test] = fit_effects(factors, x[~test], y[~test], o, symmetry,
                                     order3_degree=degree).predict(x[test])
        preds[o] = pred
    return fits, preds


def test_the_fit_equals_each_response_fitted_on_its_own(fullscale, default_campaign):
    """The demo's order-2 fit (7 responses, 10-fold CV, the symmetric two-stage fit): the
    kept models' tables and fitted values, the in-sample and cross-validated error tables,
    against each response fitted alone, order by order and fold by fold, to 1e-10."""
    from carene import api
    from carene.fits import hull as hullmod
    from carene.fits.effects import symmetry_of
    from carene.fits.fitting import fit_rows

    c = default_campaign
    frame = api.read_reduction(fullscale, c)
    hull = api.fit_hull(frame, c, fullscale, order=2)
    _, use = fit_rows(frame)
    groups = frame[use]["config"].to_numpy()
    fold = hullmod._folds(groups, 10, 0)
    label = {1: "main effects", 2: "+ order 2"}
    for r, m in hull.models.items():
        factors, x, y = hull.fitted_data(r)
        fits, preds = _reference(factors, x, y, 2, symmetry_of(r), fold, None)
        ref = fits[m.order]
        assert m.tables.keys() == ref.tables.keys()
        for t in m.tables:
            np.testing.assert_allclose(m.tables[t], ref.tables[t], rtol=1e-10,
                                       atol=1e-10 * np.ptp(y))
        np.testing.assert_allclose(m.fitted, ref.fitted, rtol=1e-10, atol=1e-10 * np.ptp(y))
        et = hull.error_tables[r]
        for o in (1, 2):
            ins = hullmod._stats(y, fits[o].fitted, et.normalisation, et.range_)
            cv = hullmod._stats(y, preds[o], et.normalisation, et.range_)
            for stat in ins:
                assert et.in_sample[label[o]][stat] == pytest.approx(ins[stat], rel=1e-10)
                assert et.cross_validated[label[o]][stat] == pytest.approx(cv[stat], rel=1e-10)


def test_the_contractions_are_tensordots_bit_for_bit():
    """The tables' contraction along one axis is the very arithmetic of the tensordot and
    moveaxis it replaced, for tables of one to three factors, along each axis."""
    from carene.doe.properties import contrasts
    from carene.fits.effects import _contract

    rng = np.random.default_rng(3)
    for shape in [(8,), (3, 5), (8, 3, 3), (5, 2, 4)]:
        table = rng.normal(size=shape)
        for k, n in enumerate(shape):
            c = contrasts(n + 1)
            old = np.moveaxis(np.tensordot(c, table, axes=([1], [k])), 0, k)
            new = _contract(c, table, k)
            assert new.shape == old.shape
            assert new.tobytes() == np.ascontiguousarray(old).tobytes()


def test_the_cached_contrasts_are_the_computed_ones_and_read_only():
    """The contrasts kept between calls are what they were computed as (orthonormal with
    mean square 1), cannot be changed in place, and `contrasts` still hands out a copy."""
    from carene.doe.properties import _contrasts, contrasts

    for s in (2, 3, 8, 9):
        c = contrasts(s)
        np.testing.assert_allclose(c.T @ c, s * np.eye(s - 1), atol=1e-12)
        np.testing.assert_allclose(c.sum(axis=0), 0, atol=1e-12)
        assert c.tobytes() == _contrasts(s).tobytes()
        c[0, 0] = 99.0
        assert _contrasts(s)[0, 0] != 99.0
        with pytest.raises(ValueError):
            _contrasts(s)[0, 0] = 1.0


def test_held_out_runs_on_the_levels_are_the_interpolations_answer_to_the_bit():
    """A held-out run on the model's levels is read from the grid (error_tables' shortcut):
    the very bits `predict` gives there; a run off the levels (within the codes' tolerance)
    is interpolated as before."""
    from carene.doe.factors import Factor
    from carene.fits.effects import fit_effects
    from carene.fits.hull import _held_out

    rng = np.random.default_rng(5)
    factors = [Factor("speed", (1.0, 1.5, 2.25, 3.0)), Factor("heel", (0.0, 10.0, 20.0)),
               Factor("leeway", (0.0, 2.0, 4.0))]
    x = np.column_stack([rng.choice(f.levels, 300) for f in factors])
    y = x[:, 0] ** 2 + 0.01 * x[:, 1] * x[:, 2] + rng.normal(0, 0.01, 300)
    test = rng.random(300) < 0.3
    m = fit_effects(factors, x[~test], y[~test], 2, "even")
    got = _held_out(m, x, test, {})
    assert got.tobytes() == m.predict(x[test]).tobytes()
    nudged = x * (1 + 1e-12)
    got = _held_out(m, nudged, test, {})
    assert got.tobytes() == m.predict(nudged[test]).tobytes()
