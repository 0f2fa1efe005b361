"""D-optimal plans from the full factorial candidates, for budgets no orthogonal array fits.

Fedorov's exchange algorithm (Fedorov, *Theory of Optimal Experiments*, 1972; the modified
form of Cook & Nachtsheim, *Technometrics* 22, 1980): start from a random non-singular
design, then repeatedly swap a design point for the candidate that most increases
``det(X'X)``; the gain of swapping x_i for x_j is
``Delta = (1 + d(x_j))(1 - d(x_i)) + d(x_i, x_j)^2 - 1`` with ``d(x, y) = x' (X'X)^-1 y``.
The result is not orthogonal and is labelled so by the planner.
"""

from __future__ import annotations

from contextlib import contextmanager
from functools import lru_cache

import numpy as np
from threadpoolctl import threadpool_limits

from .properties import model_matrix

__all__ = ["d_optimal", "d_optimal_plain", "i_criterion", "one_blas_thread", "d_augment",
           "log_det_information"]

#: Candidate sets larger than this are sampled (seeded) rather than enumerated.
MAX_CANDIDATES = 20000
#: Most design points whose exchange gains are computed in one matrix product.
MAX_BLOCK = 64
#: Fewest: a block after a swap (its points' gains are brought up to date, not thrown away,
#: so a small block saves little and costs a product of poor BLAS efficiency).
_MIN_BLOCK = 4
#: Swaps whose rank-one terms of ``M^-1`` are kept apart before they are added into it.
_FLUSH = 16
#: A candidate variance ``d(x)`` above this (a non-singular design has ``d(x) <= p`` at its
#: optimum; 1e8 where only the ridge holds the design) marks a near-singular design.
SINGULAR_DISPERSION = 1e3


@contextmanager
def one_blas_thread():
    """Run the enclosed linear algebra on one BLAS thread.

    The planner's matrices are small (at most ``MAX_CANDIDATES`` x a few hundred): a second
    OpenBLAS thread gains nothing on them, and on a loaded machine it costs several times the
    work in synchronisation (the default campaign's exchange: 1.6 s on one thread against
    7-8 s on two, on this project's 2-core machine; ``benchmarks/bench_plan.py``).
    """
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _candidates(levels, rng) -> np.ndarray:
    levels = tuple(levels)
    total = int(np.prod(levels))
    if total <= MAX_CANDIDATES:
        grids = np.meshgrid(*[np.arange(s) for s in levels], indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)
    return np.stack([rng.integers(s, size=MAX_CANDIDATES) for s in levels], axis=1)


def d_optimal(levels, n_runs: int, order: int, seed: int = 0, restarts: int = 4,
              max_passes: int = 30, order3_degree: int | None = None) -> np.ndarray:
    """Level codes of an ``n_runs``-run D-optimal plan for the order-``order`` effects model.

    Each pass visits the design points in a seeded random order and swaps each for the
    candidate of the largest gain (the first of equal gains, :func:`_tie`) when that gain
    exceeds 1e-9. The gains of a block of consecutive points come from one matrix product
    (``F M^-1 X_block'``) instead of one matrix-vector product a point; a swap changes
    ``M^-1`` by two rank-one terms, and the gains of the block's points not yet visited are
    brought up to date by the same two terms (:func:`_exchange_pass`). Blocks grow while no
    point swaps and shrink after a swap. The decisions are the plain point-by-point
    exchange's (``tests/test_planner.py`` checks the plans equal), except where a gain lies
    within rounding of the swap threshold or of a tie, which the order of the sums then
    decides: in designs at or near saturation (runs within two of the parameters), held by
    the ridge, 35 of 52 000 random passes in round 17's review. A design kept is regular
    (:func:`_regular`) whichever way such a decision fell.

    The plan is a function of the arguments alone, so the last few are kept for the process
    (``make_plan`` and the command line, run several times in one process, ask for the same
    plan again); each call gets its own copy.

    Raises
    ------
    ValueError
        When ``n_runs`` is below the number of model parameters.
    """
    return _d_optimal(tuple(int(s) for s in levels), int(n_runs), int(order), int(seed),
                      int(restarts), int(max_passes),
                      None if order3_degree is None else int(order3_degree)).copy()


@lru_cache(maxsize=8)
def _d_optimal(levels, n_runs, order, seed, restarts, max_passes, order3_degree):
    rng = np.random.default_rng(seed)
    cand = _candidates(levels, rng)
    f, _ = model_matrix(cand, levels, order, order3_degree)
    p = f.shape[1]
    if n_runs < p:
        raise ValueError(f"{n_runs} runs cannot estimate the {p} parameters of the order-{order} model")
    # Blocks of at most MAX_BLOCK points, and of at most about 2^20 gains in memory.
    max_block = max(1, min(MAX_BLOCK, (1 << 20) // len(cand)))
    best_rows, best_logdet = None, -np.inf
    ridge = 1e-8 * np.eye(p)
    f_t = np.ascontiguousarray(f.T)
    with one_blas_thread():
        for _ in range(restarts):
            rows = rng.choice(len(cand), size=n_runs, replace=len(cand) < n_runs)
            for _ in range(max_passes):
                if not _exchange_pass(f, f_t, rows, ridge, rng.permutation(n_runs), max_block):
                    break
            sign, logdet = np.linalg.slogdet(f[rows].T @ f[rows])
            if sign > 0 and logdet > best_logdet and _regular(f[rows]):
                best_rows, best_logdet = rows.copy(), logdet
    if best_rows is None:
        raise ValueError("no non-singular design was found for this model and budget")
    return cand[np.sort(best_rows)]


#: The smallest eigenvalue of a kept design's information matrix, relative to its largest:
#: below, the design is singular however its determinant's sign came out (a design held by
#: the ridge alone had a positive sign by rounding, and was returned: rank 43 of 44).
REGULAR_EIGENVALUE = 1e-10


def _regular(x: np.ndarray) -> bool:
    """Whether the design matrix ``x`` estimates every parameter (``X'X`` well conditioned,
    :data:`REGULAR_EIGENVALUE`)."""
    eig = np.linalg.eigvalsh(x.T @ x)
    return bool(eig[0] > REGULAR_EIGENVALUE * eig[-1])


def _tie(d_cand: np.ndarray) -> float:
    """Gains closer than this to the largest are ties, and the first such candidate is taken.

    Symmetric designs give several candidates the same gain, and which of them floating-point
    rounding puts first is arbitrary (it changes with the order of the sums): ties broken by
    the candidate's index give the same plan whatever way the gains are summed. The gain's
    terms are at most ``(1 + d_max)^2`` (``d_ij^2 <= d_i d_j``), and near a singular design
    (held by the ridge, ``d_max ~ 1e8``) its rounding error grows as ``d_max^2`` too.
    """
    return 1e-10 * (1 + d_cand.max()) ** 2


def _exchange_pass(f: np.ndarray, f_t: np.ndarray, rows: np.ndarray, ridge: np.ndarray,
                   visit: np.ndarray, max_block: int) -> bool:
    """One pass of the exchange over the design points in the order ``visit``; ``rows``
    (the candidate index of each design point) is changed in place. True if any point swapped.
    ``f_t`` is ``f.T`` in C order (the block products run 2-6x faster on it than on ``f.T``
    as a view, on this project's OpenBLAS).

    The gain of swapping design point x_i for candidate x_j is
    ``(1 + d_j)(1 - d_i) + d_ij^2 - 1`` with ``d_ij = x_j' M^-1 x_i`` (Fedorov 1972).

    The gains of a block of points come from one product, ``(X_block M^-1) F'``. A swap
    changes ``M^-1`` by two rank-one terms (Sherman–Morrison: remove x_i, add x_j), so the
    rows of the block's points not yet visited are brought up to date by the same two terms
    (``d_kj += (F u)_j (F u)_k / s_u - (F v)_j (F v)_k / s_v``, O(N) a point) instead of
    being computed again; ``M^-1`` itself is kept as a matrix and a short list of those
    rank-one terms, added into the matrix every ``_FLUSH`` swaps (writing a p x p matrix at
    every swap cost more than the products it served). The decisions are the plain
    point-by-point exchange's (``tests/test_planner.py``).
    """
    def fresh():
        x = f[rows]
        m_inv = np.linalg.inv(x.T @ x + ridge)
        return m_inv, np.sum((f @ m_inv) * f, axis=1)  # and d(x_j) for every candidate

    m_base, d_cand = fresh()
    p = m_base.shape[0]
    terms = np.empty((2 * _FLUSH, p))     # M^-1 = m_base + sum_t scales[t] terms[t] terms[t]'
    scales = np.empty(2 * _FLUSH)
    n_terms = 0

    def times_m_inv(x):
        """``x M^-1`` for the rows of ``x``."""
        y = x @ m_base
        if n_terms:
            y += ((x @ terms[:n_terms].T) * scales[:n_terms]) @ terms[:n_terms]
        return y

    n_runs = len(rows)
    improved = False
    k, block = 0, min(_MIN_BLOCK, max_block)
    while k < n_runs:
        at = visit[k:k + block]
        k += len(at)
        r = rows[at]
        xs = f[r]
        d_ij = times_m_inv(xs) @ f_t           # one row per point of the block
        done, swapped = 0, False              # points of the block visited
        while done < len(at):
            # one plus the gain, d_ij^2 + (1 + d_j)(1 - d_i), built in place
            gain = np.square(d_ij[done:])
            gain += np.multiply.outer(1 - d_cand[r[done:]], 1 + d_cand)
            top = gain.max(axis=1) - 1
            tie = _tie(d_cand)
            swaps = np.flatnonzero(top > max(1e-9, tie))
            if swaps.size == 0:
                break
            c = int(swaps[0])
            j = int(np.argmax(gain[c] - 1 >= top[c] - tie))
            c += done
            near_singular = d_cand.max() > SINGULAR_DISPERSION
            # Sherman–Morrison twice: remove x_i (u = M^-1 x_i; F u is its row of the block),
            # add x_j (v = M^-1 x_j after the removal); the candidates' variances follow by
            # the same two rank-one terms (O(N p), not O(N p^2)).
            xj = f[j]
            fu = d_ij[c]
            s_u = 1 - d_cand[r[c]]
            uv = times_m_inv(np.stack([xs[c], xj]))
            u, v = uv
            v += u * (fu[j] / s_u)
            s_v = 1 + xj @ v
            fuv = np.stack([fu, v @ f_t])
            if n_terms == len(terms):
                m_base += (terms.T * scales) @ terms
                n_terms = 0
            terms[n_terms:n_terms + 2] = uv
            scale = np.array([1 / s_u, -1 / s_v])
            scales[n_terms:n_terms + 2] = scale
            n_terms += 2
            d_cand += scale @ np.square(fuv)
            rows[at[c]] = j
            improved = swapped = True
            done = c + 1
            if near_singular or s_u < 1e-3 or d_cand.max() > SINGULAR_DISPERSION:
                # A design close to singular (held by the ridge alone) before or after the
                # swap, or made so by removing x_i (leverage d_i near 1), loses digits in the
                # rank-one updates as 1 / (1 - d_i) or d_max: its inverse is taken afresh.
                m_base, d_cand = fresh()
                n_terms = 0
                if done < len(at):
                    d_ij[done:] = times_m_inv(xs[done:]) @ f_t
            elif done < len(at):
                # point k's coefficients: x_k' u and x_k' v, the entries of F u and F v at
                # k's candidate
                d_ij[done:] += (fuv[:, r[done:]].T * scale) @ fuv
        block = max(min(_MIN_BLOCK, max_block), block // 2) if swapped \
            else min(2 * block, max_block)
    return improved


def d_optimal_plain(levels, n_runs: int, order: int, seed: int = 0, restarts: int = 4,
                    max_passes: int = 30, order3_degree: int | None = None,
                    afresh: bool = False) -> np.ndarray:
    """The modified Fedorov exchange written the plain way, one design point at a time: the
    reference :func:`d_optimal` is checked against (``tests/test_planner.py``) and its peer in
    ``benchmarks/bench_plan.py``.

    The same seeded starts and visiting orders as :func:`d_optimal`, the same rule for ties
    and for a gain worth a swap; at each point the gains over every candidate come from one
    matrix-vector product. ``afresh=False`` keeps ``(X'X + ridge)^-1`` and the candidates'
    variances by Sherman–Morrison updates after a swap (what carene's exchange was before it
    scored blocks of points); ``afresh=True`` takes the inverse afresh at every point visited
    and every gain from it directly (slow: small cases only).
    """
    rng = np.random.default_rng(seed)
    cand = _candidates(levels, rng)
    f, _ = model_matrix(cand, levels, order, order3_degree)
    p = f.shape[1]
    ridge = 1e-8 * np.eye(p)
    best, best_logdet = None, -np.inf

    def fresh(rows):
        x = f[rows]
        m_inv = np.linalg.inv(x.T @ x + ridge)
        return m_inv, np.einsum("ij,jk,ik->i", f, m_inv, f)

    for _ in range(restarts):
        rows = rng.choice(len(cand), size=n_runs, replace=len(cand) < n_runs)
        for _ in range(max_passes):
            m_inv, d = fresh(rows)
            improved = False
            for i in rng.permutation(n_runs):
                if afresh:
                    m_inv, d = fresh(rows)
                xi = f[rows[i]]
                u = m_inv @ xi
                fu = f @ u
                s_u = 1 - xi @ u
                gain = (1 + d) * s_u + fu**2 - 1
                tie = 1e-10 * (1 + d.max()) ** 2
                if gain.max() <= max(1e-9, tie):
                    continue
                j = int(np.flatnonzero(gain >= gain.max() - tie)[0])
                rows[i] = j
                improved = True
                if afresh:
                    continue
                near_singular = d.max() > SINGULAR_DISPERSION
                xj = f[j]
                m_inv = m_inv + np.outer(u, u) / s_u
                d = d + fu**2 / s_u
                v = m_inv @ xj
                fv = f @ v
                m_inv = m_inv - np.outer(v, v) / (1 + xj @ v)
                d = d - fv**2 / (1 + xj @ v)
                if near_singular or s_u < 1e-3 or d.max() > SINGULAR_DISPERSION:  # afresh
                    m_inv, d = fresh(rows)
            if not improved:
                break
        sign, logdet = np.linalg.slogdet(f[rows].T @ f[rows])
        if sign > 0 and logdet > best_logdet and _regular(f[rows]):
            best, best_logdet = rows.copy(), logdet
    if best is None:
        raise ValueError("no non-singular design was found for this model and budget")
    return cand[np.sort(best)]


def i_criterion(codes, levels, order: int, order3_degree: int | None = None) -> float:
    """Average prediction variance of the plan over the full factorial, in units of the
    noise variance (``trace(M^-1 W)``; infinite when the model cannot be estimated)."""
    rng = np.random.default_rng(0)
    cand = _candidates(levels, rng)
    f, _ = model_matrix(cand, levels, order, order3_degree)
    x, _ = model_matrix(np.asarray(codes), levels, order, order3_degree)
    m = x.T @ x
    if np.linalg.matrix_rank(m) < m.shape[0]:
        return float("inf")
    return float(np.trace(np.linalg.solve(m, f.T @ f / len(f))))


def d_augment(made, levels, n_new: int, order: int, seed: int = 0, restarts: int = 4,
              max_passes: int = 30, order3_degree: int | None = None) -> np.ndarray:
    """Level codes of ``n_new`` configurations that, added to the ones ``made``, maximise
    ``det(X'X)`` of the order-``order`` model: D-optimal augmentation (as AlgDesign's
    ``optFederov(augment=TRUE)``; Atkinson, Donev & Tobias, *Optimum Experimental Designs*,
    2007, ch. 19), the made runs fixed and Fedorov's exchange on the new ones only.

    A ridge of 1e-8 keeps ``X'X`` invertible while the made runs alone cannot estimate the
    model (the exchange then raises its rank first).
    """
    rng = np.random.default_rng(seed)
    levels = tuple(levels)
    made = np.asarray(made, dtype=np.int64).reshape(-1, len(levels))
    if n_new < 1:
        raise ValueError(f"the augmentation needs at least one new run, got {n_new}")
    cand = _candidates(levels, rng)
    f, _ = model_matrix(cand, levels, order, order3_degree)
    p = f.shape[1]
    fixed = model_matrix(made, levels, order, order3_degree)[0] if len(made) else np.zeros((0, p))
    if len(made) + n_new < p:
        raise ValueError(f"{len(made)} runs made and {n_new} new cannot estimate the {p} "
                         f"parameters of the order-{order} model")
    m_fixed = fixed.T @ fixed + 1e-8 * np.eye(p)
    best_rows, best_logdet = None, -np.inf
    for _ in range(restarts):
        rows = rng.choice(len(cand), size=n_new, replace=len(cand) < n_new)
        for _ in range(max_passes):
            m_inv = np.linalg.inv(m_fixed + f[rows].T @ f[rows])
            improved = False
            for i in rng.permutation(n_new):
                xi = f[rows[i]]
                d_cand = np.einsum("ij,jk,ik->i", f, m_inv, f)
                di = xi @ m_inv @ xi
                dij = f @ (m_inv @ xi)
                gain = (1 + d_cand) * (1 - di) + dij**2 - 1
                j = int(np.argmax(gain))
                if gain[j] > 1e-9:
                    rows[i] = j
                    m_inv = np.linalg.inv(m_fixed + f[rows].T @ f[rows])
                    improved = True
            if not improved:
                break
        sign, logdet = np.linalg.slogdet(m_fixed + f[rows].T @ f[rows])
        if sign > 0 and logdet > best_logdet:
            best_rows, best_logdet = rows.copy(), logdet
    return cand[np.sort(best_rows)]


def log_det_information(codes, levels, order: int, order3_degree: int | None = None) -> float:
    """``log det(X'X / N)`` of a plan's order-``order`` model matrix (-inf when singular): the
    D-criterion an augmentation raises."""
    x, _ = model_matrix(np.asarray(codes), tuple(levels), order, order3_degree)
    sign, logdet = np.linalg.slogdet(x.T @ x / len(x))
    return float(logdet) if sign > 0 else float("-inf")
