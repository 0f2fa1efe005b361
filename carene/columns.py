"""Tables as columns (an ordered mapping of names to numpy arrays), without pandas.

pandas takes 0.19 s to import, a fifth of ``carene simulate race``, whose tables are small
and simple (two tracks of a thousand rows; coefficient tables of a few dozen numbers). Two
things here, each the same as pandas' own, so that what a command writes does not depend on
which path made it (``tests/test_columns.py`` checks both against pandas):

- :func:`read_data_columns`: an embedded coefficient table (``carene.data``, plain numeric
  CSV with a header row) as columns, as ``pandas.read_csv`` reads it: a column of numbers
  as float64, any other as strings;
- :func:`columns_csv`: columns as the CSV carene writes (:func:`carene.outputs.to_csv`,
  i.e. ``DataFrame.to_csv(index=False, float_format="%.6g")``), byte for byte: floats to six
  significant digits (``%.6g``; NaN empty), booleans ``True``/``False``, integers and
  strings as they are, quoted as Python's ``csv`` module quotes (what pandas writes with).
"""

from __future__ import annotations

import csv
import io
from functools import lru_cache

import numpy as np

__all__ = ["read_data_columns", "columns_csv"]


@lru_cache(maxsize=None)
def _read(name: str) -> tuple:
    from carene.data import read_text

    rows = list(csv.reader(io.StringIO(read_text(name))))
    header, body = rows[0], [r for r in rows[1:] if r]
    out = []
    for i, col in enumerate(header):
        cells = [r[i] for r in body]
        try:
            values = np.array([float(c) for c in cells], dtype=float)
        except ValueError:
            values = np.array(cells, dtype=object)
        values.flags.writeable = False        # shared by every caller (cached)
        out.append((col, values))
    return tuple(out)


def read_data_columns(name: str) -> dict:
    """The embedded table ``name`` (``carene.data``) as ``{column: array}`` in the file's
    order: float64 where every cell is a number, else an object array of strings. The
    arrays are read once per process and read-only."""
    return dict(_read(name))


#: What makes the csv module quote a cell (QUOTE_MINIMAL, "," and '"', the line ends).
_QUOTED = (",", '"', "\n", "\r")


def _cells(values) -> tuple[list, bool]:
    """One column's cells as ``DataFrame.to_csv(float_format="%.6g")`` writes them, as
    strings, and whether they hold none the csv module would quote."""
    a = np.asarray(values)
    if a.dtype.kind in "Mm":
        # dates and durations: pandas writes them its own way (ISO dates, "0 days ..."),
        # which carene's tables never hold; refused rather than written otherwise
        raise TypeError(f"columns_csv writes numbers, booleans and strings, not {a.dtype}")
    if a.dtype.kind == "f":
        return ["" if v != v else "%.6g" % v for v in a.tolist()], True
    if a.dtype.kind == "O":
        # pandas writes a missing value (None, NaN) of an object column as na_rep ""; the
        # csv module writes str() of anything else
        # (pandas' NA too: ``v != v`` is not a bool for it, and ``str`` of it is "<NA>")
        cells = ["" if v is None or (isinstance(v, float) and v != v)
                 or type(v).__name__ == "NAType" else str(v) for v in a.tolist()]
    else:
        cells = [str(v) for v in a.tolist()]      # bool, int, str
    return cells, not any(q in c for c in set(cells) for q in _QUOTED)


def columns_csv(columns, exact=()) -> str:
    """``columns`` (``{name: array}``, all of one length; a scalar is repeated) as the CSV
    carene writes (:func:`carene.outputs.to_csv` of the DataFrame of these columns), the
    columns named in ``exact`` written in full (``%.15g``) instead of six digits."""
    n = max((np.size(v) for v in columns.values() if np.ndim(v)), default=1)
    cols, plain = [], len(columns) > 1
    for name, v in columns.items():
        if np.ndim(v) == 0:
            v = np.full(n, v, dtype=object if isinstance(v, str) else None)
        if name in exact:
            cols.append([f"{x:.15g}" for x in np.asarray(v, float).tolist()])
        else:
            cells, unquoted = _cells(v)
            cols.append(cells)
            plain = plain and unquoted
    header = [str(c) for c in columns]
    if plain and not any(q in c for c in header for q in _QUOTED):
        # nothing to quote (and no row of one empty cell): the csv module's lines, joined
        return ",".join(header) + "\n" + "".join(",".join(row) + "\n" for row in zip(*cols))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n", delimiter=",", quoting=csv.QUOTE_MINIMAL,
                   doublequote=True, escapechar=None, quotechar='"')
    w.writerow(list(columns))
    w.writerows(zip(*cols))
    return buf.getvalue()
