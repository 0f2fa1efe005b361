"""A fitted hull: the effects models of every force and moment, their error tables, a file.

The error table is the reference paper's (Roncin, sec. 4.6.3): for each order of the model,
the mean absolute relative error and the standard deviation of the relative error over the
runs, here with the absolute error beside the dynamometer's stated precision, a normalisation
by the response's range for responses that pass through zero (odd ones, and any that change
sign, where a relative error means nothing), and the same figures cross-validated by k-fold over configurations (repeats
of a configuration stay in one fold), since an order-3 model on 128 runs can flatter itself.

The hull file is JSON (schema ``carene.fitted_hull``, version 3): factors and their levels,
the tables, units, scale, the source data's SHA-256 and carene's version, the reduction's
physics as typed fields (:class:`HullPhysics`: form factor, LWL and the friction line's
length, friction line, lambda, waters, the tested box in every factor), the runs fitted with
each response's observed values and residuals by order (so that a loaded hull reports all it
reported before saving), and (optional key ``upright_curve``) the upright resistance curve
measured on a finer speed grid than the plan's (:func:`upright_curve`).

Its factor columns say the scale of their levels: a ship-scale file's speed and displacement
are ``speed_mps_ship`` and ``displacement_kg_ship`` (:data:`SHIP_COLUMNS`, the reduction's
own columns, so that a hull predicts straight from ``fullscale.csv``), a model-scale file's
``speed_mps`` and ``displacement_kg``; angles are the same at both scales. A consumer that
means "the hull's speed, whatever its scale" keys its points by factor name (``speed``).
Version-2 files (ship levels under the model's names ``speed_mps``/``displacement_kg``, and
one length, the friction length, as ``physics.lwl_m``) and version-1 files (their form factor
and friction length in the provenance) still load, as version 3 reads. It loads back to
the same predictions, and exports to a CasADi function of (speed, heel, trim, leeway,
displacement) built from CasADi interpolants on the same grid — what the VPP and the
simulator consume.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from carene.doe.factors import CAMPAIGN_FACTORS, Factor
from .effects import EffectsFit, fit_effects, fit_effects_many

__all__ = ["ErrorTable", "error_table", "error_tables", "FittedHull", "HullPhysics", "SCHEMA",
           "SCHEMA_VERSION", "SCHEMA_VERSIONS", "SHIP_COLUMNS", "upright_curve"]

SCHEMA = "carene.fitted_hull"
SCHEMA_VERSION = 3
#: The versions this carene reads.
SCHEMA_VERSIONS = (1, 2, 3)
#: A factor's column at ship scale where its levels change with the scale: the reduction's
#: own ship columns (``fullscale.csv``). Versions 1 and 2 kept the model's names.
SHIP_COLUMNS = {"speed_mps": "speed_mps_ship", "displacement_kg": "displacement_kg_ship"}
#: The key of the content's SHA-256 in a hull file (:func:`content_sha256`).
CHECKSUM_KEY = "content_sha256"
#: The largest share of a CT response's values at the runs that may be zero or negative
#: (an outlier) before the file is refused as of the wrong sign.
NEGATIVE_CT_SHARE = 0.1


class _Frame:
    """A dataclass field holding a DataFrame, set to one or to its columns (a dict of
    equal-length lists or arrays, what a hull file holds): the DataFrame is made from them
    when the field is first read. So a hull file loads without pandas (0.19 s to import),
    which ``carene simulate`` never needs; the field reads as the same DataFrame as ever."""

    def __init__(self, default=AttributeError):
        self.default = default

    def __set_name__(self, owner, name):
        self.key = "_" + name

    def __get__(self, obj, owner=None):
        if obj is None:        # the dataclass asks for the field's default
            if self.default is AttributeError:
                raise AttributeError(self.key[1:])
            return self.default
        value = obj.__dict__[self.key]
        if isinstance(value, dict):
            import pandas as pd

            value = obj.__dict__[self.key] = pd.DataFrame(value)
        return value

    def __set__(self, obj, value):
        obj.__dict__[self.key] = value


@dataclass(frozen=True)
class ErrorTable:
    """The error table of one response: rows are statistics, columns the model orders."""

    response: str
    normalisation: str          # "relative" or "range"
    range_: float
    precision: float | None
    in_sample: pd.DataFrame = _Frame()           # (set to its columns: made when read)
    cross_validated: pd.DataFrame = _Frame()
    folds: int
    saturated: tuple[bool, ...]

    @property
    def best_order(self) -> int:
        """The order whose cross-validated mean error is smallest: the one to trust."""
        row = self.cross_validated.iloc[0].to_numpy()
        return int(np.argmin(row)) + 1

    @classmethod
    def from_dict(cls, d: dict) -> "ErrorTable":
        """Back from :meth:`to_dict` (a hull file's ``error_table``)."""
        return cls(d.get("response", ""), d["normalisation"], float(d.get("range", 1.0)),
                   d.get("precision"), _columns(d["in_sample"]),
                   _columns(d["cross_validated"]), int(d["folds"]),
                   tuple(bool(v) for v in d.get("saturated", ())))

    def summary(self) -> str:
        """The table as plain text, in sample then cross-validated."""
        norm = "relative error" if self.normalisation == "relative" else \
            f"relative error, to the response's range ({self.range_:.4g})"
        lines = [f"{self.response}: {norm}; best order {self.best_order}"]
        for label, frame in (("in sample", self.in_sample),
                             (f"{self.folds}-fold CV", self.cross_validated)):
            lines.append(f"  {label}")
            lines.extend("    " + ln for ln in frame.to_string(float_format=lambda v: f"{v:.4g}")
                         .splitlines())
        return "\n".join(lines)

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


def _held_out(model, x, test, on_grid: dict) -> np.ndarray:
    """``model.predict(x[test])``. Where every run lies exactly on the model's levels (what
    a fit of a plan's runs has), that is the model's grid at the runs' codes, to the bit:
    each point's interpolation weights are exactly 1 at its own corner and 0 elsewhere,
    and adding zeros is exact. Those codes are found once per set of levels
    (``on_grid``: levels -> the runs' codes, or None where a run is off them); 140 calls of
    the interpolation were 0.03 s of `carene fit`."""
    key = model.factors
    if key not in on_grid:
        codes = np.stack([f.codes(x[:, i]) for i, f in enumerate(key)], axis=1)
        exact = all(np.array_equal(np.asarray(f.levels, float)[codes[:, i]], x[:, i])
                    for i, f in enumerate(key))
        on_grid[key] = codes if exact else None
    codes = on_grid[key]
    if codes is None:
        return model.predict(x[test])
    return model.grid()[tuple(codes[test].T)]


def error_table(factors, x, y, order: int, symmetry: str, groups=None, folds: int = 10,
                seed: int = 0, precision: float | None = None, response: str = "response",
                method: str = "auto", order3_degree: int | None = None) -> ErrorTable:
    """The paper's error table for orders 1..``order``, in sample and cross-validated
    (``order3_degree``: the smooth order-3 tables of :func:`fit_effects`)."""
    return error_tables(factors, x, {response: y}, order, symmetry, groups, folds, seed,
                        {response: precision}, method, order3_degree)[response]


def error_tables(factors, x, ys, order: int, symmetry, groups=None, folds: int = 10,
                 seed: int = 0, precision=None, method: str = "auto",
                 order3_degree: int | None = None, models: dict | None = None,
                 progress=None) -> dict:
    """:func:`error_table` of several responses measured on the same runs, with the same
    folds: each order and fold is one fit of every response (:func:`fit_effects_many`).

    ``symmetry`` and ``precision`` are one value or a mapping by response. ``models``, when
    given, receives the in-sample fit of each order: ``models[order][response]``.
    ``progress``, when given, is called as ``progress(done, total, what)`` after each fold.
    Returns response -> :class:`ErrorTable`.
    """
    x = np.asarray(x, float)
    names = list(ys)
    ys = {r: np.asarray(ys[r], float) for r in names}
    sym = {r: symmetry if isinstance(symmetry, str) else symmetry[r] for r in names}
    prec = {r: precision.get(r) if isinstance(precision, dict) else precision for r in names}
    groups = np.arange(len(x)) if groups is None else np.asarray(groups)
    # Relative to the response where it keeps one sign; relative to its range where it passes
    # through zero (odd responses, and even ones such as a pitch moment that change sign).
    norm = {r: "range" if sym[r] == "odd" or (ys[r].min() < 0 < ys[r].max()) else "relative"
            for r in names}
    rng = {r: float(np.ptp(ys[r])) or 1.0 for r in names}
    fold = _folds(groups, min(folds, len(np.unique(groups))), seed)
    ins = {r: {} for r in names}
    cvs = {r: {} for r in names}
    sat = {r: [] for r in names}
    n_fold = len(np.unique(fold))
    total, done = order * (n_fold + 1), 0
    on_grid: dict = {}
    for o in range(1, order + 1):
        fits = fit_effects_many(factors, x, ys, o, sym, method if o == order else "auto",
                                order3_degree=order3_degree)
        if models is not None:
            models[o] = fits
        pred = {r: np.empty_like(ys[r]) for r in names}
        for f in np.unique(fold):
            test = fold == f
            held = fit_effects_many(factors, x[~test], {r: ys[r][~test] for r in names}, o,
                                    sym, "auto", order3_degree=order3_degree,
                                    diagnostics=False)
            for r in names:
                pred[r][test] = _held_out(held[r], x, test, on_grid)
            done += 1
            if progress is not None:
                progress(done, total, f"order {o}, fold {f + 1} of {n_fold}")
        done += 1
        if progress is not None:
            progress(done, total, f"order {o}")
        for r in names:
            ins[r][o] = _stats(ys[r], fits[r].fitted, norm[r], rng[r])
            sat[r].append(fits[r].saturated)
            cvs[r][o] = _stats(ys[r], pred[r], norm[r], rng[r])
    label = {1: "main effects", 2: "+ order 2", 3: "+ order 3"}
    import pandas as pd

    to_frame = lambda d: pd.DataFrame({label[o]: v for o, v in d.items()})  # noqa: E731
    n_folds = int(len(np.unique(fold)))
    return {r: ErrorTable(r, norm[r], rng[r], prec[r], to_frame(ins[r]), to_frame(cvs[r]),
                          n_folds, tuple(sat[r])) for r in names}


def _columns(d):
    """A table as a hull file holds it, ``{column: values}`` (values a list of numbers, or
    an object of them by row label), kept as it is for :class:`_Frame` to make its
    DataFrame when read, where ``pandas.DataFrame`` cannot refuse it (every column an
    object, or every one a list of one length); else that DataFrame made now, so that a
    malformed table is refused when the file is read, as it was."""
    if isinstance(d, dict) and d:
        kinds = {type(v) for v in d.values()}
        if kinds == {dict}:
            return d
        if kinds <= {list, np.ndarray} and len({len(v) for v in d.values()}) == 1:
            return d
    import pandas as pd

    return pd.DataFrame(d)


def _factor_json(f: Factor) -> dict:
    return {"name": f.name, "column": f.column, "unit": f.unit, "levels": list(f.levels)}


def _factor_from(d: dict, rename: dict | None = None) -> Factor:
    column = d.get("column", d["name"])
    return Factor(d["name"], tuple(d["levels"]), d.get("unit", ""),
                  (rename or {}).get(column, column))


@dataclass(frozen=True)
class HullPhysics:
    """What the VPP and the simulator need from the reduction behind a fitted hull.

    Attributes
    ----------
    lambda_ : float
        Scale of the model, L_ship / L_model.
    lwl_m : float
        Waterline length at the hull's scale (m): what a boat's LWL is compared with.
    form_factor : float or None
        The 1 + k the reduction applied (None: the table did not say).
    friction_line : {"ittc1957", "hughes"}
    model_water, ship_water : {"fresh", "sea"}
    ship_temp_C : float
    roughness : bool
        Whether the ITTC-1978 roughness allowance is in the ship's CT.
    tested_box : dict
        Factor name -> (lowest, highest) level at the hull's scale, every factor fitted.
    held : dict
        Factor name -> the one value the campaign held it at, at the hull's scale (a held
        displacement in kg of the ship's water at ship scale): the hull is known there only.
    friction_length_m : float or None
        The friction line's length at the hull's scale (m): LWL under the ITTC convention,
        0.7 LWL under the DSYHS one (Keuning & Sonnenberg 1998). None (the default) means
        ``lwl_m``.

    Notes
    -----
    Hull files of version 2 held one length, ``physics.lwl_m``, and it was the friction
    length; they load with both lengths equal to it (right under the ITTC convention, the
    default; a DSYHS-convention file of then reads 0.7 LWL as its LWL: fit it again).
    """

    lambda_: float
    lwl_m: float
    form_factor: float | None = None
    friction_line: str = "ittc1957"
    model_water: str = "fresh"
    ship_water: str = "sea"
    ship_temp_C: float = 15.0
    roughness: bool = False
    tested_box: dict = field(default_factory=dict)
    held: dict = field(default_factory=dict)
    friction_length_m: float | None = None

    def __post_init__(self):
        if self.friction_length_m is None:
            object.__setattr__(self, "friction_length_m", self.lwl_m)

    def to_dict(self) -> dict:
        return {"lambda": self.lambda_, "lwl_m": self.lwl_m,
                "friction_length_m": self.friction_length_m, "form_factor": self.form_factor,
                "friction_line": self.friction_line, "model_water": self.model_water,
                "ship_water": self.ship_water, "ship_temp_C": self.ship_temp_C,
                "roughness": self.roughness,
                "tested_box": {k: list(v) for k, v in self.tested_box.items()},
                "held": {k: float(v) for k, v in self.held.items()}}

    @classmethod
    def from_dict(cls, d: dict) -> "HullPhysics":
        return cls(float(d["lambda"]), float(d["lwl_m"]),
                   None if d.get("form_factor") is None else float(d["form_factor"]),
                   d.get("friction_line", "ittc1957"), d.get("model_water", "fresh"),
                   d.get("ship_water", "sea"), float(d.get("ship_temp_C", 15.0)),
                   bool(d.get("roughness", False)),
                   {k: (float(v[0]), float(v[1])) for k, v in d.get("tested_box", {}).items()},
                   {k: float(v) for k, v in d.get("held", {}).items()},
                   # Version 2: lwl_m was the friction length (see the class notes).
                   float(d.get("friction_length_m", d["lwl_m"])))


@dataclass
class FittedHull:
    """The fitted effects models of a hull's responses (what ``carene fit`` writes).

    Attributes
    ----------
    models : dict
        Response column -> EffectsFit (the order kept for each).
    scale : {"ship", "model"}
    lambda_ : float
    units : dict
        Response column -> unit.
    source : dict
        ``{"file": ..., "sha256": ...}`` of the data fitted.
    error_tables : dict
        Response column -> ErrorTable.
    upright_curve : dict or None
        The upright resistance curve at this scale (:func:`upright_curve`), or None.
    physics : HullPhysics or None
        Form factor, friction line and length, waters, the tested box.
    residuals : dict
        Response column -> {order: residuals at the runs fitted} for every order fitted.
    runs : pandas.DataFrame or None
        The runs fitted, as factor values at this scale (one column per factor).
    configurations, parameters, order_asked : int
        Distinct configurations fitted, parameters of the model asked, its order.
    order3_degree : int or None
    factors : tuple of Factor
        The factors as fitted (the tested levels, at this scale; the models' own factors
        hold the mirrored levels where a symmetry applies).
    """

    models: dict
    scale: str
    lambda_: float
    units: dict = field(default_factory=dict)
    source: dict = field(default_factory=dict)
    error_tables: dict = field(default_factory=dict)
    carene_version: str = ""
    upright_curve: dict | None = None
    physics: HullPhysics | None = None
    residuals: dict = field(default_factory=dict)
    runs: pd.DataFrame | None = _Frame(None)     # (set to its columns: made when read)
    configurations: int = 0
    parameters: int = 0
    order_asked: int = 0
    order3_degree: int | None = None
    factors: tuple = ()

    # ------------------------------------------------------------------ prediction
    def predict(self, x, responses=None) -> pd.DataFrame:
        """Every response at points given by factor columns (mapping or DataFrame)."""
        import pandas as pd

        responses = responses or list(self.models)
        return pd.DataFrame({r: self.models[r].predict(x) for r in responses})

    def fitted_data(self, response: str):
        """``(factors, x, y)``: the runs one response was fitted on, as stored in the file
        (what a refit, e.g. a bootstrap, starts from). Raises ValueError for a file that
        does not keep them (version 1)."""
        m = self.models[response]
        if self.runs is None or not self.factors or len(m.observed) != len(self.runs):
            raise ValueError("this hull file does not keep the runs it was fitted on "
                             "(a version-1 file: fit again with this carene)")
        return self.factors, self.runs[[f.column for f in self.factors]].to_numpy(), m.observed

    @property
    def friction(self) -> dict:
        """``{"form_factor", "friction_length_m"}``: what carries CT beyond the tested speeds
        (either may be None when the file did not say), from the typed :attr:`physics`."""
        p = self.physics
        return {"form_factor": None if p is None else p.form_factor,
                "friction_length_m": None if p is None else p.friction_length_m}

    # ------------------------------------------------------------------ reports
    def summary(self) -> str:
        """Plain-text summary: the data, the physics, and per response its model and error
        table (statsmodels style)."""
        p = self.physics
        lines = [f"fitted hull: {len(self.models)} responses, {self.scale} scale, "
                 f"lambda {self.lambda_:g}"
                 + (f"; {len(self.runs)} runs, {self.configurations} configurations, order "
                    f"{self.order_asked} ({self.parameters} parameters)"
                    if self.runs is not None else ""),
                 f"source: {self.source.get('file', '?')} (sha256 "
                 f"{str(self.source.get('sha256', '?'))[:12]}…), carene {self.carene_version}"]
        if p is not None:
            ff = "not stated" if p.form_factor is None else f"{p.form_factor:.4f}"
            on = f"LWL {p.lwl_m:.3f} m ({self.scale} scale)" if p.friction_length_m == p.lwl_m else \
                f"{p.friction_length_m:.3f} m ({p.friction_length_m / p.lwl_m:.3g} LWL)"
            lines.append(f"reduction: 1 + k = {ff}, {p.friction_line} on {on}, "
                         f"{p.model_water} water to {p.ship_water} water at "
                         f"{p.ship_temp_C:g} °C" + (", roughness allowance" if p.roughness
                                                    else ""))
            units = {"speed": " m/s", "heel": "°", "trim": "°", "leeway": "°", "rudder": "°",
                     "displacement": " kg"}
            lines.append(f"tested box ({self.scale} scale): " + ", ".join(
                f"{k} {lo:.4g} to {hi:.4g}{units.get(k, '')}"
                for k, (lo, hi) in p.tested_box.items()))
        for name, m in self.models.items():
            lines.append("")
            lines.append(m.summary())
            res = self.residuals.get(name, {})
            if res:
                lines.append("residual rms by order: " + ", ".join(
                    f"{o}: {np.sqrt(np.mean(np.asarray(r) ** 2)):.4g}"
                    for o, r in sorted(res.items())))
            et = self.error_tables.get(name)
            if et is not None:
                lines.append(et.summary())
        if self.upright_curve:
            uc = self.upright_curve
            lines.append("")
            lines.append(f"upright curve: {len(uc['speed_mps'])} speeds from "
                         f"{uc['runs']} unflagged runs")
        return "\n".join(lines)

    def summary_dict(self, strata: bool = False) -> dict:
        """The fitted hull as plain data, what ``carene fit --json`` prints
        (:func:`carene.fits.summaries.hull_summary`; ``strata``: a split-plot campaign's
        error strata too)."""
        from .summaries import hull_summary

        return hull_summary(self, strata)

    def _repr_html_(self) -> str:
        import html as _html

        return f"<pre>{_html.escape(self.summary())}</pre>"

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        responses = {}
        for name, m in self.models.items():
            responses[name] = {
                "unit": self.units.get(name, ""), "symmetry": m.symmetry, "order": m.order,
                "method": m.method, "mean": m.mean, "n_runs": m.n_runs,
                "n_parameters": m.n_parameters, "rank": m.rank, "aliased": list(m.aliased),
                "order3_degree": m.order3_degree,
                "tested_rank": m.tested_rank,
                "tested_configurations": m.tested_configurations,
                "factors": [_factor_json(f) for f in m.factors],
                "tables": [{"term": [m.factors[i].name for i in t], "values": tab.tolist()}
                           for t, tab in m.tables.items()],
            }
            if len(m.observed):
                responses[name]["observed"] = [float(v) for v in m.observed]
            res = self.residuals.get(name)
            if res:
                responses[name]["residuals_by_order"] = {
                    str(o): [float(v) for v in r] for o, r in sorted(res.items())}
            et = self.error_tables.get(name)
            if et is not None:
                responses[name]["error_table"] = et.to_dict() if isinstance(et, ErrorTable) else et
        out = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION,
               "carene_version": self.carene_version, "scale": self.scale,
               "lambda": self.lambda_, "source": self.source,
               "order": self.order_asked, "order3_degree": self.order3_degree,
               "configurations": self.configurations, "parameters": self.parameters}
        if self.physics is not None:
            out["physics"] = self.physics.to_dict()
        if self.factors:
            out["factors"] = [_factor_json(f) for f in self.factors]
        if self.runs is not None:
            out["runs"] = {c: [float(v) for v in self.runs[c]] for c in self.runs.columns}
        out["responses"] = responses
        if self.upright_curve is not None:
            out["upright_curve"] = self.upright_curve
        out[CHECKSUM_KEY] = content_sha256(out)
        return out

    def dumps(self) -> str:
        return json.dumps(self.to_dict(), indent=1, sort_keys=False)

    def save(self, path, force: bool = True) -> None:
        """Write the hull file (JSON) to ``path`` atomically (a temporary file, then a rename:
        :func:`carene.outputs.write_atomic`); over an existing file only with ``force`` (an
        :class:`~carene.inputs.InputError` otherwise)."""
        from carene.outputs import write_atomic

        write_atomic(path, self.dumps(), force)

    @classmethod
    def load(cls, path, accept_edited: bool = False) -> "FittedHull":
        """Read a hull file (version 1, 2 or 3); see :meth:`from_dict` for ``accept_edited``."""
        from pathlib import Path

        return cls.loads(Path(path).read_text(encoding="utf-8"), accept_edited)

    @classmethod
    def from_dict(cls, d: dict, accept_edited: bool = False) -> "FittedHull":
        """A hull from its file's JSON object (see :meth:`_from_dict`). Any field missing or
        of the wrong type, wherever it is, is one ValueError, not the KeyError or TypeError
        of the line that met it."""
        try:
            return cls._from_dict(d, accept_edited)
        except ValueError:
            raise
        except KeyError as e:
            raise ValueError(f"the hull file is malformed: it lacks {e.args[0]!r} where carene "
                             "looks for it (fit again)") from None
        except (TypeError, AttributeError, IndexError, OverflowError) as e:
            msg = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise ValueError(f"the hull file is malformed: a value of the wrong type ({msg}; "
                             "fit again)") from None

    @classmethod
    def _from_dict(cls, d: dict, accept_edited: bool = False) -> "FittedHull":
        """A hull from its file's JSON object. A file carene wrote carries the SHA-256 of
        its content (``content_sha256``): a file changed since (a table edited by hand) is
        refused unless ``accept_edited``. Files without it (version 1, older version 2)
        load as before. Physically absurd content (a scale or length not positive, a
        resistance coefficient negative) is refused either way."""
        if not isinstance(d, dict) or d.get("schema") != SCHEMA:
            raise ValueError(f"not a carene fitted hull (schema "
                             f"{d.get('schema') if isinstance(d, dict) else None!r})")
        version = d.get("schema_version")
        if version not in SCHEMA_VERSIONS or isinstance(version, bool):
            raise ValueError(f"fitted hull schema version {version!r}; this carene reads "
                             f"versions {', '.join(map(str, SCHEMA_VERSIONS))}")
        if CHECKSUM_KEY in d and not accept_edited:
            stated = d[CHECKSUM_KEY]
            body = {k: v for k, v in d.items() if k != CHECKSUM_KEY}
            if stated != content_sha256(body):
                raise ValueError("the hull file was changed after carene wrote it (its content "
                                 f"no longer matches its {CHECKSUM_KEY}); fit again, or pass "
                                 "--accept-edited-hull to use it as it is")
        _check_numbers(d)
        # Versions 1 and 2 named ship-scale levels as the model's: read as version 3 names them.
        rename = SHIP_COLUMNS if version < 3 and d["scale"] == "ship" else {}
        factor_from = lambda f: _factor_from(f, rename)  # noqa: E731
        runs = n_runs = None
        if isinstance(d.get("runs"), dict):
            # its columns (the DataFrame is made when first read: see _Frame)
            runs = _columns({rename.get(k, k): np.asarray(v, float)
                             for k, v in d["runs"].items()})
            # an empty table ({}: no runs stored) is a DataFrame of no columns, whose truth
            # is ambiguous: its length taken as such (it was refused, the review)
            n_runs = len(runs) if not isinstance(runs, dict) else \
                len(next(iter(runs.values()))) if runs else 0
        models, units, tables, residuals = {}, {}, {}, {}
        if not isinstance(d.get("responses"), dict) or not d["responses"]:
            raise ValueError("the hull file has no responses")
        for name, r in d["responses"].items():
            try:
                factors = tuple(factor_from(f) for f in r["factors"])
                names = [f.name for f in factors]
                tabs = {tuple(names.index(n) for n in t["term"]): np.asarray(t["values"], float)
                        for t in r["tables"]}
                observed = np.asarray(r.get("observed", []), float)
                m = EffectsFit(factors, name, r["order"], r["symmetry"], float(r["mean"]),
                               tabs, r["method"], list(r["aliased"]), r["n_runs"],
                               r["n_parameters"], r["rank"], observed, np.zeros(0),
                               order3_degree=r.get("order3_degree"))
            except (KeyError, TypeError, AttributeError) as e:
                raise ValueError(f"response {name!r} is incomplete or malformed ({e!s})") from None
            m.tested_rank = int(r.get("tested_rank", 0))
            m.tested_configurations = int(r.get("tested_configurations", 0))
            _check_tables(m)
            if runs is not None and len(observed) == n_runs:
                # The runs as they were fitted: fitted values and the codes behind the
                # variance shares come back with them.
                m._fit_codes = np.stack([f.codes(np.asarray(runs[f.column]))
                                         for f in factors], axis=1)
                m.fitted = m.grid()[tuple(m._fit_codes.T)]
            _check_sign(m, getattr(m, "fitted", None))
            models[name] = m
            units[name] = r.get("unit", "")
            if "error_table" in r:
                tables[name] = ErrorTable.from_dict({"response": name, **r["error_table"]})
            if "residuals_by_order" in r:
                residuals[name] = {int(o): np.asarray(v, float)
                                   for o, v in r["residuals_by_order"].items()}
        curve = d.get("upright_curve")
        if curve is not None:
            _check_curve(curve)
        lam = float(d["lambda"])
        source = d.get("source", {})
        if "physics" in d:
            physics = HullPhysics.from_dict(d["physics"])
        elif version > 1:
            physics = None
        else:
            # Version 1 carried the form factor and friction length in its provenance.
            box = {}
            for m in models.values():
                for f in m.factors:
                    box.setdefault(f.name, (float(min(f.levels)), float(max(f.levels))))
            physics = HullPhysics(lam, float(source.get("lwl_m", float("nan"))),
                                  source.get("form_factor"), tested_box=box) \
                if "lwl_m" in source else HullPhysics(lam, float("nan"), None, tested_box=box)
        return cls(models, d["scale"], lam, units, source, tables,
                   d.get("carene_version", ""), curve, physics, residuals, runs,
                   int(d.get("configurations", 0)), int(d.get("parameters", 0)),
                   int(d.get("order", max((m.order for m in models.values()), default=0))),
                   d.get("order3_degree"),
                   tuple(factor_from(f) for f in d.get("factors", [])))

    @classmethod
    def loads(cls, text: str, accept_edited: bool = False) -> "FittedHull":
        """A hull from its file's text; see :meth:`from_dict` for ``accept_edited``."""
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"not JSON: {e.msg} (line {e.lineno})") from None
        return cls.from_dict(d, accept_edited)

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


def _check_tables(m: EffectsFit) -> None:
    """Each table of a loaded model has the shape of its factors' levels."""
    for term, tab in m.tables.items():
        want = tuple(m.factors[i].n_levels for i in term)
        if tab.shape != want:
            raise ValueError(f"response {m.response!r}: table "
                             f"{'×'.join(m.factors[i].name for i in term)} has shape "
                             f"{tab.shape}, expected {want} (one entry per level)")
        if not np.all(np.isfinite(tab)):
            raise ValueError(f"response {m.response!r}: table "
                             f"{'×'.join(m.factors[i].name for i in term)} holds a value that "
                             "is not a finite number")


def content_sha256(d: dict) -> str:
    """SHA-256 of a hull file's content (its JSON object without the checksum), in one
    canonical form (keys sorted, no spaces): a float reads back to the same repr, so a file
    loaded and written again keeps its checksum."""
    import hashlib

    body = {k: v for k, v in d.items() if k != CHECKSUM_KEY}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _finite_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x)


def _check_numbers(d: dict) -> None:
    """The hull file's scalars the VPP reads: each a finite number, named where it is not;
    the scale and the friction length positive."""
    if not _finite_number(d.get("lambda")) or d["lambda"] <= 0:
        raise ValueError(f"lambda = {d.get('lambda')!r}; expected the model's scale, a positive "
                         "number (L_ship / L_model)")
    ph = d.get("physics")
    if ph is not None:
        if not isinstance(ph, dict):
            raise ValueError("physics must be an object")
        for key in ("lambda", "lwl_m", "friction_length_m"):
            if key in ph and not (_finite_number(ph[key]) and ph[key] > 0):
                raise ValueError(f"physics.{key} = {ph[key]!r}; expected a positive number")
        for key in ("form_factor", "ship_temp_C"):
            if ph.get(key) is not None and not _finite_number(ph[key]):
                raise ValueError(f"physics.{key} = {ph[key]!r}; expected a finite number")
        ff = ph.get("form_factor")
        if ff is not None and not 0.5 <= ff <= 2.0:
            raise ValueError(f"physics.form_factor = {ff!r}; expected a 1 + k of 0.5 to 2")
        box = ph.get("tested_box", {})
        if not isinstance(box, dict) or not all(
                isinstance(v, list) and len(v) == 2 and all(map(_finite_number, v))
                for v in box.values()):
            raise ValueError("physics.tested_box must map each factor to [lowest, highest]")
    responses = d.get("responses")
    if isinstance(responses, dict):
        for name, r in responses.items():
            if isinstance(r, dict) and "mean" in r and not _finite_number(r["mean"]):
                raise ValueError(f"responses.{name}.mean = {r['mean']!r}; expected a finite "
                                 "number")
            if isinstance(r, dict) and isinstance(r.get("factors"), list):
                for f in r["factors"]:
                    lv = f.get("levels") if isinstance(f, dict) else None
                    if not (isinstance(lv, list) and lv and all(map(_finite_number, lv))):
                        raise ValueError(f"responses.{name}.factors: "
                                         f"{f.get('name') if isinstance(f, dict) else f!r} "
                                         "needs a list of finite levels")


def _check_sign(m: EffectsFit, fitted=None) -> None:
    """A resistance coefficient (``ct_ship``, ``ct_model``) is positive: its mean, and the
    values observed and fitted at the runs where the file keeps them (the full table is no
    test: it holds the untested quadrant of opposite heel and leeway, extrapolated)."""
    if m.response not in ("ct_ship", "ct_model"):   # the reduction's CT columns
        return
    for what, values in (("observed", m.observed), ("fitted", fitted)):
        if values is None or not len(values):
            continue
        share = float(np.mean(np.asarray(values) <= 0))
        if share > NEGATIVE_CT_SHARE:
            raise ValueError(f"response {m.response!r}: {100 * share:.0f} % of the {what} "
                             "resistance coefficients are not positive; expected positive "
                             "(drag of the wrong sign?)")
    if m.mean <= 0:
        raise ValueError(f"response {m.response!r}: the resistance coefficient's mean is "
                         f"{m.mean:.3g}; expected positive (drag of the wrong sign?)")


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
    need = {"flag", "speed_mps" + suffix, ct_col}
    if not need <= set(frame.columns) or not {"block", "change"} & set(frame.columns):
        return None
    import pandas as pd

    from carene.doe.schedule import in_block

    from .checks import unflagged

    use = in_block(frame, "upright curve") & unflagged(frame)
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
