"""A polar as sailors and their routing tools read it: the files and the certificate table.

- ``.pol`` for OpenCPN (weather_routing plugin) and qtVlm: a TWA x TWS table, tab-separated,
  first row ``TWA\\TWS`` and the wind speeds in knots, then one row per TWA with boat speeds in
  knots. It opens with a TWS 0 column and a TWA 0 row of zeros, so that a router
  interpolates down to rest and into the no-go zone instead of extrapolating the first
  tested angle and wind (qtVlm reads no comment lines, so the file carries none).
- Expedition's text polar: a ``!`` comment line, then one line per TWS: the wind speed and
  (TWA, boat speed) pairs, opening with the pair ``0 0`` as ORC's exports do.
- A plain CSV, one row per point, with the flags of each (converged, extrapolated outside
  the tested box, at a bound of the hull table where the polar says so).
- The certificate-style table of a rating certificate (ORC's layout): beat angle and VMG,
  boat speeds at 52, 60, 75, 90, 110, 120, 135 and 150° of true wind angle, run VMG and gybe
  angle, one column per true wind speed.

A point that did not converge has no speed. The routing files cannot hold a hole, so there
it takes the value interpolated along TWA between its converged neighbours (linear, from 0 at
TWA 0); :func:`pol_text` says how many it filled. The CSV and the certificate keep them empty.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["pol_text", "expedition_text", "plain_csv", "certificate_table", "CERTIFICATE_TWA",
           "write_polar_file", "POLAR_FORMATS"]

#: The true wind angles of a rating certificate's boat-speed rows (ORC), degrees.
CERTIFICATE_TWA = (52.0, 60.0, 75.0, 90.0, 110.0, 120.0, 135.0, 150.0)


def _flag(polar: pd.DataFrame, column: str) -> pd.Series:
    if column in polar:
        return polar[column].fillna(False).astype(bool)
    return pd.Series(False, index=polar.index)


def _wide(polar: pd.DataFrame) -> tuple[pd.DataFrame, int]:
    """Boat speed (kn), TWA rows x TWS columns, with TWA 0 and TWS 0 at zero and the points
    that did not converge filled along TWA; and how many were filled."""
    p = polar.copy()
    p.loc[~p["converged"].astype(bool), "speed_kn"] = np.nan
    wide = p.pivot_table(index="twa_deg", columns="tws_kn", values="speed_kn",
                         aggfunc="first", dropna=False)
    wide = wide.reindex(index=sorted(set(wide.index) | {0.0}),
                        columns=sorted(set(wide.columns) | {0.0}))
    wide.loc[0.0, :] = 0.0
    wide.loc[:, 0.0] = 0.0
    holes = int(wide.isna().to_numpy().sum())
    if holes:
        angles = wide.index.to_numpy(float)
        for tws in wide.columns:
            col = wide[tws].to_numpy(float)
            ok = np.isfinite(col)
            wide[tws] = np.interp(angles, angles[ok], col[ok])
    return wide, holes


def pol_text(polar: pd.DataFrame) -> tuple[str, int]:
    r"""The ``.pol`` table for OpenCPN and qtVlm (see the module notes) and the number of
    points that did not converge and were filled by interpolation along TWA."""
    wide, holes = _wide(polar)
    lines = ["TWA\\TWS\t" + "\t".join(f"{t:g}" for t in wide.columns)]
    for twa, row in wide.iterrows():
        lines.append(f"{twa:g}\t" + "\t".join(f"{v:.2f}" for v in row))
    return "\n".join(lines) + "\n", holes


def expedition_text(polar: pd.DataFrame, name: str = "") -> str:
    """Expedition's text polar: one line per TWS, the wind speed and (TWA, speed) pairs of
    the converged points, opening with ``0 0``."""
    lines = ["!Expedition polar" + (f" - {name}" if name else "")
             + " (carene VPP: TWS kn, then TWA deg and boat speed kn pairs)"]
    ok = polar[polar["converged"].astype(bool)]
    for tws, g in ok.groupby("tws_kn"):
        g = g.sort_values("twa_deg")
        pairs = ["0\t0"] + [f"{a:g}\t{v:.2f}" for a, v in zip(g["twa_deg"], g["speed_kn"])
                            if a > 0]
        lines.append(f"{tws:g}\t" + "\t".join(pairs))
    return "\n".join(lines) + "\n"


#: A polar's columns that are a point's solution: empty where it did not converge.
SOLUTION_COLUMNS = ("speed_kn", "heel_deg", "leeway_deg", "rudder_deg", "reef", "flat", "crew",
                    "trim_deg", "awa_deg", "aws_kn", "vmg_kn")


def unsolved_blank(polar: pd.DataFrame) -> pd.DataFrame:
    """The polar with the points that did not converge kept (their status and balance
    residual) but their solution empty: the solver's last iterate is no boat state (-16.5
    kn at 40 kn TWA 30, a flat of 1.98), and the CSV held it."""
    bad = ~polar["converged"].astype(bool)
    if not bad.any():
        return polar
    out = polar.copy()
    for c in SOLUTION_COLUMNS:
        if c in out:
            out[c] = out[c].astype(float)
            out.loc[bad, c] = np.nan
    return out


def plain_csv(polar: pd.DataFrame) -> str:
    """One row per point: TWS, TWA, boat speed and VMG (kn), heel and leeway (deg), and the
    point's flags; a point that did not converge keeps no speed."""
    cols = ["tws_kn", "twa_deg", "speed_kn", "vmg_kn", "heel_deg", "leeway_deg"]
    out = unsolved_blank(polar)[[c for c in cols if c in polar]].copy()
    for c in out.columns[2:]:
        out[c] = out[c].astype(float)
    out["converged"] = polar["converged"].astype(bool)
    out["extrapolated"] = _flag(polar, "outside_tested_box")
    out["at_table_bound"] = _flag(polar, "at_table_bound")
    if "sails" in polar:
        out["sails"] = polar["sails"]
    return out.to_csv(index=False, float_format="%.4g", lineterminator="\n")


def _along_twa(g: pd.DataFrame, twa: float):
    """Speed (kn) at ``twa`` interpolated between the converged points of one TWS, and
    whether a point used is extrapolated or at a bound (None where ``twa`` is off the
    converged range)."""
    a = g["twa_deg"].to_numpy(float)
    if len(a) == 0 or twa < a[0] - 1e-9 or twa > a[-1] + 1e-9:
        return None, ""
    j = int(np.clip(np.searchsorted(a, twa), 0, len(a) - 1))
    used = g.iloc[sorted({max(j - 1, 0), j})] if not np.isclose(a[j], twa) else g.iloc[[j]]
    mark = ("*" if _flag(used, "outside_tested_box").any() else "") + \
        ("†" if _flag(used, "at_table_bound").any() else "")
    return float(np.interp(twa, a, g["speed_kn"].to_numpy(float))), mark


def certificate_table(polar: pd.DataFrame, best: pd.DataFrame | None = None):
    """The certificate-style table: ``(values, marks)``, two DataFrames with the rows
    ``beat angle (deg)``, ``beat VMG (kn)``, the boat speeds (kn) at :data:`CERTIFICATE_TWA`,
    ``run VMG (kn)`` and ``gybe angle (deg)``, one column per TWS (kn).

    ``marks`` holds ``*`` where a value rests on an extrapolated point (outside the tested
    box) and ``†`` where it rests on a point at a bound of the hull table; a value the
    converged points do not reach is NaN. ``best``: the best VMG table (default
    :func:`carene.sim.vpp.best_vmg` of the polar).
    """
    if best is None:
        from carene.sim.vpp import best_vmg

        best = best_vmg(polar)
    ok = polar[polar["converged"].astype(bool)].sort_values("twa_deg")
    rows = (["beat angle (deg)", "beat VMG (kn)"] + [f"{a:g}°" for a in CERTIFICATE_TWA]
            + ["run VMG (kn)", "gybe angle (deg)"])
    tws_all = sorted(polar["tws_kn"].unique())
    values = pd.DataFrame(np.nan, index=rows, columns=tws_all)
    marks = pd.DataFrame("", index=rows, columns=tws_all)
    by = {t: g for t, g in ok.groupby("tws_kn")}
    bests = best.set_index("tws_kn") if len(best) else best
    for tws in tws_all:
        g = by.get(tws, ok.iloc[0:0])
        for a, r in zip(CERTIFICATE_TWA, rows[2:-2]):
            v, m = _along_twa(g, a)
            if v is not None:
                values.loc[r, tws], marks.loc[r, tws] = v, m
        if tws not in getattr(bests, "index", []):
            continue
        b = bests.loc[tws]
        for kind, angle_row, vmg_row in (("upwind", "beat angle (deg)", "beat VMG (kn)"),
                                         ("downwind", "gybe angle (deg)", "run VMG (kn)")):
            values.loc[angle_row, tws] = b[f"{kind}_twa_deg"]
            values.loc[vmg_row, tws] = b[f"{kind}_vmg_kn"]
            if f"{kind}_outside_tested_box" in b.index:
                # the best VMG's own flags: a solved angle lies between the grid's, where no
                # polar row is (its stars were lost)
                out, bound = (bool(b[f"{kind}_{f}"]) for f in ("outside_tested_box",
                                                               "at_table_bound"))
            else:                       # a best VMG table of an older carene: the grid's row
                at = g[np.isclose(g["twa_deg"], b[f"{kind}_twa_deg"])]
                out = _flag(at, "outside_tested_box").any()
                bound = _flag(at, "at_table_bound").any()
            m = ("*" if out else "") + ("†" if bound else "")
            marks.loc[angle_row, tws] = marks.loc[vmg_row, tws] = m
    values.columns.name = marks.columns.name = "TWS (kn)"
    return values, marks


#: File suffix -> (format name, writer) for :func:`write_polar_file`.
POLAR_FORMATS = {".pol": "OpenCPN / qtVlm", ".txt": "Expedition", ".csv": "plain CSV"}


def write_polar_file(polar: pd.DataFrame, suffix: str, name: str = "") -> tuple[str, int]:
    """The text of a polar file in the format its suffix names (:data:`POLAR_FORMATS`) and
    the number of points filled by interpolation (``.pol`` only). Raises ValueError for a
    suffix it does not know."""
    s = suffix.lower()
    if s == ".pol":
        return pol_text(polar)
    if s == ".txt":
        return expedition_text(polar, name), 0
    if s == ".csv":
        return plain_csv(polar), 0
    raise ValueError(f"a polar file ends in {', '.join(POLAR_FORMATS)} "
                     f"({', '.join(POLAR_FORMATS.values())}), got {suffix!r}")
