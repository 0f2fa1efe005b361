"""Water properties from temperature: density and kinematic viscosity, fresh and sea water.

The ITTC's recommended procedure 7.5-02-01-03 (*Fresh Water and Seawater Properties*, 2011)
tabulates these properties; its values are reproduced here from the correlations it rests on:

- density of fresh water: the SMOW polynomial (Bigg 1967, as in UNESCO EOS-80);
- density of sea water: UNESCO EOS-80 at one atmosphere (Millero & Poisson 1981), practical
  salinity 35 (the ITTC's standard sea water, 35.16504 g/kg);
- dynamic viscosity of fresh water and of sea water: Sharqawy, Lienhard & Zubair (2010),
  *Desalination and Water Treatment* 16, eqs. 22–23 (fits of IAPWS 2008 and of sea-water data).

Against the ITTC table: fresh water at 15 °C 999.10 kg/m3 and 1.1386e-6 m2/s, sea water at
15 °C 1.1892e-6 m2/s (tests). Valid, as used here, from 0 to 40 °C.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Water", "water", "density", "kinematic_viscosity", "T_RANGE_C", "GRAVITY"]

#: Temperature range of the formulas as carene uses them (°C).
T_RANGE_C = (0.0, 40.0)
#: Standard gravity (m/s2).
GRAVITY = 9.80665
#: Salinity of ITTC standard sea water: practical 35 (EOS-80), absolute 35.16504 g/kg.
_SP = 35.0
_SA = 35.16504e-3


def _check(t):
    t = np.asarray(t, dtype=float)
    lo, hi = T_RANGE_C
    if np.any(~np.isfinite(t)) or np.any(t < lo) or np.any(t > hi):
        bad = t[~((t >= lo) & (t <= hi))].ravel()
        raise ValueError(f"water temperature {bad[0]:g} °C is outside the formulas' range "
                         f"{lo:g} to {hi:g} °C")
    return t


def _rho_fresh(t):
    return (999.842594 + 6.793952e-2 * t - 9.095290e-3 * t**2 + 1.001685e-4 * t**3
            - 1.120083e-6 * t**4 + 6.536332e-9 * t**5)


def _rho_sea(t):
    a = 8.24493e-1 - 4.0899e-3 * t + 7.6438e-5 * t**2 - 8.2467e-7 * t**3 + 5.3875e-9 * t**4
    b = -5.72466e-3 + 1.0227e-4 * t - 1.6546e-6 * t**2
    c = 4.8314e-4
    return _rho_fresh(t) + a * _SP + b * _SP**1.5 + c * _SP**2


def _mu_fresh(t):
    return 4.2844e-5 + 1.0 / (0.157 * (t + 64.993) ** 2 - 91.296)


def _mu_sea(t):
    a = 1.541 + 1.998e-2 * t - 9.52e-5 * t**2
    b = 7.974 - 7.561e-2 * t + 4.724e-4 * t**2
    return _mu_fresh(t) * (1.0 + a * _SA + b * _SA**2)


def density(temp_C, kind: str = "fresh"):
    """Density (kg/m3) of ``"fresh"`` or ``"sea"`` water at ``temp_C``."""
    t = _check(temp_C)
    if kind == "fresh":
        return _rho_fresh(t)
    if kind == "sea":
        return _rho_sea(t)
    raise ValueError(f"water kind must be 'fresh' or 'sea', got {kind!r}")


def kinematic_viscosity(temp_C, kind: str = "fresh"):
    """Kinematic viscosity (m2/s) of ``"fresh"`` or ``"sea"`` water at ``temp_C``."""
    t = _check(temp_C)
    if kind == "fresh":
        return _mu_fresh(t) / _rho_fresh(t)
    if kind == "sea":
        return _mu_sea(t) / _rho_sea(t)
    raise ValueError(f"water kind must be 'fresh' or 'sea', got {kind!r}")


@dataclass(frozen=True)
class Water:
    """Water at one temperature: ``rho`` (kg/m3) and ``nu`` (m2/s)."""

    kind: str
    temp_C: float
    rho: float
    nu: float


def water(temp_C: float, kind: str = "fresh") -> Water:
    """Properties of fresh or sea water at ``temp_C``."""
    return Water(kind, float(temp_C), float(density(temp_C, kind)),
                 float(kinematic_viscosity(temp_C, kind)))
