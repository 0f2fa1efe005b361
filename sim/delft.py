"""Forces on a sailing-yacht hull from the Delft Systematic Yacht Hull Series regressions.

One object, any scale: the geometry is given at one scale and :meth:`DelftHull.scaled` gives
the geometrically similar hull at another, so the virtual tank "tests" the model and the VPP
sails the ship with the same physics. Forces are in the course frame (x along the towing
direction, y horizontal to port, z up), moments about the reference point (on the waterline
above the LCB), signs as in carene's design notes: drag is the positive resistance, positive
leeway (sliding to starboard) gives a positive side force (to port) and a positive heel moment;
pitch moment is positive bow down.

Components and their sources (coefficient tables in ``carene/data``, see ``SOURCES.md``):

- **Viscous drag**: ITTC-1957 friction on LWL times the form factor ``1 + k``, on the heeled
  canoe-body wetted area (Keuning & Sonnenberg 1998, "KS 1998"); the keel and rudder (twice
  their lateral areas) on their own Reynolds numbers, on their mean chords (area over span),
  with Hoerner's foil form factor ``1 + 2 t/c + 60 (t/c)^4`` (as the DSYHS appendage method
  and ydeos do; shared data notes, item 7). The DSYHS itself uses 0.7 LWL and 1 + k = 1 for
  the canoe body and lets the residuary absorb the rest; carene uses the ITTC convention for
  the canoe body. That is the boat's hull the VPP sails (``foil_reynolds``). The virtual
  tank's hull keeps the foils on the hull's friction line with its form factor (the ITTC
  convention), so that the ITTC reduction recovers it exactly: at model scale the foils'
  short chords put them at 2-3e5, and Prohaska's form factor would read 1.32 for the true
  1.08. The laminar scale effect of an unstimulated model is the virtual tank's
  (:mod:`carene.sim.tank`, ``[model] turbulence_stimulation``).
- **Upright residuary resistance** of the canoe body: Keuning & Katgert (2008), Fn 0.15–0.75,
  with ``a0`` outside the bracket (checked against Sysser 1 in the shared data notes, sec. 9);
  KS 1998 (Fn 0.10–0.60, nine coefficients) is the alternative (``upright="ks1998"``); its
  ``a7(Fn 0.35) = 0.0223`` as three sources give (one copy's 0.0233 is a typo).
- **Change with heel**: KS 1998, ``dRrh(phi) = dRrh(20 deg) 6 phi^1.7``. Its ``LCB`` is taken
  as the DSYHS's own convention, % of LWL from midship, negative aft — the convention of the
  DSYHS data themselves (UCI set: -5 ... 0) and of the ydeos implementation; the Trimarchi and
  Meneghello codes use LCBfpp/LWL instead. The ``u5(Fn 0.45) = +0.2026`` of one copy is a typo
  (four sources give -0.2026, as in our table).
- **Keel residuary resistance**: KS 1998, ``Rrk/(Vk rho g) = A0 + A1 T/BWL + A2 X + A3 Vc/Vk``
  with ``X = (Tc + Zcbk)/Vk^(1/3)``: the depth of the keel's centre of buoyancy below the
  waterline (``Zcbk`` below the canoe body) over the keel's length scale, as in the ydeos
  code. The other published form, ``(Tc + Zcbk)^3/Vk``, is that ratio cubed: dimensionless
  too (a length cubed over a volume), not a slip of units, but it makes ``A2`` multiply a
  different quantity, and the two cannot both fit one set of coefficients. The linear form
  is kept because ``A2`` as tabulated then gives keel residuaries of a few per cent of the
  total, as the DSYHS keel series measured, where the cube (about 17 times larger for this
  fin) would make the keel's term dominate the hull's; ``T - Zcbk`` (Trimarchi, gvpp, Zcbk
  below the waterline) measures a depth from the keel tip instead. Here
  ``keel_cb_depth_m`` is the depth of the keel's volume centroid below the *waterline*
  (``Tc + Zcbk``). Its heel change: ``Vk rho g Ch Fn^2 phi`` with ``LWL/Vc^(1/3)`` a cube
  root (gvpp's ``**1/3`` is a precedence bug).
- **Side force**: Keuning & Verwerft (2009) lifting-surface method (effective aspect ratio with
  the hull as a mirror, Whicker & Fehlner lift slope, zero-lift leeway with heel, keel downwash
  on the rudder, hull and heel influence factors), with a smooth stall limit ``CL_max tanh``.
- **Induced resistance**: KS 1998 effective draft ``Te``, ``Ri = Fh^2 / (pi Te^2 q)``.
- **The foils' lift-dependent drag** (not in the DSYHS, whose tests had the rudder at zero):
  each foil's profile drag rises with its lift, ``0.01 CL^2 q A`` (section data), and past
  the stall incidence ``CL_max / (dCL/dalpha)`` separated flow adds ``1.2 sin^2(alpha) q A``;
  the rudder's helm adds its own induced drag, ``(CL(delta) - CL(0))^2 / (pi e AR) q_r A_r``
  (e = 0.9), the part of its lift the whole boat's ``Te`` does not see, being carried on the
  rudder's short span. So a helm costs drag, and a stalled rudder a lot of it.
- **Trim** (not in the DSYHS): a quadratic penalty about an optimum trim that stays 1 deg bow
  down up to Fn 0.2, moves bow up at higher speed (-1.7 deg at Fn 0.47) and shifts bow down
  with heel (0.3 deg per 10 deg), as the reference paper (Roncin) reports. Its size per square
  degree, ``1e-4 (Fn/0.2)^6 / (1 + (Fn/0.35)^6) rho g Vc``, is 1.5 % of drag at Fn 0.19 and
  3.5 % at Fn 0.47, and fades like Fn^6 at low speed as wave-making does, so the low-speed
  upright runs keep Prohaska's form. A model, documented as such.
- **Moments and sinkage**: the side force of each surface at its centre of effort: the canoe
  body's a quarter of LWL aft of the bow at Tc/3 (the Keuning & Verwerft implementation's
  "3/4 LWL" is measured forward from the aft end of the waterline, the same point; slender-body
  theory puts a hull's side force well forward, its yaw moment being close to Munk's
  ``-(a22 - a11) u v``), keel 0.43 of its depth, rudder 0.43 of its span below its root. The
  side force is horizontal; a foil's lift is normal to its heeled span, ``F / cos(heel)``,
  and acts at the distance ``z`` along the span from the waterline, so its heeling moment is
  ``F z / cos(heel)``; drag at half the canoe-body draft; the pitch
  moment that holds the model at its trim against the hydrostatic and dynamic trimming moment
  (longitudinal GM from ``I_L = 0.045 LWL^3 BWL``, dynamic trim 1.5 deg bow up at Fn 0.45);
  sinkage ``0.04 Fn^2 LWL (1 + 0.3 sin^2 phi)``. Plausible models, Froude-scaled, documented.

Symmetry holds by construction: drag, pitch moment and sinkage are even, side force, heel and
yaw moments odd, in (heel, leeway) jointly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from carene.sim.splines import PchipInterpolator

from carene.fits.friction import ittc1957
from carene.fits.water import GRAVITY, Water

__all__ = ["HullGeometry", "DelftHull", "FORCE_COLUMNS", "upright_residuary", "hoerner_foil_form_factor"]

#: Lift-dependent profile drag of a foil section, CD_p = K CL^2 (smooth NACA 00xx sections at
#: Re ~ 1e6: the section drag rises from about 0.006 at zero lift by 0.005-0.008 at CL 0.8,
#: Abbott & von Doenhoff, "Theory of wing sections", 1959, app. IV; an estimate).
PROFILE_DRAG_K = 0.01
#: Separated flow past the stall: CD90 sin^2(alpha), CD90 of a flat plate of this aspect
#: ratio (Hoerner, "Fluid-dynamic drag", 1965, ch. 3), faded in over STALL_WIDTH_RAD about
#: the stall incidence CL_max / (dCL/dalpha).
STALL_CD90 = 1.2
STALL_WIDTH_RAD = np.radians(2.0)
#: Span efficiency of the foils' own induced drag (Keuning & Verwerft 2009, e = 0.9).
FOIL_SPAN_EFFICIENCY = 0.9


def hoerner_foil_form_factor(thickness_ratio):
    """Hoerner's form factor of a foil section, ``1 + 2 t/c + 60 (t/c)^4``."""
    t = np.asarray(thickness_ratio, float)
    return 1.0 + 2.0 * t + 60.0 * t**4

FORCE_COLUMNS = ["drag_N", "side_force_N", "heel_moment_Nm", "pitch_moment_Nm",
                 "yaw_moment_Nm", "sinkage_mm"]


def _table(name: str) -> dict:
    """An embedded coefficient table as columns (:func:`carene.columns.read_data_columns`:
    the numbers pandas' ``read_csv`` reads, without importing pandas)."""
    from carene.columns import read_data_columns

    return read_data_columns(name)


@lru_cache(maxsize=None)
def _fn_interp(name: str, x_col: str, scale: float = 1.0):
    t = _table(name)
    x = np.asarray(t[x_col], float)
    y = np.column_stack([t[c] for c in t if c != x_col]).astype(float) * scale
    return x, PchipInterpolator(x, y, axis=0, extrapolate=False)


def upright_residuary(fn, lwl, bwl, tc, vc, cp, cm, lcb_fraction, lcf_fraction, aw, sc,
                      method: str = "kk2008"):
    """Upright residuary resistance of the canoe body per unit weight, ``Rrh / (rho g Vc)``.

    ``method`` is ``"kk2008"`` (Keuning & Katgert 2008, a0 outside the bracket, Fn 0.15–0.75)
    or ``"ks1998"`` (Keuning & Sonnenberg 1998, Fn 0.10–0.60). Below the table the value fades
    like Fn^6 (wave-making coefficient ~ Fn^4); above it the last coefficients hold. Negative
    regression values (small hulls at low Fn) are set to zero.
    """
    fn = np.asarray(fn, float)
    ratio = vc ** (1 / 3) / lwl
    if method == "kk2008":
        x, f = _fn_interp("dsyhs_kk2008_upright_rr_coefficients.csv", "Fn")
        c = f(np.clip(fn, x[0], x[-1]))
        a = [c[..., i] for i in range(8)]
        val = a[0] + (a[1] * lcb_fraction + a[2] * cp + a[3] * vc ** (2 / 3) / aw
                      + a[4] * bwl / lwl + a[5] * lcb_fraction / lcf_fraction + a[6] * bwl / tc
                      + a[7] * cm) * ratio
    elif method == "ks1998":
        x, f = _fn_interp("dsyhs_ks1998_upright_rr_coefficients.csv", "Fn")
        c = f(np.clip(fn, x[0], x[-1]))
        a = [c[..., i] for i in range(9)]
        val = a[0] + (a[1] * lcb_fraction + a[2] * cp + a[3] * vc ** (2 / 3) / aw
                      + a[4] * bwl / lwl) * ratio \
            + (a[5] * vc ** (2 / 3) / sc + a[6] * lcb_fraction / lcf_fraction
               + a[7] * lcb_fraction**2 + a[8] * cp**2) * ratio
    else:
        raise ValueError(f"upright must be 'kk2008' or 'ks1998', got {method!r}")
    val = np.maximum(val, 0.0)
    return np.where(fn < x[0], val * (np.maximum(fn, 1e-9) / x[0]) ** 6, val)


@dataclass(frozen=True)
class HullGeometry:
    """Hull and appendage particulars at one scale (SI; fractions of LWL from the bow).

    ``displacement_kg`` and ``water_density`` fix the nominal canoe-body volume; the
    displacement of a run changes the draft by parallel sinkage over the waterplane.
    """

    lwl_m: float
    bwl_m: float
    tc_m: float
    draft_m: float
    cp: float
    cm: float
    lcb_fraction: float
    lcf_fraction: float
    waterplane_area_m2: float
    wetted_area_m2: float
    displacement_kg: float
    keel_span_m: float
    keel_area_m2: float
    keel_tip_root_ratio: float
    keel_volume_m3: float
    keel_cb_depth_m: float
    keel_sweep_deg: float
    rudder_span_m: float
    rudder_area_m2: float
    keel_x_m: float = 0.0
    rudder_x_m: float = 0.0
    form_factor: float = 1.08
    water_density: float = 999.1
    keel_thickness_ratio: float = 0.10     # t/c of the keel's section (Hoerner form factor)
    rudder_thickness_ratio: float = 0.10

    @property
    def keel_chord_m(self) -> float:
        """Mean chord of the keel (area over span), its friction length."""
        return self.keel_area_m2 / self.keel_span_m

    @property
    def rudder_chord_m(self) -> float:
        return self.rudder_area_m2 / self.rudder_span_m

    def scaled(self, factor: float) -> "HullGeometry":
        """The geometrically similar hull ``factor`` times larger (same water density)."""
        f = float(factor)
        lengths = ["lwl_m", "bwl_m", "tc_m", "draft_m", "keel_span_m", "keel_cb_depth_m",
                   "rudder_span_m", "keel_x_m", "rudder_x_m"]
        areas = ["waterplane_area_m2", "wetted_area_m2", "keel_area_m2", "rudder_area_m2"]
        kw = {k: getattr(self, k) * f for k in lengths}
        kw.update({k: getattr(self, k) * f**2 for k in areas})
        kw["keel_volume_m3"] = self.keel_volume_m3 * f**3
        kw["displacement_kg"] = self.displacement_kg * f**3
        return replace(self, **kw)

    @property
    def canoe_volume_m3(self) -> float:
        return self.displacement_kg / self.water_density - self.keel_volume_m3


def _lift_slope(aspect: float, sweep_rad: float = 0.0) -> float:
    """Whicker & Fehlner lift slope per radian of a foil of effective aspect ratio ``aspect``."""
    c = np.cos(sweep_rad)
    return 5.7 * aspect / (1.8 + c * np.sqrt(aspect**2 / c**4 + 4.0))


@dataclass(frozen=True)
class DelftHull:
    """Hull forces from the DSYHS regressions (see the module notes for every model).

    Parameters
    ----------
    geometry : HullGeometry
    upright : {"kk2008", "ks1998"}
        Regression for the upright residuary resistance of the canoe body.
    cl_max : float
        Stall limit of the keel and rudder lift coefficients.
    foil_reynolds : bool
        Keel and rudder friction on their own Reynolds numbers with Hoerner's form factor
        (the boat's hull, :func:`carene.sim.boat.delft_hull`), or on the hull's friction line
        with its form factor (the ITTC convention; the virtual tank's hull, built by
        :meth:`from_particulars`, so that the ITTC reduction recovers it exactly: with the
        foils on their own Re at model scale, 2-3e5, Prohaska's form factor would read 1.32
        for the true 1.08).
    """

    geometry: HullGeometry
    upright: str = "kk2008"
    cl_max: float = 1.2
    foil_reynolds: bool = True

    @classmethod
    def from_particulars(cls, model, **kw) -> "DelftHull":
        """Build from a campaign's model particulars (``[model]`` and ``[hull]``); the
        foils on the hull's friction line unless ``foil_reynolds=True`` is passed."""
        kw.setdefault("foil_reynolds", False)
        h = dict(model.hull)
        need = ["bwl_m", "tc_m", "draft_m", "cp", "cm", "lcb_fraction", "lcf_fraction",
                "waterplane_area_m2", "keel_span_m", "keel_area_m2", "keel_tip_root_ratio",
                "keel_volume_m3", "keel_cb_depth_m", "keel_sweep_deg", "rudder_span_m",
                "rudder_area_m2"]
        missing = [k for k in need if k not in h]
        if missing:
            raise ValueError(f"the [hull] section lacks {', '.join(missing)}")
        g = HullGeometry(lwl_m=model.lwl_m, wetted_area_m2=model.wetted_area_m2,
                         displacement_kg=model.displacement_kg,
                         **{k: h[k] for k in need},
                         keel_x_m=h.get("keel_x_m", 0.0), rudder_x_m=h.get("rudder_x_m", 0.0),
                         form_factor=h.get("form_factor", 1.08),
                         keel_thickness_ratio=h.get("keel_thickness_ratio", 0.10),
                         rudder_thickness_ratio=h.get("rudder_thickness_ratio",
                                                      h.get("keel_thickness_ratio", 0.10)))
        return cls(g, **kw)

    def scaled(self, factor: float) -> "DelftHull":
        """The same hull ``factor`` times larger (``factor = lambda`` from model to ship)."""
        return replace(self, geometry=self.geometry.scaled(factor))

    # ---------------------------------------------------------------- geometry at a displacement
    def _hydrostatics(self, displacement_kg, rho):
        g = self.geometry
        vc0 = g.canoe_volume_m3
        vc = np.maximum(np.asarray(displacement_kg, float) / rho - g.keel_volume_m3, 0.2 * vc0)
        dz = (vc - vc0) / g.waterplane_area_m2          # parallel sinkage
        tc = g.tc_m + dz
        t_total = g.draft_m + dz
        # DSYHS wetted area formula Sc = (1.97 + 0.171 BWL/Tc)(0.65/Cm)^(1/3) sqrt(Vc LWL),
        # used as a ratio to the given area at the nominal displacement.
        def sc(v, t):
            return (1.97 + 0.171 * g.bwl_m / t) * np.sqrt(v * g.lwl_m)
        s_canoe = g.wetted_area_m2 * sc(vc, tc) / sc(vc0, g.tc_m)
        return vc, tc, t_total, s_canoe

    # ---------------------------------------------------------------- the regressions
    def _rr_upright(self, fn, vc, tc, sc):
        g = self.geometry
        return upright_residuary(fn, g.lwl_m, g.bwl_m, tc, vc, g.cp, g.cm, g.lcb_fraction,
                                 g.lcf_fraction, g.waterplane_area_m2, sc, self.upright)

    def _rr_heel(self, fn, heel_rad, tc):
        g = self.geometry
        x, f = _fn_interp("dsyhs_ks1998_heel20_delta_rr_coefficients_x1e-3.csv", "Fn", 1e-3)
        c = f(np.clip(fn, x[0], x[-1]))
        lcb = (0.5 - g.lcb_fraction) * 100.0      # % LWL from midship, negative aft
        u = [c[..., i] for i in range(6)]
        b_t = g.bwl_m / tc
        d20 = u[0] + u[1] * g.lwl_m / g.bwl_m + u[2] * b_t + u[3] * b_t**2 + u[4] * lcb + u[5] * lcb**2
        d20 = np.where(fn < x[0], d20 * (np.maximum(fn, 1e-9) / x[0]) ** 6, d20)
        return d20 * 6.0 * np.abs(heel_rad) ** 1.7

    def _rr_keel(self, fn, vc, tc, t_total, heel_rad):
        g = self.geometry
        vk = g.keel_volume_m3
        x, f = _fn_interp("dsyhs_ks1998_keel_rr_coefficients.csv", "Fn")
        c = f(np.clip(fn, x[0], x[-1]))
        depth = g.keel_cb_depth_m + (tc - g.tc_m)
        val = c[..., 0] + c[..., 1] * t_total / g.bwl_m + c[..., 2] * depth / vk ** (1 / 3) \
            + c[..., 3] * vc / vk
        val = np.maximum(val, 0.0)
        val = np.where(fn < x[0], val * (np.maximum(fn, 1e-9) / x[0]) ** 6, val)
        ch = (-3.5837 * tc / t_total - 0.0518 * g.bwl_m / tc + 0.5958 * g.bwl_m / t_total
              + 0.2055 * g.lwl_m / vc ** (1 / 3))
        return val + ch * fn**2 * np.abs(heel_rad)        # both per (Vk rho g)

    def _wetted_heel_factor(self, heel_deg, tc):
        g = self.geometry
        t = _table("dsyhs_ks1998_heeled_wetted_area_coefficients.csv")
        h = np.r_[0.0, np.asarray(t["heel_deg"], float)]
        b_t = g.bwl_m / tc
        s = np.column_stack([t[c] for c in ("s0", "s1", "s2", "s3")]).astype(float)
        ah = np.abs(np.asarray(heel_deg, float))
        ah_b, bt_b = np.broadcast_arrays(ah, b_t)
        vals = np.stack([np.zeros_like(bt_b)] + [s[i, 0] + s[i, 1] * bt_b + s[i, 2] * bt_b**2
                                                 + s[i, 3] * g.cm for i in range(len(s))], -1)
        idx = np.clip(np.searchsorted(h, ah_b, side="right") - 1, 0, len(h) - 2)
        w = np.clip((ah_b - h[idx]) / (h[idx + 1] - h[idx]), 0.0, 1.0)
        lo = np.take_along_axis(vals, idx[..., None], -1)[..., 0]
        hi = np.take_along_axis(vals, (idx + 1)[..., None], -1)[..., 0]
        corr = lo + w * (hi - lo)
        return 1.0 + corr / 100.0

    def _effective_draft(self, fn, heel_deg, tc, t_total):
        g = self.geometry
        t = _table("dsyhs_ks1998_effective_draft_coefficients.csv")
        h = np.asarray(t["heel_deg"], float)
        coef = PchipInterpolator(h, np.column_stack([t[c] for c in t if c != "heel_deg"])
                                 .astype(float), axis=0)
        c = coef(np.clip(np.abs(heel_deg), h[0], h[-1]))
        r = tc / t_total
        te_t = c[..., 0] * r + c[..., 1] * r**2 + c[..., 2] * g.bwl_m / tc + c[..., 3] * g.keel_tip_root_ratio
        return t_total * te_t * (c[..., 4] + c[..., 5] * fn)

    # ---------------------------------------------------------------- side force (KV 2009)
    def _lift(self, speed, heel_rad, leeway_deg, tc, rho, rudder_deg=0.0):
        """Keel, rudder and canoe-body side forces (N, horizontal)."""
        f = self._foils(speed, heel_rad, leeway_deg, tc, rho, rudder_deg)
        return f["keel"], f["rudder"], f["canoe"]

    def _foils(self, speed, heel_rad, leeway_deg, tc, rho, rudder_deg=0.0):
        """The side forces, the foils' lift coefficients and incidences (rad), as a dict."""
        g = self.geometry
        ar_k = 2.0 * g.keel_span_m**2 / g.keel_area_m2
        ar_r = 2.0 * g.rudder_span_m**2 / g.rudder_area_m2
        slope_k = _lift_slope(ar_k, np.radians(g.keel_sweep_deg))
        slope_r = _lift_slope(ar_r)
        beta0 = np.sign(heel_rad) * (0.405 * g.bwl_m / tc * np.abs(heel_rad)) ** 2   # deg
        a_k = np.radians((leeway_deg - beta0) * np.cos(heel_rad))
        cl_k = self.cl_max * np.tanh(slope_k * a_k / self.cl_max)
        eps = np.sign(cl_k) * np.degrees((0.136 + 0.001 * np.degrees(np.abs(heel_rad)) / 15.0)
                                         * np.sqrt(np.abs(cl_k) / ar_k))
        a_r = np.radians((leeway_deg - beta0 - eps + rudder_deg) * np.cos(heel_rad))
        cl_r = self.cl_max * np.tanh(slope_r * a_r / self.cl_max)
        c_hull = 1.0 + 1.80 * tc / g.keel_span_m
        c_heel = 1.0 - 0.382 * np.abs(heel_rad)
        q = 0.5 * rho * speed**2
        l_k = c_hull * c_heel * q * g.keel_area_m2 * cl_k
        l_r = c_hull * c_heel * 0.5 * rho * (0.9 * speed) ** 2 * g.rudder_area_m2 * cl_r
        l_h = (l_k + l_r) * (1.0 - 1.0 / c_hull)
        return {"keel": l_k / c_hull, "rudder": l_r / c_hull, "canoe": l_h, "cl_keel": cl_k,
                "cl_rudder": cl_r, "alpha_keel": a_k, "alpha_rudder": a_r, "ar_keel": ar_k,
                "ar_rudder": ar_r, "slope_keel": slope_k, "slope_rudder": slope_r}

    def _foil_drag(self, speed, heel_rad, leeway_deg, tc, rho, rudder_deg):
        """Lift-dependent drag of the keel and rudder (N): profile, stall and the helm's
        induced drag (see the module notes)."""
        g = self.geometry
        f = self._foils(speed, heel_rad, leeway_deg, tc, rho, rudder_deg)
        f0 = self._foils(speed, heel_rad, leeway_deg, tc, rho, 0.0 * np.asarray(rudder_deg))
        q = 0.5 * rho * speed**2
        q_r = 0.5 * rho * (0.9 * speed) ** 2

        def viscous(cl, alpha, slope):
            stall_alpha = self.cl_max / slope
            gate = 0.5 * (1.0 + np.tanh((np.abs(alpha) - stall_alpha) / STALL_WIDTH_RAD))
            return PROFILE_DRAG_K * cl**2 + STALL_CD90 * np.sin(alpha) ** 2 * gate

        d_keel = q * g.keel_area_m2 * viscous(f["cl_keel"], f["alpha_keel"], f["slope_keel"])
        helm = f["cl_rudder"] - f0["cl_rudder"]
        d_rudder = q_r * g.rudder_area_m2 * (
            viscous(f["cl_rudder"], f["alpha_rudder"], f["slope_rudder"])
            + helm**2 / (np.pi * FOIL_SPAN_EFFICIENCY * f["ar_rudder"]))
        return d_keel, d_rudder

    def _wetted_areas(self, heel_deg, tc, s_canoe):
        """The canoe body's wetted area heeled, and with the keel's and rudder's (m^2)."""
        g = self.geometry
        canoe_area = s_canoe * self._wetted_heel_factor(heel_deg, tc)
        return canoe_area, canoe_area + 2 * (g.keel_area_m2 + g.rudder_area_m2)

    def wetted_area_m2(self, heel_deg, displacement_kg, water: Water) -> np.ndarray:
        """The wetted area (m^2, canoe body heeled, keel and rudder) at these heels and
        displacements: :meth:`forces`' ``wetted_area_m2`` without the rest (the hull table
        of a fitted hull needs it alone)."""
        heel, disp = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, float))
                                           for a in (heel_deg, displacement_kg)))
        _, tc, _, s_canoe = self._hydrostatics(disp, water.rho)
        return self._wetted_areas(heel, tc, s_canoe)[1]

    # ---------------------------------------------------------------- the whole torsor
    def forces(self, speed_mps, heel_deg, trim_deg, leeway_deg, displacement_kg,
               water: Water, rudder_deg=0.0):
        """The six measured quantities and their components, one row per point (a
        DataFrame of :meth:`force_columns`).

        Parameters
        ----------
        speed_mps, heel_deg, trim_deg, leeway_deg, displacement_kg : array_like
            The five factors at this hull's scale (broadcast together).
        water : Water
            Density and viscosity of the water the hull moves in.
        rudder_deg : array_like
            Rudder angle (0 in the tank).
        """
        import pandas as pd

        return pd.DataFrame(self.force_columns(speed_mps, heel_deg, trim_deg, leeway_deg,
                                               displacement_kg, water, rudder_deg))

    def force_columns(self, speed_mps, heel_deg, trim_deg, leeway_deg, displacement_kg,
                      water: Water, rudder_deg=0.0, expand: bool = True) -> dict:
        """:meth:`forces` as ``{column: array}`` (the hull table's tabulation reads a few
        columns of fifty thousand points: the same numbers without a DataFrame's copy).

        ``expand=False`` leaves the factors as they broadcast, and each column in the shape
        of the factors it depends on: factors given on a grid's axes (speed, heel, trim and
        leeway along one, the rudder along another) compute what the rudder does not change
        once per rudder-free point, every value the same as on the grid expanded (the same
        operations on the same numbers, element by element)."""
        g = self.geometry
        factors = [np.atleast_1d(np.asarray(a, float)) for a in (
            speed_mps, heel_deg, trim_deg, leeway_deg, displacement_kg, rudder_deg)]
        v, heel, trim, lee, disp, rud = np.broadcast_arrays(*factors) if expand else factors
        rho, nu = water.rho, water.nu
        heel_rad = np.radians(heel)
        vc, tc, t_total, s_canoe = self._hydrostatics(disp, rho)
        fn = v / np.sqrt(GRAVITY * g.lwl_m)
        q = 0.5 * rho * v**2
        rhogv = rho * GRAVITY * vc

        canoe_area, area = self._wetted_areas(heel, tc, s_canoe)
        cf = ittc1957(v * g.lwl_m / nu)
        # the keel and rudder on their own Reynolds numbers (mean chords) and form factors
        if self.foil_reynolds:
            cf_keel = ittc1957(np.maximum(v, 1e-6) * g.keel_chord_m / nu)
            cf_rudder = ittc1957(np.maximum(v, 1e-6) * g.rudder_chord_m / nu)
            r_friction = q * (g.form_factor * canoe_area * cf
                              + hoerner_foil_form_factor(g.keel_thickness_ratio) * 2
                              * g.keel_area_m2 * cf_keel
                              + hoerner_foil_form_factor(g.rudder_thickness_ratio) * 2
                              * g.rudder_area_m2 * cf_rudder)
        else:
            cf_keel = cf_rudder = cf
            r_friction = g.form_factor * q * area * cf
        r_upright = self._rr_upright(fn, vc, tc, s_canoe) * rhogv
        r_heel = self._rr_heel(fn, heel_rad, tc) * rhogv
        r_keel = self._rr_keel(fn, vc, tc, t_total, heel_rad) * rho * GRAVITY * g.keel_volume_m3
        theta_opt = 1.0 - 10.0 * np.maximum(fn - 0.2, 0.0) + 0.03 * np.abs(heel)
        # Fades like Fn^6 at low speed, as wave-making does (Prohaska's form), and grows
        # no faster than Fn^0 at high speed.
        r_trim = 1e-4 * (fn / 0.2) ** 6 / (1.0 + (fn / 0.35) ** 6) * (trim - theta_opt) ** 2 * rhogv
        l_k, l_r, l_h = self._lift(v, heel_rad, lee, tc, rho, rud)
        side = l_k + l_r + l_h
        te = self._effective_draft(fn, heel, tc, t_total)
        r_induced = np.where(q > 0, side**2 / (np.pi * te**2 * np.maximum(q, 1e-12)), 0.0)
        d_keel, d_rudder = self._foil_drag(v, heel_rad, lee, tc, rho, rud)
        drag = r_friction + r_upright + r_heel + r_keel + r_trim + r_induced + d_keel + d_rudder

        # Centres of effort (depth below the waterline, x forward of the reference point).
        x_ref = g.lcb_fraction * g.lwl_m
        z_h, x_h = tc / 3.0, x_ref - 0.25 * g.lwl_m      # a quarter of LWL aft of the bow
        z_k, x_k = 0.43 * (tc + g.keel_span_m), -g.keel_x_m
        z_r, x_r = 0.5 * tc + 0.43 * g.rudder_span_m, -g.rudder_x_m
        cos_h = np.cos(heel_rad)
        # each horizontal side force F is the lift F / cos(heel) normal to the heeled span,
        # acting at the distance z along the span
        heel_moment = (l_h * z_h + l_k * z_k + l_r * z_r) / cos_h
        yaw_moment = l_h * x_h + l_k * x_k + l_r * x_r
        i_l = 0.045 * g.lwl_m**3 * g.bwl_m
        theta_dyn = -1.5 * (fn / 0.45) ** 3
        pitch = drag * 0.5 * tc - rho * GRAVITY * i_l * np.radians(trim - theta_dyn)
        sinkage = 0.04 * fn**2 * g.lwl_m * (1.0 + 0.3 * np.sin(heel_rad) ** 2)

        return {
            "drag_N": drag, "side_force_N": side, "heel_moment_Nm": heel_moment,
            "pitch_moment_Nm": pitch, "yaw_moment_Nm": yaw_moment, "sinkage_mm": sinkage * 1e3,
            "friction_N": r_friction, "residuary_upright_N": r_upright, "residuary_heel_N": r_heel,
            "keel_residuary_N": r_keel, "trim_N": r_trim, "induced_N": r_induced,
            "keel_lift_drag_N": d_keel, "rudder_lift_drag_N": d_rudder,
            "canoe_side_force_N": l_h, "keel_side_force_N": l_k, "rudder_side_force_N": l_r,
            "canoe_yaw_moment_Nm": l_h * x_h,
            "wetted_area_m2": area, "froude": fn, "reynolds": v * g.lwl_m / nu, "cf": cf,
            "keel_cf": cf_keel, "rudder_cf": cf_rudder,
        }
