"""Properties of a design, checked by counting: balance, strength, GWLP, aliasing, D-efficiency.

A design here is an integer array ``codes`` (runs x factors) of level indices ``0 .. s_i - 1``
with the level counts ``levels = (s_1, ..., s_n)``. Nothing here trusts where a design came
from: a library array, a generated fraction and a D-optimal plan are judged the same way.

Sources
-------
- Strength: Hedayat, Sloane & Stufken, *Orthogonal Arrays* (1999), def. 1.1 — every projection
  on t columns holds each level combination equally often.
- Generalised word-length pattern: Xu & Wu (2001), *Ann. Statist.* 29, 1066–1077. With complex
  characters of Z_s as orthonormal contrasts, ``A_j = N^-2 sum_{|supp w| = j} |F(w)|^2`` where F
  is the multidimensional discrete Fourier transform of the run-count histogram over the full
  factorial grid; this is the same quantity as their contrast formula (the sum over a term's
  contrast space does not depend on the basis chosen), computed in one FFT.
- D-efficiency relative to the full factorial: with contrasts orthonormal over the full
  factorial, the full factorial's information matrix per run is the identity, so
  ``D = det(X'X / N)^(1/p)``. A model the design cannot estimate has D = 0, decided by the
  rank of X (:func:`model_rank`, tolerance :data:`RANK_RTOL`), never by how small the
  determinant is: a rank-deficient X'X has a roundoff determinant that depends on the run
  order (0.261 or 0.268 for the same 128-run 4^4·2 design in two orders, rank 77 of 80).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations
from math import comb, prod

import numpy as np

__all__ = [
    "balance",
    "is_uniform",
    "strength",
    "gwlp",
    "krawtchouk",
    "contrasts",
    "polynomial_contrasts",
    "term_contrasts",
    "term_matrix",
    "model_terms",
    "model_matrix",
    "n_parameters",
    "RANK_RTOL",
    "matrix_rank",
    "model_rank",
    "d_efficiency",
    "AliasEntry",
    "alias_structure",
    "rao_bound",
    "max_strength_bound",
    "MAX_FACTORS",
    "strength_obstacle",
]

_TOL = 1e-9
#: Rank tolerance: a singular value of a model matrix counts as zero when it is below
#: ``RANK_RTOL`` times the largest. The model columns are contrasts of mean square 1, so the
#: largest singular value is about sqrt(N) and roundoff leaves the null directions near
#: 1e-16 of it (2e-16 for the paper's 128-run plan); a design that estimates its model keeps
#: its smallest far above (0.42 to 0.75 of the largest for the planner's D-optimal plans and
#: the default campaign's plan).
RANK_RTOL = 1e-8
#: Largest full-factorial grid the FFT route to the GWLP handles (cells).
MAX_GWLP_CELLS = 1 << 22


def _as_codes(codes, levels) -> tuple[np.ndarray, tuple[int, ...]]:
    codes = np.asarray(codes, dtype=np.int64)
    if codes.ndim != 2:
        raise ValueError("a design is a 2-D array of level indices (runs x factors)")
    levels = tuple(int(s) for s in levels)
    if codes.shape[1] != len(levels):
        raise ValueError(f"design has {codes.shape[1]} columns but {len(levels)} level counts")
    if codes.size and (codes.min() < 0 or np.any(codes.max(axis=0) >= np.array(levels))):
        raise ValueError("level indices must lie in 0 .. s-1 for each factor")
    return codes, levels


def _cell_index(codes: np.ndarray, levels: tuple[int, ...], cols) -> tuple[np.ndarray, int]:
    """Mixed-radix index of each run's level combination on the columns ``cols``."""
    idx = np.zeros(codes.shape[0], dtype=np.int64)
    size = 1
    for c in cols:
        idx = idx * levels[c] + codes[:, c]
        size *= levels[c]
    return idx, size


def balance(codes, levels) -> list[np.ndarray]:
    """Number of runs at each level of each factor."""
    codes, levels = _as_codes(codes, levels)
    return [np.bincount(codes[:, i], minlength=s) for i, s in enumerate(levels)]


def is_uniform(codes, levels, cols) -> bool:
    """True when every level combination of ``cols`` occurs equally often."""
    codes, levels = _as_codes(codes, levels)
    idx, size = _cell_index(codes, levels, cols)
    if codes.shape[0] % size:
        return False
    counts = np.bincount(idx, minlength=size)
    return bool(np.all(counts == codes.shape[0] // size))


def strength(codes, levels) -> int:
    """Largest t for which every t-column projection is uniform (0 if a factor is unbalanced).

    Counted directly, projection by projection; a design holding all level combinations has
    the strength of its number of factors.
    """
    codes, levels = _as_codes(codes, levels)
    n = len(levels)
    for t in range(1, n + 1):
        if not all(is_uniform(codes, levels, cols) for cols in combinations(range(n), t)):
            return t - 1
    return n


def krawtchouk(j: int, x: int, n: int, q: int) -> float:
    """Krawtchouk polynomial K_j(x; n, q) (MacWilliams & Sloane, 1977, ch. 5)."""
    return float(sum((-1) ** i * (q - 1) ** (j - i) * comb(x, i) * comb(n - x, j - i)
                     for i in range(j + 1)))


def _gwlp_fft(codes: np.ndarray, levels: tuple[int, ...]) -> np.ndarray:
    n_runs = codes.shape[0]
    hist = np.zeros(levels, dtype=float)
    np.add.at(hist, tuple(codes.T), 1.0)
    power = np.abs(np.fft.fftn(hist)) ** 2 / n_runs**2
    # Support size of each frequency vector: how many coordinates are non-zero.
    support = np.zeros(levels, dtype=np.int64)
    for axis, s in enumerate(levels):
        shape = [1] * len(levels)
        shape[axis] = s
        support = support + (np.arange(s) != 0).reshape(shape)
    return np.bincount(support.ravel(), weights=power.ravel(), minlength=len(levels) + 1)


def _gwlp_pairs(codes: np.ndarray, levels: tuple[int, ...]) -> np.ndarray:
    """Xu & Wu (2001), thm. 3: MacWilliams transform of the distance distribution by level class."""
    n_runs = codes.shape[0]
    classes: dict[int, list[int]] = {}
    for i, s in enumerate(levels):
        classes.setdefault(s, []).append(i)
    dists, krs = [], []
    for s, cols in sorted(classes.items()):
        d = np.zeros((n_runs, n_runs), dtype=np.int64)
        for c in cols:
            d += codes[:, c][:, None] != codes[:, c][None, :]
        dists.append(d.ravel())
        n = len(cols)
        krs.append(np.array([[krawtchouk(j, x, n, s) for x in range(n + 1)] for j in range(n + 1)]))
    shape = [len(cols) + 1 for _, cols in sorted(classes.items())]
    dist = np.zeros(shape)
    np.add.at(dist, tuple(dists), 1.0)
    for axis, kr in enumerate(krs):
        dist = np.moveaxis(np.tensordot(kr, dist, axes=([1], [axis])), 0, axis)
    dist /= n_runs**2
    out = np.zeros(len(levels) + 1)
    for idx in np.ndindex(*dist.shape):
        out[sum(idx)] += dist[idx]
    return out


def gwlp(codes, levels) -> np.ndarray:
    """Generalised word-length pattern ``(A_0 = 1, A_1, ..., A_n)`` of Xu & Wu (2001).

    Computed by one FFT of the run histogram when the full factorial grid is small, else from
    the pairwise distance distribution; both give the same pattern (tested).
    """
    codes, levels = _as_codes(codes, levels)
    cells = prod(levels)
    if cells <= MAX_GWLP_CELLS and cells <= 16 * codes.shape[0] ** 2:
        pattern = _gwlp_fft(codes, levels)
    else:
        pattern = _gwlp_pairs(codes, levels)
    pattern[np.abs(pattern) < 1e-9] = 0.0
    return pattern


def contrasts(s: int) -> np.ndarray:
    """Orthonormal contrasts of an s-level factor, ``s x (s-1)``, mean square 1 per column.

    Normalised Helmert contrasts: columns orthogonal to the constant and to each other, with
    ``C.T @ C = s I``, so that over a full factorial each model column has squared norm N.
    """
    return _contrasts(int(s)).copy()


@lru_cache(maxsize=64)
def _contrasts(s: int) -> np.ndarray:
    """:func:`contrasts`, computed once per ``s`` and read-only (a fit asks for them a few
    thousand times: 0.05 s of `carene fit`)."""
    c = np.zeros((s, s - 1))
    for j in range(1, s):
        c[:j, j - 1] = -1.0
        c[j, j - 1] = float(j)
    c = c / np.sqrt((c**2).mean(axis=0))
    c.flags.writeable = False
    return c


def polynomial_contrasts(values, degree: int) -> np.ndarray:
    """Orthogonal polynomial contrasts of degrees 1 .. ``degree`` on a factor's level values,
    ``s x degree``, each column of mean square 1 (R's ``contr.poly``, scaled as
    :func:`contrasts`).

    With ``degree = s - 1`` they span the same sum-to-zero space as :func:`contrasts`; a lower
    degree restricts a table to a smooth (polynomial) shape along that factor.
    """
    v = np.asarray(values, dtype=float)
    s = len(v)
    if not 1 <= degree <= s - 1:
        raise ValueError(f"degree must be 1 to {s - 1} for {s} levels, got {degree}")
    t = (v - v.mean()) / (np.ptp(v) or 1.0)
    q, _ = np.linalg.qr(np.vander(t, degree + 1, increasing=True))
    c = q[:, 1:] * np.sign(q[-1, 1:])     # rising with the level at the top
    return c / np.sqrt((c**2).mean(axis=0))


def term_contrasts(levels, term, order3_degree: int | None = None, values=None) -> list:
    """The contrast matrix of each factor of ``term``.

    Terms of order 1 and 2, and every term when ``order3_degree`` is None, take the full
    sum-to-zero space (:func:`contrasts`); an order-3 term takes polynomial contrasts of
    degree at most ``order3_degree`` along each factor (on ``values[i]``, the level values,
    or on equally spaced levels), the smooth order-3 tables of the effects model.
    """
    out = []
    for i in term:
        s = levels[i]
        if order3_degree is None or len(term) < 3 or order3_degree >= s - 1:
            out.append(_contrasts(s))
        else:
            out.append(polynomial_contrasts(np.arange(s) if values is None else values[i],
                                            order3_degree))
    return out


def term_matrix(codes, levels, term, order3_degree: int | None = None, values=None) -> np.ndarray:
    """Contrast columns of one term (a tuple of factor indices): row-wise Kronecker product."""
    codes, levels = _as_codes(codes, levels)
    x = np.ones((codes.shape[0], 1))
    for i, c in zip(term, term_contrasts(levels, term, order3_degree, values)):
        ci = c[codes[:, i]]
        x = (x[:, :, None] * ci[:, None, :]).reshape(codes.shape[0], -1)
    return x


def model_terms(n_factors: int, order: int) -> list[tuple[int, ...]]:
    """All terms up to ``order``: main effects, then pairs, then triples (lexicographic)."""
    return [t for o in range(1, order + 1) for t in combinations(range(n_factors), o)]


def _term_df(levels, term, order3_degree) -> int:
    if order3_degree is None or len(term) < 3:
        return prod(levels[i] - 1 for i in term)
    return prod(min(levels[i] - 1, order3_degree) for i in term)


def n_parameters(levels, order: int, order3_degree: int | None = None) -> int:
    """Parameters of the effects model of ``order``: 1 + sum over terms of prod(s_i - 1)
    (``min(s_i - 1, order3_degree)`` in the order-3 terms of the smooth model)."""
    levels = tuple(levels)
    return 1 + sum(_term_df(levels, t, order3_degree) for t in model_terms(len(levels), order))


def model_matrix(codes, levels, order: int, order3_degree: int | None = None,
                 values=None) -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """Model matrix (intercept, then every term up to ``order``) and the term of each column."""
    codes, levels = _as_codes(codes, levels)
    blocks = [np.ones((codes.shape[0], 1))]
    owner: list[tuple[int, ...]] = [()]
    for t in model_terms(len(levels), order):
        x = term_matrix(codes, levels, t, order3_degree, values)
        blocks.append(x)
        owner.extend([t] * x.shape[1])
    return np.hstack(blocks), owner


def matrix_rank(x: np.ndarray) -> int:
    """Numerical rank: singular values above :data:`RANK_RTOL` times the largest."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return 0
    s = np.linalg.svd(x, compute_uv=False)
    return int(np.sum(s > RANK_RTOL * s[0])) if s[0] > 0 else 0


def model_rank(codes, levels, order: int, order3_degree: int | None = None) -> tuple[int, int]:
    """``(rank, parameters)`` of the order-``order`` model matrix of the design; the model is
    estimable when they are equal."""
    x, _ = model_matrix(codes, levels, order, order3_degree)
    return matrix_rank(x), x.shape[1]


def d_efficiency(codes, levels, order: int, order3_degree: int | None = None) -> float:
    """D-efficiency of the order-``order`` model relative to the full factorial (0 to 1).

    Exactly 0 when the model cannot be estimated: the model matrix has rank below its number
    of columns by :func:`matrix_rank` (tolerance :data:`RANK_RTOL`). Otherwise
    ``det(X'X / N)^(1/p)``, capped at 1 against roundoff.
    """
    x, _ = model_matrix(codes, levels, order, order3_degree)
    n, p = x.shape
    if n < p:
        return 0.0
    s = np.linalg.svd(x, compute_uv=False)
    if s[0] <= 0 or np.sum(s > RANK_RTOL * s[0]) < p:
        return 0.0
    # det(X'X / N) from the singular values of X: no squaring of its condition number.
    log_det = 2.0 * np.sum(np.log(s)) - p * np.log(n)
    return min(float(np.exp(log_det / p)), 1.0)


@dataclass(frozen=True)
class AliasEntry:
    """How one term of the effects model stands in a design.

    Attributes
    ----------
    term : tuple of int
        Factor indices of the term.
    df : int
        Degrees of freedom of the term.
    averaged : bool
        Its factors' projection is uniform, so its table is an average over equally filled
        cells (the paper's way of computing effects).
    estimable : bool
        Estimable in the model of the asked order (its columns are not spanned by the rest).
    aliases : tuple of (tuple of int, float)
        Other terms up to order 3 it is correlated with, and the largest canonical correlation
        (1.0: at least one contrast of the two terms is confounded).
    """

    term: tuple[int, ...]
    df: int
    averaged: bool
    estimable: bool
    aliases: tuple[tuple[tuple[int, ...], float], ...]

    @property
    def clear(self) -> bool:
        """Estimable and correlated with no other term up to order 3."""
        return self.estimable and not self.aliases


def alias_structure(codes, levels, order: int, max_order: int = 3,
                    order3_degree: int | None = None) -> list[AliasEntry]:
    """Estimability and aliases of every term up to ``max_order``.

    ``order`` is the model the plan is asked to estimate: a term counts as estimable when, in
    the model of ``max(order, its own order)``, removing its columns lowers the rank by its
    degrees of freedom. Aliases are listed among all terms up to ``max_order``. With
    ``order3_degree`` the order-3 terms are the smooth ones (:func:`term_contrasts`).
    """
    codes, levels = _as_codes(codes, levels)
    n_runs, n = codes.shape
    max_order = min(max_order, n)
    terms = model_terms(n, max_order)
    mats = {t: term_matrix(codes, levels, t, order3_degree) for t in terms}
    projectors: dict[int, tuple[np.ndarray, list]] = {}

    def row_space(o: int):
        # A coefficient block is estimable iff its unit vectors lie in the row space of X
        # (Searle, *Linear Models*, 1971, sec. 5.4): with X = U S V', iff V V' e_j = e_j.
        if o not in projectors:
            x, owner = model_matrix(codes, levels, o, order3_degree)
            _, sv, vt = np.linalg.svd(x, full_matrices=False)
            keep = sv > RANK_RTOL * sv[0]
            projectors[o] = (vt[keep].T, owner)
        return projectors[o]

    out = []
    for t in terms:
        v, owner = row_space(max(order, len(t)))
        cols = np.array([j for j, ow in enumerate(owner) if ow == t])
        df = mats[t].shape[1]
        block = v @ v[cols].T
        unit = np.zeros_like(block)
        unit[cols, np.arange(len(cols))] = 1.0
        estimable = bool(np.max(np.abs(block - unit)) < 1e-8)
        aliases = []
        for u in terms:
            if u == t:
                continue
            cross = mats[t].T @ mats[u] / n_runs
            if np.max(np.abs(cross)) > _TOL:
                aliases.append((u, round(float(np.linalg.norm(cross, 2)), 6)))
        out.append(
            AliasEntry(
                term=t,
                df=df,
                averaged=is_uniform(codes, levels, t),
                estimable=bool(estimable),
                aliases=tuple(aliases),
            )
        )
    return out


def rao_bound(levels, t: int) -> int:
    """Rao's lower bound on the runs of a mixed-level orthogonal array of strength t.

    Hedayat, Sloane & Stufken (1999), thm. 9.4: for t = 2u, the parameters of the order-u
    model; for t = 2u + 1, that plus the largest (s_i - 1) times the order-u terms without i.
    """
    levels = tuple(levels)
    u = t // 2
    base = n_parameters(levels, u) if u else 1
    if t % 2 == 0:
        return base
    n = len(levels)
    best = 0
    for i in range(n):
        others = [j for j in range(n) if j != i]
        extra = sum(prod(levels[j] - 1 for j in c) for c in combinations(others, u)) if u else 1
        best = max(best, (levels[i] - 1) * extra)
    return base + best


def max_strength_bound(levels, n_runs: int) -> int:
    """Largest t that ``n_runs`` allows by divisibility and Rao's bound (a necessary condition)."""
    levels = tuple(levels)
    n = len(levels)
    t_ok = 0
    for t in range(1, n + 1):
        divisible = all(n_runs % prod(levels[i] for i in c) == 0 for c in combinations(range(n), t))
        if not divisible or rao_bound(levels, t) > n_runs:
            break
        t_ok = t
    return t_ok



#: Largest number of factors of a symmetric orthogonal array ``OA(N, s^k, t)``, keyed by
#: ``(s, N, t)``, where it is below what divisibility and Rao's bound allow. Each by complete
#: enumeration of the non-isomorphic arrays (Schoen, Eendebak & Nguyen, *J. Combin. Des.* 18,
#: 2010, 123–140; repeated with OApackage in tests/test_planner.py); (3, 27, 3) is also Bush's
#: bound for index 1 (Bush, *Ann. Math. Statist.* 23, 1952: s <= t gives k <= t + 1).
MAX_FACTORS = {
    (2, 32, 4): 6,      # Rao allows 7 (29 <= 32)
    (2, 64, 4): 8,      # Rao allows 10 (56 <= 64)
    (2, 64, 5): 7,      # Rao allows 8 (58 <= 64)
    (3, 27, 3): 4,      # Rao allows 5 (27 <= 27)
}


def strength_obstacle(levels, n_runs: int, t: int, names=None) -> str | None:
    """Why no orthogonal array of strength ``t`` with ``levels`` fits ``n_runs`` runs, by the
    first result of theory that excludes it, or None when none known here does.

    In order: divisibility (every t factors' level combinations must occur an integer
    ``lambda = N / prod s_i`` times; Hedayat, Sloane & Stufken 1999, sec. 1.1), Rao's bound
    (:func:`rao_bound`), and the largest symmetric arrays of :data:`MAX_FACTORS` (an array
    of strength t restricted to its m factors of s levels is an ``OA(N, s^m, t)``). The text
    completes "strength t ..." (``names``: the factors' names, else f0, f1, ...).
    """
    levels = tuple(int(s) for s in levels)
    n = len(levels)
    names = list(names) if names is not None else [f"f{i}" for i in range(n)]
    if t > n:
        return f"needs more than the {n} factors there are"
    bad = [c for c in combinations(range(n), t) if n_runs % prod(levels[i] for i in c)]
    if bad:
        c = max(bad, key=lambda c: prod(levels[i] for i in c))
        cells = prod(levels[i] for i in c)
        return (f"needs a multiple of {cells} runs ({', '.join(names[i] for i in c)}: "
                f"{'·'.join(str(levels[i]) for i in c)} level combinations, each an equal "
                f"number of times), and {n_runs} is not one")
    r = rao_bound(levels, t)
    if r > n_runs:
        return (f"needs at least {r} runs by Rao's bound (Hedayat, Sloane & Stufken 1999, "
                f"thm. 9.4), more than {n_runs}")
    for s in sorted(set(levels)):
        m = levels.count(s)
        k_max = MAX_FACTORS.get((s, n_runs, t))
        if k_max is not None and m > k_max:
            return (f"is impossible: no OA({n_runs}, {s}^{m}, {t}) exists (at most {k_max} "
                    f"factors of {s} levels reach strength {t} in {n_runs} runs, by complete "
                    "enumeration: Schoen, Eendebak & Nguyen 2010), though divisibility and "
                    "Rao's bound allow it")
    return None
