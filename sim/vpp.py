"""The velocity prediction program: the steady state where the sails balance the hull.

Unknowns: boat speed V, heel, leeway, rudder angle and trim; sail trim (reef and flat) and
the crew's position. For each
true wind speed and angle one nonlinear programme (CasADi, exact derivatives; a verified
Newton-KKT step from a warm start, :mod:`carene.sim.kkt`, else SQP with IPOPT as the
fallback) maximises V subject to the five balances of the course frame:

- surge: sail drive = hull drag;
- sway: sail side force (horizontal) = hull side force;
- roll: sail heeling moment + hull heeling moment = righting moment
  ``Delta g GZ(heel) + c crew g arm cos(heel)`` (GZ linear in GM, or the boat file's GZ
  curve; the crew's position c from the centreline, 0, to the rail, 1, is chosen too);
- yaw: sail yaw moment + hull yaw moment = 0 (the rudder balances it);
- pitch (positive bow down, as the trim): the sails' drive at the heeled centre of effort's
  height + the hull's hydrodynamic pitch moment (the tank's captive-trim moment less the
  waterplane's restoring: the resistance at its centre and the dynamic trim) + the crew's
  weight at ``crew_x_m`` = the hydrostatic restoring ``Delta g GM_L sin(trim) cos(heel)``
  (:mod:`carene.sim.hydrostatics`). A fitted hull whose tank held the trim sails at it.

Heel is bounded by the boat's limit: above it the optimum depowers (reef, flat). Points are
solved along each true wind speed from a warm start at the previous angle (Newton's method
on the KKT conditions at the bounds the start sits at, its answer taken only where it
verifies as a strict local optimum, else SQP from the same start), and again from a
cold start where a branch may have been lost; then backwards, where the next angle sits on
the other side of a heel bound (upright or the limit), from that neighbour (two optima can
coexist there). The faster converged solution is kept and every point carries its solver's
status — a point that did not converge says so and is never replaced by a guess.

Downwind (from TWA 60) a boat with a spinnaker is solved with each sail set, main and jib
or main and spinnaker, and the faster kept (a ``sails`` column); along each TWS the main
and jib stop where the spinnaker leads it by :data:`SAIL_SET_STOP_MARGIN` at two consecutive
angles. (The NLP's unknowns are not scaled: scaling them to the Lagrangian's curvature
halved SQP's iterations on the default polar but lost 11 of the 19 565 points of a
0.25 kn x 0.5 deg polar; ``tests/test_vpp.py``.) The best VMG upwind and
downwind is solved for with the TWA an unknown (:func:`best_vmg` with the VPP), as rating
certificates give beat and run angles, not read off the TWA grid.

The hull force source here is the Delft hull (or a fitted one), made differentiable by
tabulating it at full scale on a grid of speed (0.2 m/s to Fn 1 on the hull's LWL), heel,
leeway and rudder angle (at the sailing displacement), and its trim increments over speed,
heel, leeway and trim, into cubic B-splines through the table; a point held at the table's
speed, leeway, rudder or trim bound is flagged (``at_table_bound``), a trim outside the
trims tested as any extrapolation (``outside_tested_box``). The sails' scalar graph
takes the table's five forces and moments as inputs and the two meet in an MX graph, so that the
Jacobian calls the table's own derivative once a step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from carene.fits.water import GRAVITY, water
from .aero import sail_forces
from .hydrostatics import pitch_crew_moment, pitch_restoring_moment, righting_arm

__all__ = ["HullTable", "tabulate_delft", "tabulate_fitted", "VPP", "KNOT", "best_vmg",
           "default_speeds", "MAX_FROUDE", "SPINNAKER_MIN_TWA_DEG",
           "upright_model_ct", "curve_offset", "curve_pchip", "CURVE_WEIGHT", "hull_boat_mismatch",
           "mismatch_refusal",
           "MISMATCH_TOLERANCE", "FLAT_MIN", "SAIL_SET_STOP_MARGIN", "HullMismatch"]

from carene.units import KNOT  # noqa: E402  (re-exported)

#: Weight of the upright resistance curve against the effects model's own upright CT at the
#: speed levels (:func:`curve_offset`): equal, two estimates of like precision. On the
#: default campaign, over ten seeds of the virtual tank, the curve (two runs a speed) misses
#: the truth by 0.48 % RMS and the model by 0.38 %, an inverse-variance weight of 0.41 for the
#: curve; on the same campaign with eight speed levels, 0.38 % and 0.64 %, a weight of 0.72
#: (``python benchmarks/bench_upright_curve.py``).
CURVE_WEIGHT = 0.5


@dataclass(frozen=True)
class HullTable:
    """A CasADi function ``(V, heel_deg, leeway_deg, rudder_deg, trim_deg) -> (drag, side,
    heel moment, yaw moment, pitch moment)`` and the box it was tabulated on (the splines are
    zero outside it).

    The pitch moment (positive bow down, about the reference point on the waterline) is the
    hull's hydrodynamic one: the tank's captive-trim measurement less the waterplane's
    hydrostatic restoring ``-rho g I_L sin(trim)``, which the VPP and the simulator put back
    as the boat's own (:func:`carene.sim.hydrostatics.pitch_restoring_moment`). The trim
    enters as an increment over the table's reference trim ``box["trim_ref_deg"]``, taken at
    rudder zero (a second table over speed, heel, leeway and trim): exact for the Delft hull
    and for a fitted hull whose tank held the rudder at zero, where trim and rudder do not
    interact. ``box["trim_solved"]`` says whether the hull knows what trim does (else the
    VPP holds the trim at the reference, as the campaign did).
    """

    function: object
    box: dict
    parts: tuple = ()
    #: the name its CasADi functions were built under, and its splines' knots and
    #: coefficients by part (:func:`table_from_splines`: what a cache stores)
    name: str = "hull"
    splines: dict = field(default=None, repr=False, compare=False)

    def __call__(self, x):
        """Evaluate, numbers or expressions; in an SX graph the splines stay call nodes."""
        if not self.parts:
            return self.function.call([x], False, True)[0]
        main, trim = self.parts
        out = main.call([x[:4]], False, True)[0]
        if trim is not None:
            out = out + trim.call([_trim_inputs(x)], False, True)[0]
        return out


_HULL_COLUMNS = ("drag_N", "side_force_N", "heel_moment_Nm", "yaw_moment_Nm", "pitch_moment_Nm")
_AXES = ("speed_mps", "heel_deg", "leeway_deg", "rudder_deg")
_TRIM_AXES = ("speed_mps", "heel_deg", "leeway_deg", "trim_deg")
#: The Delft hull's trim axis (deg, positive bow down): its dynamic trim, 1.5 degrees bow up
#: at Fn 0.45, grows as Fn^3 (8 degrees at Fn 0.8, in a strong wind off it), and the sails
#: put 1-2 degrees bow down. A point held at the axis' end is flagged (``at_table_bound``).
DELFT_TRIMS = tuple(np.arange(-10.0, 6.5, 1.0))
#: How far a fitted hull's trim axis reaches beyond the trims tested (deg): there its forces
#: hold their edge values (the fit clamps), the hydrostatic restoring keeps growing, and the
#: points are flagged.
FITTED_TRIM_MARGIN_DEG = 3.0


def _trim_inputs(x):
    import casadi as ca

    return ca.vertcat(x[0], x[1], x[2], x[4])


#: The smallest TWA at which the polar tries the spinnaker (deg): its ORC table's lift
#: starts near an AWA of 30 degrees; below a true 60 degrees a kite never pays.
SPINNAKER_MIN_TWA_DEG = 60.0

#: Along a TWS the polar stops solving the main and jib once the spinnaker is faster by more
#: than this fraction at two consecutive angles (:meth:`VPP.polar`). On the default polar the
#: two sets' speeds cross once, between TWA 85 and 105 degrees, and the spinnaker's lead
#: beyond grows to 11-39 % and stays above 5.8 % to 180 degrees.
SAIL_SET_STOP_MARGIN = 0.05

#: Options every VPP solver shares. A trial step of SQP's line search or IPOPT's may land
#: where the model is not defined (a NaN); the solver steps back, and a point is converged
#: only when its balances hold (``_solve``), so CasADi's warning of it is not printed on the
#: command line's stderr, where it broke the one-line rule of an error or an interrupt.
QUIET = {"show_eval_warnings": False}

#: The hull table's default speed range: up to this Froude number (a displacement yacht's
#: practical limit; above it a planing hull needs its own data), in steps of about
#: SPEED_STEP_MPS from 0.2 m/s.
MAX_FROUDE = 1.0
SPEED_STEP_MPS = 0.25


def default_speeds(lwl_m: float, max_froude: float = MAX_FROUDE) -> np.ndarray:
    """The hull table's speed axis for a hull of waterline ``lwl_m``: 0.2 m/s to ``max_froude
    sqrt(g LWL)``, in steps of about :data:`SPEED_STEP_MPS`."""
    top = max_froude * np.sqrt(GRAVITY * lwl_m)
    return np.linspace(0.2, top, int(np.ceil((top - 0.2) / SPEED_STEP_MPS)) + 1)


def _grid(speeds, heels, leeways, rudders, lwl_m=None, max_froude=MAX_FROUDE):
    """The tabulation axes (defaults where not given) and every grid point, flattened.

    The speed axis goes to ``max_froude`` on ``lwl_m`` (or 6 m/s without it). Leeway and
    rudder axes are symmetric about zero so that the fitted splines keep the odd
    responses odd at zero heel: the simulator mirrors them through upright, and a jump there
    would stall its integrator in every tack.
    """
    speed_axis = np.linspace(0.2, 6.0, 24) if lwl_m is None else default_speeds(lwl_m, max_froude)
    defaults = (speed_axis, np.linspace(0.0, 35.0, 8),
                np.linspace(-12.0, 12.0, 17), np.linspace(-15.0, 15.0, 11))
    axes = [d if a is None else np.asarray(a, float)
            for a, d in zip((speeds, heels, leeways, rudders), defaults)]
    g = np.meshgrid(*axes, indexing="ij")
    return axes, dict(zip(_AXES, (v.ravel() for v in g))), g[0].shape


def _spline(name: str, values: dict, axes, shape):
    """Cubic B-splines of the hull columns over a grid, as one CasADi function.

    The splines interpolate the table (tensor products of not-a-knot cubic splines, fitted
    axis by axis with scipy, exact at every grid point) and share one basis for the
    columns. Built from their coefficients, their derivatives cost CasADi a fraction of a
    second, where a fitted interpolant's Jacobian takes seconds a column.
    """
    return _bspline(name, *_spline_coefficients(values, axes, shape))


def _spline_coefficients(values: dict, axes, shape):
    """The knots (a list per axis) and the flat coefficients of :func:`_spline`'s splines."""
    from carene.sim.splines import make_interp_spline
    from threadpoolctl import threadpool_limits

    coef = np.stack([np.asarray(values[col], float).reshape(shape) for col in _HULL_COLUMNS], -1)
    knots = []
    # One BLAS thread: scipy's banded solves here are small, and a second OpenBLAS thread
    # made them 20-50 times slower on a loaded 2-core machine (0.5-0.9 s for the table
    # against 0.02 s; benchmarks/bench_sim.py), for the same coefficients.
    with threadpool_limits(limits=1, user_api="blas"):
        for ax, a in enumerate(axes):
            spline = make_interp_spline(a, coef, k=3, axis=ax)
            # scipy returns the fitted axis first, always: move it back (testing the shape
            # instead failed where two axes have the same length)
            coef = np.moveaxis(spline.c, 0, ax)
            knots.append(spline.t.tolist())
    flat = np.moveaxis(coef, -1, 0).ravel(order="F")      # outputs fastest, then axis 0, ...
    return knots, flat


def _bspline(name: str, knots, flat):
    """The CasADi B-spline function of cubic splines of the hull columns (knots per axis,
    flat coefficients: :func:`_spline_coefficients`)."""
    import casadi as ca

    return ca.Function.bspline(name, [list(k) for k in knots], _doubles(flat),
                               [3] * len(knots), len(_HULL_COLUMNS))


def _doubles(values):
    """The values as an ``array.array`` of doubles, what CasADi's functions take as a list
    of numbers: the same numbers, converted in a third of a list's time (0.01 s a table)."""
    from array import array

    out = array("d")
    # read through a view of the array's memory (a copy of it as bytes cost 0.002 s a table)
    out.frombytes(memoryview(np.ascontiguousarray(values, dtype=float)).cast("B"))
    return out


def _hull_table(name: str, values: dict, axes, shape, tested=None, trim=None,
                trim_ref: float = 0.0) -> HullTable:
    """The hull table: the splines of ``values`` over ``axes`` (speed, heel, leeway, rudder,
    at the reference trim ``trim_ref``) and, with ``trim = (increments, trim axes, shape)``,
    those of the trim increments over speed, heel, leeway and trim, summed in one function
    (see :class:`HullTable`)."""
    splines = {"main": _spline_coefficients(values, axes, shape)}
    box = {k: (a[0], a[-1]) for k, a in zip(_AXES, axes)}
    if trim is not None:
        increments, trim_axes, trim_shape = trim
        splines["trim"] = _spline_coefficients(increments, trim_axes, trim_shape)
        box["trim_deg"] = (trim_axes[3][0], trim_axes[3][-1])
    else:
        box["trim_deg"] = (trim_ref - 5.0, trim_ref + 5.0)
    box["trim_ref_deg"] = float(trim_ref)
    box["trim_solved"] = trim is not None
    if tested is not None:
        box["tested"] = tested
    return table_from_splines(name, splines, box)


def table_from_splines(name: str, splines: dict, box: dict) -> HullTable:
    """A :class:`HullTable` from its splines' knots and coefficients (``splines["main"]``,
    and ``splines["trim"]`` for a table over trim) and its box: what
    :attr:`HullTable.splines` keeps, so that a table can be stored and built again, the
    same function to the bit."""
    import casadi as ca

    main = _bspline(f"{name}_table", *splines["main"])
    part = _bspline(f"{name}_trim_table", *splines["trim"]) if "trim" in splines else None
    x = ca.MX.sym("x", 5)
    out = _with_jacobian(main, *splines["main"])(x[:4])
    if part is not None:
        out = out + _with_jacobian(part, *splines["trim"])(_trim_inputs(x))
    return HullTable(ca.Function(f"{name}_hull", [x], [out]), box, (main, part), name, splines)


def _with_jacobian(spline, knots, flat):
    """``spline`` (a CasADi B-spline of the hull columns) as an MX function whose Jacobian
    is given: its derivative along each axis, the B-spline of one degree less there on the
    inner knots, with coefficients ``(c[j+1] - c[j]) * (3 / (t[j+4] - t[j+1]))`` (the
    arithmetic of CasADi's own derivative, so the Jacobian is the same to the bit). CasADi
    derives it itself from the coefficients in 0.1 s a table, where numpy takes 0.01 s and
    the functions' construction 0.03 s; the MX graphs of the VPP and the simulator ask for
    the Jacobian (``jac_penalty`` 0: the Jacobian, never directional derivatives)."""
    import casadi as ca

    knots = [np.asarray(k, float) for k in knots]
    n = [len(k) - 4 for k in knots]
    m = len(_HULL_COLUMNS)
    coef = np.moveaxis(np.asarray(flat, float).reshape([m] + n, order="F"), 0, -1)
    derivatives = []
    for i, t in enumerate(knots):
        shape = [1] * (len(n) + 1)
        shape[i] = n[i] - 1
        scale = (3.0 / (t[4:n[i] + 3] - t[1:n[i]])).reshape(shape)
        d = np.diff(coef, axis=i) * scale
        d_knots = [k.tolist() for k in knots]
        d_knots[i] = t[1:-1].tolist()
        degrees = [3] * len(n)
        degrees[i] = 2
        derivatives.append(ca.Function.bspline(
            f"{spline.name()}_d{i}", d_knots, _doubles(np.moveaxis(d, -1, 0).ravel(order="F")),
            degrees, m))
    x, out = ca.MX.sym("x", len(n)), ca.MX.sym("out", m)
    name = f"{spline.name()}_given"
    jac = ca.Function(f"jac_{name}", [x, out], [ca.horzcat(*[d(x) for d in derivatives])])
    return ca.Function(name, [x], [spline(x)], {"custom_jacobian": jac, "jac_penalty": 0})


def _forces(hull, *args):
    """``hull.forces(*args)``, its columns read as arrays: a :class:`DelftHull`'s own
    (:meth:`~carene.sim.delft.DelftHull.force_columns`, the same numbers without making a
    DataFrame of fifty thousand rows), any other hull's (a perturbed one, a subclass) through
    its ``forces``."""
    from .delft import DelftHull

    if type(hull) is DelftHull:
        return hull.force_columns(*args)
    return hull.forces(*args)


def _rudder_grid_forces(hull, pts, trim, n_rudder: int, displacement_kg, sea) -> dict:
    """The hull's five columns at the grid points ``pts`` (trim ``trim``), whose last
    (fastest) axis, of length ``n_rudder``, is the rudder's: a :class:`DelftHull`'s computed
    on the grid's two parts (what the rudder does not change once per rudder-free point:
    half the work), the same numbers as at every point (``force_columns(expand=False)``);
    any other hull, or points that are not such a grid, at every point."""
    from .delft import DelftHull

    rudder = np.asarray(pts["rudder_deg"], float)
    trim = np.broadcast_to(np.asarray(trim, float), rudder.shape)
    args = (pts["speed_mps"], pts["heel_deg"], trim, pts["leeway_deg"])
    if type(hull) is DelftHull and n_rudder > 1 and rudder.size % n_rudder == 0:
        rows = [np.asarray(a, float).reshape(-1, n_rudder) for a in args]
        rud = rudder.reshape(-1, n_rudder)
        if all(np.array_equal(r, np.broadcast_to(r[:, :1], r.shape)) for r in rows) \
                and np.array_equal(rud, np.broadcast_to(rud[:1], rud.shape)):
            f = hull.force_columns(*(r[:, :1] for r in rows), displacement_kg, sea, rud[:1],
                                   expand=False)
            return {c: np.broadcast_to(f[c], rud.shape).ravel() for c in _HULL_COLUMNS}
    return _forces(hull, *args, displacement_kg, sea, rudder)


def _trim_grid(axes, trims):
    """The trim table's axes (speed, heel, leeway of the main grid; ``trims``), its points
    (rudder zero) and shape."""
    t_axes = [axes[0], axes[1], axes[2], np.asarray(trims, float)]
    g = np.meshgrid(*t_axes, indexing="ij")
    pts = dict(zip(_TRIM_AXES, (v.ravel() for v in g)))
    pts["rudder_deg"] = np.zeros_like(pts["speed_mps"])
    return t_axes, pts, g[0].shape


def _hydrodynamic_pitch(total, trim_deg, geometry, rho):
    """The tank's captive-trim pitch moment less the waterplane's hydrostatic restoring."""
    from .hydrostatics import waterplane_pitch_stiffness

    k = waterplane_pitch_stiffness(geometry.lwl_m, geometry.bwl_m, rho)
    return np.asarray(total, float) + k * np.sin(np.radians(trim_deg))


def tabulate_delft(hull, displacement_kg: float, sea=None, speeds=None, heels=None,
                   leeways=None, rudders=None, max_froude: float = MAX_FROUDE,
                   trims=DELFT_TRIMS) -> HullTable:
    """Tabulate a Delft hull (full scale) for the VPP, by default up to ``max_froude``, and
    over ``trims`` (deg, its pitch moment and trim drag; :class:`HullTable`)."""
    sea = sea or water(15.0, "sea")
    axes, pts, shape = _grid(speeds, heels, leeways, rudders, hull.geometry.lwl_m, max_froude)

    def columns(p, trim, n_rudder=1):
        f = _rudder_grid_forces(hull, p, trim, n_rudder, displacement_kg, sea)
        out = {c: np.asarray(f[c]) for c in _HULL_COLUMNS}
        out["pitch_moment_Nm"] = _hydrodynamic_pitch(out["pitch_moment_Nm"], trim,
                                                     hull.geometry, sea.rho)
        return out

    trim_axes, tpts, tshape = _trim_grid(axes, trims)
    # the reference, at trim zero, is the same along the trim axis (the last, fastest)
    n = len(trim_axes[3])
    ref = columns({k: a[::n] for k, a in tpts.items()}, 0.0)
    at = columns(tpts, tpts["trim_deg"])
    increments = {c: at[c] - np.repeat(ref[c], n) for c in _HULL_COLUMNS}
    return _hull_table("hull", columns(pts, 0.0, len(axes[3])), axes, shape,
                       trim=(increments, trim_axes, tshape), trim_ref=0.0)


#: The fitted responses the VPP needs (ship scale), and the pitch moment it uses where the
#: hull has it (else the resistance at its centre).
FITTED_RESPONSES = tuple(c + "_ship" for c in _HULL_COLUMNS[:4])
PITCH_RESPONSE = "pitch_moment_Nm_ship"


#: How far a boat may lie from the hull file it sails, as a fraction: its LWL from the hull's
#: ship LWL (lambda times the model's), its displacement beyond the tested displacements.
MISMATCH_TOLERANCE = 0.05


#: How far a boat's displacement may be from the one a campaign held and still sail the
#: tested hull (within it, the hull's forces are the boat's; beyond, its points are outside
#: the tested box, and the polar's notes say the forces are those of the tested displacement).
HELD_BAND = 0.02


def hull_boat_mismatch(fitted, lwl_m: float, displacement_kg: float,
                       tolerance: float = MISMATCH_TOLERANCE) -> list[str]:
    """What keeps a fitted hull (ship scale) from being the boat's: its ship LWL more than
    ``tolerance`` from the boat's ``lwl_m``, or the boat's ``displacement_kg`` more than
    ``tolerance`` outside the displacements tested (or from the one a campaign held). Each
    with the figures; empty when the hull file fits the boat or says nothing to judge by (a
    model-scale hull: its lengths and masses are the model's, and its scale is refused on
    its own)."""
    out = []
    ph = getattr(fitted, "physics", None)
    if getattr(fitted, "scale", "ship") != "ship":
        return out
    if ph is not None and ph.lwl_m:
        off = lwl_m / ph.lwl_m - 1.0
        if abs(off) > tolerance:
            out.append(f"the boat's LWL {lwl_m:.3f} m is {100 * off:+.0f} % from the hull "
                       f"file's ship LWL {ph.lwl_m:.3f} m (lambda {ph.lambda_:g} times the "
                       f"model's {ph.lwl_m / ph.lambda_:.3f} m)")
    box = ph.tested_box.get("displacement") if ph is not None else None
    held = (getattr(ph, "held", None) or {}).get("displacement") if ph is not None else None
    if box is None and held is not None:
        # tested at one displacement: a boat far from it is as far outside the tested box as
        # one beyond a varied displacement's levels (it was only noted, at 12 % off)
        box = (held, held)
    if box is None:
        for m in getattr(fitted, "models", {}).values():
            f = {f.name: f for f in m.factors}.get("displacement")
            if f is not None:
                box = (f.levels[0], f.levels[-1])
                break
    if box is not None and not box[0] * (1 - tolerance) <= displacement_kg \
            <= box[1] * (1 + tolerance):
        if box[0] == box[1]:
            out.append(f"the boat's displacement {displacement_kg:.0f} kg is "
                       f"{100 * (displacement_kg / box[0] - 1):+.0f} % from the one the hull "
                       f"was tested at, {box[0]:.0f} kg (ship scale)")
        else:
            out.append(f"the boat's displacement {displacement_kg:.0f} kg is outside the "
                       f"hull's tested {box[0]:.0f} to {box[1]:.0f} kg (ship scale)")
    return out


def mismatch_refusal(problems, anyway: str = "sail it anyway with mismatch='warn'") -> str:
    """The refusal of a hull file not tested for the boat (``problems``:
    :func:`hull_boat_mismatch`), ending with ``anyway``: how its caller sails it anyway (a
    command its option, a library call ``mismatch='warn'``), or why it cannot."""
    return ("this hull file was not tested for this boat: " + "; ".join(problems)
            + (f" ({anyway})" if anyway else ""))


class HullMismatch(ValueError):
    """A hull file not tested for the boat (:func:`tabulate_fitted` with ``mismatch="refuse"``):
    its ``problems`` (:func:`hull_boat_mismatch`), so that a caller can word the refusal its
    own way (:func:`mismatch_refusal`)."""

    def __init__(self, problems):
        super().__init__(mismatch_refusal(problems))
        self.problems = list(problems)


def tabulate_fitted(fitted, delft, displacement_kg: float, sea=None, speeds=None, heels=None,
                    leeways=None, rudders=None, max_froude: float = MAX_FROUDE,
                    mismatch: str = "refuse") -> HullTable:
    """Tabulate a fitted hull (ship scale) for the VPP.

    The tank measured the hull with its rudder at zero, so the fitted tables have no rudder
    term: the rudder's increment comes from the lifting-surface model of the Delft hull,
    ``Delft(rudder) - Delft(0)``, added to the fitted forces (trim level).

    Drag comes from the fitted total-resistance coefficient ``ct_ship`` when the hull has it,
    as the reference paper models its drag coefficient: ``CT q S``, with the wetted area of
    the hull's geometry at that heel; where the hull file holds an upright resistance curve,
    upright CT takes the curve's shape between the speed levels and the mean of curve and
    model at them, and the model gives the increments (:func:`curve_offset`). A
    coefficient keeps its relative accuracy over the
    whole speed range, where a fit of the drag in newtons spends its errors evenly and can
    turn negative at the slowest speeds; the fitted ``drag_N_ship`` serves otherwise.

    Heel and leeway of opposite signs, which no tank campaign of one quarter tests, are
    extended additively from the tested lines heel-only and leeway-only (see the code).
    Even responses (drag) are interpolated between the leeway levels linearly in leeway
    squared, so that the induced drag keeps its shape near zero leeway; the values at the
    levels are the fit's. Outside the tested box the fitted model holds its edge values
    (clamps), except along speed: beyond the tested speeds the forces and moments keep their
    coefficients (go as ``V^2``), so that the hull comes to rest with the boat and a keel's
    lift grows with the dynamic pressure; the drag coefficient is carried beyond the tested
    speeds by friction line and residue where the hull file gives the form factor
    (:func:`_ct_beyond_speeds`). The box is returned with
    the table so that solutions outside it can be flagged, and the trim and displacement the
    table holds (``box["held"]``) so that those are flagged too.

    A hull file whose ship LWL or tested displacements do not fit the boat
    (:func:`hull_boat_mismatch`: the delft hull's LWL, ``displacement_kg``) is refused with
    the figures (ValueError), unless ``mismatch="warn"``: then the table sails it and keeps
    the figures in ``box["mismatch"]``.
    """
    problems = hull_boat_mismatch(fitted, delft.geometry.lwl_m, displacement_kg)
    if problems and mismatch != "warn":
        raise HullMismatch(problems)
    missing = [r for r in FITTED_RESPONSES[1:] if r not in fitted.models]
    if "ct_ship" not in fitted.models and FITTED_RESPONSES[0] not in fitted.models:
        missing.insert(0, "ct_ship or drag_N_ship")
    if missing:
        raise ValueError(f"the fitted hull lacks {', '.join(missing)} (fit them at ship scale)")
    sea = sea or water(15.0, "sea")
    axes, pts, shape = _grid(speeds, heels, leeways, rudders, delft.geometry.lwl_m, max_froude)
    some = fitted.models.get("ct_ship") or fitted.models[FITTED_RESPONSES[0]]
    tested_speeds = some.factors[0].levels if some.factors[0].name == "speed" else (0.0, np.inf)
    # A factor the campaign held is known at its value only: the boat sails there (a held
    # trim), and a rudder angle the tank varied is the fit's, not the Delft increment's.
    held = getattr(getattr(fitted, "physics", None), "held", None) or {}
    levels = {f.name: f.levels for f in some.factors}
    # Trim is solved from the pitch balance where the tank varied it; the table's reference
    # trim is the level trim (or the tested trim nearest it).
    solve_trim = "trim" in levels
    trim_box = (levels["trim"][0], levels["trim"][-1]) if solve_trim else None
    trim_ref = float(np.clip(0.0, *trim_box)) if solve_trim else float(held.get("trim", 0.0))
    fitted_rudder = any(f.name == "rudder" for f in some.factors)

    def columns(pts, trim, n_same: int = 1):
        """The five columns at the points ``pts`` and trim ``trim`` (deg). ``n_same``: the
        points are a grid whose last (fastest) axis, of that length, the columns do not
        depend on (the rudder's, without a rudder factor; the trim's, at one trim): they are
        computed at its first value and repeated along it (a tenth of the work or less)."""
        full_trim = np.broadcast_to(np.asarray(trim, float), pts["speed_mps"].shape)
        # The rudder's part comes from the Delft increment; none where the rudder is at zero
        # (the trim tables).
        increment = not fitted_rudder and bool(np.any(pts["rudder_deg"] != 0.0))
        if increment:
            with_rudder = _rudder_grid_forces(delft, pts, full_trim, n_same, displacement_kg,
                                              sea)
        pts = {k: np.asarray(a)[::n_same] for k, a in pts.items()}
        v = pts["speed_mps"]
        trim = full_trim[::n_same]
        # the Delft hull without its rudder: for the rudder's increment, else its wetted area
        # alone (the trim tables)
        no_rudder = _forces(delft, v, pts["heel_deg"], trim, pts["leeway_deg"],
                            displacement_kg, sea, 0.0) \
            if increment or not hasattr(delft, "wetted_area_m2") else None
        v_fit = np.clip(v, tested_speeds[0], tested_speeds[-1])
        # Beyond the tested speeds a force or moment keeps its coefficient (goes as V^2).
        carry = (v / v_fit) ** 2
        # Keyed by factor name: a hull file names its ship-scale columns speed_mps_ship
        # (version 3) or speed_mps (before); the factor names are the same at every scale.
        points = {"speed": v_fit, "heel": pts["heel_deg"], "trim": trim,
                  "leeway": pts["leeway_deg"], "displacement": np.full(v.shape, displacement_kg),
                  "rudder": pts["rudder_deg"]}
        mixed = (pts["leeway_deg"] < 0) & (pts["heel_deg"] > 0)
        # The quarter the tank tested (heel, leeway >= 0) and its mirror image say nothing
        # of heel and leeway of opposite signs (a boat starting or tacking sails there);
        # that quadrant is extended additively from the two tested lines that bound it:
        # f(heel, leeway) = f(heel, 0) + f(0, leeway) - f(0, 0).
        if mixed.any():
            sub = {k: np.asarray(a)[mixed] for k, a in points.items()}
            zero = np.zeros(int(mixed.sum()))
            lines = [{**sub, "heel": h, "leeway": b}
                     for h, b in ((sub["heel"], zero), (zero, sub["leeway"]), (zero, zero))]
        # every response evaluated at each distinct point once (the grids repeat their
        # clamped points: a tenth of the work), the points shared by the responses
        distinct = _Distinct()

        def predict(name):
            model = fitted.models[name]
            # Drag is even in leeway and grows as its square near zero (induced drag): linear
            # interpolation between the levels 0 and 2 deg would make it linear there, and the
            # boat sailing downwind at a fraction of a degree pays twice the induced drag.
            square = ("leeway",) if model.symmetry == "even" else ()
            out = distinct.predict(model, points, square)
            if mixed.any():
                at = [distinct.predict(model, p, square) for p in lines]
                out = out.copy()
                out[mixed] = at[0] + at[1] - at[2]
            return out

        # the drag in newtons is not read where the drag coefficient gives it
        values = {c: predict(r) * carry if r in fitted.models
                  and not (c == "drag_N" and "ct_ship" in fitted.models) else None
                  for c, r in zip(_HULL_COLUMNS, FITTED_RESPONSES)}
        if "ct_ship" in fitted.models:
            if no_rudder is not None:
                area = np.asarray(no_rudder["wetted_area_m2"])
            else:
                heels, back = np.unique(pts["heel_deg"], return_inverse=True)
                area = delft.wetted_area_m2(heels, displacement_kg, sea)[back.ravel()]
            model = fitted.models["ct_ship"]
            source = fitted.friction
            ct = _ct_beyond_speeds(model, source, points, predict("ct_ship"), v, sea,
                                   distinct) \
                + curve_offset(getattr(fitted, "upright_curve", None), model, source, v, sea)
            values["drag_N"] = ct * 0.5 * sea.rho * v**2 * area
        if PITCH_RESPONSE in fitted.models:
            # the measurement less its hydrostatic part at the trim the fit answers for (it
            # clamps to the trims tested), carried beyond the tested speeds as the rest
            answered = np.clip(trim, *trim_box) if solve_trim else trim
            values["pitch_moment_Nm"] = _hydrodynamic_pitch(
                predict(PITCH_RESPONSE), answered, delft.geometry, sea.rho) * carry
        else:
            # no pitch moment measured: the resistance at its centre, half the canoe body's
            # draft below the waterline (the simulator's convention before the pitch column)
            values["pitch_moment_Nm"] = values["drag_N"] * 0.5 * delft.geometry.tc_m
        for c in _HULL_COLUMNS:
            values[c] = np.repeat(values[c], n_same)
            if increment:
                values[c] = values[c] + (np.asarray(with_rudder[c])
                                         - np.repeat(np.asarray(no_rudder[c]), n_same))
        return values

    trim_part = None
    if solve_trim:
        lo, hi = trim_box
        step = (hi - lo) / max(len(levels["trim"]) - 1, 1) or 1.0
        n_out = int(np.ceil(FITTED_TRIM_MARGIN_DEG / step))
        trims = np.r_[lo - step * np.arange(n_out, 0, -1), levels["trim"],
                      hi + step * np.arange(1, n_out + 1)]
        t_axes, tpts, tshape = _trim_grid(axes, trims)
        # the reference is one trim: the same along the trim axis
        at, ref = columns(tpts, tpts["trim_deg"]), columns(tpts, trim_ref, len(trims))
        trim_part = ({c: at[c] - ref[c] for c in _HULL_COLUMNS}, t_axes, tshape)
    tested = {f.name: (f.levels[0], f.levels[-1]) for f in some.factors}
    if "displacement" in held and "displacement" not in tested:
        # one displacement tested: a boat within HELD_BAND of it sails the tested hull, one
        # beyond (sailed with mismatch="warn") is outside the tested box at every point (it
        # was flagged nowhere)
        h = float(held["displacement"])
        tested["displacement"] = (h * (1 - HELD_BAND), h * (1 + HELD_BAND))
    table = _hull_table("fitted", columns(pts, trim_ref, 1 if fitted_rudder else len(axes[3])),
                        axes, shape, tested,
                        trim=trim_part,
                        trim_ref=trim_ref)
    table.box["held"] = {"displacement": float(displacement_kg)} if solve_trim else {
        "trim": trim_ref, "displacement": float(displacement_kg)}
    table.box["mismatch"] = problems
    return table


class _Distinct:
    """A fitted model's prediction at points that repeat, each distinct point evaluated once.

    The inputs are clamped to the model's levels first, as :meth:`EffectsFit.predict` clamps
    them: the hull table's grids reach beyond the tested box (speed to Fn 1, heel to 35 deg,
    leeway to 12 deg, trim 3 deg past the tested), so that most of their points clamp onto a
    few. The prediction of a point does not depend on the other points it is evaluated with,
    so the values are the same to the bit. The distinct points of a set of points are found
    once for all the models with the same factors and levels.
    """

    def __init__(self):
        self._found = {}

    def _points(self, model, points):
        key = (id(points), tuple((f.name, f.column, tuple(f.levels)) for f in model.factors))
        if key not in self._found:
            x = model._matrix(points)
            code = np.zeros(x.shape[0], np.int64)
            clamped = np.empty_like(x)
            for i, f in enumerate(model.factors):
                lv = np.asarray(f.levels, dtype=float)
                clamped[:, i] = np.clip(x[:, i], lv[0], lv[-1])
                values, index = _unique_inverse(clamped[:, i])
                code = code * len(values) + index
            first, inverse = _first_and_inverse(code)
            # the points dict is held so that its id is not reused while it is a key
            self._found[key] = (clamped[first], inverse, points)
        return self._found[key]

    def predict(self, model, points, square_axes=()) -> np.ndarray:
        """``model.predict(points, square_axes=square_axes)``, each distinct point once."""
        rows, inverse, _ = self._points(model, points)
        return model.predict(rows, square_axes=square_axes)[inverse]


def _unique_inverse(values: np.ndarray):
    """``np.unique(values, return_inverse=True)``, the same arrays in a single sort (a
    third faster: the tabulation codes some hundred thousand points)."""
    if np.isnan(values).any():
        values, index = np.unique(values, return_inverse=True)
        return values, index.ravel()
    s = np.sort(values)
    distinct = s[np.r_[True, s[1:] != s[:-1]]]
    return distinct, np.searchsorted(distinct, values)


def _first_and_inverse(code: np.ndarray):
    """``np.unique(code, return_index=True, return_inverse=True)[1:]`` of integer codes:
    each distinct code's first place (the sort is stable, as numpy's for ``return_index``)
    and every code's rank among the distinct ones."""
    order = np.argsort(code, kind="stable")
    ordered = code[order]
    new = np.r_[True, ordered[1:] != ordered[:-1]]
    inverse = np.empty(len(code), np.intp)
    inverse[order] = np.cumsum(new) - 1
    return order[new], inverse


def curve_pchip(curve):
    """The upright resistance curve's CT as a monotone cubic of speed, or None."""
    if not curve:
        return None
    from carene.sim.splines import PchipInterpolator

    return PchipInterpolator(np.asarray(curve["speed_mps"], float),
                             np.asarray(curve["ct"], float), extrapolate=True)


def upright_model_ct(model, source: dict, curve: dict, speed_mps, sea) -> np.ndarray:
    """The effects model's upright CT at the curve's trim and displacement, at ``speed_mps``
    (carried beyond the tested speeds as :func:`_ct_beyond_speeds` does)."""
    speed = np.atleast_1d(np.asarray(speed_mps, float))
    levels = model.factors[0].levels
    one = np.ones(len(speed))
    at = {"speed": np.clip(speed, levels[0], levels[-1]), "heel": 0.0 * one,
          "leeway": 0.0 * one, "trim": curve["trim_deg"] * one,
          "displacement": curve["displacement_kg"] * one, "rudder": 0.0 * one}
    square = ("leeway",) if model.symmetry == "even" else ()
    return _ct_beyond_speeds(model, source, at, model.predict(at, square_axes=square), speed,
                             sea)


def curve_offset(curve, model, source: dict, v: np.ndarray, sea,
                  weight: float = CURVE_WEIGHT) -> np.ndarray:
    """What the upright resistance curve adds to the fitted CT at speeds ``v``.

    The curve is the upright resistance measured directly, repeated, on a finer speed grid
    than the plan's levels; the effects model gives what heel, leeway, trim and displacement
    add to the upright resistance, as the Delft series splits a yacht's resistance. Two
    things come from the curve:

    - its shape between (and below) the speed levels, which the model's linear interpolation
      between the levels cannot have (the wave resistance's humps and hollows);
    - at the levels, a second estimate of the upright CT at the curve's trim and
      displacement, next to the model's: the two are averaged with ``weight`` on the curve
      (:data:`CURVE_WEIGHT`).

    So the upright CT at the curve's condition is ``S(V) - (1 - weight) E(V)``, with ``S`` the
    curve (monotone cubic through its points) and ``E`` its difference from the model at the
    levels, interpolated linearly between them and held beyond; the same offset carries to
    every heel, leeway, trim and displacement. Held above the curve's fastest speed, faded as
    ``Fn^4`` below its slowest (a residue, as in :func:`_ct_beyond_speeds`).
    """
    shape = curve_pchip(curve)
    if shape is None or model.factors[0].name != "speed":
        return np.zeros_like(v)
    lo, hi = shape.x[0], shape.x[-1]
    levels = np.asarray(model.factors[0].levels, float)
    # the levels the curve spans (its speeds come from a table of six significant digits)
    lv = levels[(levels >= lo * (1 - 1e-5)) & (levels <= hi * (1 + 1e-5))]
    upright = lambda speed: upright_model_ct(model, source, curve, speed, sea)  # noqa: E731
    speeds, back = np.unique(np.clip(v, lo, hi), return_inverse=True)
    delta = shape(speeds) - upright(speeds)
    if len(lv) and weight < 1.0:
        delta = delta - (1.0 - weight) * np.interp(speeds, lv, shape(lv) - upright(lv))
    delta = delta[back.ravel()].reshape(v.shape)
    return np.where(v < lo, delta * (v / lo) ** 4, delta)


def _key(model, points: dict, name: str) -> str:
    """The key of factor ``name`` in ``points`` as ``model.predict`` reads it: the factor's
    column where ``points`` has it, else its name."""
    f = next((f for f in model.factors if f.name == name), None)
    return f.column if f is not None and f.column in points else name


def _ct_beyond_speeds(model, source: dict, points: dict, ct: np.ndarray, v: np.ndarray,
                      sea, distinct: "_Distinct | None" = None) -> np.ndarray:
    """The fitted CT (``ct``, predicted at ``points``) at speeds ``v``, carried beyond the
    tested speeds the ITTC way.

    Where the hull file gives the reduction's form factor and friction length
    (``source["form_factor"]``, ``source["friction_length_m"]``: :attr:`FittedHull.friction`),
    CT splits into friction,
    ``(1 + k) CF(Re)`` by the ITTC-1957 line at every speed, and a residue. Below the slowest
    tested speed the upright residue goes as ``Fn^4`` (Prohaska's assumption) while the
    increment of heel and leeway over upright (induced drag, mostly) keeps its coefficient;
    above the fastest the residue keeps its last tested value (an underestimate past the
    hump: test up to the fastest speed the boat sails). Otherwise CT is held at its edge
    values. ``distinct``: the predictions made through it (each distinct point once, the
    same values).
    """
    from carene.fits.friction import ittc1957

    ff, lwl = source.get("form_factor"), source.get("friction_length_m")
    if ff is None or lwl is None or model.factors[0].name != "speed":
        return ct
    lv = np.asarray(model.factors[0].levels, float)
    friction = lambda speed: ff * ittc1957(speed * lwl / sea.nu)  # noqa: E731
    square = ("leeway",) if model.symmetry == "even" else ()
    predict = model.predict if distinct is None else (
        lambda at, square_axes: distinct.predict(model, at, square_axes))
    ct = np.array(ct, dtype=float)
    for mask, level in ((v < lv[0], lv[0]), (v > lv[-1], lv[-1])):
        if not mask.any():
            continue
        at = {k: np.broadcast_to(a, v.shape)[mask] for k, a in points.items()}
        at[_key(model, at, "speed")] = np.full(int(mask.sum()), level)
        edge = predict(at, square_axes=square)
        if level == lv[0]:
            zero = 0.0 * edge
            upright = predict({**at, **{_key(model, at, n): zero for n in ("heel", "leeway")}},
                              square_axes=square)
            residue = (upright - friction(level)) * (v[mask] / level) ** 4 + (edge - upright)
        else:
            residue = edge - friction(level)
        ct[mask] = friction(v[mask]) + residue
    return ct


#: The flattest a sail is trimmed (ORC VPP documentation 2026, sec. 5.1.3, as python-vpp
#: has it: FLAT_MIN): below it the boat reefs instead (it was 0.3, and the boat beat in 20 kn
#: with its lift flattened to 0.4 of full at full area).
FLAT_MIN = 0.53

#: The VPP's unknowns (speed, heel, leeway, rudder, reef, flat, crew, trim) and balances
#: (surge, sway, roll, yaw, pitch).
N_UNKNOWNS, N_BALANCES = 8, 5


def _hull_inputs(x):
    """The hull table's inputs (speed, heel, leeway, rudder, trim) from the unknowns."""
    import casadi as ca

    return ca.vertcat(x[0], x[1], x[2], x[3], x[7])


class VPP:
    """Steady sailing equilibria of a boat (see the module notes).

    Parameters
    ----------
    boat : carene.sim.boat.Boat
    hull : HullTable
    """

    def __init__(self, boat, hull: HullTable, sail_set: str = "main+jib", spinnaker: bool = True,
                 newton: bool = True):
        import casadi as ca

        self.boat, self.hull, self.sail_set = boat, hull, sail_set
        # the warm start's verified Newton-KKT fast path (see _warm); False: SQP alone
        self.newton = bool(newton)
        self._kkt = None
        # downwind the polar tries the spinnaker too, where the boat has one (ORC tables)
        self.spinnaker = bool(spinnaker and sail_set == "main+jib"
                              and getattr(boat.sails, "spinnaker_area_m2", 0.0) > 0
                              and getattr(boat.sails, "model", "orc") == "orc")
        self._kite = None
        s = boat.sails
        # The sails and the righting moment are scalar expressions (SX) of the unknowns and
        # of the hull's four forces; the hull table joins them as call nodes, and the
        # Jacobian is given (_balances_with_jacobian: the table's derivative splines called
        # once each; left to CasADi, a call node inside SX was differentiated direction by
        # direction, over half of a point's time, and the MX graph cost 25 us against 17).
        x = ca.SX.sym("x", N_UNKNOWNS)  # V, heel, leeway, rudder (deg), reef, flat, crew (0..1), trim (deg)
        p = ca.SX.sym("p", 2)       # TWS (m/s), TWA (rad)
        hyd = ca.SX.sym("hull", 5)  # drag, side force, heel, yaw and pitch moments of the hull
        v, heel, lee, rud, reef, flat, crew, trim = (x[i] for i in range(N_UNKNOWNS))
        heel_rad = heel * np.pi / 180.0
        aero = sail_forces(s, p[0], p[1], v, heel_rad, reef, flat, ca, sail_set)
        m = boat.mass
        rm = m.displacement_kg * GRAVITY * righting_arm(boat, heel_rad, ca) \
            + crew * m.crew_mass_kg * GRAVITY * m.crew_arm_m * ca.cos(heel_rad)
        self.force_scale = m.displacement_kg * GRAVITY / 10.0
        self.trim_solved = bool(hull.box.get("trim_solved", False))
        if self.trim_solved:
            # pitch, positive bow down: the sails, the hull (its hydrodynamic moment, the
            # resistance's included), the crew's weight forward of its place, and the
            # hydrostatic restoring through GM_L
            pitch = (aero["pitch_moment_Nm"] + hyd[4] + pitch_crew_moment(boat, trim * np.pi / 180.0, ca)
                     + pitch_restoring_moment(boat, trim * np.pi / 180.0, heel_rad, ca))
        else:
            # a hull that does not know what trim does sails at the trim it was tested at
            pitch = (trim - hull.box["trim_ref_deg"]) * self.force_scale
        balances = ca.Function("balances", [x, p, hyd], [ca.vertcat(
            aero["drive_N"] - hyd[0],
            aero["side_N"] - hyd[1],
            aero["heel_moment_Nm"] + hyd[2] - rm,
            aero["yaw_moment_Nm"] + hyd[3],
            pitch) / self.force_scale],
            # its Jacobian in one sweep, not eight forward directions: 17 % of a step
            {"jac_penalty": 0})
        self._aero = ca.Function("aero", [x, p], [ca.vertcat(aero["awa"], aero["aws"])])
        self._balances, self._vmg_solvers = balances, {}
        xm, pm = ca.MX.sym("x", N_UNKNOWNS), ca.MX.sym("p", 2)
        self._gj, jac = _balances_with_jacobian(balances, hull)
        # the balances a call node of their own (SX, the hull's splines call nodes in it),
        # whose Jacobian is the one given
        xs, ps = self._gj.sx_in()
        g = ca.Function("vpp_balances", [xs, ps], [self._gj(xs, ps)[0]],
                        {"custom_jacobian": jac, "jac_penalty": 0})(xm, pm)
        self._nlp = {"x": xm, "p": pm, "f": -xm[0], "g": g}
        # SQP (CasADi's sqpmethod, qrqp subproblems, BFGS Hessian) first: a point costs well
        # under a millisecond of overhead; IPOPT, slower to build and to call, is the
        # fallback where SQP does not converge. Both report their own status.
        self._sqp = ca.nlpsol("vpp_sqp", "sqpmethod", self._nlp, {**QUIET,
            "qpsol": "qrqp", "hessian_approximation": "limited-memory", "max_iter": 200,
            "tol_pr": 1e-10, "tol_du": 1e-8, "print_iteration": False, "print_header": False,
            "print_time": False, "print_status": False, "error_on_fail": False,
            # the polar reads neither the parameters' multipliers nor the objective (-V), and
            # its bounds are consistent: 5-8 % of a polar's time
            "calc_lam_p": False, "calc_f": False, "bound_consistency": False,
            "qpsol_options": {"print_iter": False, "print_header": False, "max_iter": 50,
                              "error_on_fail": False}})
        self._ipopt = self._bounds = self._sqp_buffer = self._aero_buffer = None
        b = hull.box
        self.lbx = [b["speed_mps"][0], 0.0, b["leeway_deg"][0], b["rudder_deg"][0], 0.3, FLAT_MIN, 0.0,
                    b["trim_deg"][0]]
        self.ubx = [b["speed_mps"][1], min(s.max_heel_deg, b["heel_deg"][1]), b["leeway_deg"][1],
                    b["rudder_deg"][1], 1.0, 1.0, 1.0, b["trim_deg"][1]]

    def _heel_bound(self, x) -> int:
        """-1 upright (heel at its lower bound), +1 at the heel limit, 0 between."""
        return 1 if abs(x[1] - self.ubx[1]) < 1e-6 else -1 if abs(x[1] - self.lbx[1]) < 1e-6 else 0

    def _limits(self, x) -> tuple:
        """Which of heel, reef, flat and crew sit at their limits (the branch a point is on)."""
        return (abs(x[1] - self.ubx[1]) < 1e-6, abs(x[4] - 1.0) < 1e-6, abs(x[5] - 1.0) < 1e-6,
                abs(x[6] - 1.0) < 1e-6)

    def _branch_may_change(self, a, b) -> bool:
        return abs(b[0] - a[0]) > 0.1 * max(a[0], 1e-6) or self._limits(a) != self._limits(b)

    def _solver(self, method):
        if method == "sqp":
            return self._sqp
        if self._ipopt is None:
            import casadi as ca

            self._ipopt = ca.nlpsol("vpp", "ipopt", self._nlp, {**QUIET,
                "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10, "ipopt.max_iter": 3000,
                "ipopt.hessian_approximation": "limited-memory"})
        return self._ipopt

    def _solve(self, tws, twa_rad, x0, method="ipopt"):
        """(x, converged, status, balances in N) from one start."""
        import casadi as ca

        solver = self._solver(method)
        if method == "sqp":
            # through a buffer: a call's conversions of its inputs and outputs cost ~80 us
            if self._sqp_buffer is None:
                buf, run = solver.buffer()
                args = [np.zeros(N_UNKNOWNS), np.zeros(2), np.array(self.lbx, float),
                        np.array(self.ubx, float), np.zeros(N_BALANCES), np.zeros(N_BALANCES),
                        np.zeros(N_UNKNOWNS), np.zeros(N_BALANCES)]
                outs = [np.zeros(N_UNKNOWNS), np.zeros(1), np.zeros(N_BALANCES),
                        np.zeros(N_UNKNOWNS), np.zeros(N_BALANCES), np.zeros(2)]
                for i, a in enumerate(args):
                    buf.set_arg(i, memoryview(a))
                for i, o in enumerate(outs):
                    buf.set_res(i, memoryview(o))
                self._sqp_buffer = (buf, run, args, outs)
            buf, run, args, outs = self._sqp_buffer
            # positional inputs x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0; outputs x, f, g, ...
            args[0][:] = x0
            args[1][:] = (tws, twa_rad)
            run()
            st = buf.stats()
            x, g = outs[0].copy(), outs[2] * self.force_scale
        else:
            if self._bounds is None:      # converted once: each conversion costs ~20 us
                self._bounds = [ca.DM(self.lbx), ca.DM(self.ubx), ca.DM.zeros(N_BALANCES),
                                ca.DM.zeros(N_BALANCES), ca.DM.zeros(N_UNKNOWNS),
                                ca.DM.zeros(N_BALANCES)]
            out = solver.call([np.asarray(x0, float), np.array([tws, twa_rad])] + self._bounds)
            st = solver.stats()
            x = np.array(out[0].nonzeros())
            g = np.array(out[2].nonzeros()) * self.force_scale
        ok = bool(st["success"])
        if ok and method == "sqp":
            # sqpmethod's success is on its own tolerances: hold it to the balances too
            ok = float(np.max(np.abs(g))) < 1e-7 * self.force_scale
        return x, ok, f"{'SQP' if method == 'sqp' else 'IPOPT'}: {st['return_status']}", g

    @property
    def newton_counts(self) -> dict:
        """The Newton-KKT fast path's counts so far: solves tried, accepted, Newton steps."""
        return dict(self._kkt.counts) if self._kkt is not None else {
            "tried": 0, "accepted": 0, "steps": 0}

    def _warm(self, tws, twa_rad, x0, guess):
        """A warm start's solve: Newton's method on the KKT conditions at the active set of
        ``guess`` (:class:`carene.sim.kkt.NewtonKKT`), accepted only where it verifies as a
        strict local optimum of this point's NLP (balances to 1e-12 of ``force_scale``, free
        unknowns inside their bounds, the bounds' multipliers signed to hold them, the reduced
        Hessian positive definite); anything else, and with ``newton`` off, SQP from ``x0``
        as before. The answer is then SQP's or a verified optimum of the same NLP; on the
        default polar the two agree to 6e-11 kn (``tests/test_vpp.py``)."""
        if not self.newton:
            return self._solve(tws, twa_rad, x0, "sqp")
        from .kkt import NewtonKKT, active_set

        if self._kkt is None:
            c = np.zeros(N_UNKNOWNS)
            c[0] = -1.0                  # minimise -V
            self._kkt = NewtonKKT(self._nlp["x"], self._nlp["p"], self._nlp["g"], c,
                                  jacobian=self._gj)
            # the bounds converted once, as the SQP's are
            self._kkt_bounds = np.array(self.lbx, float), np.array(self.ubx, float)
        lbx, ubx = self._kkt_bounds
        res = self._kkt.solve(x0, (tws, twa_rad), lbx, ubx, active_set(guess, lbx, ubx),
                              # the null space's coordinates: the sails' trim and the crew
                              # first (with them held, the balances fix the boat's state)
                              nonbasic_order=(5, 4, 6, 1, 7, 3, 2, 0))
        if not res.accepted:
            return self._solve(tws, twa_rad, x0, "sqp")
        return res.x, True, "Newton-KKT: converged", res.g * self.force_scale

    def _vmg_solver(self, method):
        """The NLP of the best VMG: the point's unknowns and the TWA, VMG the objective."""
        if method not in self._vmg_solvers:
            import casadi as ca

            n = N_UNKNOWNS
            # x: the point's unknowns, TWA (rad); p: TWS, sense
            xm, pm = ca.MX.sym("x", n + 2), ca.MX.sym("p", 2)
            g = self._balances(xm[:n], ca.vertcat(pm[0], xm[n]),
                               self.hull.function(_hull_inputs(xm)))
            # xm[n + 1] is a dummy kept at zero so that the point's bounds arrays line up
            nlp = {"x": xm, "p": pm, "f": -pm[1] * xm[0] * ca.cos(xm[n]), "g": g}
            if method == "sqp":
                opts = {**QUIET,
                    "qpsol": "qrqp", "hessian_approximation": "limited-memory", "max_iter": 300,
                    "tol_pr": 1e-10, "tol_du": 1e-9, "print_iteration": False,
                    "print_header": False, "print_time": False, "print_status": False,
                    "error_on_fail": False, "qpsol_options": {"print_iter": False,
                    "print_header": False, "max_iter": 50, "error_on_fail": False}}
                self._vmg_solvers[method] = ca.nlpsol("vmg_sqp", "sqpmethod", nlp, opts)
            else:
                self._vmg_solvers[method] = ca.nlpsol("vmg", "ipopt", nlp, {**QUIET,
                    "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                    "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10,
                    "ipopt.max_iter": 3000, "ipopt.hessian_approximation": "limited-memory"})
        return self._vmg_solvers[method]

    def best_vmg_point(self, tws_mps: float, x0, twa0_deg: float, upwind: bool = True) -> dict:
        """The best VMG at ``tws_mps``, upwind or downwind, solved for with the TWA as an
        unknown (the beat or run angle of a rating certificate), from the point ``x0`` at
        ``twa0_deg``. A polar row (:meth:`point`'s columns) with ``at_twa_bound`` where the
        optimum is the angle's bound (20 or 90 deg upwind, 90 or 180 deg downwind)."""
        lo, hi = (20.0, 90.0) if upwind else (90.0, 180.0)
        start = np.r_[np.asarray(x0, float), np.radians(np.clip(twa0_deg, lo, hi)), 0.0]
        lbx = self.lbx + [np.radians(lo), 0.0]
        ubx = self.ubx + [np.radians(hi), 0.0]
        p = [tws_mps, 1.0 if upwind else -1.0]
        best = None
        for method in ("sqp", "ipopt"):
            solver = self._vmg_solver(method)
            out = solver(x0=start, p=p, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
            st = solver.stats()
            x = np.array(out["x"]).ravel()
            g = np.array(out["g"]).ravel() * self.force_scale
            ok = bool(st["success"]) and float(np.max(np.abs(g))) < 1e-7 * self.force_scale
            best = (x, ok, f"{'SQP' if method == 'sqp' else 'IPOPT'}: {st['return_status']}", g)
            if ok:
                break
        x, ok, status, g = best
        twa = float(np.degrees(x[N_UNKNOWNS]))
        row = self._row(tws_mps, twa, x[:N_UNKNOWNS], ok, status, g)
        row["at_twa_bound"] = bool(min(abs(twa - lo), abs(twa - hi)) < 1e-3)
        return row

    def point(self, tws_mps: float, twa_deg: float, x0=None, fallback: bool = True,
              previous=None) -> dict:
        """One equilibrium, from ``x0`` (warm) and from a cold start; the faster converged.
        SQP first, then (``fallback``) IPOPT where SQP converged from neither start.

        With ``previous`` (the solution ``x0`` came from, the neighbour along TWA) the cold
        start is made only where a branch could have been lost: the warm start failed, the
        speed moved by more than a tenth, or a limit (heel, reef, flat, crew) was taken up or
        let go between the two points. The warm start is then solved first by Newton's method
        at the bounds ``x0`` sits at (the previous point's, and those the secant predictor ran
        into), verified (:meth:`_warm`; its row's status "Newton-KKT: converged"), else SQP.
        """
        twa = np.radians(twa_deg)
        cold = [0.4 * tws_mps + 0.5, 8.0, 2.0, 0.0, 1.0, 1.0, 1.0, self.hull.box["trim_ref_deg"]]
        starts = [cold] + ([x0] if x0 is not None else [])
        if x0 is not None and previous is not None:
            warm = self._warm(tws_mps, twa, x0, x0)
            tries = [warm]
            if not warm[1] or self._branch_may_change(previous, warm[0]):
                tries.append(self._solve(tws_mps, twa, cold, "sqp"))
        else:
            tries = [self._solve(tws_mps, twa, s, "sqp") for s in starts]
        if fallback and not any(t[1] for t in tries):
            tries += [self._solve(tws_mps, twa, s, "ipopt") for s in starts]
        ok = [t for t in tries if t[1]]
        return self._row(tws_mps, twa_deg, *(max(ok, key=lambda t: t[0][0]) if ok else tries[-1]))

    def _row(self, tws_mps, twa_deg, x, success, status, g) -> dict:
        """A point's row of the polar table."""
        twa = np.radians(twa_deg)
        if self._aero_buffer is None:       # a buffer: a call's conversions cost ~20 us
            buf, run = self._aero.buffer()
            arrays = (np.zeros(N_UNKNOWNS), np.zeros(2), np.zeros(2))
            buf.set_arg(0, memoryview(arrays[0]))
            buf.set_arg(1, memoryview(arrays[1]))
            buf.set_res(0, memoryview(arrays[2]))
            self._aero_buffer = (buf, run) + arrays
        _, run, xa, pa, out = self._aero_buffer
        xa[:] = x
        pa[:] = (tws_mps, twa)
        run()
        awa, aws = out.tolist()
        tested = self.hull.box.get("tested")
        outside = bool(tested) and not (
            tested["speed"][0] - 1e-9 <= x[0] <= tested["speed"][1] + 1e-9
            and tested["heel"][0] - 1e-9 <= x[1] <= tested["heel"][1] + 1e-9
            and tested["leeway"][0] - 1e-9 <= x[2] <= tested["leeway"][1] + 1e-9
            # the trim solved (or held) and the displacement the table holds, where the hull
            # was tested in them
            and all(tested[k][0] - 1e-9 <= v <= tested[k][1] + 1e-9
                    for k, v in {**self.hull.box.get("held", {}), "trim": x[7]}.items()
                    if k in tested))
        box = self.hull.box
        # the table's own bounds (speed, leeway, rudder, trim): a point there is held by the
        # table (its solution is capped, not found), whatever its solver says
        at_bound = any(min(abs(x[i] - box[k][0]), abs(x[i] - box[k][1])) < 1e-6 * max(1.0, abs(box[k][1]))
                       for i, k in ((0, "speed_mps"), (2, "leeway_deg"), (3, "rudder_deg"),
                                    (7, "trim_deg")))
        return {"tws_kn": tws_mps / KNOT, "twa_deg": twa_deg, "speed_kn": x[0] / KNOT,
                "outside_tested_box": outside, "at_table_bound": bool(at_bound),
                "sails": self.sail_set,
                "heel_deg": x[1], "leeway_deg": x[2], "rudder_deg": x[3], "reef": x[4],
                "flat": x[5], "crew": x[6], "trim_deg": x[7], "awa_deg": np.degrees(awa),
                "aws_kn": aws / KNOT,
                "vmg_kn": x[0] * np.cos(twa) / KNOT, "converged": success, "status": status,
                "balance_residual": float(np.max(np.abs(g)) / self.force_scale), "_x": x}

    def for_sails(self, sail_set: str) -> "VPP":
        """The VPP of this boat and hull with ``sail_set`` (this one, or its spinnaker's)."""
        if sail_set == self.sail_set:
            return self
        if sail_set != "main+spinnaker" or not self.spinnaker:
            raise ValueError(f"this VPP has no sail set {sail_set!r}")
        if self._kite is None:
            self._kite = VPP(self.boat, self.hull, "main+spinnaker", newton=self.newton)
        return self._kite

    def polar(self, tws_kn, twa_deg) -> pd.DataFrame:
        """The polar table: every TWS and TWA, with status (rows are never dropped);
        :meth:`polar_rows` made a table."""
        return self._frame(self.polar_rows(tws_kn, twa_deg))

    def polar_rows(self, tws_kn, twa_deg) -> list[dict]:
        """The polar's rows, TWS by TWS and TWA by TWA (dicts of :meth:`polar`'s columns, and
        ``_x``, the point's unknowns), before they are made a table (what needs no pandas
        takes them: the race's upwind scan).

        With a spinnaker, the points from :data:`SPINNAKER_MIN_TWA_DEG` are solved with each
        sail set where it can win and the faster converged one is kept; the ``sails``
        column says which. Along each TWS both sets walk up the angles side by side; the main
        and jib stop once the spinnaker is faster by more than :data:`SAIL_SET_STOP_MARGIN`
        at two consecutive angles (both converged). What this can miss: a main and jib that
        loses by that margin at two consecutive angles and wins again further on (a second
        crossover of the two sets' speeds). Where the spinnaker then fails to converge, the
        main and jib is solved there after all.
        """
        down = [a for a in twa_deg if a >= SPINNAKER_MIN_TWA_DEG]
        if not (self.spinnaker and down):
            return self._polar_set_rows(tws_kn, twa_deg)
        kite = self.for_sails("main+spinnaker")
        up = list(twa_deg)
        jib_grid, kite_grid = {}, {}
        for jib, spin in _map_wind_speeds(lambda tws: self._wind_speed(kite, tws, up, down),
                                          tws_kn, len(tws_kn) * len(up)):
            jib_grid.update(jib)
            kite_grid.update(spin)
        self._retry(jib_grid, tws_kn, twa_deg)
        kite._retry(kite_grid, tws_kn, twa_deg)
        for (tws, twa), k in kite_grid.items():
            if not k["converged"] and (tws, twa) not in jib_grid:
                i = up.index(twa)
                near = next((jib_grid[tws, a] for a in up[i - 1::-1]
                             if (tws, a) in jib_grid and jib_grid[tws, a]["converged"]), None)
                jib_grid[tws, twa] = self.point(tws * KNOT, twa,
                                                None if near is None else near["_x"])
        rows = []
        for t in tws_kn:
            for a in twa_deg:
                j, k = jib_grid.get((t, a)), kite_grid.get((t, a))
                take = k is not None and k["converged"] and (
                    j is None or not j["converged"] or k["speed_kn"] > j["speed_kn"])
                rows.append(k if take else j)
        return rows

    def _wind_speed(self, kite, tws, up, down):
        """One TWS of :meth:`polar`, the forward and back passes of both sail sets: the main
        and jib's rows and the spinnaker's, by ``(tws, twa)``."""
        jib_grid, kite_grid = {}, {}
        # The spinnaker walks up from its first angle as the main and jib do (walked down
        # from 180 degrees instead, it kept another branch at three points of the default
        # polar, up to 0.011 kn slower), so only the main and jib can stop.
        jib, spin, beaten = self._walk(tws, up), kite._walk(tws, down), 0
        for twa in up:
            if jib is not None:
                jib_grid[tws, twa] = next(jib)[1]
            if twa < SPINNAKER_MIN_TWA_DEG:
                continue
            k = kite_grid[tws, twa] = next(spin)[1]
            if jib is not None:
                j = jib_grid[tws, twa]
                beaten = beaten + 1 if (j["converged"] and k["converged"] and k["_x"][0]
                                        > j["_x"][0] * (1.0 + SAIL_SET_STOP_MARGIN)) else 0
                if beaten >= 2:
                    jib = None
        self._back_pass(jib_grid, tws, [a for a in up if (tws, a) in jib_grid])
        kite._back_pass(kite_grid, tws, down)
        return jib_grid, kite_grid

    @staticmethod
    def _frame(rows) -> pd.DataFrame:
        import pandas as pd      # here, where the table is made (the race's scan needs none)

        return pd.DataFrame(rows).drop(columns=["_x"]).astype({"converged": bool})

    def _wind_speed_set(self, tws, twa_deg):
        """One TWS of :meth:`_polar_set_rows`: its forward and back passes, rows by ``(tws, twa)``."""
        grid = {(tws, twa): r for twa, r in self._walk(tws, twa_deg)}
        self._back_pass(grid, tws, list(twa_deg))
        return grid

    def _walk(self, tws, twa_deg):
        """The forward pass along one TWS: ``(twa, row)`` a point at a time, each started
        warm from a secant predictor of the previous converged ones (see :meth:`point`)."""
        x0 = x00 = None
        for twa in twa_deg:
            # a secant predictor from the two previous points, inside the bounds
            guess = x0 if x00 is None else np.clip(2 * x0 - x00, self.lbx, self.ubx)
            r = self.point(tws * KNOT, twa, guess, fallback=False, previous=x0)
            if r["converged"]:
                x00, x0 = x0, r["_x"]
            else:
                x00 = None
            yield twa, r

    def _back_pass(self, grid, tws, walked):
        """Two optima can coexist over a range of angles, heel free or at a bound: at its
        limit and depowered, or upright with the crew in (off the wind, where some heel
        also pays): the forward pass keeps the branch it was on until that branch ends.
        Where the next point (in ``walked``, the forward pass' order) is on the other, start
        the point again from it (Newton's method at its active set, verified, else SQP: see
        :meth:`_warm`); going backwards, a replaced point is the next one of its own
        neighbour."""
        for a, b in zip(walked[-2::-1], walked[::-1]):
            r, n = grid[tws, a], grid[tws, b]
            if not (r["converged"] and n["converged"]) or (
                    self._heel_bound(r["_x"]) == self._heel_bound(n["_x"])
                    and not self._branch_may_change(r["_x"], n["_x"])):
                continue
            back = self._warm(tws * KNOT, np.radians(a), n["_x"], n["_x"])
            if back[1] and back[0][0] > r["_x"][0] * (1 + 1e-9):
                grid[tws, a] = self._row(tws * KNOT, a, *back)

    def _retry(self, grid, tws_kn, twa_deg):
        """A point that failed is tried again from every converged neighbour in ``grid``
        (along TWA and across TWS) by SQP, and only then by IPOPT."""
        tws_l, twa_l = list(tws_kn), list(twa_deg)
        for fallback in (False, True):
            for (tws, twa), r in list(grid.items()):
                if r["converged"]:
                    continue
                i, j = tws_l.index(tws), twa_l.index(twa)
                near = [grid.get((tws_l[i + di], twa_l[j + dj]))
                        for di, dj in ((0, 1), (0, -1), (1, 0), (-1, 0))
                        if 0 <= i + di < len(tws_l) and 0 <= j + dj < len(twa_l)]
                for n in [n for n in near if n is not None and n["converged"]] \
                        or ([None] if fallback else []):
                    retry = self.point(tws * KNOT, twa, None if n is None else n["_x"], fallback)
                    if retry["converged"]:
                        grid[tws, twa] = retry
                        break

    def _polar_set_rows(self, tws_kn, twa_deg) -> list[dict]:
        """The polar's rows of this VPP's sail set alone (see :meth:`polar`).

        Along each TWS every point starts warm from a secant predictor of the previous
        converged ones, and cold where a branch may have been lost (see :meth:`point`); then,
        backwards, a point next to one on the other side of a heel bound (upright, or the
        limit), or where the branch may change between the two (another limit of heel, reef,
        flat or crew taken up, or a jump in speed), starts again from it (the faster is kept). A point that failed is tried again
        from every converged neighbour (along TWA and across TWS) by SQP, and only then by
        IPOPT; if none converges it keeps its failed status.
        """
        grid = {}
        for rows in _map_wind_speeds(lambda tws: self._wind_speed_set(tws, twa_deg), tws_kn,
                                     len(tws_kn) * len(twa_deg)):
            grid.update(rows)
        self._retry(grid, tws_kn, twa_deg)
        return [grid[t, a] for t in tws_kn for a in twa_deg]


def _hull_jacobian(hull, hull_in):
    """The hull table's Jacobian (5 x 5, its forces by its inputs) at ``hull_in`` (SX), from
    its splines' derivative functions called directly (:func:`table_from_splines`: the main
    table over speed, heel, leeway and rudder, the trim table's increments over speed, heel,
    leeway and trim, each spline's Jacobian given as its four derivative splines), the
    columns of the two tables summed as CasADi's Jacobian of the table's function sums them.
    A table of another make: its function's Jacobian, as one call."""
    import casadi as ca

    f = hull.function
    given = {}
    for k in range(f.n_instructions()):
        if f.instruction_id(k) == ca.OP_CALL:
            fn = f.instruction_MX(k).which_function()
            given[fn.name()] = fn
    main, trim = (tuple(hull.parts) + (None, None))[:2]
    tables = [(main, hull_in[:4], (0, 1, 2, 3))] if main is not None else []
    if trim is not None:
        tables.append((trim, _trim_inputs(hull_in), (0, 1, 2, 4)))
    columns = [None] * 5
    for spline, inputs, where in tables:
        jac = given[f"{spline.name()}_given"].jacobian() if f"{spline.name()}_given" in given \
            else None
        calls = {} if jac is None else {
            jac.instruction_MX(i).which_function().name(): jac.instruction_MX(i).which_function()
            for i in range(jac.n_instructions()) if jac.instruction_id(i) == ca.OP_CALL}
        names = [f"{spline.name()}_d{i}" for i in range(4)]
        if len(calls) != 4 or any(n not in calls for n in names):
            break
        for name, col in zip(names, where):
            d = calls[name].call([inputs], False, True)[0]
            columns[col] = d if columns[col] is None else columns[col] + d
    else:
        if tables and all(c is not None for c in columns):
            return ca.horzcat(*columns)
    return f.jacobian().call([hull_in, ca.SX(5, 1)], False, True)[0]


def _balances_with_jacobian(balances, hull):
    """The balances and their Jacobian, ``(x, p) -> (g, dg/dx)``, as one SX graph: the
    balances' own derivatives inline and the hull table's value and derivative splines as call
    nodes (:func:`_hull_jacobian`), multiplied out inline. The same arithmetic as CasADi's
    Jacobian of the MX graph (the same numbers to the bit, ``tests/test_kkt.py``) in 15 us
    instead of 25 (the MX graph's instructions cost more than its splines' value): the
    Newton-KKT path's evaluation."""
    import casadi as ca

    x, p = ca.SX.sym("x", N_UNKNOWNS), ca.SX.sym("p", 2)
    hull_in = _hull_inputs(x)
    h = hull(hull_in)
    g = balances.call([x, p, h], True, False)[0]
    # the balances' own Jacobian function (the one CasADi's Jacobian of the MX graph calls)
    jx, jp, jh = balances.jacobian().call([x, p, h, ca.SX(N_BALANCES, 1)], True, False)
    dh = _hull_jacobian(hull, hull_in)
    # the hull's inputs are the unknowns 0-3 and 7 (speed, heel, leeway, rudder, trim)
    select = np.zeros((5, N_UNKNOWNS))
    select[np.arange(5), [0, 1, 2, 3, 7]] = 1.0
    jac = jx + ca.mtimes(ca.mtimes(jh, dh), ca.DM(select))
    return (ca.Function("vpp_balances_jacobian", [x, p], [g, ca.densify(jac)]),
            # the solvers' custom Jacobian of the balances (x, p, g) -> (dg/dx, dg/dp)
            ca.Function("jac_vpp_balances", [x, p, ca.SX.sym("g", N_BALANCES)],
                        [ca.densify(jac), ca.densify(jp)]))


#: A polar of this many points or more is solved in two processes (forked) where there are two
#: cores: its wind speeds are independent until the retries, which stay in this process, so
#: the polar is the same. On the 2-core machine, ``carene vpp --tws 4:20:0.25 --twa
#: 30:180:0.5`` (19 565 points) took 9.7-13 s in one process and 6.5-6.8 s in two (load
#: average 1.5); the default 279 points 0.45 s and 0.50 s: the fork and the rows' trip back
#: cost more than they save there.
PARALLEL_MIN_POINTS = 4000


def _map_wind_speeds(solve, tws_kn, n_points):
    """``[solve(tws) for tws in tws_kn]``, in two processes for a large polar (see
    :data:`PARALLEL_MIN_POINTS`): the child forked from this one solves every other wind speed
    and sends its rows back through a pipe. Only from a main process with one thread (a
    worker of ``carene sweep`` or a thread pool is already one of many), where ``os.fork``
    exists. Should the child fail, its wind speeds are solved here."""
    import multiprocessing
    import os
    import threading

    tws_kn = list(tws_kn)
    if (n_points < PARALLEL_MIN_POINTS or len(tws_kn) < 2 or (os.cpu_count() or 1) < 2
            or not hasattr(os, "fork") or multiprocessing.parent_process() is not None
            or threading.active_count() > 1):
        return [solve(t) for t in tws_kn]
    import pickle

    theirs_tws = tws_kn[1::2]
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:                                   # the child: solve, send, and leave at once
        status = 1
        try:
            os.close(read)
            data = pickle.dumps([solve(t) for t in theirs_tws], pickle.HIGHEST_PROTOCOL)
            with os.fdopen(write, "wb") as pipe:
                pipe.write(data)
            status = 0
        finally:
            os._exit(status)
    os.close(write)
    done = False
    try:
        mine = [solve(t) for t in tws_kn[0::2]]
        done = True
    finally:
        if not done:
            # this process stops (Ctrl-C, SIGTERM, a fault): the child is stopped too, or it
            # would solve its whole share before this one could exit (2.3 s measured)
            import signal

            os.kill(pid, signal.SIGKILL)
        with os.fdopen(read, "rb") as pipe:
            data = pipe.read()
        _, status = os.waitpid(pid, 0)
    theirs = pickle.loads(data) if status == 0 and data else [solve(t) for t in theirs_tws]
    out = [None] * len(tws_kn)
    out[0::2], out[1::2] = mine, theirs
    return out


_X_COLUMNS = ("speed_kn", "heel_deg", "leeway_deg", "rudder_deg", "reef", "flat", "crew",
              "trim_deg")


def best_vmg(polar: pd.DataFrame, vpp: "VPP | None" = None) -> pd.DataFrame:
    """Best upwind and downwind VMG per true wind speed.

    With ``vpp`` (the VPP that solved ``polar``) each is solved for, the TWA an unknown
    started from the polar's best converged point (:meth:`VPP.best_vmg_point`), so the beat
    and run angles do not depend on the TWA grid; ``*_optimised`` says whether that
    optimisation converged (if not, the grid's best point is given, and said to be) and
    ``*_at_twa_bound`` whether the optimum sits on the angle's bound. Without it, the best
    converged point of the grid (``*_optimised`` False). ``*_outside_tested_box`` and
    ``*_at_table_bound``: the point's own flags (extrapolated; held at a bound of the hull
    table).
    """
    ok = polar[polar["converged"]]
    rows = []
    for tws, g in ok.groupby("tws_kn"):
        row = {"tws_kn": tws}
        for side, pick in (("upwind", g["vmg_kn"].idxmax()), ("downwind", g["vmg_kn"].idxmin())):
            r = g.loc[pick]
            found = None
            if vpp is not None:
                x0 = [r[c] for c in _X_COLUMNS]
                x0[0] *= KNOT
                solver = vpp.for_sails(r["sails"]) if "sails" in r else vpp
                found = solver.best_vmg_point(tws * KNOT, x0, r["twa_deg"], side == "upwind")
                if not found["converged"]:
                    found = None
            src = found if found is not None else r
            sign = 1.0 if side == "upwind" else -1.0
            row.update({f"{side}_twa_deg": float(src["twa_deg"]),
                        f"{side}_vmg_kn": sign * float(src["vmg_kn"]),
                        f"{side}_speed_kn": float(src["speed_kn"]),
                        f"{side}_heel_deg": float(src.get("heel_deg", np.nan)),
                        f"{side}_rudder_deg": float(src.get("rudder_deg", np.nan)),
                        f"{side}_sails": src.get("sails", "main+jib"),
                        f"{side}_optimised": found is not None,
                        f"{side}_at_twa_bound": bool(found["at_twa_bound"]) if found else False,
                        # the point's own flags: a solved angle is not a row of the polar
                        f"{side}_outside_tested_box": bool(src.get("outside_tested_box", False)),
                        f"{side}_at_table_bound": bool(src.get("at_table_bound", False))})
        rows.append(row)
    import pandas as pd

    return pd.DataFrame(rows)
