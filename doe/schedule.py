"""The run sheet: the plan's configurations in an order a tank crew can follow, with times.

Slow changes are made rare: ballast (displacement) changes fewest, then attitude (heel, trim,
leeway) changes, with the speeds swept within one attitude. Attitudes within a ballast block
follow a serpentine (boustrophedon) order so that consecutive attitudes differ in as few
angles as possible. An optional seeded randomisation shuffles attitudes within a ballast block
and speeds within an attitude, never across the slow changes. A reference run, the same
configuration for a given ballast, opens and closes each day to watch for drift.

Time model of one run (the carriage accelerates at a, runs the measuring length at speed V,
decelerates, returns, and the water settles)::

    t_run = 2 V / a + (L - V^2 / a) / V + L / V_return + t_settle

where ``L - V^2/a`` is the tank left after acceleration and deceleration (at least the
measuring length). Change times are added before a run that changes speed, attitude or ballast.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from .campaign import Tank

if TYPE_CHECKING:   # a run sheet is read (carene fit) without the planner's modules
    from .planner import Plan

__all__ = ["RunSheet", "order_configurations", "run_time_s", "schedule", "RUN_SHEET_COLUMNS",
           "RUDDER_COLUMN", "BLOCK_COLUMN", "BLOCKS", "sheet_columns", "validate_run_sheet",
           "check_blocks", "EXTRA_BLOCKS", "outside_plan", "in_block", "block_of"]

#: The column of a run's block (:data:`BLOCKS`): what the run is for, beside ``change``,
#: which says what the crew changed before it.
BLOCK_COLUMN = "block"
#: The blocks of a run sheet: the plan's configurations, the reference runs that open and
#: close each day (a configuration of the plan, repeated), and the upright runs outside the
#: plan (:data:`EXTRA_BLOCKS`).
BLOCKS = ("plan", "reference", "prohaska", "upright curve")

RUN_SHEET_COLUMNS = ["run", "config", "speed_mps", "heel_deg", "trim_deg", "leeway_deg",
                     "displacement_kg", BLOCK_COLUMN, "change", "start_h", "day"]
_ATTITUDE = ["heel_deg", "trim_deg", "leeway_deg"]
#: The rudder angle's column: in a run sheet only when the campaign names the rudder; a
#: rudder change counts as an attitude change (the model is re-set on the carriage).
RUDDER_COLUMN = "rudder_deg"


def _attitude(frame: pd.DataFrame) -> list[str]:
    return _ATTITUDE + ([RUDDER_COLUMN] if RUDDER_COLUMN in frame.columns else [])


def sheet_columns(frame: pd.DataFrame) -> list[str]:
    """The run-sheet columns of ``frame``: :data:`RUN_SHEET_COLUMNS`, with ``rudder_deg``
    after ``displacement_kg`` when the frame has it."""
    cols = list(RUN_SHEET_COLUMNS)
    if RUDDER_COLUMN in frame.columns:
        cols.insert(cols.index("displacement_kg") + 1, RUDDER_COLUMN)
    return cols

#: The blocks of upright runs added outside the plan.
EXTRA_BLOCKS = ("prohaska", "upright curve")


def block_of(runs) -> np.ndarray:
    """Each run's block (:data:`BLOCKS`), as strings.

    ``runs`` is a run sheet or a measurement or reduced table (a DataFrame): its ``block``
    column where it has one. Files written before the run sheet had that column say the
    block only in the human-readable ``change`` text (``reference (set-up)``, ``prohaska
    (speed)``, ``upright curve (speed)``); for those, and for ``runs`` given as the
    ``change`` cells themselves, the block is parsed from that text, anything else being
    the plan; so it is for a run whose block cell is empty (an old file's runs joined to a
    new one's). A frame with neither column is all plan (a tank's own file).
    """
    if isinstance(runs, pd.DataFrame):
        change = runs["change"] if "change" in runs.columns else pd.Series([""] * len(runs))
        if BLOCK_COLUMN not in runs.columns:
            return _parse_change(change)
        cells = runs[BLOCK_COLUMN]
        empty = (cells.isna() | (cells.astype(str).str.strip() == "")).to_numpy()
        out = cells.astype(str).to_numpy(dtype=object)
        if empty.any():
            out[empty] = _parse_change(change[empty])
        return out
    return _parse_change(runs)


def _parse_change(change) -> np.ndarray:
    """The block of each ``change`` cell, as the scheduler wrote it before the block had its
    column: the text's first words (``reference (set-up)``, ``prohaska (speed)``)."""
    change = pd.Series(change, dtype=object).fillna("").astype(str)
    out = np.full(len(change), "plan", dtype=object)
    for block in ("reference",) + EXTRA_BLOCKS:
        out[change.str.startswith(block).to_numpy()] = block
    return out


def outside_plan(runs) -> np.ndarray:
    """Mask of the runs outside the plan (Prohaska and upright-curve blocks), by
    :func:`block_of` (``runs``: a table, or its ``change`` cells); they stand outside the
    plan's levels and its fit."""
    return np.isin(block_of(runs), EXTRA_BLOCKS)


def in_block(runs, block: str) -> np.ndarray:
    """Mask of the runs of one block (:data:`BLOCKS`), by :func:`block_of`: the ``block``
    column of ``runs`` (a table), or, for files written before it and for ``runs`` given
    as the ``change`` cells, the block parsed from the ``change`` text."""
    if block not in BLOCKS:
        raise ValueError(f"no block {block!r}; the blocks are {', '.join(BLOCKS)}")
    return block_of(runs) == block


def check_blocks(frame: pd.DataFrame, source: str = "<run sheet>",
                 shown_as: str = BLOCK_COLUMN) -> None:
    """Each cell of ``frame``'s ``block`` column (where it has one) is one of
    :data:`BLOCKS` or empty (read from ``change``: :func:`block_of`), else
    :class:`InputError` at its line (header = line 1), naming the column ``shown_as`` (a
    tank's file calls it its own way)."""
    from .errors import InputError

    if BLOCK_COLUMN not in frame.columns:
        return
    cells = frame[BLOCK_COLUMN]
    empty = cells.isna() | (cells.astype(str).str.strip() == "")
    bad = np.flatnonzero(~(cells.isin(BLOCKS) | empty).to_numpy())
    if bad.size:
        raw = cells.iloc[bad[0]]
        # The cell as the file has it (not numpy's repr: np.float64(1.5)).
        shown = repr(raw.item() if hasattr(raw, "item") else raw)
        raise InputError(f"{shown_as} = {shown} is not a block; expected one of "
                         f"{', '.join(BLOCKS)}", source, int(bad[0]) + 2)


def run_time_s(speed_mps, tank: Tank):
    """Carriage time of one run at ``speed_mps``, settling included (s)."""
    v = np.asarray(speed_mps, dtype=float)
    steady = tank.length_m - v**2 / tank.carriage_acceleration_mps2
    return (2 * v / tank.carriage_acceleration_mps2 + steady / v
            + tank.length_m / tank.return_speed_mps + tank.settling_time_s)


def _serpentine(keys: np.ndarray) -> np.ndarray:
    """Row order of integer keys as a reflected (Gray-code) sweep: each inner key runs up or
    down by the parity of its enclosing prefix's rank in the sweep so far, so consecutive rows
    of a full grid differ in one key (the order a crew walks heel, trim and leeway)."""
    signed = keys.copy()
    for col in range(1, keys.shape[1]):
        order = np.lexsort(signed[:, :col].T[::-1])
        prefix = signed[order, :col]
        rank_sorted = np.cumsum(np.r_[True, np.any(prefix[1:] != prefix[:-1], axis=1)]) - 1
        rank = np.empty(len(keys), dtype=np.int64)
        rank[order] = rank_sorted
        signed[:, col] = np.where(rank % 2 == 1, -keys[:, col], keys[:, col])
    return np.lexsort(signed.T[::-1])


def order_configurations(frame: pd.DataFrame, randomise: bool = False, seed: int = 0,
                         first_ballast: float | None = None) -> np.ndarray:
    """Row order of the configurations: ballast blocks, attitudes within, speeds within those.

    ``first_ballast`` puts that displacement's block first (where the sheet already is).
    """
    rng = np.random.default_rng(seed)
    disp = frame["displacement_kg"].to_numpy()
    out = []
    blocks = list(np.unique(disp))
    if first_ballast is not None and first_ballast in blocks:
        blocks.remove(first_ballast)
        blocks.insert(0, first_ballast)
    for d in blocks:
        block = np.flatnonzero(disp == d)
        att = frame.iloc[block][_attitude(frame)].to_numpy()
        uniq, inv = np.unique(att, axis=0, return_inverse=True)
        inv = inv.ravel()
        codes = np.stack([np.unique(uniq[:, j], return_inverse=True)[1].ravel()
                          for j in range(uniq.shape[1])], axis=1)
        att_order = _serpentine(codes)
        if randomise:
            att_order = rng.permutation(att_order)
        for a in att_order:
            rows = block[inv == a]
            speeds = frame.iloc[rows]["speed_mps"].to_numpy()
            rows = rows[np.argsort(speeds, kind="stable")]
            if randomise:
                rows = rng.permutation(rows)
            out.extend(rows.tolist())
    return np.asarray(out, dtype=np.int64)


def _reference(frame: pd.DataFrame, rows: np.ndarray) -> int:
    """The reference configuration of a ballast block: least heel, least leeway, trim nearest
    zero, speed nearest the block's median."""
    sub = frame.iloc[rows]
    med = float(np.median(sub["speed_mps"]))
    key = np.lexsort((np.abs(sub["speed_mps"].to_numpy() - med),
                      np.abs(sub["trim_deg"].to_numpy()),
                      np.abs(sub["leeway_deg"].to_numpy()),
                      np.abs(sub["heel_deg"].to_numpy())))
    return int(rows[key[0]])


@dataclass(frozen=True)
class RunSheet:
    """A run sheet and its time estimate.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per carriage run, columns :data:`RUN_SHEET_COLUMNS` (``block``: the run's
        block, :data:`BLOCKS`).
    total_h : float
        Tank time, working hours.
    days : int
    random_total_h : float
        The same runs in a random order (seeded), for comparison.
    changes : dict
        Number of speed, attitude and ballast changes.
    """

    table: pd.DataFrame
    total_h: float
    days: int
    random_total_h: float
    changes: dict

    @property
    def saving_h(self) -> float:
        return self.random_total_h - self.total_h

    def summary(self) -> str:
        """Plain-text summary: runs, hours, days, changes."""
        c = self.changes
        return (f"run sheet: {len(self.table)} carriage runs, {self.total_h:.1f} h over "
                f"{self.days} days; " + ", ".join(f"{v} {k} changes" for k, v in c.items())
                + f"; {self.saving_h:.1f} h saved against a random order")

    def _repr_html_(self) -> str:
        import html

        return f"<pre>{html.escape(self.summary())}</pre>"


def _timeline(frame: pd.DataFrame, sequence: list[tuple[int, bool]], tank: Tank,
              references: dict | None):
    """Start time, day and change of each run of ``sequence`` ((config row, is_reference)).

    A day that would end with a run overflowing it starts the next day, opening (and the
    previous one closing) with the ballast block's reference run when ``references`` is given.
    """
    cols = ["speed_mps"] + _attitude(frame) + ["displacement_kg"]
    values = frame[cols].to_numpy()
    bal = len(cols) - 1                     # the displacement's column in ``values``
    day_s = tank.day_hours * 3600.0
    out = []
    state = None
    t_day, day, clock = 0.0, 1, 0.0
    counts = {"speed": 0, "attitude": 0, "ballast": 0}

    def cost(prev, row):
        if prev is None:
            return 0.0, "set-up"
        what, c = [], 0.0
        if values[row, bal] != values[prev, bal]:
            what.append("ballast")
            c += tank.ballast_change_s
        if np.any(values[row, 1:bal] != values[prev, 1:bal]):
            what.append("attitude")
            c += tank.attitude_change_s
        if values[row, 0] != values[prev, 0]:
            what.append("speed")
            c += tank.speed_change_s
        return c, "+".join(what) if what else "repeat"

    def emit(row, is_ref):
        nonlocal state, t_day, clock
        c, what = cost(state, row)
        for w in what.split("+"):
            if w in counts:
                counts[w] += 1
        clock += c
        t_day += c
        out.append((row, what if not is_ref else f"reference ({what})", clock / 3600.0, day,
                    is_ref))
        dt = float(run_time_s(values[row, 0], tank))
        clock += dt
        t_day += dt
        state = row

    i = 0
    opened = False
    while i < len(sequence):
        row, is_ref = sequence[i]
        ref = references.get(values[row, bal]) if references else None
        if references and not opened:
            emit(ref, True)
            opened = True
        c, _ = cost(state, row)
        dt = c + float(run_time_s(values[row, 0], tank))
        # The day closes with the reference of the ballast the model is in, which is not the
        # next run's when that run starts a new ballast block.
        close_ref = references.get(values[state, bal], ref) if references and state is not None else ref
        closing = float(run_time_s(values[close_ref, 0], tank)) + tank.attitude_change_s if close_ref is not None else 0.0
        if t_day > 0 and t_day + dt + closing > day_s and len(out) > 1:
            if close_ref is not None:
                emit(close_ref, True)
            day += 1
            t_day = 0.0
            opened = False
            continue
        emit(row, is_ref)
        i += 1
    if references and sequence:
        emit(references[values[sequence[-1][0], bal]], True)
    return out, clock / 3600.0, day, counts


def schedule(plan: Plan, tank: Tank, randomise: bool = False, seed: int = 0,
             reference_runs: bool = True, prohaska=None, upright_curve=None,
             held: dict | None = None) -> RunSheet:
    """Order a plan's configurations into a run sheet with start times and days.

    ``held`` (column -> value, :attr:`carene.doe.campaign.Campaign.held_columns`) fills the
    columns of the factors the plan does not vary: every run-sheet column is present whatever
    the campaign varies (``rudder_deg`` only when the plan varies or holds the rudder).

    ``prohaska`` and ``upright_curve`` (:class:`carene.doe.campaign.UprightRuns`) add blocks
    of upright runs outside the plan: the low-speed runs for the form factor, then the upright
    resistance curve, at the start in the first ballast, numbered after the plan's
    configurations, each in alternating speed order (a block's repeats pass over its speeds
    again, in reverse); their ``change`` reads ``prohaska (...)`` and ``upright curve (...)``
    (:data:`EXTRA_BLOCKS`), and so does their ``block`` (the daily reference runs':
    ``reference``; the plan's: ``plan``).
    """
    frame = pd.DataFrame(plan.values())
    for col, value in (held or {}).items():
        if col not in frame.columns:
            frame[col] = float(value)
    missing = [c for c in ["speed_mps"] + _ATTITUDE + ["displacement_kg"]
               if c not in frame.columns]
    if missing:
        raise ValueError(f"the plan neither varies nor holds {', '.join(missing)}: give their "
                         "held values")
    frame.insert(0, "config", np.arange(1, len(frame) + 1))
    n_plan = len(frame)
    first = None
    blocks = []                             # (label, first row, rows, repeats)
    for label, runs in zip(EXTRA_BLOCKS, (prohaska, upright_curve)):
        if runs is None:
            continue
        extra = pd.DataFrame({"speed_mps": list(runs.speeds_mps), "heel_deg": 0.0,
                              "trim_deg": runs.trim_deg, "leeway_deg": 0.0,
                              "displacement_kg": runs.displacement_kg})
        if RUDDER_COLUMN in frame.columns:
            extra[RUDDER_COLUMN] = 0.0      # upright resistance runs: rudder amidships
        start = len(frame)
        extra.insert(0, "config", np.arange(start + 1, start + len(extra) + 1))
        frame = pd.concat([frame, extra], ignore_index=True)
        blocks.append((label, start, len(extra), runs.repeats))
        first = runs.displacement_kg if first is None else first
    order = order_configurations(frame.iloc[:n_plan], randomise=randomise, seed=seed,
                                 first_ballast=first)
    # Each block in alternating order (slowest, fastest, second slowest, ...): speed changes
    # are set-points, and a zero that drifts linearly over the block then runs across the
    # speeds instead of along them, where it would tilt the Prohaska line.
    head = []
    for _, start, n, repeats in blocks:
        by_speed = start + np.argsort(frame["speed_mps"].to_numpy()[start:start + n],
                                      kind="stable")
        once = [by_speed[(k // 2) if k % 2 == 0 else n - 1 - k // 2] for k in range(n)]
        for r in range(repeats):
            head += once if r % 2 == 0 else once[::-1]
    order = np.r_[np.asarray(head, dtype=np.int64), order]
    label_of = np.full(len(frame), "", dtype=object)
    for label, start, n, _ in blocks:
        label_of[start:start + n] = label
    refs = None
    if reference_runs:
        disp = frame["displacement_kg"].to_numpy()[:n_plan]
        refs = {d: _reference(frame, np.flatnonzero(disp == d)) for d in np.unique(disp)}
        if first is not None and first not in refs:
            refs[first] = refs[min(refs, key=lambda d: abs(d - first))]
    timeline, total_h, days, counts = _timeline(frame, [(int(r), False) for r in order], tank, refs)
    rows = [r for r, *_ in timeline]
    table = frame.iloc[rows].reset_index(drop=True)
    table.insert(0, "run", np.arange(1, len(table) + 1))
    table[BLOCK_COLUMN] = ["reference" if ref else label_of[r] if r >= n_plan else "plan"
                           for r, _, _, _, ref in timeline]
    table["change"] = [f"{label_of[r]} ({w})" if r >= n_plan and not ref else w
                       for r, w, _, _, ref in timeline]
    table["start_h"] = np.round([t for _, _, t, _, _ in timeline], 4)
    table["day"] = [d for _, _, _, d, _ in timeline]
    table = table[sheet_columns(frame)]
    rng = np.random.default_rng(seed + 1)
    rand = np.r_[np.asarray(head, dtype=np.int64), rng.permutation(n_plan)]
    _, random_h, _, _ = _timeline(frame, [(int(r), False) for r in rand], tank, refs)
    return RunSheet(table, total_h, days, random_h, counts)


def validate_run_sheet(frame: pd.DataFrame, factors, source: str = "<run sheet>",
                       extra_columns=(), held: dict | None = None) -> pd.DataFrame:
    """Check a run sheet read from a file against the campaign's factors.

    Missing columns, missing or non-numeric values, and factor values that are not levels of
    the campaign are :class:`InputError` with the file and the line (header = line 1).
    ``held`` (column -> value) are the factors the campaign holds: a file without such a
    column gets it filled with the held value; a file with it must have that value in every
    run of the plan. A ``block`` cell must be one of :data:`BLOCKS`; a file written before
    the run sheet had that column gets it, before ``change``, from the ``change`` text
    (:func:`block_of`). Returns the frame with numeric factor columns.
    """
    from .errors import InputError

    held = dict(held or {})
    frame = frame.copy()
    for col, value in held.items():
        if col not in frame.columns:
            frame[col] = float(value)
    if BLOCK_COLUMN in frame.columns:
        check_blocks(frame, source)
        frame[BLOCK_COLUMN] = block_of(frame)       # empty cells from their change
    elif "change" in frame.columns:
        frame.insert(list(frame.columns).index("change"), BLOCK_COLUMN, block_of(frame))
    need = list(RUN_SHEET_COLUMNS) + [f.column for f in factors
                                      if f.column not in RUN_SHEET_COLUMNS] + list(extra_columns)
    missing = [c for c in need if c not in frame.columns]
    if missing:
        raise InputError(f"missing columns {', '.join(missing)}; expected {', '.join(need)}",
                         source)
    if len(frame) == 0:
        raise InputError("no runs", source)
    out = frame.copy()
    numeric = ["run", "config", "start_h", "day"] + [f.column for f in factors] + \
        list(held) + [c for c in extra_columns]
    for col in numeric:
        values = pd.to_numeric(out[col], errors="coerce")
        bad = np.flatnonzero(~np.isfinite(values.to_numpy(float)))
        if bad.size:
            raw = out[col].iloc[bad[0]]
            # The cell as the file has it (not numpy's repr: np.float64(nan)).
            shown = "empty or NaN" if isinstance(raw, float) and raw != raw else repr(
                raw.item() if hasattr(raw, "item") else raw)
            raise InputError(f"{col} is missing or not a number ({shown}); expected a number",
                             source, int(bad[0]) + 2)
        out[col] = values
    # Prohaska and upright-curve runs stand outside the plan's levels by design.
    in_plan = ~outside_plan(out)
    for f in factors:
        lv = np.asarray(f.levels)
        v = out[f.column].to_numpy(float)
        ok = np.isclose(v[:, None], lv[None, :], rtol=1e-9, atol=1e-9).any(axis=1) | ~in_plan
        bad = np.flatnonzero(~ok)
        if bad.size:
            raise InputError(f"{f.column} = {v[bad[0]]:g} is not a level of the campaign "
                             f"({', '.join(f'{x:g}' for x in lv)})", source, int(bad[0]) + 2)
    for col, value in held.items():
        v = out[col].to_numpy(float)
        bad = np.flatnonzero(~np.isclose(v, value, rtol=1e-9, atol=1e-9) & in_plan)
        if bad.size:
            raise InputError(f"{col} = {v[bad[0]]:g} but the campaign holds it at {value:g}",
                             source, int(bad[0]) + 2)
    if (out["displacement_kg"] <= 0).any():
        row = int(np.flatnonzero(out["displacement_kg"].to_numpy() <= 0)[0])
        raise InputError("displacement_kg must be positive", source, row + 2)
    if (out["speed_mps"] <= 0).any():
        row = int(np.flatnonzero(out["speed_mps"].to_numpy() <= 0)[0])
        raise InputError("speed_mps must be positive", source, row + 2)
    return out
