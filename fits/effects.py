"""The effects model: a response as mean + main effects + order-2 + order-3 interactions.

Roncin (sec. 4.6.1) writes each force on the hull as a sum of functions of one, two and three
of the factors (speed, heel, trim, leeway, displacement), each a table over the factor levels,
linearly interpolated between them. Here:

- **Fit.** Each table is parametrised by orthonormal sum-to-zero contrasts (every table sums
  to zero over each of its indices) and the coefficients come from least squares; where the
  plan leaves contrasts aliased, the minimum-norm solution is taken, the fitted values at the
  runs are still unique, and the aliased terms are reported (``EffectsFit.aliased``). On a
  balanced design (an orthogonal array of strength at least twice the order, replicated
  evenly) the tables are differences of averages, computed by inclusion–exclusion over cell
  means with ``numpy.bincount`` — the paper's way — and equal the least-squares tables.
- **Smooth order-3 tables** (``order3_degree``): each order-3 table restricted to a polynomial
  of that degree along each of its factors (orthogonal polynomial contrasts on the level
  values, as R's ``contr.poly``), still a table over the levels. Quadratic tables take 8
  parameters for three 4-level factors instead of 27: what lets a campaign of a few hundred
  runs estimate an order-3 model of five factors.
- **Symmetry.** Drag, pitch moment and sinkage are even, side force, heel and yaw moments odd,
  in (heel, leeway) jointly. Tanks test the quarter heel >= 0, leeway >= 0; the fit mirrors
  every run to (-heel, -leeway) with the response kept (even) or negated (odd), so the tables
  live on symmetric level sets, are projected onto the symmetric subspace, and the model is
  exactly odd or even and continuous through zero heel and leeway.
- **Prediction.** A sum of tables, each multilinear between its levels, is multilinear on the
  full grid of levels; the model is evaluated once on that grid and interpolated there
  (the same grid the CasADi export uses). Outside the tested box the inputs are clamped to it
  and flagged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from itertools import combinations
from math import prod

import numpy as np

from carene.doe.factors import Factor
from carene.doe.properties import is_uniform, n_parameters, term_contrasts, term_matrix

__all__ = ["EffectsFit", "fit_effects", "fit_effects_many", "symmetry_of", "ODD_RESPONSES", "EVEN_RESPONSES",
           "HEEL", "LEEWAY"]

HEEL, LEEWAY = "heel", "leeway"
ODD_RESPONSES = ("side_force_N", "heel_moment_Nm", "yaw_moment_Nm", "cy", "ck", "cn")
EVEN_RESPONSES = ("drag_N", "pitch_moment_Nm", "sinkage_mm", "ct", "cr", "cf", "cm")


def symmetry_of(response: str) -> str:
    """``"odd"``, ``"even"`` or ``"none"`` from a response column's name."""
    base = response.replace("_ship", "").replace("_model", "")
    if base in ODD_RESPONSES:
        return "odd"
    if base in EVEN_RESPONSES:
        return "even"
    return "none"


def _terms(n: int, order: int):
    return [t for o in range(1, order + 1) for t in combinations(range(n), o)]


def _codes(factors, x: np.ndarray) -> np.ndarray:
    return np.stack([f.codes(x[:, i]) for i, f in enumerate(factors)], axis=1)


@dataclass
class EffectsFit:
    """A fitted effects model of one response (statsmodels-style results object).

    Attributes
    ----------
    factors : tuple of Factor
        Factors with the levels the tables live on (mirrored where symmetry applies).
    response : str
    order : int
    symmetry : {"odd", "even", "none"}
    mean : float
    tables : dict
        Term (tuple of factor indices) -> table (array over the term's levels).
    method : {"averages", "least squares"}
    aliased : list of str
        Terms whose contrasts the data cannot separate from others (fitted by minimum norm).
    n_runs, n_parameters, rank : int
    fitted, residuals, observed : numpy.ndarray
        At the runs the model was fitted on (original quarter, not the mirror).
    order3_degree : int or None
        Polynomial degree of the smooth order-3 tables along each factor (None: full tables).
    """

    factors: tuple
    response: str
    order: int
    symmetry: str
    mean: float
    tables: dict
    method: str
    aliased: list
    n_runs: int
    n_parameters: int
    rank: int
    observed: np.ndarray = field(repr=False)
    fitted: np.ndarray = field(repr=False)
    _grid: np.ndarray | None = field(default=None, repr=False)
    _fit_codes: np.ndarray | None = field(default=None, repr=False)
    tested_rank: int = 0
    tested_configurations: int = 0
    order3_degree: int | None = None

    @property
    def saturated(self) -> bool:
        """As many independent parameters as tested configurations: the fit interpolates
        them and its in-sample error says nothing (cross-validate)."""
        return self.tested_configurations > 0 and self.tested_rank >= self.tested_configurations

    # ------------------------------------------------------------------ evaluation
    @property
    def residuals(self) -> np.ndarray:
        return self.observed - self.fitted

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.factors]

    def term_name(self, term) -> str:
        return "×".join(self.factors[i].name for i in term) if term else "mean"

    def grid(self) -> np.ndarray:
        """The model on the full grid of levels (mean plus every table, broadcast)."""
        if self._grid is None:
            shape = tuple(f.n_levels for f in self.factors)
            g = np.full(shape, self.mean)
            for term, table in self.tables.items():
                idx = [slice(None) if i in term else None for i in range(len(shape))]
                g = g + table[tuple(idx)]
            self._grid = g
        return self._grid

    def _locate(self, x: np.ndarray, square_axes=()):
        """Per factor: lower cell index, weight, and whether the point was clamped."""
        lo, w = [], []
        outside = np.zeros(x.shape[0], dtype=bool)
        for i, (f, (lv, steps)) in enumerate(zip(self.factors, self._level_arrays())):
            xi = np.ascontiguousarray(x[:, i])
            xc = np.clip(xi, lv[0], lv[-1])
            outside |= xc != xi
            j = np.searchsorted(lv, xc, side="right") - 1
            np.clip(j, 0, len(lv) - 2, out=j)
            lo.append(j.astype(np.int32))
            if f.name in square_axes:
                # Linear in the signed square of the value: a quadratic through zero (the
                # induced drag in leeway) is then exact between the levels.
                sq = lambda a: a * np.abs(a)  # noqa: E731
                w.append((sq(xc) - sq(lv[j])) / (sq(lv[j + 1]) - sq(lv[j])))
            else:
                w.append((xc - lv[j]) / steps[j])
        return lo, w, outside

    def _level_arrays(self):
        """Each factor's levels and the steps between them, as arrays (made once: a hull
        table's tabulation predicts some eighty times)."""
        held = self.__dict__.get("_levels_held")
        if held is None or held[0] is not self.factors:
            arrays = []
            for f in self.factors:
                lv = np.asarray(f.levels, dtype=float)
                arrays.append((lv, np.diff(lv)))
            held = self.__dict__["_levels_held"] = (self.factors, arrays)
        return held[1]

    def predict(self, x, return_outside: bool = False, square_axes=()):
        """Interpolated prediction at points ``x`` (rows; columns in the order of ``factors``,
        or a mapping / DataFrame keyed by factor column or name).

        Points outside the tested box are clamped to it; ``return_outside=True`` also returns
        the boolean mask of those points. Between levels the tables are interpolated
        linearly, along the factors named in ``square_axes`` linearly in the signed square
        of the value (for an even response near zero leeway, whose induced drag goes as
        leeway squared; the values at the levels are the same).
        """
        x = self._matrix(x)
        grid = self.grid()
        flat = grid.ravel()
        n = len(self.factors)
        strides = [prod(grid.shape[i + 1:]) for i in range(n)]
        lo, w, outside = self._locate(x, tuple(square_axes))
        out = np.empty(x.shape[0])
        chunk = 1 << 15
        corners = 1 << n
        idx = np.empty((corners, chunk), dtype=np.int32)
        wt = np.empty((corners, chunk))
        for s0 in range(0, x.shape[0], chunk):
            m = min(chunk, x.shape[0] - s0)
            sl = slice(s0, s0 + m)
            # Corners of the cell, built one axis at a time (2^n rows of index and weight).
            idx[0, :m] = 0
            for i in range(n):
                idx[0, :m] += lo[i][sl] * strides[i]
            wt[0, :m] = 1.0
            filled = 1
            for i in range(n):
                wi = w[i][sl]
                idx[filled:2 * filled, :m] = idx[:filled, :m] + strides[i]
                wt[filled:2 * filled, :m] = wt[:filled, :m] * wi
                wt[:filled, :m] *= 1.0 - wi
                filled *= 2
            out[sl] = np.einsum("ij,ij->j", wt[:, :m], flat[idx[:, :m]])
        return (out, outside) if return_outside else out

    def _matrix(self, x) -> np.ndarray:
        if hasattr(x, "keys"):
            cols = []
            for f in self.factors:
                key = f.column if f.column in x else f.name
                if key not in x:
                    # A ship-scale hull names its speed speed_mps_ship: say so, not KeyError.
                    raise KeyError(f"the points give no {f.column!r} (or {f.name!r}) for "
                                   f"factor {f.name}; they give {', '.join(map(str, x))}")
                cols.append(np.asarray(x[key], dtype=float))
            return np.column_stack(np.broadcast_arrays(*cols))
        x = np.asarray(x, dtype=float)
        return x.reshape(-1, len(self.factors)) if x.ndim == 1 else x

    def truncation(self, terms, include_mean: bool = True):
        """The sum of chosen terms (names such as ``"heel"``, ``("heel", "trim")``) as a
        function of the factors it involves: returns ``(factor indices, function)``.

        Roncin's ``S = mean + E2 + E3 + E23`` is ``truncation(["heel", "trim", ("heel",
        "trim")])``: drag against heel and trim.
        """
        chosen = []
        for t in terms:
            names = (t,) if isinstance(t, str) else tuple(t)
            idx = tuple(sorted(self.names.index(nm) for nm in names))
            if idx not in self.tables:
                raise KeyError(f"no term {'×'.join(names)} in this model (order {self.order})")
            chosen.append(idx)
        involved = tuple(sorted({i for t in chosen for i in t}))
        sub_factors = [self.factors[i] for i in involved]
        sub_tables = {tuple(involved.index(i) for i in t): self.tables[t] for t in chosen}
        part = EffectsFit(tuple(sub_factors), self.response, self.order, "none",
                          self.mean if include_mean else 0.0, sub_tables, self.method, [],
                          0, 0, 0, np.zeros(0), np.zeros(0))
        return involved, part

    def truncation_table(self, terms, include_mean: bool = True):
        """The truncation on the grid of its factors' levels, as a labelled DataFrame."""
        import pandas as pd

        involved, part = self.truncation(terms, include_mean)
        grids = np.meshgrid(*[np.asarray(f.levels) for f in part.factors], indexing="ij")
        frame = pd.DataFrame({f.column: g.ravel() for f, g in zip(part.factors, grids)})
        frame[self.response] = part.grid().ravel()
        return frame

    # ------------------------------------------------------------------ diagnostics
    def variance_shares(self) -> dict:
        """Share of the fitted variance carried by each term (its table at the runs)."""
        if not self.tables:
            return {}
        contrib = {}
        for term, table in self.tables.items():
            contrib[term] = float(np.var(table[tuple(self._fit_codes[:, list(term)].T)]))
        total = sum(contrib.values()) or 1.0
        return {self.term_name(t): v / total for t, v in contrib.items()}

    def summary(self) -> str:
        smooth = (f", order-3 tables of degree {self.order3_degree}"
                  if self.order3_degree else "")
        lines = [f"effects model of {self.response}: order {self.order}{smooth}, {self.method}, "
                 f"symmetry {self.symmetry}",
                 f"runs {self.n_runs}, parameters {self.n_parameters}, rank {self.rank}"]
        if self.aliased:
            lines.append(f"aliased (minimum-norm split): {', '.join(self.aliased)}")
        r = self.residuals
        lines.append(f"residual rms {np.sqrt(np.mean(r**2)):.4g}")
        return "\n".join(lines)


def _mirror(factors, x, y, symmetry):
    names = [f.name for f in factors]
    if symmetry == "none" or HEEL not in names or LEEWAY not in names:
        return factors, x, y, False
    ih, il = names.index(HEEL), names.index(LEEWAY)
    new = list(factors)
    for i in (ih, il):
        f = factors[i]
        lv = sorted(set(f.levels) | {-v for v in f.levels})
        new[i] = Factor(f.name, tuple(lv), f.unit, f.column)
    xm = x.copy()
    xm[:, [ih, il]] *= -1
    ym = -y if symmetry == "odd" else y
    return tuple(new), np.vstack([x, xm]), np.concatenate([y, ym]), (ih, il)


def _symmetrise(tables: dict, mean: float, factors, pair, symmetry):
    """Project tables onto the odd or even subspace of the joint (heel, leeway) flip."""
    ih, il = pair
    sign = -1.0 if symmetry == "odd" else 1.0
    out = {}
    for term, table in tables.items():
        axes = [k for k, i in enumerate(term) if i in (ih, il)]
        flipped = np.flip(table, axis=axes) if axes else table
        out[term] = 0.5 * (table + sign * flipped)
    return out, (0.0 if symmetry == "odd" else mean)


def _design(codes, levels, order, smooth=None):
    """Model matrix on orthonormal contrasts and the column blocks of each term.

    ``smooth`` is ``(order3_degree, level values)`` for the smooth order-3 tables, or None.
    """
    degree, values = smooth or (None, None)
    n_runs = codes.shape[0]
    blocks = [np.ones((n_runs, 1))]
    spans = {}
    start = 1
    for t in _terms(len(levels), order):
        x = term_matrix(codes, levels, t, degree, values)
        blocks.append(x)
        spans[t] = (start, start + x.shape[1])
        start += x.shape[1]
    return np.hstack(blocks), spans


def _contract(c, table, k):
    """``np.moveaxis(np.tensordot(c, table, axes=([1], [k])), 0, k)``: the contrasts ``c``
    applied along axis ``k``, by the very ``np.dot`` tensordot makes (the same operands, so
    the same bits) without its bookkeeping (2 300 calls were 0.04 s of `carene fit`)."""
    shape, nd = table.shape, table.ndim
    if k:   # axis k first, as tensordot transposes it (moveaxis's checks cost as much again)
        table = table.transpose((k, *range(k), *range(k + 1, nd)))
    out = np.dot(c, table.reshape(shape[k], -1)).reshape((c.shape[0],) + shape[:k]
                                                         + shape[k + 1:])
    return out.transpose((*range(1, k + 1), 0, *range(k + 1, nd))) if k else out


def _tables_from_coef(coef, spans, levels, smooth=None):
    degree, values = smooth or (None, None)
    tables = {}
    for t, (a, b) in spans.items():
        bases = term_contrasts(levels, t, degree, values)
        table = coef[a:b].reshape([c.shape[1] for c in bases])
        for k, c in enumerate(bases):
            table = _contract(c, table, k)
        tables[t] = table
    return tables


#: Quarter grids up to this size take the two-stage symmetric fit (1152 for the default campaign).
_MAX_QUARTER_GRID = 200_000


def _cell_means(codes, ys):
    """Distinct configurations, their run counts and each response's mean there
    (``ys``: runs x responses)."""
    uniq, inv, counts = np.unique(codes, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    ybar = np.column_stack([np.bincount(inv, weights=y) for y in ys.T]) / counts[:, None]
    return uniq, counts, ybar


def _weighted_lstsq(codes, ys, levels, order, smooth=None, grid_values=None):
    """Least squares over distinct configurations weighted by their counts: the same
    solution as over every run (repeated rows), at the cost of one pass over the data;
    minimum norm where the design is rank-deficient. ``ys`` holds one response a column
    (runs x responses): the responses share one factorisation. Returns coefficients
    (parameters x responses), spans, rank.

    ``grid_values`` (the levels' values, a tuple of tuples): the design's rows are taken
    from the design on the whole grid of levels (:func:`_grid_design`, kept between calls)
    instead of being built again; each row is the same product of contrasts either way."""
    uniq, counts, ybar = _cell_means(codes, ys)
    if grid_values is not None:
        grid, spans = _grid_design(grid_values, order, smooth[0] if smooth else None, True)
        xu = grid[np.ravel_multi_index(tuple(uniq.T), levels)]
    else:
        xu, spans = _design(uniq, levels, order, smooth)
    sw = np.sqrt(counts)
    coef, _, rank, _ = np.linalg.lstsq(xu * sw[:, None], ybar * sw[:, None], rcond=None)
    return coef, spans, int(rank)


class _SvdSolver:
    """Minimum-norm weighted least squares on one fixed set of configurations, factorised
    once (SVD, with numpy ``lstsq``'s cut-off: singular values below ``eps * max(m, n)`` of
    the largest are zero) and applied to any number of right-hand sides."""

    def __init__(self, xw: np.ndarray, sw: np.ndarray):
        u, s, vt = np.linalg.svd(xw, full_matrices=False)
        keep = s > np.finfo(float).eps * max(xw.shape) * (s[0] if s.size else 0.0)
        self.rank = int(keep.sum())
        self._ut = u[:, keep].T
        self._vs = vt[keep].T / s[keep]
        self._sw = sw

    def solve(self, ybar: np.ndarray) -> np.ndarray:
        return self._vs @ (self._ut @ (ybar * self._sw[:, None]))


def _flip_eigenbasis(s: int):
    """Eigenvectors and signs (+1 or -1) of the level reversal of an ``s``-level factor with
    symmetric levels, on its orthonormal contrasts: ``Q = C.T F C / s``, an orthogonal
    involution (``F`` reverses the levels, ``C`` are :func:`contrasts`)."""
    c = term_contrasts([s], (0,))[0]
    q = c[::-1].T @ c / s
    w, v = np.linalg.eigh(0.5 * (q + q.T))
    return v, np.where(w > 0, 1.0, -1.0)


def _sign_basis(levels, pair, order: int, sign: float) -> np.ndarray:
    """Orthonormal basis (parameters x its dimension) of the coefficients of the effects
    model on the mirrored levels whose model is even (``sign = 1``) or odd (``-1``) under
    the joint flip of heel and leeway: per term, Kronecker products of the flip's
    eigenvectors along heel and leeway (identity along the other factors) whose signs
    multiply to ``sign``. The intercept is even."""
    eig = {i: _flip_eigenbasis(levels[i]) for i in pair}
    blocks = [np.ones((1, 1)) if sign > 0 else np.zeros((1, 0))]
    for t in _terms(len(levels), order):
        m, e = np.ones((1, 1)), np.ones(1)
        for i in t:
            v, w = eig[i] if i in pair else (np.eye(levels[i] - 1), np.ones(levels[i] - 1))
            m, e = np.kron(m, v), np.kron(e, w)
        blocks.append(m[:, e == sign])
    rows = sum(b.shape[0] for b in blocks)
    out = np.zeros((rows, sum(b.shape[1] for b in blocks)))
    r = c = 0
    for b in blocks:
        out[r:r + b.shape[0], c:c + b.shape[1]] = b
        r, c = r + b.shape[0], c + b.shape[1]
    return out


@lru_cache(maxsize=8)
def _symmetric_stage(q_values: tuple, m_values: tuple, pair: tuple, order: int, sign: float):
    """What the second stage of the symmetric fit needs, for one set of levels, order and
    symmetry.

    The second stage fits the full-table model on the mirrored levels (``m_values``) to the
    quarter fit's values on the whole quarter grid (``q_values``) and their mirror images,
    by minimum-norm least squares. That design depends on the levels alone: it is
    factorised once here and serves every response and fold. Its solution is even (odd)
    under the flip, since the data are, so it is sought in that half of the coefficients
    (:func:`_sign_basis`), and a configuration and its mirror image, whose residuals are then
    equal up to sign, are one row weighted by both counts: half the columns and half the
    rows of the full problem, the same solution.

    Returns the rows (distinct configurations of the mirrored data) that each grid point
    and its image fall on, the run counts there, the representative row of each pair of
    mirror images, the basis, the spans and the solver.
    """
    q_levels = [len(v) for v in q_values]
    m_levels = [len(v) for v in m_values]
    g_codes = np.indices(q_levels).reshape(len(q_levels), -1).T
    g_x = np.column_stack([np.asarray(v)[g_codes[:, i]] for i, v in enumerate(q_values)])
    gx_m = g_x.copy()
    gx_m[:, list(pair)] *= -1
    both = np.vstack([g_x, gx_m])
    m_codes = np.column_stack([np.searchsorted(np.asarray(v), both[:, i])
                               for i, v in enumerate(m_values)])
    uniq, inv, counts = np.unique(m_codes, axis=0, return_inverse=True, return_counts=True)
    # The mirror image of each distinct configuration (symmetric levels: codes reversed).
    flipped = uniq.copy()
    for i in pair:
        flipped[:, i] = m_levels[i] - 1 - flipped[:, i]
    # Rows by their index on the grid of levels: np.unique sorted them lexicographically,
    # that is by this index, so each image is found by bisection.
    keys = np.ravel_multi_index(tuple(uniq.T), m_levels)
    image = np.searchsorted(keys, np.ravel_multi_index(tuple(flipped.T), m_levels))
    rep = np.flatnonzero(np.arange(len(uniq)) <= image)
    weight = counts[rep] + np.where(image[rep] != rep, counts[image[rep]], 0)
    basis = _sign_basis(m_levels, pair, order, sign)
    xu, spans = _design(uniq[rep], m_levels, order)
    sw = np.sqrt(weight)
    solver = _SvdSolver((xu @ basis) * sw[:, None], sw)
    return inv.ravel(), counts, rep, basis, spans, solver


@lru_cache(maxsize=8)
def _grid_design(q_values: tuple, order: int, degree, with_spans: bool = False):
    """The quarter model's design on its whole grid of levels (the first stage's values),
    rows in the order of ``np.ravel_multi_index``; and its spans, ``with_spans``."""
    levels = [len(v) for v in q_values]
    g_codes = np.indices(levels).reshape(len(levels), -1).T
    smooth = (degree, [list(v) for v in q_values]) if degree else None
    design, spans = _design(g_codes, levels, order, smooth)
    if with_spans:
        return design, spans
    return design


def _averages(codes, levels, y, order):
    """Effects as differences of averages (inclusion–exclusion over cell means)."""
    mean = float(y.mean())
    tables = {}
    for t in _terms(len(levels), order):
        shape = [levels[i] for i in t]
        idx = np.ravel_multi_index(tuple(codes[:, i] for i in t), shape)
        sums = np.bincount(idx, weights=y, minlength=prod(shape))
        counts = np.bincount(idx, minlength=prod(shape))
        table = (sums / counts).reshape(shape) - mean
        for o in range(1, len(t)):
            for sub in combinations(range(len(t)), o):
                sub_term = tuple(t[k] for k in sub)
                bshape = [shape[k] if k in sub else 1 for k in range(len(t))]
                table = table - tables[sub_term].reshape(bshape)
        tables[t] = table
    return mean, tables


def _balanced(codes, levels, order) -> bool:
    n = len(levels)
    t = min(2 * order, n)
    return all(is_uniform(codes, levels, c) for c in combinations(range(n), t))


def fit_effects(factors, x, y, order: int, symmetry: str = "none", method: str = "auto",
                response: str = "response", order3_degree: int | None = None) -> EffectsFit:
    """Fit the effects model of ``order`` to runs ``x`` (factor values, rows) and ``y``.

    Parameters
    ----------
    factors : sequence of Factor
        The factors the response depends on (a subset of the campaign's, any order).
    x : array_like, shape (n_runs, n_factors)
        Factor values in the factors' units; every value must be one of the levels.
    y : array_like, shape (n_runs,)
    order : {1, 2, 3}
    symmetry : {"none", "even", "odd"}
        Joint (heel, leeway) symmetry; needs both factors among ``factors``.
    method : {"auto", "averages", "least squares"}
        ``auto`` takes averages on balanced data, least squares otherwise. ``averages`` on
        unbalanced data is refused (it would not be what it says).
    order3_degree : int, optional
        Smooth order-3 tables: each order-3 table is a polynomial of at most this degree
        along each of its factors (orthogonal polynomial contrasts on the level values),
        still a table over the levels, interpolated linearly. Degree 2 on 4-level factors
        takes 8 parameters per table instead of 27, which is what lets a 256-run plan
        estimate an order-3 model of five factors (136 parameters instead of 242). None: full
        tables. Fitted by least squares.
    """
    return fit_effects_many(factors, x, {response: y}, order, symmetry, method,
                            order3_degree)[response]


def fit_effects_many(factors, x, ys, order: int, symmetry="none", method: str = "auto",
                     order3_degree: int | None = None, diagnostics: bool = True) -> dict:
    """:func:`fit_effects` of several responses measured on the same runs.

    The responses share the design, so each least-squares stage is factorised once for all
    of them (several right-hand sides), and the symmetric stage's factorisation depends on
    the levels alone and is kept between calls: cross-validation's folds and the orders of
    an error table reuse it. The answers are those of fitting each response on its own.

    Parameters
    ----------
    ys : mapping
        Response name -> values at the runs (each of length ``len(x)``).
    symmetry : str or mapping
        One symmetry for every response, or response name -> symmetry.
    diagnostics : bool
        False skips the rank of the tested design and the aliased terms (what the folds of a
        cross-validation do not need): ``aliased`` is then empty and ``tested_rank`` 0.

    Returns
    -------
    dict
        Response name -> :class:`EffectsFit`, in the order of ``ys``.
    """
    factors = tuple(factors)
    x = np.asarray(x, dtype=float)
    names = list(ys)
    Y = np.column_stack([np.asarray(ys[r], dtype=float) for r in names]) if names \
        else np.zeros((len(x), 0))
    sym_of = {r: symmetry if isinstance(symmetry, str) else symmetry[r] for r in names}
    if order not in (1, 2, 3):
        raise ValueError(f"order must be 1, 2 or 3, got {order}")
    order = min(order, len(factors))
    q_levels = [f.n_levels for f in factors]
    if order3_degree is not None:
        if order3_degree < 1:
            raise ValueError(f"order3_degree must be at least 1, got {order3_degree}")
        limits = order >= 3 and any(order3_degree < s - 1 for s in q_levels)
        order3_degree = order3_degree if limits else None
    if method == "averages" and order3_degree:
        raise ValueError("averages give full tables; the smooth order-3 model "
                         "(order3_degree) is fitted by least squares")
    smooth_q = (order3_degree, [f.levels for f in factors]) if order3_degree else None
    q_codes = _codes(factors, x)
    # The responses of one symmetry share the mirrored data's design.
    groups: dict = {}
    for r in names:
        groups.setdefault(sym_of[r], []).append(r)
    first_stage = None   # the quarter's least squares, shared by every symmetry
    results = {}
    for sym, members in groups.items():
        cols = [names.index(r) for r in members]
        fac, xa, _, pair = _mirror(factors, x, Y[:, 0] if names else np.zeros(len(x)), sym)
        levels = [f.n_levels for f in fac]
        codes = _codes(fac, xa)
        balanced = not order3_degree and _balanced(codes, levels, order)
        kind = method
        if kind == "auto":
            kind = "averages" if balanced else "least squares"
        if kind == "averages" and not balanced:
            raise ValueError("the data are not balanced for averages at this order; "
                             "use least squares")
        Ys = Y[:, cols]
        Ya = np.vstack([Ys, -Ys if sym == "odd" else Ys]) if pair else Ys
        if kind == "averages":
            spans = None
            fitted_tables = [_averages(codes, levels, Ya[:, k], order) for k in range(len(cols))]
            rank = 1 + sum(prod(levels[i] - 1 for i in t) for t in _terms(len(levels), order))
            smooth_m = None
        else:
            q_grid = prod(q_levels)
            smooth_m = (order3_degree, [f.levels for f in fac]) if order3_degree else None
            if pair and q_grid <= _MAX_QUARTER_GRID:
                # Two stages where the data cover one quarter: the tested quarter is fitted
                # on its own (its minimum-norm split of aliased terms is the quarter's), then
                # the symmetric model is fitted to that fit's values on the whole quarter
                # grid and their mirror images. On the quarter it is the quarter's fit; the
                # mirror makes it exactly symmetric; only the untested quadrants are left to
                # minimum norm. (Mirroring the runs themselves lets the minimum norm of the
                # untested quadrants move the quarter's aliased split: it doubled the error
                # at untested configurations of the paper's 128-run plan.) The smooth
                # order-3 restriction belongs to the quarter's fit; the symmetric model
                # through its values takes full tables, which hold it exactly.
                q_values = tuple(tuple(float(v) for v in f.levels) for f in factors)
                if first_stage is None:
                    first_stage = _weighted_lstsq(q_codes, Y, q_levels, order, smooth_q,
                                                  q_values)
                coef_q, _, rank = first_stage
                m_values = tuple(tuple(float(v) for v in f.levels) for f in fac)
                g_y = _grid_design(q_values, order, order3_degree, True)[0] @ coef_q[:, cols]
                inv, counts, rep, basis, spans, solver = _symmetric_stage(
                    q_values, m_values, pair, order, -1.0 if sym == "odd" else 1.0)
                g_ya = np.vstack([g_y, -g_y if sym == "odd" else g_y])
                ybar = np.column_stack([np.bincount(inv, weights=v) for v in g_ya.T]) \
                    / counts[:, None]
                coef = basis @ solver.solve(ybar[rep])
                smooth_m = None
            else:
                coef, spans, rank = _weighted_lstsq(codes, Ya, levels, order, smooth_m)
            fitted_tables = [(float(coef[0, k]), _tables_from_coef(coef[:, k], spans, levels,
                                                                  smooth_m))
                             for k in range(len(cols))]
        # The runs' codes on the model's levels: the mirrored data's first rows are the runs.
        fit_codes = np.ascontiguousarray(codes[:len(x)])
        at_runs = tuple(fit_codes.T)
        for k, r in enumerate(members):
            mean, tables = fitted_tables[k]
            if pair:
                tables, mean = _symmetrise(tables, mean, fac, pair, sym)
            y = Ys[:, k]
            model = EffectsFit(fac, r, order, sym if pair else "none", mean, tables, kind, [],
                               int(len(y)), n_parameters(q_levels, order, order3_degree),
                               int(rank), y, np.zeros_like(y), order3_degree=order3_degree)
            model._fit_codes = fit_codes
            model.fitted = model.grid()[at_runs]
            results[r] = model
    if diagnostics and names:
        # What the plan cannot estimate is judged on the runs as tested (the quarter),
        # whatever the mirror adds: in the untested quadrants (heel and leeway of opposite
        # signs) the symmetric extension is the minimum-norm one.
        q_x, q_spans = _design(np.unique(q_codes, axis=0), q_levels, order, smooth_q)
        q_rank = int(np.linalg.matrix_rank(q_x))
        aliased = _aliased_terms(q_x, q_spans, factors) if q_rank < q_x.shape[1] else []
        n_conf = len(np.unique(q_codes, axis=0))
        for m in results.values():
            m.aliased = list(aliased) if m.method != "averages" else []
            m.tested_rank = q_rank
            m.tested_configurations = n_conf
    return {r: results[r] for r in names}


def _aliased_terms(xm, spans, factors) -> list[str]:
    """Terms with a coefficient block the data cannot pin down (row-space test)."""
    _, sv, vt = np.linalg.svd(xm, full_matrices=False)
    keep = sv > max(xm.shape) * sv[0] * 1e-10
    v = vt[keep].T
    out = []
    for t, (a, b) in spans.items():
        block = v[a:b] @ v[a:b].T
        if np.max(np.abs(block - np.eye(b - a))) > 1e-8:
            out.append("×".join(factors[i].name for i in t))
    return out
