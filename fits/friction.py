"""Friction lines and the roughness allowance.

- ITTC-1957 model–ship correlation line: ``CF = 0.075 / (log10 Re - 2)^2``
  (ITTC 7.5-02-02-01; 1e7 gives 0.0030000).
- Hughes (1954) line, for comparison: ``CF = 0.066 / (log10 Re - 2.03)^2`` (1e7: 0.002672).
- ITTC-1978 roughness allowance (1978 form, ITTC 7.5-02-03-01.4):
  ``dCF = (105 (ks/L)^(1/3) - 0.64) 1e-3`` with ks = 150e-6 m.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ittc1957", "hughes", "friction_coefficient", "roughness_allowance", "reynolds",
           "LINES"]


def reynolds(speed_mps, length_m, nu):
    """Reynolds number ``V L / nu``."""
    return np.asarray(speed_mps, dtype=float) * length_m / nu


def ittc1957(re):
    """ITTC-1957 friction coefficient."""
    re = np.asarray(re, dtype=float)
    return 0.075 / (np.log10(re) - 2.0) ** 2


def hughes(re):
    """Hughes (1954) flat-plate friction coefficient."""
    re = np.asarray(re, dtype=float)
    return 0.066 / (np.log10(re) - 2.03) ** 2


LINES = {"ittc1957": ittc1957, "hughes": hughes}


def friction_coefficient(re, line: str = "ittc1957"):
    """Friction coefficient by the named line (``"ittc1957"`` or ``"hughes"``)."""
    try:
        return LINES[line](re)
    except KeyError:
        raise ValueError(f"friction line must be one of {', '.join(LINES)}, got {line!r}") from None


def roughness_allowance(length_m: float, ks_m: float = 150e-6) -> float:
    """ITTC-1978 roughness allowance dCF for a hull of length ``length_m``."""
    return (105.0 * (ks_m / length_m) ** (1.0 / 3.0) - 0.64) * 1e-3
