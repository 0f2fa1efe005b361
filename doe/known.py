"""Published orthogonal arrays from pydoe (Taguchi's tables), used only once checked.

pydoe (>= 1.7, the continuation of pyDOE3) ships Taguchi's arrays. Earlier releases had
faults that must never reach a plan (pyDOE3 1.6.2: a corrupt ``L64(2^31)`` with 33 distinct
rows, ``L27(2^1 3^12)`` that is really 3^13, ``L36(3^23)`` that is 2^11 3^12). So every array
is re-read here, its real level counts taken from its columns, and its strength counted
before it may serve; an array that fails is skipped and reported.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations, islice
from itertools import product as iproduct

import numpy as np

from .properties import gwlp, strength

__all__ = ["KnownArray", "known_arrays", "best_columns"]


@dataclass(frozen=True)
class KnownArray:
    name: str
    codes: np.ndarray
    levels: tuple[int, ...]
    strength: int
    problem: str | None = None


@lru_cache(maxsize=1)
def known_arrays() -> tuple[KnownArray, ...]:
    """Every pydoe array with its counted level counts and strength (problems noted)."""
    import pydoe  # lazy: only the planner's search needs it

    out = []
    for name in pydoe.list_orthogonal_arrays():
        a = np.asarray(pydoe.get_orthogonal_array(name), dtype=np.int64)
        a = a - a.min(axis=0)
        levels = tuple(int(len(np.unique(a[:, j]))) for j in range(a.shape[1]))
        problem = None
        if any(set(np.unique(a[:, j])) != set(range(s)) for j, s in enumerate(levels)):
            problem = "level codes are not consecutive"
        elif len({tuple(r) for r in a}) != a.shape[0]:
            problem = f"{a.shape[0]} rows but only {len({tuple(r) for r in a})} distinct"
        t = strength(a, levels) if problem is None else 0
        if problem is None and t < 2:
            problem = f"strength {t} by counting, not an orthogonal array"
        out.append(KnownArray(name, a, levels, t, problem))
    return tuple(out)


def best_columns(array: KnownArray, levels: tuple[int, ...], max_subsets: int = 2000):
    """Columns of ``array`` carrying factors of ``levels`` (in order), minimum aberration first.

    Returns ``(columns, gwlp)`` or None when the array has too few columns of some level count.
    At most ``max_subsets`` assignments are scored (lexicographic enumeration).
    """
    by_level: dict[int, list[int]] = {}
    for j, s in enumerate(array.levels):
        by_level.setdefault(s, []).append(j)
    need: dict[int, int] = {}
    for s in levels:
        need[s] = need.get(s, 0) + 1
    if any(len(by_level.get(s, [])) < k for s, k in need.items()):
        return None
    kinds = sorted(need.items())
    best = None
    # A 31-column array offers C(31, 10) assignments: each level class is capped before the
    # product (itertools.product materialises its inputs).
    per_class = max(1, int(max_subsets ** (1.0 / len(kinds))))
    pools = [list(islice(combinations(by_level[s], k), per_class)) for s, k in kinds]
    for picked in islice(iproduct(*pools), max_subsets):
        pool = {s: list(c) for (s, _), c in zip(kinds, picked)}
        cols = [pool[s].pop(0) for s in levels]
        pattern = gwlp(array.codes[:, cols], levels)
        key = tuple(np.round(pattern[1:], 9))
        if best is None or key < best[0]:
            best = (key, cols, pattern)
    return None if best is None else (best[1], best[2])
