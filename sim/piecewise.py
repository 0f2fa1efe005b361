"""Piecewise polynomials of one variable, written in CasADi's scalar operations.

The sail coefficient tables are curves in the apparent wind angle. As CasADi interpolants
they are call nodes inside the VPP's scalar (SX) graph, and every evaluation of its Jacobian
pays for one call per table and direction: measured, the five sail tables cost four times
the rest of the sail model. The same curves written as nested ``if_else`` of local
polynomials are plain scalar operations, differentiated and evaluated with the rest.

The interpolating cubic is scipy's not-a-knot spline, the construction CasADi's "bspline"
interpolant uses (the two agree to 1e-15 inside the table); outside the table the curve is
held at its end values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PiecewisePolynomial"]


@dataclass(frozen=True)
class PiecewisePolynomial:
    """Vector-valued piecewise polynomial ``x -> (y_1, ..., y_m)``.

    Parameters
    ----------
    breaks : tuple of float
        Increasing breakpoints, ``n + 1`` of them for ``n`` pieces.
    coefficients : numpy.ndarray
        Shape ``(n, degree + 1, m)``: on piece ``k`` output ``j`` is
        ``sum_i c[k, i, j] (x - breaks[k])^(degree - i)`` (highest power first).
    """

    breaks: tuple
    coefficients: np.ndarray

    @classmethod
    def interpolating(cls, x, values, degree: int = 3) -> "PiecewisePolynomial":
        """Interpolate the columns of ``values`` (shape ``(len(x), m)``) at ``x``: linear
        (``degree=1``) or the not-a-knot cubic spline (``degree=3``)."""
        from carene.sim.splines import PPoly, make_interp_spline

        x = np.asarray(x, float)
        y = np.asarray(values, float).reshape(len(x), -1)
        if degree == 1:
            slope = np.diff(y, axis=0) / np.diff(x)[:, None]
            return cls(tuple(x), np.stack([slope, y[:-1]], axis=1))
        if degree != 3:
            raise ValueError("degree must be 1 (linear) or 3 (cubic spline)")
        pieces = [PPoly.from_spline(make_interp_spline(x, y[:, j], k=3))
                  for j in range(y.shape[1])]
        keep = np.diff(pieces[0].x) > 0         # drop the spline's repeated end knots
        breaks = pieces[0].x[np.r_[keep, False] | np.r_[False, keep]]
        return cls(tuple(breaks), np.stack([pp.c[:, keep].T for pp in pieces], axis=-1))

    def __call__(self, x, ca=np) -> list:
        """The outputs at ``x``: numbers with ``ca=numpy``, expressions with ``ca=casadi``."""
        b, c = self.breaks, self.coefficients
        x = ca.fmin(ca.fmax(x, b[0]), b[-1])
        # Pick the piece's origin and coefficients, then one Horner evaluation per output:
        # the selections are constants to differentiation, so the derivative costs one
        # polynomial, not one per piece.
        n = c.shape[0]
        if hasattr(ca, "if_else"):
            # In a graph: a 0/1 indicator per piece (x in [b_k, b_k+1)) times its constants,
            # summed: exactly the piece's values (the other terms are zeros), in 30 % fewer
            # operations than a chain of if_else (each of which is four).
            ge = [x >= b[k] for k in range(1, n)]
            inside = ([ca.logic_not(ge[0])] if n > 1 else [1.0]) + [
                ca.logic_and(ge[k - 1], ca.logic_not(ge[k])) for k in range(1, n - 1)] + (
                [ge[-1]] if n > 1 else [])
            flat = c.reshape(n, -1)
            if n > 1 and isinstance(x, ca.SX):
                # the same sums as below, built in one product (a row of indicators times
                # the pieces' origins and coefficients): the same expressions, node for node
                # (CasADi drops the products by zero and the first sum with zero alike),
                # built in a third of the time
                both = ca.mtimes(ca.horzcat(*inside), ca.DM(
                    np.column_stack([np.asarray(b[:n], float), flat])))
                origin, coef = both[0], [both[1 + j] for j in range(flat.shape[1])]
            else:
                origin = sum(inside[k] * b[k] for k in range(n))
                coef = [sum(inside[k] * flat[k, j] for k in range(n))
                        for j in range(flat.shape[1])]
        else:
            origin, coef = b[0], list(c[0].ravel())
            for k in range(1, n):
                inside = x >= b[k]
                origin = np.where(inside, b[k], origin)
                coef = [np.where(inside, new, old) for new, old in zip(c[k].ravel(), coef)]
        u = x - origin
        degree, outputs = c.shape[1] - 1, c.shape[2]
        out = []
        for j in range(outputs):
            value = coef[j]
            for i in range(1, degree + 1):
                value = value * u + coef[i * outputs + j]
            out.append(value)
        return out
