"""The righting arm GZ(heel) and the pitch restoring moment: one definition for the VPP and
the simulator.

- ``linear``: ``GZ = GM sin(heel)``, the reference paper's hydrostatics (small angles).
- ``wall_sided``: ``GZ = sin(heel) (GM + BM tan^2(heel) / 2)``, the wall-sided formula (a
  textbook result for vertical topsides, valid until the deck edge immerses), with BM from
  the estimated transverse waterplane inertia (:func:`waterplane_inertia`).
- ``curve``: the boat file's GZ curve (heel in degrees, GZ in metres, from a hydrostatics
  program or an inclining experiment), a cubic spline through its points, extended oddly to
  negative heel and held at its last value beyond its range.

And the pitch restoring moment ``-Delta g GM_L sin(trim) cos(heel)`` (positive bow down, as
the trim), with the longitudinal metacentric height from the waterplane: on either axis
``KM = KB + BM``, ``BM = I / volume`` and ``GM = KM - KG`` (Derrett & Barrass, "Ship
Stability for Masters and Mates", the metacentric height and the longitudinal stability
chapters), so that ``GM_L = GM_T + BM_L - BM_T``: the boat file's transverse GM fixes
``KG - KB`` and the two waterplane inertias give the rest.
"""

from __future__ import annotations

import numpy as np

from carene.fits.water import GRAVITY
from carene.units import SEA_DENSITY

__all__ = ["waterplane_inertia", "longitudinal_gm", "pitch_restoring_moment", "pitch_crew_moment",
           "waterplane_pitch_stiffness", "righting_arm", "default_kind", "KINDS"]

KINDS = ("linear", "wall_sided", "curve")


def waterplane_inertia(boat) -> tuple[float, float]:
    """Transverse and longitudinal waterplane inertias (m4), estimated from L and B.

    ``I_T = 0.045 L B^3`` and ``I_L = 0.045 L^3 B``: coefficients for a yacht's fine
    waterplane (about half a rectangle's 1/12), the same estimate the Delft hull's pitch
    restoring uses. A measured hydrostatics table should replace them.
    """
    return _inertias(float(boat.hull["lwl_m"]), float(boat.hull["bwl_m"]))


def _inertias(lwl, bwl):
    return 0.045 * lwl * bwl**3, 0.045 * lwl**3 * bwl


def waterplane_pitch_stiffness(lwl_m: float, bwl_m: float, rho: float) -> float:
    """``rho g I_L`` (N m/rad): the waterplane's own pitch stiffness, the hydrostatic part of a
    captive-trim tank measurement (heave free; the virtual tank's hull, :mod:`carene.sim.delft`,
    measures it with G at B). The hull table takes it out of the measured pitch moment, and
    the VPP puts the boat's own, :func:`pitch_restoring_moment`, back."""
    return rho * GRAVITY * _inertias(lwl_m, bwl_m)[1]


def pitch_crew_moment(boat, trim_rad, ca):
    """The crew's weight at ``crew_x_m`` forward of the place the sailing displacement's
    centre of gravity assumes it (N m, positive bow down, as the trim)."""
    m = boat.mass
    return m.crew_mass_kg * GRAVITY * getattr(m, "crew_x_m", 0.0) * ca.cos(trim_rad)


def longitudinal_gm(boat, rho: float = SEA_DENSITY) -> float:
    """GM_L = GM_T + BM_L - BM_T (m), ``BM = I / volume`` on each axis (see the module notes):
    the transverse GM of the boat file places G above B, the same on both axes."""
    i_t, i_l = waterplane_inertia(boat)
    volume = boat.mass.displacement_kg / rho
    return boat.mass.gm_m + (i_l - i_t) / volume


def pitch_restoring_moment(boat, trim_rad, heel_rad, ca, rho: float = SEA_DENSITY):
    """The hydrostatic pitch moment (N m, positive bow down) at trim ``trim_rad`` (positive
    bow down) and heel ``heel_rad``: ``-Delta g GM_L sin(trim) cos(heel)``, trim measured
    from the boat's static trim at rest (where the moment is zero)."""
    return -boat.mass.displacement_kg * GRAVITY * longitudinal_gm(boat, rho) \
        * ca.sin(trim_rad) * ca.cos(heel_rad)


def default_kind(boat) -> str:
    """``curve`` when the boat file gives one, else the paper's ``linear``."""
    return "curve" if boat.mass.gz_curve else "linear"


def _curve(points):
    import casadi as ca

    heel, gz = zip(*points)
    return ca.interpolant("gz_curve", "bspline", [list(map(float, heel))], list(map(float, gz)))


def righting_arm(boat, phi, ca, kind: str | None = None, rho: float = SEA_DENSITY):
    """GZ (m) at heel ``phi`` (rad, expression or number)."""
    kind = kind or default_kind(boat)
    gm = boat.mass.gm_m
    if kind == "linear":
        return gm * ca.sin(phi)
    if kind == "wall_sided":
        bm = waterplane_inertia(boat)[0] / (boat.mass.displacement_kg / rho)
        return ca.sin(phi) * (gm + 0.5 * bm * ca.tan(phi) ** 2)
    if kind == "curve":
        if not boat.mass.gz_curve:
            raise ValueError("the boat file has no GZ curve ([mass] gz_heel_deg, gz_m)")
        fn = _curve(boat.mass.gz_curve)
        top = float(boat.mass.gz_curve[-1][0])
        deg = phi * 180 / np.pi
        # odd in heel, each side its own branch: sign(phi) fn(|phi|) had a zero derivative at
        # upright (the derivatives of sign and fabs are zero there), so that the VPP's
        # Newton-KKT checks certified upright points that were not optima (YD-41 at 12 kn)
        return ca.if_else(deg >= 0, fn(ca.fmin(deg, top)), -fn(ca.fmin(-deg, top)))
    raise ValueError(f"righting arm {kind!r}: expected one of {', '.join(KINDS)}")
