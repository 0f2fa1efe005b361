"""The Prohaska form factor from low-speed runs (ITTC 7.5-02-02-01, 7.5-02-03-01.4).

Least squares on ``CT/CF = (1 + k) + c Fn^n / CF`` (n = 4), over the upright runs at low Froude
number (about 0.1 < Fn < 0.2). The intercept is the form factor ``1 + k``, reported with its
standard error, the points used and what the data cannot support: fewer than four points,
``CT/CF < 1`` (laminar flow at low Reynolds number: the line does not apply), a form factor
uncertain by more than 1 % (one standard error; the slope's share of the scatter, R^2, is
reported but not judged: at Fn < 0.15 the wave term is small and R^2 low on good data), a
negative slope or ``1 + k < 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .checks import robust_sigma

__all__ = ["ProhaskaResult", "prohaska", "prohaska_outliers"]


@dataclass(frozen=True)
class ProhaskaResult:
    """A Prohaska fit.

    Attributes
    ----------
    form_factor, form_factor_se : float
        ``1 + k`` and its standard error.
    slope, slope_se : float
        ``c`` and its standard error.
    n_points : int
    froude : numpy.ndarray
        Froude numbers of the points used.
    ct_over_cf, fn4_over_cf : numpy.ndarray
        The plotted coordinates.
    r2 : float
    warnings : tuple of str
    """

    form_factor: float
    form_factor_se: float
    slope: float
    slope_se: float
    n_points: int
    froude: np.ndarray
    reynolds: np.ndarray
    ct_over_cf: np.ndarray
    fn4_over_cf: np.ndarray
    r2: float
    warnings: tuple[str, ...]

    @property
    def k(self) -> float:
        return self.form_factor - 1.0

    def summary(self) -> str:
        text = (f"1 + k = {self.form_factor:.4f} ± {self.form_factor_se:.4f} (se), "
                f"c = {self.slope:.3g} ± {self.slope_se:.2g}, {self.n_points} points, "
                f"Fn {self.froude.min():.3f} to {self.froude.max():.3f}, R^2 = {self.r2:.4f}")
        return "\n".join([text] + [f"warning: {w}" for w in self.warnings])


#: Relative standard error of 1 + k above which the form factor is called uncertain: 1 % of
#: 1 + k moves the full-scale CT by about half a per cent at the default campaign's speeds.
UNCERTAIN = 0.01


def prohaska(ct, cf, froude, reynolds=None, exponent: float = 4.0) -> ProhaskaResult:
    """Fit the form factor to the given low-speed points.

    Raises
    ------
    ValueError
        With fewer than two points, or all at one Froude number (no line can be fitted).
    """
    ct, cf, fn = (np.asarray(a, float).ravel() for a in (ct, cf, froude))
    re = np.full_like(fn, np.nan) if reynolds is None else np.asarray(reynolds, float).ravel()
    n = len(ct)
    if n < 2:
        raise ValueError(f"Prohaska needs at least two low-speed upright runs, got {n}")
    if np.ptp(fn) <= 1e-9 * max(float(np.max(np.abs(fn))), 1.0):
        raise ValueError(f"Prohaska needs runs at two Froude numbers or more: all {n} are at "
                         f"Fn {fn[0]:.3f} (repeats of one speed fit no line)")
    y = ct / cf
    x = fn**exponent / cf
    a = np.column_stack([np.ones(n), x])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ coef
    dof = n - 2
    warnings = []
    if dof > 0:
        s2 = float(resid @ resid / dof)
        cov = s2 * np.linalg.inv(a.T @ a)
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    else:
        se = np.array([np.nan, np.nan])
        warnings.append("two points fit a line exactly: no standard error")
    ss_tot = float(((y - y.mean()) ** 2).sum())
    r2 = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 1.0
    if n < 4:
        warnings.append(f"only {n} points: the ITTC asks for more low-speed runs "
                        "(the fit cannot be judged)")
    below = np.flatnonzero(y < 1.0)
    if below.size:
        where = ", ".join(f"Fn {fn[i]:.3f}" + (f" (Re {re[i]:.2g})" if np.isfinite(re[i]) else "")
                          for i in below[:4])
        warnings.append(f"CT/CF below 1 at {where}: laminar flow at low Reynolds number, where "
                        "the turbulent friction line does not apply; turbulence stimulation is "
                        "needed (ITTC 7.5-02-05-01 asks for it below Re 5e6) and the form "
                        "factor is unreliable")
    if coef[1] < 0:
        warnings.append(f"negative slope c = {coef[1]:.3g}: CT/CF falls with Fn^4/CF, which "
                        "wave-making cannot do")
    if coef[0] < 1.0:
        warnings.append(f"1 + k = {coef[0]:.3f} below 1: no form drag is negative")
    if n >= 3 and se[0] > UNCERTAIN * abs(coef[0]):
        warnings.append(f"uncertain: 1 + k = {coef[0]:.4f} ± {se[0]:.4f} (one standard error, "
                        f"over {100 * UNCERTAIN:.0f} %): the low-speed runs scatter widely about "
                        "the line; more of them, or repeats, would narrow it")
    return ProhaskaResult(float(coef[0]), float(se[0]), float(coef[1]), float(se[1]), n, fn, re,
                          y, x, float(r2), tuple(warnings))


def prohaska_outliers(ct, cf, froude, exponent: float = 4.0, k_sigma: float = 5.0,
                      floor_rel: float = 0.02) -> np.ndarray:
    """Points that stray from the Prohaska line of the others (boolean mask).

    The most extreme point (largest deleted residual) is judged against the scatter of the
    others about their own line (median absolute deviation, floored at ``floor_rel`` of
    CT/CF), so that a gross error does not inflate the yardstick it is judged by; repeated
    until nothing new is found, never below three points. The floor (2 %, so 10 % at five
    deviations) is set by the slowest runs, where a dynamometer's absolute noise is 1 to 2 %
    of the drag and a median of seven deviations can come out small by chance.
    """
    ct, cf, fn = (np.asarray(a, float).ravel() for a in (ct, cf, froude))
    y = ct / cf
    a = np.column_stack([np.ones_like(y), fn**exponent / cf])
    out = np.zeros(len(y), dtype=bool)
    while (~out).sum() > 3:
        keep = np.flatnonzero(~out)
        resid = np.empty(len(keep))
        for k, i in enumerate(keep):
            others = keep[keep != i]
            coef, *_ = np.linalg.lstsq(a[others], y[others], rcond=None)
            resid[k] = y[i] - a[i] @ coef
        worst = int(np.argmax(np.abs(resid)))
        others = np.delete(keep, worst)
        coef, *_ = np.linalg.lstsq(a[others], y[others], rcond=None)
        sigma = max(robust_sigma(y[others] - a[others] @ coef), floor_rel * np.median(y))
        if abs(resid[worst]) <= k_sigma * sigma:
            break
        out[keep[worst]] = True
    return out
