"""A fitted hull: the effects models of every force and moment, their error tables, a file.

The error table is the reference paper's (Roncin, sec. 4.6.3): for each order of the model,
the mean absolute relative error and the standard deviation of the relative error over the
runs, here with the absolute error beside the dynamometer's stated precision, a normalisation
by the response's range for responses that pass through zero (odd ones, and any that change
sign, where a relative error means nothing), and the same figures cross-validated by k-fold over configurations (repeats
of a configuration stay in one fold), since an order-3 model on 128 runs can flatter itself.

The hull file is JSON (schema ``carene.fitted_hull``, version 1): factors and their levels,
the tables, units, scale, the source data's SHA-256 and carene's version, and (optional key
``upright_curve``) the upright resistance curve measured on a finer speed grid than the
plan's (:func:`upright_curve`). It loads back to
the same predictions, and exports to a CasADi function of (speed, heel, trim, leeway,
displacement) built from CasADi interpolants on the same grid — what the VPP and the
simulator consume.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from carene.doe.factors import CAMPAIGN_FACTORS, Factor
from carene.doe.schedule import in_block
from .checks import unflagged
from .effects import EffectsFit, fit_effects

__all__ = ["ErrorTable", "error_table", "FittedHull", "SCHEMA", "SCHEMA_VERSION",
           "upright_curve"]

SCHEMA = "carene.fitted_hull"
SCHEMA_VERSION = 1


@dataclass(frozen=True)
class ErrorTable:
    """The error table of one response: rows are statistics, columns the model orders."""

    response: str
    normalisation: str          # "relative" or "range"
    range_: float
    precision: float | None
    in_sample: pd.DataFrame
    cross_validated: pd.DataFrame
    folds: int
    saturated: tuple[bool, ...]

    @property
    def best_order(self) -> int:
        """The order whose cross-validated mean error is smallest: the one to trust."""
        row = self.cross_validated.iloc[0].to_numpy()
        return int(np.argmin(row)) + 1

    def to_dict(self) -> dict:
        return {"response": self.response, "best_order": self.best_order, "normalisation": self.normalisation,
                "range": self.range_, "precision": self.precision, "folds": self.folds,
                "saturated": list(self.saturated),
                "in_sample": self.in_sample.to_dict(), "cross_validated": self.cross_validated.to_dict()}


def _stats(y, pred, norm: str, rng: float) -> dict:
    e = pred - y
    if norm == "relative":
        rel = e / np.abs(y)
    else:
        rel = e / rng
    return {"mean |rel. error| %": 100 * float(np.mean(np.abs(rel))),
            "std rel. error %": 100 * float(np.std(rel)),
            "mean |error|": float(np.mean(np.abs(e))),
            "std error": float(np.std(e))}


def _folds(groups: np.ndarray, k: int, seed: int) -> np.ndarray:
    """Fold number of each run; all runs of a configuration share a fold."""
    uniq = np.unique(groups)
    rng = np.random.default_rng(seed)
    fold_of = dict(zip(rng.permutation(uniq), np.arange(len(uniq)) % k))
    return np.array([fold_of[g] for g in groups])


def error_table(factors, x, y, order: int, symmetry: str, groups=None, folds: int = 10,
                seed: int = 0, precision: float | None = None, response: str = "response",
                method: str = "auto", order3_degree: int | None = None) -> ErrorTable:
    """The paper's error table for orders 1..``order``, in sample and cross-validated
    (``order3_degree``: the smooth order-3 tables of :func:`fit_effects`)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    groups = np.arange(len(y)) if groups is None else np.asarray(groups)
    # Relative to the response where it keeps one sign; relative to its range where it passes
    # through zero (odd responses, and even ones such as a pitch moment that change sign).
    norm = "range" if symmetry == "odd" or (y.min() < 0 < y.max()) else "relative"
    rng = float(np.ptp(y)) or 1.0
    fold = _folds(groups, min(folds, len(np.unique(groups))), seed)
    ins, cvs, sat = {}, {}, []
    for o in range(1, order + 1):
        m = fit_effects(factors, x, y, o, symmetry, method if o == order else "auto",
                        order3_degree=order3_degree)
        ins[o] = _stats(y, m.fitted, norm, rng)
        sat.append(m.saturated)
        pred = np.empty_like(y)
        for f in np.unique(fold):
            test = fold == f
            mf = fit_effects(factors, x[~test], y[~test], o, symmetry, "auto",
                             order3_degree=order3_degree)
            pred[test] = mf.predict(x[test])
        cvs[o] = _stats(y, pred, norm, rng)
    label = {1: "main effects", 2: "+ order 2", 3: "+ order 3"}
    to_frame = lambda d: pd.DataFrame({label[o]: v for o, v in d.items()})
    return ErrorTable(response, norm, rng, precision, to_frame(ins), to_frame(cvs),
                      int(len(np.unique(fold))), tuple(sat))


def _factor_json(f: Factor) -> dict:
    return {"name": f.name, "column": f.column, "unit": f.unit, "levels": list(f.levels)}


def _factor_from(d: dict) -> Factor:
    return Factor(d["name"], tuple(d["levels"]), d.get("unit", ""), d.get("column", d["name"]))


@dataclass
class FittedHull:
    """The fitted effects models of a hull's responses.

    Attributes
    ----------
    models : dict
        Response column -> EffectsFit.
    scale : {"ship", "model"}
    lambda_ : float
    units : dict
        Response column -> unit.
    source : dict
        ``{"file": ..., "sha256": ...}`` of the data fitted.
    error_tables : dict
        Response column -> ErrorTable (as plain data once loaded).
    upright_curve : dict or None
        The upright resistance curve at this scale (:func:`upright_curve`), or None.
    """

    models: dict
    scale: str
    lambda_: float
    units: dict = field(default_factory=dict)
    source: dict = field(default_factory=dict)
    error_tables: dict = field(default_factory=dict)
    carene_version: str = ""
    upright_curve: dict | None = None

    # ------------------------------------------------------------------ prediction
    def predict(self, x, responses=None) -> pd.DataFrame:
        """Every response at points given by factor columns (mapping or DataFrame)."""
        responses = responses or list(self.models)
        return pd.DataFrame({r: self.models[r].predict(x) for r in responses})

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        responses = {}
        for name, m in self.models.items():
            responses[name] = {
                "unit": self.units.get(name, ""), "symmetry": m.symmetry, "order": m.order,
                "method": m.method, "mean": m.mean, "n_runs": m.n_runs,
                "n_parameters": m.n_parameters, "rank": m.rank, "aliased": list(m.aliased),
                "order3_degree": m.order3_degree,
                "factors": [_factor_json(f) for f in m.factors],
                "tables": [{"term": [m.factors[i].name for i in t], "values": tab.tolist()}
                           for t, tab in m.tables.items()],
            }
            et = self.error_tables.get(name)
            if et is not None:
                responses[name]["error_table"] = et.to_dict() if isinstance(et, ErrorTable) else et
        out = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION,
               "carene_version": self.carene_version, "scale": self.scale,
               "lambda": self.lambda_, "source": self.source, "responses": responses}
        if self.upright_curve is not None:
            out["upright_curve"] = self.upright_curve
        return out

    def dumps(self) -> str:
        return json.dumps(self.to_dict(), indent=1, sort_keys=False)

    @classmethod
    def from_dict(cls, d: dict) -> "FittedHull":
        if d.get("schema") != SCHEMA:
            raise ValueError(f"not a carene fitted hull (schema {d.get('schema')!r})")
        if d.get("schema_version") != SCHEMA_VERSION:
            raise ValueError(f"fitted hull schema version {d.get('schema_version')!r}; this "
                             f"carene reads version {SCHEMA_VERSION}")
        models, units, tables = {}, {}, {}
        for name, r in d["responses"].items():
            factors = tuple(_factor_from(f) for f in r["factors"])
            names = [f.name for f in factors]
            tabs = {tuple(names.index(n) for n in t["term"]): np.asarray(t["values"], float)
                    for t in r["tables"]}
            models[name] = EffectsFit(factors, name, r["order"], r["symmetry"], float(r["mean"]),
                                      tabs, r["method"], list(r["aliased"]), r["n_runs"],
                                      r["n_parameters"], r["rank"], np.zeros(0), np.zeros(0),
                                      order3_degree=r.get("order3_degree"))
            units[name] = r.get("unit", "")
            if "error_table" in r:
                tables[name] = r["error_table"]
        curve = d.get("upright_curve")
        if curve is not None:
            _check_curve(curve)
        return cls(models, d["scale"], float(d["lambda"]), units, d.get("source", {}), tables,
                   d.get("carene_version", ""), curve)

    @classmethod
    def loads(cls, text: str) -> "FittedHull":
        return cls.from_dict(json.loads(text))

    # ------------------------------------------------------------------ CasADi
    def to_casadi(self, responses=None, method: str = "linear", name: str = "hull"):
        """A CasADi function ``(speed, heel, trim, leeway, displacement) -> responses``.

        Inputs in the factors' units (m/s, deg, deg, deg, kg) at this hull's scale; each is
        clamped to the tested box as :meth:`EffectsFit.predict` does. ``method="linear"``
        equals the numpy prediction; ``"bspline"`` is a smooth alternative for optimisers.
        """
        import casadi as ca  # lazy: only the VPP and the simulator need it

        if method not in ("linear", "bspline"):
            raise ValueError(f"method must be 'linear' or 'bspline', got {method!r}")
        responses = responses or list(self.models)
        syms = [ca.MX.sym(n) for n, _, _ in CAMPAIGN_FACTORS]
        by_name = {n: s for (n, _, _), s in zip(CAMPAIGN_FACTORS, syms)}
        outs = []
        for r in responses:
            m = self.models[r]
            axes = [list(map(float, f.levels)) for f in m.factors]
            values = m.grid().ravel(order="F")
            opts = {}
            if method == "bspline":
                # Cubic along axes of four levels or more; an axis of two or three is linear.
                opts = {"degree": [3 if len(a) >= 4 else 1 for a in axes]}
            interp = ca.interpolant(f"{name}_{r}", method, axes, values, opts)
            args = [ca.fmin(ca.fmax(by_name[f.name], f.levels[0]), f.levels[-1]) for f in m.factors]
            outs.append(interp(ca.vertcat(*args)))
        return ca.Function(name, syms, [ca.vertcat(*outs)],
                           [n for n, _, _ in CAMPAIGN_FACTORS], ["responses"])


def _check_curve(curve) -> None:
    """A hull file's ``upright_curve``: what the VPP reads from it, or ValueError."""
    def numbers(x):
        return isinstance(x, list) and all(isinstance(v, (int, float)) for v in x)

    speeds, ct = (curve.get(k) if isinstance(curve, dict) else None for k in ("speed_mps", "ct"))
    if not (numbers(speeds) and numbers(ct) and len(speeds) == len(ct) >= 2):
        raise ValueError("upright_curve must hold lists speed_mps and ct of numbers, of one "
                         "length (two points at least)")
    if not all(0 < a < b for a, b in zip(speeds, speeds[1:])):
        raise ValueError("upright_curve.speed_mps must be positive and increasing")
    for key in ("trim_deg", "displacement_kg"):
        if not isinstance(curve.get(key), (int, float)):
            raise ValueError(f"upright_curve lacks {key} (a number)")


def upright_curve(frame: pd.DataFrame, scale: str = "ship") -> dict | None:
    """The upright resistance curve of a reduced table: its unflagged ``upright curve`` runs.

    A campaign's ``[upright_curve]`` block tows the hull upright on a finer speed grid than the
    plan's speed levels. The effects tables are interpolated between their levels, and the
    wave resistance has humps and hollows there (on the default campaign CT, interpolated
    linearly between levels 0.047 in Fn apart, misses the truth by up to 3 % near Fn 0.31);
    the curve keeps their shape for the VPP (:func:`carene.sim.vpp.tabulate_fitted`).

    Returns ``{"speed_mps", "ct", "trim_deg", "displacement_kg", "runs"}`` at ``scale``
    (``ct`` is ``ct_ship`` or ``ct_model``; repeated speeds averaged), or None when the table
    has fewer than four such runs or lacks the columns.
    """
    suffix = "_ship" if scale == "ship" else ""
    ct_col = "ct_ship" if scale == "ship" else "ct_model"
    need = {"change", "flag", "speed_mps" + suffix, ct_col}
    if not need <= set(frame.columns):
        return None
    use = in_block(frame["change"], "upright curve") & unflagged(frame)
    if use.sum() < 4:
        return None
    runs = frame[use]
    speed = pd.to_numeric(runs["speed_mps" + suffix]).round(9)
    g = pd.to_numeric(runs[ct_col]).groupby(speed).mean()
    disp_col = "displacement_kg" + suffix if "displacement_kg" + suffix in frame.columns \
        else "displacement_kg"
    return {"speed_mps": [float(v) for v in g.index], "ct": [float(v) for v in g.to_numpy()],
            "trim_deg": float(pd.to_numeric(runs["trim_deg"]).iloc[0]),
            "displacement_kg": float(pd.to_numeric(runs[disp_col]).mean()),
            "runs": int(use.sum())}
