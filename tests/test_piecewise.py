"""Piecewise polynomials against independent interpolants (CasADi's own, numpy's)."""

import casadi as ca
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from carene.sim.aero import sail_tables
from carene.sim.piecewise import PiecewisePolynomial


def _in_casadi(pp, x):
    s = ca.SX.sym("s")
    f = ca.Function("f", [s], pp(s, ca))
    out = f.map(len(x))(x)
    return np.array([np.asarray(v).ravel() for v in (out if isinstance(out, tuple) else [out])])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=5, max_size=12),
       st.lists(st.floats(0.1, 2.0), min_size=5, max_size=12))
def test_cubic_matches_casadi_bspline_interpolant(values, gaps):
    n = min(len(values), len(gaps))
    x = np.cumsum(gaps[:n])
    y = np.asarray(values[:n])
    pp = PiecewisePolynomial.interpolating(x, y[:, None], degree=3)
    reference = ca.interpolant("r", "bspline", [x.tolist()], y.tolist())
    at = np.linspace(x[0], x[-1], 97)
    want = np.asarray(reference(at)).ravel()
    scale = 1.0 + np.abs(y).max()
    assert np.allclose(pp(at)[0], want, atol=1e-9 * scale)
    assert np.allclose(_in_casadi(pp, at)[0], want, atol=1e-9 * scale)
    assert np.allclose(pp(x)[0], y, atol=1e-12 * scale)        # it interpolates


def test_linear_matches_numpy_and_is_held_outside():
    x, y = np.array([0.0, 1.0, 3.0, 4.0]), np.array([1.0, 2.0, 0.0, 5.0])
    pp = PiecewisePolynomial.interpolating(x, y[:, None], degree=1)
    at = np.linspace(-1.0, 5.0, 61)
    assert np.allclose(pp(at)[0], np.interp(at, x, y), atol=1e-14)     # np.interp holds too
    assert np.allclose(_in_casadi(pp, at)[0], np.interp(at, x, y), atol=1e-14)


def test_casadi_derivative_is_the_piece_slope():
    pp = PiecewisePolynomial.interpolating([0.0, 1.0, 3.0], [[0.0], [2.0], [3.0]], degree=1)
    s = ca.SX.sym("s")
    d = ca.Function("d", [s], [ca.jacobian(pp(s, ca)[0], s)])
    assert float(d(0.5)) == 2.0 and float(d(2.0)) == 0.5 and float(d(4.0)) == 0.0


def test_sail_tables_pass_through_the_orc_points():
    import io

    import pandas as pd

    from carene.data import read_text

    t = pd.read_csv(io.StringIO(read_text("orc_sail_coefficients_from_python_vpp.csv")))
    tab = sail_tables()
    for sail in ("main", "jib"):
        s = t[(t["sail"] == sail) & (t["table"] == "high")]
        cl, cd = tab[sail](s["awa_deg"].to_numpy(float))
        assert np.allclose(cl, s["cl"], atol=1e-12) and np.allclose(cd, s["cd"], atol=1e-12)
    k = pd.read_csv(io.StringIO(read_text("orc_effective_height_factor_from_python_vpp.csv")))
    assert np.allclose(tab["kheff"](k["awa_deg"].to_numpy(float))[0], k["kheff"], atol=1e-12)
    # smooth: the slope is continuous across every point of the table (a linear
    # interpolation's kinks stall the SQP where the optimum sits on one)
    s, eps = ca.SX.sym("s"), 1e-7
    slope = ca.Function("d", [s], [ca.jacobian(tab["kheff"](s, ca)[0], s)])
    for a in k["awa_deg"].to_numpy(float)[1:-1]:
        assert abs(float(slope(a + eps)) - float(slope(a - eps))) < 1e-6
