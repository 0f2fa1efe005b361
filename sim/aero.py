"""Apparent wind and sail forces (the VPP's aerodynamics).

- **Apparent wind** in the course frame (x along the boat's velocity, y to port): the true
  wind blows from ``TWA`` off the course at ``TWS`` (at 10 m; an optional power-law gradient
  ``(z/10)^(1/7)`` carries it to the centre of effort), the apparent wind is the true wind
  less the boat's velocity. Heel turns the sail plane: the sails see the component of the
  apparent wind normal to the mast, at ``tan(AWA_e) = tan(AWA) cos(heel)`` and
  ``AWS_e^2 = AWS^2 (cos^2 AWA + sin^2 AWA cos^2 heel)`` (Jackson; as in the ORC VPP).
- **Sail coefficients**: the ORC VPP tables of lift and parasitic drag against AWA for the
  mainsail and the jib ("high" set; ``carene/data``, see ``SOURCES.md``), combined by area,
  and the ORC drag model complete (ORC VPP documentation, as in the shared data notes, item
  12, and python-vpp): ``flat`` scales the lift coefficient, ``reef`` the sails' linear
  dimensions (area by reef^2, centre-of-effort height above the boom by reef), and

      CD = CD0 (flat fcdmult(flat) f_jib + 1 - f_jib)
           + (sum_i kp_i CL_i^2 A_i / A + A CL^2 / (pi h_eff^2)) flat^2 fcdmult(flat)

  with ``CL``, ``CD0`` the area-weighted coefficients of the sails at full power, ``f_jib``
  the jib's share of ``CD0 A``, ``kp_i`` each sail's quadratic parasitic-drag constant,
  ``fcdmult`` the drag multiplier of a flattened sail (its table, item 17, as a monotone
  cubic: it is 1.06 at flat 1, 1.00 at 0.9 and 1.06 again below 0.55, as tabulated), and the
  effective height ``h_eff = eff_span_corr kheff(AWA) (mast height above the waterline)
  reef``, ``eff_span_corr = 1.1 + 0.08 (roach - 0.2) + 0.5 (0.68 + 0.31 fractionality +
  0.0075 overlap - 1.1)``. Flattening lowers the centre of effort:
  ``z_ce (1 - 0.203 (1 - flat) - 0.451 (1 - flat)(1 - fractionality))``. Windage: the rig's
  ``0.5 rho_a AWS^2 CdA`` along the apparent wind, and the hull's as ORC has it (ORC VPP
  documentation, windage forces, as python-vpp implements it): ``0.816`` on the mean
  freeboard ``0.625 F_fore + 0.375 F_aft`` times ``(1 - sin^2 AWA) B_max + sin^2(AWA) LOA``,
  in the wind at half that freeboard (:func:`hull_windage_area`).
- **Spinnaker**: the main with the spinnaker instead of the jib (``sail_set =
  "main+spinnaker"``), the ORC spinnaker table (shared data item 16, python-vpp's kite.dat;
  a symmetric kite on a pole) in the same formula, its centre of effort and area from the
  boat file, no jib term in the flattening of ``CD0``, and the downwind effective height
  (the mast above the waterline, reef-scaled; ORC's downwind ``heff``). The VPP solves each
  point with each set and keeps the faster (:mod:`carene.sim.vpp`).
- **Forces**: lift normal to the effective apparent wind, drag along it, resolved into drive
  (+x), side force (to leeward) and the heeling moment about the waterline; the drive force
  acting at the heeled centre of effort, offset to leeward by ``z_ce sin(heel)``, gives the
  yaw moment that makes a heeled boat gripe to windward; the drive at the centre of effort's
  height gives the pitch moment (bow down) that the VPP's pitch balance trims against.

- **Myers** (1975, as the reference paper uses it, sec. 5): the rig's force close-hauled from
  one regression in the apparent wind angle ``b`` (rad), ``C_L = 1.04 + 0.344 b + 0.041 b^2``
  (the paper's genoa, applied here to the whole rig; valid for b in [pi/8, pi/2], held at
  pi/2 above, and falling linearly to zero head to wind below pi/8, where the sails luff),
  the force ``q A C_L / cos(gamma)`` turned aft of the normal to the apparent wind by the
  drag angle ``gamma`` (Myers' 10 degrees): side force
  ``F cos(b - gamma) cos(heel)``, drive ``F sin(b - gamma)``. Self-trimmed, so ``flat``
  scales C_L and ``reef`` the area and height as above; windage as above. A close-hauled model:
  off the wind its answers are the regression's ends, not a prediction.

Written with ``casadi`` operations so that the same code serves numbers and the VPP's exact
derivatives; the coefficient tables become piecewise polynomials in AWA written in the same
operations (:mod:`carene.sim.piecewise`), not interpolant calls, which the VPP's Jacobian
would pay for at every evaluation.
"""

from __future__ import annotations

import io
from functools import lru_cache

import numpy as np

from .piecewise import PiecewisePolynomial

__all__ = ["RHO_AIR", "apparent_wind", "sail_tables", "sail_forces", "myers_lift_coefficient",
           "hull_windage_area", "hull_windage_force", "hull_windage_height", "HULL_WINDAGE_CD",
           "MYERS_DRAG_ANGLE_DEG", "effective_span_correction", "centre_of_effort_flat_factor",
           "SAIL_SETS"]

MYERS_DRAG_ANGLE_DEG = 10.0

RHO_AIR = 1.225     # kg/m3, ISA sea level


def apparent_wind(tws, twa_rad, speed, heel_rad, ca=np):
    """``(AWS, AWA, AWS_e, AWA_e)``: apparent wind, and as seen in the heeled sail plane."""
    ax = tws * ca.cos(twa_rad) + speed
    ay = tws * ca.sin(twa_rad)
    aws = ca.sqrt(ax**2 + ay**2)
    awa = ca.arctan2(ay, ax)
    awa_e = ca.arctan2(ay * ca.cos(heel_rad), ax)
    aws_e = ca.sqrt(ax**2 + (ay * ca.cos(heel_rad)) ** 2)
    return aws, awa, aws_e, awa_e


def _read(name) -> dict:
    """An embedded table as columns (the numbers pandas' ``read_csv`` reads, without it)."""
    from carene.columns import read_data_columns

    return read_data_columns(name)


@lru_cache(maxsize=None)
def sail_tables(table: str = "high"):
    """The ORC tables as curves in AWA (degrees): ``main`` and ``jib`` give ``(CL, CD)``
    and ``kheff`` the effective height factor, each a not-a-knot cubic spline through the
    table's points (a :class:`~carene.sim.piecewise.PiecewisePolynomial`). python-vpp
    interpolates kheff linearly; its 33 points sample a smooth curve, and the kinks of a
    linear interpolation stalled the VPP where an optimum sat on one (a fitted hull at TWS
    16 kn, TWA 35 deg); the cubic moves the default polar by 0.004 % on average, 0.09 % at
    most."""
    a, b = (_read(f"orc_{n}_coefficients_from_python_vpp.csv") for n in ("sail", "spinnaker"))
    t = {c: np.concatenate([a[c], b[c]]) for c in a}
    out = {}
    for sail in ("main", "jib", "spinnaker"):
        rows = np.flatnonzero((t["sail"] == sail) & (t["table"] == table))
        # by angle, ties in the files' order (a stable sort; the files hold none)
        rows = rows[np.argsort(t["awa_deg"][rows], kind="stable")]
        out[sail] = PiecewisePolynomial.interpolating(
            t["awa_deg"][rows], np.column_stack([t["cl"][rows], t["cd"][rows]]), degree=3)
        out[f"{sail}_kp"] = float(t["kp"][rows[0]])
    k = _read("orc_effective_height_factor_from_python_vpp.csv")
    out["kheff"] = PiecewisePolynomial.interpolating(
        np.asarray(k["awa_deg"], float), np.asarray(k["kheff"], float)[:, None], degree=3)
    out["fcdmult"] = _monotone_cubic(_read("orc_fcdmult_from_python_vpp.csv"), "flat", "fcdmult")
    return out


def _monotone_cubic(t, x_col, y_col) -> PiecewisePolynomial:
    """A monotone (PCHIP) cubic through a table: no overshoot where the table turns sharply
    (fcdmult rises from 1.004 to 1.06 between flat 0.95 and 1), smooth for the optimiser."""
    from carene.sim.splines import PchipInterpolator

    pp = PchipInterpolator(np.asarray(t[x_col], float), np.asarray(t[y_col], float))
    return PiecewisePolynomial(tuple(pp.x), pp.c.T[:, :, None].copy())


def effective_span_correction(sails) -> float:
    """ORC's ``eff_span_corr`` from the rig's fractionality, roach and headsail overlap."""
    return 1.1 + 0.08 * (sails.roach - 0.2) + 0.5 * (
        0.68 + 0.31 * sails.fractionality + 0.0075 * sails.overlap - 1.1)


def centre_of_effort_flat_factor(sails, flat):
    """ORC's fall of the centre of effort's height as the sails are flattened."""
    return 1.0 - 0.203 * (1.0 - flat) - 0.451 * (1.0 - flat) * (1.0 - sails.fractionality)


#: The sail sets: the mainsail with the jib (upwind, reaching) or with the spinnaker.
SAIL_SETS = ("main+jib", "main+spinnaker")


def sail_forces(sails, tws, twa_rad, speed, heel_rad, reef, flat, ca, sail_set="main+jib"):
    """Drive, side force (to leeward, horizontal), heeling and yaw moments of the rig.

    ``sails`` is a :class:`carene.sim.boat.Sails` (its ``model``: "orc" tables or "myers");
    ``ca`` is ``casadi`` (or a module with the same functions); ``sail_set`` one of
    :data:`SAIL_SETS` (the spinnaker with the ORC tables only). Returns a dict of expressions.
    """
    if getattr(sails, "model", "orc") == "myers":
        return _myers_forces(sails, tws, twa_rad, speed, heel_rad, reef, flat, ca)
    if sail_set not in SAIL_SETS:
        raise ValueError(f"sail set {sail_set!r}: expected one of {', '.join(SAIL_SETS)}")
    kite = sail_set == "main+spinnaker"
    head = "spinnaker" if kite else "jib"
    head_area, head_ce = ((sails.spinnaker_area_m2, sails.spinnaker_ce_m) if kite
                          else (sails.jib_area_m2, sails.jib_ce_m))
    tab = sail_tables()
    z_ce0 = (sails.main_area_m2 * sails.main_ce_m + head_area * head_ce) / (
        sails.main_area_m2 + head_area)
    z_ce = sails.boom_height_m + reef * (z_ce0 - sails.boom_height_m)
    gradient = _power_law(z_ce, ca) if sails.wind_gradient else 1.0
    aws, awa, aws_e, awa_e = apparent_wind(tws * gradient, twa_rad, speed, heel_rad, ca)
    awa_deg = awa_e * 180.0 / np.pi
    a_main = sails.main_area_m2 * reef**2
    a_jib = head_area * reef**2
    area = a_main + a_jib
    (main_cl, main_cd), (jib_cl, jib_cd) = tab["main"](awa_deg, ca), tab[head](awa_deg, ca)
    cl_full = (main_cl * a_main + jib_cl * a_jib) / area
    cd0 = (main_cd * a_main + jib_cd * a_jib) / area
    # only a jib's parasitic drag falls as it is flattened (ORC; python-vpp's fcdj)
    f_jib = 0.0 if kite else jib_cd * a_jib / (cd0 * area)
    kpp = (tab["main_kp"] * main_cl**2 * a_main + tab[f"{head}_kp"] * jib_cl**2 * a_jib) / area
    # a spinnaker set's effective height is the rig's (ORC's downwind heff, about the mast
    # above the waterline), without the upwind kheff(AWA) and span correction
    h_eff = (sails.mast_height_m * reef if kite else effective_span_correction(sails)
             * tab["kheff"](awa_deg, ca)[0] * sails.mast_height_m * reef)
    fcdmult = tab["fcdmult"](flat, ca)[0]
    cd = cd0 * (flat * fcdmult * f_jib + 1.0 - f_jib) \
        + (kpp + area * cl_full**2 / (np.pi * h_eff**2)) * flat**2 * fcdmult
    cl = cl_full * flat
    z_ce = z_ce * centre_of_effort_flat_factor(sails, flat)
    q = 0.5 * RHO_AIR * aws_e**2
    lift, drag = q * area * cl, q * area * cd
    drive = lift * ca.sin(awa_e) - drag * ca.cos(awa_e)
    side_sail_plane = lift * ca.cos(awa_e) + drag * ca.sin(awa_e)
    windage = 0.5 * RHO_AIR * aws**2 * sails.windage_cda_m2
    drive = drive - windage * ca.cos(awa)
    side_h = side_sail_plane * ca.cos(heel_rad) + windage * ca.sin(awa)
    heel_moment = side_sail_plane * z_ce
    pitch = _pitch_moment(sails, drive, side_sail_plane, z_ce, heel_rad, ca)
    # Drive at the heeled centre of effort (to leeward by z_ce sin(heel)) turns the bow to
    # windward; the side force at the centre of effort's lead ahead of the reference point
    # turns it to leeward. Positive: bow to windward (to port on port tack).
    yaw_moment = drive * z_ce * ca.sin(heel_rad) - side_h * sails.ce_lead_m
    # the hull's windage acts about the hull's middle, the reference point: no yaw moment
    drive, side_h, heel_moment, pitch = _with_hull_windage(
        sails, tws, twa_rad, speed, heel_rad, ca, drive, side_h, heel_moment, pitch)
    return {"drive_N": drive, "side_N": side_h, "heel_moment_Nm": heel_moment,
            "yaw_moment_Nm": yaw_moment, "pitch_moment_Nm": pitch,
            "aws": aws, "awa": awa, "cl": cl, "cd": cd, "z_ce": z_ce,
            "lift_N": lift, "sail_drag_N": drag, "h_eff_m": h_eff}


def _pitch_moment(sails, drive, side_sail_plane, z_ce, heel_rad, ca):
    """The rig's pitch moment about the reference point on the waterline (N m, positive bow
    down, as the trim): the drive at the heeled centre of effort's height ``z_ce cos(heel)``,
    and the downward component ``F sin(heel)`` of the force normal to the heeled mast at the
    centre of effort's lead ahead of the reference point. The windage is in the drive (at
    the centre of effort: the mast's and the hull's are lower, a small overestimate)."""
    return drive * z_ce * ca.cos(heel_rad) + side_sail_plane * ca.sin(heel_rad) * sails.ce_lead_m


#: ORC's drag coefficient of the hull's windage area (ORC VPP documentation, windage forces,
#: as python-vpp implements it: ``AeroMod._get_Rw``).
HULL_WINDAGE_CD = 0.816


def hull_windage_area(sails, awa_rad, ca=np):
    """ORC's windage reference area of the hull above the water (m2): its mean freeboard
    ``0.625 F_fore + 0.375 F_aft`` times a length that goes from the maximum beam head to
    wind to the overall length abeam, ``(1 - d) B_max + d LOA`` with ``d = sin^2(AWA)``."""
    d = ca.sin(awa_rad) ** 2
    return _mean_freeboard(sails) * ((1.0 - d) * sails.beam_max_m + d * sails.loa_m)


def _power_law(z, ca):
    """The wind at height ``z`` (m) over the wind at 10 m, ``(z/10)^(1/7)``; ``z`` held above
    0.1 m, so that a solver's trial step with the sails reefed past zero stays finite."""
    return (ca.fmax(z, 0.1) / 10.0) ** (1.0 / 7.0)


def _mean_freeboard(sails) -> float:
    return 0.625 * getattr(sails, "freeboard_fore_m", 0.0) \
        + 0.375 * getattr(sails, "freeboard_aft_m", 0.0)


def hull_windage_force(sails, aws, awa_rad, ca=np):
    """The hull's windage drag (N) along the apparent wind ``aws``, ``awa_rad`` at half its
    mean freeboard: ``0.5 rho_a AWS^2 HULL_WINDAGE_CD A(AWA)``."""
    return 0.5 * RHO_AIR * aws**2 * HULL_WINDAGE_CD * hull_windage_area(sails, awa_rad, ca)


def hull_windage_height(sails) -> float:
    """Where the hull's windage acts: half its mean freeboard above the waterline (m)."""
    return 0.5 * _mean_freeboard(sails)


def _with_hull_windage(sails, tws, twa_rad, speed, heel_rad, ca, drive, side, heel_moment,
                       pitch):
    """Drive, side force, heeling and pitch moments with the hull's windage, in the wind at
    half the mean freeboard (where the boat file's wind gradient, if on, puts it): its side
    force heels and its drag pitches at that height."""
    if _mean_freeboard(sails) <= 0.0:
        return drive, side, heel_moment, pitch
    z = hull_windage_height(sails)
    gradient = _power_law(z, ca) if sails.wind_gradient else 1.0
    aws, awa, _, _ = apparent_wind(tws * gradient, twa_rad, speed, heel_rad, ca)
    force = hull_windage_force(sails, aws, awa, ca)
    return (drive - force * ca.cos(awa), side + force * ca.sin(awa),
            heel_moment + force * ca.sin(awa) * z, pitch - force * ca.cos(awa) * z)


def myers_lift_coefficient(awa_rad, ca=np):
    """Myers' close-hauled regression (the reference paper's genoa), held at pi/2 beyond its
    range; below pi/8 the sails luff and the lift falls linearly to zero head to wind, as
    the ORC tables' does (zero at AWA 0): held at pi/8 it kept full lift through a tack."""
    b = ca.fmin(ca.fmax(awa_rad, np.pi / 8), np.pi / 2)
    return (1.04 + 0.344 * b + 0.041 * b**2) * ca.fmin(ca.fabs(awa_rad) / (np.pi / 8), 1.0)


def _centre_height(sails, reef):
    z_ce0 = (sails.main_area_m2 * sails.main_ce_m + sails.jib_area_m2 * sails.jib_ce_m) / (
        sails.main_area_m2 + sails.jib_area_m2)
    return sails.boom_height_m + reef * (z_ce0 - sails.boom_height_m)


def _myers_forces(sails, tws, twa_rad, speed, heel_rad, reef, flat, ca):
    z_ce = _centre_height(sails, reef)
    gradient = _power_law(z_ce, ca) if sails.wind_gradient else 1.0
    aws, awa, _, _ = apparent_wind(tws * gradient, twa_rad, speed, heel_rad, ca)
    area = (sails.main_area_m2 + sails.jib_area_m2) * reef**2
    gamma = np.radians(MYERS_DRAG_ANGLE_DEG)
    cl = myers_lift_coefficient(awa, ca) * flat
    q = 0.5 * RHO_AIR * aws**2
    force = q * area * cl / np.cos(gamma)
    side_sail_plane = force * ca.cos(awa - gamma)
    drive = force * ca.sin(awa - gamma)
    windage = 0.5 * RHO_AIR * aws**2 * sails.windage_cda_m2
    drive = drive - windage * ca.cos(awa)
    side_h = side_sail_plane * ca.cos(heel_rad) + windage * ca.sin(awa)
    pitch = _pitch_moment(sails, drive, side_sail_plane, z_ce, heel_rad, ca)
    yaw_moment = drive * z_ce * ca.sin(heel_rad) - side_h * sails.ce_lead_m
    drive, side_h, heel_moment, pitch = _with_hull_windage(
        sails, tws, twa_rad, speed, heel_rad, ca, drive, side_h, side_sail_plane * z_ce, pitch)
    return {"drive_N": drive, "side_N": side_h, "heel_moment_Nm": heel_moment,
            "yaw_moment_Nm": yaw_moment, "pitch_moment_Nm": pitch,
            "aws": aws, "awa": awa, "cl": cl,
            "cd": cl * np.tan(gamma), "z_ce": z_ce, "lift_N": force * np.cos(gamma),
            "sail_drag_N": force * np.sin(gamma),
            # the rig's effective height as ORC's upwind model has it (for the interaction)
            "h_eff_m": effective_span_correction(sails) * sail_tables()["kheff"](
                ca.fabs(awa) * 180.0 / np.pi, ca)[0] * sails.mast_height_m * reef}
