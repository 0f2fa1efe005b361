"""Newton's method on the Karush-Kuhn-Tucker conditions of a small NLP at a guessed active set,
with the answer verified before it is used.

The problem: minimise the linear objective ``c . x`` subject to ``g(x) = 0`` (``m``
equalities) and ``lbx <= x <= ubx`` (``n`` unknowns). Given which bounds are active (a guess,
e.g. those of a neighbouring solution), the unknowns at a bound are fixed there and the rest,
``F``, solved for:

- ``|F| = m`` (a square active set): ``g(x_F) = 0`` by Newton's method; the multipliers then
  follow from ``J_F^T lam = -c_F``.
- ``|F| > m`` (an interior optimum): Newton's method on the KKT conditions in the null-space
  form of variable reduction (Nocedal & Wright, *Numerical Optimization*, 2nd ed., 2006,
  sections 15.3, 16.2 and 18.1): ``F`` split into ``m`` basic unknowns ``B`` and the others
  ``N``, the null space of ``J_F`` is spanned by ``Z = [-B^-1 N; I]``; the step is
  ``p_B + Z p_Z`` with ``J_F p_B = -g`` and ``Z^T H Z p_Z = -(Z^T c_F + (H Z)^T p_B)``, ``H``
  the Hessian of the Lagrangian ``lam . g`` in ``F`` (only its products ``H Z`` are needed)
  and ``lam`` the multipliers of the basic unknowns' stationarity (``B^T lam = -c_B``) at
  each iterate: their error is of the order of the iterate's, so the convergence stays
  quadratic.

A result is accepted only if it is a strict local minimum (Nocedal & Wright, theorem 12.6,
the second-order sufficient conditions with strict complementarity): the equalities hold to
``tol_g``, the reduced gradient vanishes to ``tol_stationarity``, every free unknown lies inside
its bounds (by ``margin``), every active bound's multiplier has the sign that holds it
(``>= min_multiplier`` in size: at an upper bound the objective wants to go up, at a lower one
down), ``J_F`` has full rank (LICQ) and, for an interior optimum, the reduced Hessian
``Z^T H Z`` is positive definite. Anything else returns the reason it was rejected, and the
caller falls back to its general solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["KKTResult", "NewtonKKT", "active_set"]


@dataclass(frozen=True)
class KKTResult:
    """What :meth:`NewtonKKT.solve` found.

    Attributes
    ----------
    x : numpy.ndarray
        The last iterate (the solution where ``accepted``).
    lam_g, lam_x : numpy.ndarray
        The multipliers of the equalities and of the bounds (``lam_x`` positive at an upper
        bound, negative at a lower one, zero for a free unknown; the objective's gradient plus
        ``J^T lam_g + lam_x`` vanishes).
    g : numpy.ndarray
        The equalities' residuals at ``x``.
    iterations : int
        Newton steps taken (each one evaluation of ``g`` and ``J``, and of ``H Z`` for an
        interior optimum).
    accepted : bool
        Whether ``x`` passed every check (a verified strict local minimum).
    reason : str
        ``"converged"``, or why the result was rejected.
    """

    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    g: np.ndarray
    iterations: int
    accepted: bool
    reason: str


def active_set(x, lbx, ubx, tol: float = 1e-6) -> np.ndarray:
    """The bounds ``x`` sits at: -1 at the lower, +1 at the upper, 0 free (within ``tol``
    times the bound's size, at least 1)."""
    # element by element in Python floats: for a few unknowns, half numpy's time (the same
    # comparisons)
    x, lbx, ubx = (np.asarray(v, float).tolist() for v in (x, lbx, ubx))
    return np.array([1 if abs(v - hi) < tol * max(1.0, abs(hi))
                     else -1 if abs(v - lo) < tol * max(1.0, abs(lo)) else 0
                     for v, lo, hi in zip(x, lbx, ubx)], int)


class NewtonKKT:
    """Newton's method on the KKT conditions of ``min c . x  s.t.  g(x, p) = 0,  lbx <= x <=
    ubx`` at a guessed active set (see the module), each step one call of a CasADi function.

    Parameters
    ----------
    x, p : casadi.MX
        The unknowns (n) and the parameters.
    g : casadi.MX
        The equalities (m), an expression of ``x`` and ``p``.
    c : array_like
        The objective's gradient (n,), constant.
    hessian_step : float
        The step of the forward difference of ``J^T lam`` that gives the Lagrangian's Hessian
        along the null space (times the direction's largest component, at least 1): exact second
        derivatives of spline tables cost CasADi a second to build, and the difference quotient
        (error about the step) only slows the quadratic convergence at the last digits; the
        answer is checked on the exact ``g`` and ``J`` alone, the reduced Hessian's sign apart.
    jacobian : casadi.Function, optional
        ``(x, p) -> (g, dg/dx)`` (dense), where the caller has a faster one than CasADi's
        Jacobian of ``g``: it must be the same function (its answer is what is verified).
    """

    def __init__(self, x, p, g, c, hessian_step: float = 1e-6, jacobian=None):
        import casadi as ca

        self.n, self.m = x.numel(), g.numel()
        self.c = np.asarray(c, float)
        self._c_size = max(float(np.max(np.abs(self.c))), 1e-300)
        self._x, self._p = x, p
        self._gj = jacobian if jacobian is not None else ca.Function(
            "kkt_gj", [x, p], [g, ca.densify(ca.jacobian(g, x))])
        # the Hessian's difference columns need J alone: an SX Jacobian's own graph without
        # what only g needs (in the VPP the hull table's value, 4 us of 19)
        if self._gj.is_a("SXFunction"):
            xs, ps = self._gj.sx_in()
            self._j = ca.Function("kkt_j", [xs, ps], [self._gj(xs, ps)[1]])
        else:
            xs, ps = ca.MX.sym("x", self.n), ca.MX.sym("p", p.numel())
            self._j = ca.Function("kkt_j", [xs, ps], [self._gj(xs, ps)[1]])
        self._h = float(hessian_step)
        self._steps, self._layouts = {}, {}
        #: why the last solve was rejected ("converged" if it was not)
        self.last_reason = ""
        #: counts: solves tried, accepted, Newton steps
        self.counts = {"tried": 0, "accepted": 0, "steps": 0}

    def _step(self, k: int):
        """The buffer of ``(x, p, P_B, P_N, lo, hi, active, lo_m, hi_m) -> (g, J, lam, step,
        Z^T H Z, lam_x, checks)`` with ``k`` null-space directions, built once for each ``k``.
        The checks: max |g|, max |reduced gradient|, how far ``x + step`` leaves ``[lo,
        hi]``, how far ``x`` is inside ``[lo_m, hi_m]`` (negative: outside), the smallest
        active bound's multiplier times its side (``active``: -1, +1, or 0 where free), and
        the basis' condition number (1-norm)."""
        if k not in self._steps:
            import casadi as ca

            n, m = self.n, self.m
            x, p = ca.MX.sym("x", n), ca.MX.sym("p", self._p.numel())
            pb, pn = ca.MX.sym("P_B", n, m), ca.MX.sym("P_N", n, k)
            lo, hi = ca.MX.sym("lo", n), ca.MX.sym("hi", n)
            act, lo_m, hi_m = ca.MX.sym("active", n), ca.MX.sym("lo_m", n), ca.MX.sym("hi_m", n)
            c = ca.DM(self.c)
            g, jac = self._gj(x, p)
            jb = ca.mtimes(jac, pb)
            lam = ca.solve(jb.T, -ca.mtimes(pb.T, c))
            if k:
                jn = ca.mtimes(jac, pn)
                sol = ca.solve(jb, ca.horzcat(-g, jn))
                step = ca.mtimes(pb, sol[:, 0])
                z = pn - ca.mtimes(pb, sol[:, 1:])
                reduced = ca.mtimes(pn.T, c) + ca.mtimes(jn.T, lam)
                jtl = ca.mtimes(jac.T, lam)
                cols = []
                for j in range(k):
                    eps = self._h / ca.fmax(1.0, ca.mmax(ca.fabs(z[:, j])))
                    cols.append((ca.mtimes(self._j(x + eps * z[:, j], p).T, lam) - jtl) / eps)
                hz = ca.horzcat(*cols)
                hzz = ca.mtimes(z.T, hz)
                step = step + ca.mtimes(z, ca.solve(hzz, -(reduced + ca.mtimes(hz.T, step))))
                rmax = ca.mmax(ca.fabs(reduced))
            else:
                step = ca.mtimes(pb, ca.solve(jb, -g))
                hzz, rmax = ca.MX(0, 0), ca.MX(0.0)
            xn = x + step
            side = ca.fabs(act)
            lam_x = -(c + ca.mtimes(jac.T, lam)) * side
            held = ca.mmin(lam_x * act + (1.0 - side) * 1e300)
            inside = ca.mmin(ca.fmin(x - lo_m, hi_m - x))
            cond = ca.mmax(ca.sum1(ca.fabs(jb))) * ca.mmax(ca.sum1(ca.fabs(ca.solve(jb, ca.DM.eye(m)))))
            diag = ca.vertcat(ca.mmax(ca.fabs(g)), rmax, ca.mmax(ca.fmax(xn - hi, lo - xn)),
                              inside, held, cond)
            f = ca.Function(f"kkt_step_{k}", [x, p, pb, pn, lo, hi, act, lo_m, hi_m],
                            [g, jac.T, lam, step, ca.densify(hzz), lam_x, diag])
            buf, run = f.buffer()
            # column-major: a (rows, cols) matrix is a C-ordered (cols, rows) array (J^T out,
            # J read)
            args = [np.zeros(n), np.zeros(self._p.numel()), np.zeros((m, n)), np.zeros((k, n))] \
                + [np.zeros(n) for _ in range(5)]
            res = [np.zeros(m), np.zeros((m, n)), np.zeros(m), np.zeros(n), np.zeros((k, k)),
                   np.zeros(n), np.zeros(6)]
            for i, a in enumerate(args):
                buf.set_arg(i, memoryview(a))
            for i, r in enumerate(res):
                buf.set_res(i, memoryview(r))
            self._steps[k] = [buf, run, args, res, None]
        return self._steps[k]

    def _layout(self, active, nonbasic_order, lbx, ubx, margin):
        """What an active set fixes, once for each: (k, the free unknowns, those at their
        upper and lower bounds, the inputs of the step's function from ``P_B^T`` on: the basic
        unknowns' selection, the others', where an iterate has left the bounds (5 % of the
        range beyond; the fixed unknowns never), the active set, and where a free unknown must
        end (``margin`` inside))."""
        key = (active.tobytes(), nonbasic_order, lbx.tobytes(), ubx.tobytes(), margin)
        lay = self._layouts.get(key)
        if lay is None:
            n, m = self.n, self.m
            free = [i for i in range(n) if active[i] == 0]
            order = [i for i in (range(n - 1, -1, -1) if nonbasic_order is None
                                 else nonbasic_order) if i in free]
            nonbasic = order[:max(len(free) - m, 0)]
            basic = [i for i in free if i not in nonbasic]
            k = len(nonbasic)
            pbt, pnt = np.zeros((m, n)), np.zeros((k, n))
            if len(free) >= m:
                pbt[np.arange(m), basic] = 1.0
                pnt[np.arange(k), nonbasic] = 1.0
            span, is_free = ubx - lbx, active == 0
            big = 1e300
            inputs = (pbt, pnt, np.where(is_free, lbx - 0.05 * span, -big),
                      np.where(is_free, ubx + 0.05 * span, big), active.astype(float),
                      np.where(is_free, lbx + margin * np.maximum(1.0, np.abs(lbx)), -big),
                      np.where(is_free, ubx - margin * np.maximum(1.0, np.abs(ubx)), big))
            lay = (k, free, np.flatnonzero(active == 1), np.flatnonzero(active == -1), inputs)
            self._layouts[key] = lay
        return lay

    def solve(self, x0, p, lbx, ubx, active, *, nonbasic_order=None, tol_g: float = 1e-12,
              tol_stationarity: float = 1e-10, max_iter: int = 6, margin: float = 1e-6,
              min_multiplier: float = 1e-8) -> KKTResult:
        """Newton's method on the KKT conditions at the active set ``active`` from ``x0``.

        Parameters
        ----------
        x0 : array_like
            The start; the unknowns at an active bound are set to it.
        p : array_like
            The parameters.
        lbx, ubx : array_like
            The bounds (n,).
        active : array_like of int
            -1 (at the lower bound), +1 (at the upper) or 0 (free), for each unknown.
        nonbasic_order : tuple of int, optional
            For an interior optimum, which free unknowns are the null space's coordinates:
            the first free ones in this order (the rest, ``m`` of them, must make a
            nonsingular square block of ``J``). Default: the last unknowns.
        tol_g : float
            The largest residual of an equality accepted.
        tol_stationarity : float
            The largest reduced gradient accepted (the objective's units per unknown).
        max_iter : int
            Newton steps at most.
        margin : float
            How far inside its bounds a free unknown must end (times the bound's size, at
            least 1): nearer, its bound may be about to be active, and the guess is rejected.
        min_multiplier : float
            The smallest bound multiplier accepted (times the size of ``c``): a smaller one is
            a degenerate bound, whose other side the guess cannot tell.
        """
        n, m = self.n, self.m
        lbx, ubx = np.asarray(lbx, float), np.asarray(ubx, float)
        active = np.asarray(active, int)
        nonbasic_order = None if nonbasic_order is None else tuple(nonbasic_order)
        self.counts["tried"] += 1
        k, free, up, down, inputs = self._layout(active, nonbasic_order, lbx, ubx, margin)
        x = np.array(x0, float)
        x[up], x[down] = ubx[up], lbx[down]
        if len(free) < m:
            self.last_reason = "more active bounds than the equalities leave"
            return KKTResult(x, np.full(m, np.nan), np.zeros(n), np.full(m, np.nan), 0, False,
                             self.last_reason)
        entry = self._step(k)
        buf, run, args, (g, jac, lam, step, hzz, lam_x, diag), last = entry
        xa = args[0]
        args[1][:] = p
        if last is not inputs:          # the selections and boxes of another active set
            for a, v in zip(args[2:], inputs):
                a[:] = v
            entry[4] = inputs
        it = 0
        reason = None
        ret, inf = buf.ret, np.inf
        xa[:] = x                       # the iterate, updated in place
        while True:
            run()
            gmax, rmax, excess, inside, held, cond = diag.tolist()
            if ret() != 0:
                reason = "singular basis or reduced Hessian"
                break
            if gmax <= tol_g and rmax <= tol_stationarity:
                break
            if not (gmax < inf and rmax < inf):
                reason = "not finite"
                break
            if it >= max_iter:
                reason = "not converged"
                break
            if excess > 0.0:            # far outside the box (a table's edge): not coming back
                reason = "left the bounds"
                break
            xa += step
            it += 1
        self.counts["steps"] += it
        x = xa.copy()
        if reason is None and not (np.isfinite(g).all() and np.isfinite(lam).all()
                                   and np.isfinite(lam_x).all() and np.isfinite(x).all()
                                   and np.isfinite(hzz).all()):
            # CasADi's mmax and mmin pass over a NaN: the diagnostics can read converged
            # where a balance or a multiplier is not a number
            reason = "not finite"
        if reason is None:
            if not inside >= 0.0:
                reason = "a free unknown at or beyond its bound"
            elif not held >= min_multiplier * self._c_size:
                reason = "a bound's multiplier of the wrong sign (or zero)"
            # LICQ: the basis well conditioned (J_F then of full rank, and Z spans its null
            # space)
            elif not cond <= 1e10:
                reason = "an ill-conditioned basis"
            elif k and not (hzz[0, 0] > 0.0 if k == 1 else
                            np.linalg.eigvalsh(0.5 * (hzz + hzz.T)).min() > 0.0):
                reason = "reduced Hessian not positive definite"
        self.last_reason = reason or "converged"
        if reason is None:
            self.counts["accepted"] += 1
        return KKTResult(x, lam.copy(), lam_x.copy(), g.copy(), it, reason is None,
                         self.last_reason)
