"""The simulator's graphs built faster for issue 20 are the same graphs, and the race the
same race, to the bit.

- The sails' tables as CasADi expressions (:class:`~carene.sim.piecewise.PiecewisePolynomial`
  in an SX graph) serialise the same as the sums they were built from before (written out
  here: the independent path), for every sail table and for small tables.
- The race's states (two boats, 40 s, a tack at 20 s, the lifting-line interaction) hash to
  the digests the code before issue 20's set-up work computed (commit e33ec25), on the
  embedded boat's Delft hull and on a fitted hull, and the leads are its leads. The digests
  depend on the arithmetic of numpy, CasADi and CVODES: computed with numpy 2.4.6 and
  CasADi 3.8.2 on this project's machine, they are compared only there.
"""

import hashlib
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from carene.sim.aero import sail_tables
from carene.sim.piecewise import PiecewisePolynomial

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "data" / "boat.toml"
HULL_V2 = ROOT / "tests" / "data" / "hull_v2_ship.json"

#: (sha256 of the states, final lead in m) of the race as commit e33ec25 sailed it
RACES_E33EC25 = {
    "delft": ("943a03dbfbc2bf2b3adca9387f04bc87800056ec63194a7f64b749bb77878c88",
              5.844843205237321),
    "fitted_v2": ("e5b5905d3da6055a81dbacdc4e75b0dfcad3c9ba9cb4b822d1ebb6584db30507",
                  5.685136195154115),
}
VERSIONS = ("2.4.6", "3.8.2")


def _summed(pp, x):
    """The piecewise polynomial's expressions as built before: indicator times constant,
    summed piece by piece in Python."""
    b, c = pp.breaks, pp.coefficients
    x = ca.fmin(ca.fmax(x, b[0]), b[-1])
    n = c.shape[0]
    ge = [x >= b[k] for k in range(1, n)]
    inside = ([ca.logic_not(ge[0])] if n > 1 else [1.0]) + [
        ca.logic_and(ge[k - 1], ca.logic_not(ge[k])) for k in range(1, n - 1)] + (
        [ge[-1]] if n > 1 else [])
    flat = c.reshape(n, -1)
    origin = sum(inside[k] * b[k] for k in range(n))
    coef = [sum(inside[k] * flat[k, j] for k in range(n)) for j in range(flat.shape[1])]
    u = x - origin
    degree, outputs = c.shape[1] - 1, c.shape[2]
    out = []
    for j in range(outputs):
        value = coef[j]
        for i in range(1, degree + 1):
            value = value * u + coef[i * outputs + j]
        out.append(value)
    return out


def _tables():
    tab = sail_tables()
    out = {k: v for k, v in tab.items() if isinstance(v, PiecewisePolynomial)}
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.uniform(0.5, 2.0, 6))
    out["random cubic"] = PiecewisePolynomial.interpolating(x, rng.normal(size=(6, 3)))
    out["linear, with zeros"] = PiecewisePolynomial.interpolating(
        [0.0, 1.0, 2.0, 3.0], [[0.0], [0.0], [1.0], [-1.0]], degree=1)
    out["one piece"] = PiecewisePolynomial.interpolating([0.0, 1.0], [[2.0], [3.0]], degree=1)
    return out


@pytest.mark.parametrize("name", sorted(_tables()))
def test_piecewise_graph_is_the_summed_graph(name):
    pp = _tables()[name]
    x = ca.SX.sym("x")
    new, old = pp(x, ca), _summed(pp, x)
    f_new, f_old = ca.Function("f", [x], new), ca.Function("f", [x], old)
    assert f_new.serialize() == f_old.serialize()
    j_new = ca.Function("j", [x], [ca.jacobian(ca.vertcat(*new), x)])
    j_old = ca.Function("j", [x], [ca.jacobian(ca.vertcat(*old), x)])
    assert j_new.serialize() == j_old.serialize()


@pytest.mark.skipif((np.__version__, ca.__version__) != VERSIONS,
                    reason=f"the digests were computed with numpy and CasADi {VERSIONS}")
@pytest.mark.parametrize("which", sorted(RACES_E33EC25))
def test_race_is_the_old_codes_to_the_bit(which):
    import carene
    from carene.api import read_boat
    from carene.sim.race import paper_race

    boat = read_boat(BOAT)
    hull = None if which == "delft" else carene.load_hull(HULL_V2)
    table, target = carene.upwind_start(boat, hull)
    race = paper_race(boat, table, target, 5.0, 40.0, tacks_s=(20.0,))
    digest, lead = RACES_E33EC25[which]
    assert hashlib.sha256(race.result.states.tobytes()).hexdigest() == digest
    assert race.final_lead_m == lead
