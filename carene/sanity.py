"""Physical sense of the values a person gives carene, checked where they enter.

The readers (:mod:`carene.doe.campaign`, :mod:`carene.sim.boat`, :mod:`carene.fits.hull`, the
run-sheet and measurement readers here) already check types and signs; these checks catch
values of the right type and sign that no hull, tank or measurement could have — a scale of
1e9, a model of 1e6 m, speeds in km/h, drag in mN — which otherwise give plausible-looking
output. Each fault is one :class:`~carene.inputs.InputError` naming the file, the line and the
range expected. The bands are wide on purpose (a factor of a few around any yacht or towing
tank), so that they refuse units and typing errors, not unusual designs.

Sources of the bands:

- block coefficient C_B = ∇ / (L B T) between 0.2 and 0.8 (sailing yachts' canoe bodies
  0.3 to 0.45, ships up to 0.85: Larsson & Eliasson, *Principles of Yacht Design*, ch. 3; the
  Delft series spans 0.35 to 0.41 by its Cp x Cm);
- wetted area against sqrt(∇ L): about 2.6 to 3.0 for displacement hulls (Denny–Mumford's
  S = 1.7 L T + ∇ / T), accepted from 1.5 to 6;
- towing-tank models 0.3 to 20 m long, scales 1 to 100 (ITTC 7.5-01-01-01, model
  manufacture);
- Froude number 0.02 to 2, model Reynolds number 1e5 to 1e10 (below 1e5 no friction line
  holds: ITTC 7.5-02-02-01 asks for turbulent flow on the model);
- the total resistance coefficient of a measured run, C_T = R / (½ ρ V² S), 2e-4 to 0.2
  (a yacht model's 0.003 to 0.02 including induced and heeled resistance; a factor of a
  thousand off is a unit error: mN or kN for N);
- the form factor 1 + k: refused outside 0.8 to 2, a warning outside 1.0 to 1.5 (yachts
  1.05 to 1.3 by Prohaska: ITTC 7.5-02-02-01 and Larsson & Eliasson).
"""

from __future__ import annotations

import math

import numpy as np

from carene.inputs import InputError

__all__ = ["BLOCK_COEFFICIENT", "FORM_FACTOR_REFUSED", "FORM_FACTOR_PLAUSIBLE", "check_campaign",
           "check_runs", "check_boat", "form_factor_verdict", "check_finite_option",
           "read_runs", "check_reduction_inputs"]

G = 9.80665
#: Densities (kg/m3) and fresh water's kinematic viscosity (m2/s) at 15 °C (ITTC 2011): the
#: bands below are wide enough that the temperature does not matter.
RHO = {"fresh": 999.1, "sea": 1025.9}
NU_FRESH = 1.1386e-6

BLOCK_COEFFICIENT = (0.2, 0.8)
WETTED_AREA_RATIO = (1.5, 6.0)          # S / sqrt(volume * L)
SLENDERNESS = (3.0, 15.0)               # L / volume^(1/3), when beam and draft are not given
MODEL_LWL_M = (0.3, 20.0)
SHIP_LWL_M = (1.0, 150.0)
SCALE = (1.0, 100.0)
FROUDE = (0.02, 2.0)
REYNOLDS = (1e5, 1e10)
CT_MEASURED = (2e-4, 0.2)
FORM_FACTOR_REFUSED = (0.8, 2.0)
FORM_FACTOR_PLAUSIBLE = (1.0, 1.5)
MAX_HEEL_DEG = (5.0, 90.0)


def _outside(value, band) -> bool:
    return not (band[0] <= value <= band[1])


def _hull_form(what: str, lwl_m: float, bwl_m, tc_m, displacement_kg: float,
               wetted_area_m2, rho: float, src: str, line) -> None:
    """Displacement against the volume the dimensions allow, and the wetted area against it."""
    volume = displacement_kg / rho
    if bwl_m and tc_m:
        cb = volume / (lwl_m * bwl_m * tc_m)
        if _outside(cb, BLOCK_COEFFICIENT):
            raise InputError(
                f"{what}: a displacement of {displacement_kg:g} kg in a hull of {lwl_m:g} x "
                f"{bwl_m:g} x {tc_m:g} m (LWL x BWL x Tc) gives a block coefficient of {cb:.3g}; "
                f"expected {BLOCK_COEFFICIENT[0]:g} to {BLOCK_COEFFICIENT[1]:g} (check the units "
                "and the scale)", src, line)
    else:
        sl = lwl_m / volume ** (1 / 3)
        if _outside(sl, SLENDERNESS):
            raise InputError(
                f"{what}: a displacement of {displacement_kg:g} kg on {lwl_m:g} m of waterline "
                f"gives L/volume^(1/3) = {sl:.3g}; expected {SLENDERNESS[0]:g} to "
                f"{SLENDERNESS[1]:g}", src, line)
    if wetted_area_m2 is not None:
        ratio = wetted_area_m2 / math.sqrt(volume * lwl_m)
        if _outside(ratio, WETTED_AREA_RATIO):
            raise InputError(
                f"a wetted area of {wetted_area_m2:g} m2 for {displacement_kg:g} kg on "
                f"{lwl_m:g} m is {ratio:.3g} sqrt(volume x LWL); expected "
                f"{WETTED_AREA_RATIO[0]:g} to {WETTED_AREA_RATIO[1]:g} (about 2.7 for a "
                "displacement hull)", src, line)


def check_campaign(campaign, loc) -> None:
    """The physical sense of a campaign's particulars: scale, model length, wetted area and
    displacement against the hull's dimensions (block coefficient), at every displacement
    level. Raises :class:`InputError` at the key's line."""
    src, m = campaign.source, campaign.model
    for section, seed in (("plan", campaign.plan.seed),
                          ("virtual_tank", campaign.virtual_tank.get("seed", 0))):
        if seed is not None and seed < 0:
            raise InputError(f"{section}.seed = {seed}; expected a whole number 0 or more",
                             src, loc.line(section, "seed"))
    if _outside(m.scale, SCALE):
        raise InputError(f"model.scale = {m.scale:g}; expected a scale L_ship / L_model of "
                         f"{SCALE[0]:g} to {SCALE[1]:g}", src, loc.line("model", "scale"))
    if _outside(m.lwl_m, MODEL_LWL_M):
        raise InputError(f"model.lwl_m = {m.lwl_m:g} m; a towing-tank model is "
                         f"{MODEL_LWL_M[0]:g} to {MODEL_LWL_M[1]:g} m long", src,
                         loc.line("model", "lwl_m"))
    rho = RHO[campaign.tank.water if campaign.tank is not None else "fresh"]
    bwl, tc = m.hull.get("bwl_m"), m.hull.get("tc_m")
    _hull_form("model.displacement_kg", m.lwl_m, bwl, tc, m.displacement_kg, None, rho, src,
               loc.line("model", "displacement_kg"))
    _hull_form("model.wetted_area_m2", m.lwl_m, None, None, m.displacement_kg,
               m.wetted_area_m2, rho, src, loc.line("model", "wetted_area_m2"))
    disp = next((f for f in campaign.factors if f.column == "displacement_kg"), None)
    if disp is not None:
        for level in disp.levels:
            _hull_form(f"the displacement level {level:g} kg", m.lwl_m, bwl, tc, level, None,
                       rho, src, loc.line("factors", "displacement_kg"))
    speed = next((f for f in campaign.factors if f.column == "speed_mps"), None)
    if speed is not None:
        for v in speed.levels:
            fn = v / math.sqrt(G * m.lwl_m)
            if _outside(fn, FROUDE):
                raise InputError(f"the speed level {v:g} m/s is Fn {fn:.3g} on {m.lwl_m:g} m; "
                                 f"expected Fn {FROUDE[0]:g} to {FROUDE[1]:g} (speeds in m/s)",
                                 src, loc.line("factors", "speed_mps"))
    for name, block in (("prohaska", campaign.prohaska), ("upright_curve", campaign.upright_curve)):
        if block is None:
            continue
        for v in block.speeds_mps:
            fn = v / math.sqrt(G * m.lwl_m)
            if _outside(fn, FROUDE):
                raise InputError(f"{name}.speeds_mps: {v:g} m/s is Fn {fn:.3g} on {m.lwl_m:g} m;"
                                 f" expected Fn {FROUDE[0]:g} to {FROUDE[1]:g} (speeds in m/s)",
                                 src, loc.line(name, "speeds_mps"))
            if campaign.tank is not None:
                _tank_length(campaign.tank, v, src, loc.line(name, "speeds_mps"))


def _tank_length(tank, speed_mps: float, src, row) -> None:
    a = tank.carriage_acceleration_mps2
    need = tank.measuring_length_m + speed_mps ** 2 / a
    if need > tank.length_m:
        vmax = math.sqrt((tank.length_m - tank.measuring_length_m) * a)
        raise InputError(f"a run at {speed_mps:g} m/s needs {need:.1f} m of tank (acceleration "
                         f"at {a:g} m/s2, measuring length, deceleration); the tank is "
                         f"{tank.length_m:g} m (speeds up to {vmax:.2f} m/s)", src, row)


def check_runs(frame, campaign, source: str, measured: bool = False) -> None:
    """A run sheet or a measurement file (already checked column by column against the
    factors) against physics: run ids unique, every row's Froude and Reynolds numbers, the
    tank's length at its speed, Prohaska and upright-curve rows at their block's speeds, and
    (``measured``) the drag against the model's expected resistance order. ``frame`` is at
    model scale; rows are reported as file lines (header = line 1)."""
    from carene.doe.schedule import in_block

    runs = frame["run"].to_numpy(float)
    _, first, counts = np.unique(runs, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup = runs[first[counts > 1][0]]
        rows = np.flatnonzero(runs == dup)
        raise InputError(f"run {dup:g} appears {len(rows)} times (lines "
                         f"{', '.join(str(r + 2) for r in rows[:4])}); each run has one id",
                         source, int(rows[1]) + 2)
    m = campaign.model
    v = frame["speed_mps"].to_numpy(float)
    fn = v / math.sqrt(G * m.lwl_m)
    bad = np.flatnonzero((fn < FROUDE[0]) | (fn > FROUDE[1]))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"speed_mps = {v[i]:g} is Fn {fn[i]:.3g} on the {m.lwl_m:g} m model; "
                         f"expected Fn {FROUDE[0]:g} to {FROUDE[1]:g} (speeds in m/s)",
                         source, i + 2)
    re = v * m.lwl_m / NU_FRESH
    bad = np.flatnonzero((re < REYNOLDS[0]) | (re > REYNOLDS[1]))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"speed_mps = {v[i]:g} is a Reynolds number of {re[i]:.3g} on the "
                         f"{m.lwl_m:g} m model; expected {REYNOLDS[0]:.0e} to "
                         f"{REYNOLDS[1]:.0e}", source, i + 2)
    if campaign.tank is not None:
        vmax = math.sqrt((campaign.tank.length_m - campaign.tank.measuring_length_m)
                         * campaign.tank.carriage_acceleration_mps2)
        bad = np.flatnonzero(v > vmax * (1 + 1e-9))
        if bad.size:
            _tank_length(campaign.tank, float(v[bad[0]]), source, int(bad[0]) + 2)
    if {"block", "change"} & set(frame.columns):
        for name, block in (("prohaska", campaign.prohaska),
                            ("upright curve", campaign.upright_curve)):
            if block is None:
                continue
            rows = np.flatnonzero(in_block(frame, name))
            if not rows.size:
                continue
            article = "an" if name[0] in "aeiou" else "a"
            lv = np.asarray(block.speeds_mps)
            ok = np.isclose(v[rows, None], lv[None, :], rtol=1e-6, atol=1e-9).any(axis=1)
            if not ok.all():
                i = int(rows[np.flatnonzero(~ok)[0]])
                key = name.replace(" ", "_")
                raise InputError(f"{article} {name} run at speed_mps = {v[i]:g} is not one of the "
                                 f"campaign's {key}.speeds_mps ({', '.join(f'{x:g}' for x in lv)}"
                                 " m/s; speeds in m/s)", source, i + 2)
            # these blocks tow the hull upright and straight: a run at 7 deg of heel there was
            # taken into the upright curve, or silently left out of the upright table
            for col in ("heel_deg", "leeway_deg"):
                if col not in frame.columns:
                    continue
                a = frame[col].to_numpy(float)[rows]
                off = np.flatnonzero(~(np.abs(a) <= 1e-9))
                if off.size:
                    i = int(rows[off[0]])
                    raise InputError(f"{article} {name} run at {col} = {a[off[0]]:g} is not upright and "
                                     f"straight: the {name} block tows heel 0 and leeway 0",
                                     source, i + 2)
    if measured and "drag_N" in frame.columns:
        water = campaign.tank.water if campaign.tank is not None else "fresh"
        area = frame["wetted_area_m2"].to_numpy(float) if "wetted_area_m2" in frame.columns \
            else np.full(len(frame), m.wetted_area_m2)
        ct = frame["drag_N"].to_numpy(float) / (0.5 * RHO[water] * v ** 2 * area)
        bad = np.flatnonzero(~((ct >= CT_MEASURED[0]) & (ct <= CT_MEASURED[1])))
        if bad.size:
            i = int(bad[0])
            expect = 0.5 * RHO[water] * v[i] ** 2 * area[i]
            raise InputError(f"drag_N = {frame['drag_N'].iloc[i]:g} at {v[i]:g} m/s is C_T = "
                             f"{ct[i]:.3g}; expected {CT_MEASURED[0]:g} to {CT_MEASURED[1]:g} "
                             f"(about {0.006 * expect:.3g} N here; drag in newtons)",
                             source, i + 2)


def read_runs(path, campaign, extra_columns=(), measured: bool = False):
    """A run sheet or measurement file, read, checked against the campaign's factors
    (:func:`carene.doe.schedule.validate_run_sheet`) and against physics
    (:func:`check_runs`)."""
    from carene.doe.schedule import validate_run_sheet
    from carene.inputs import read_csv

    raw, extra = read_csv(path), list(extra_columns)
    if measured and getattr(campaign, "measurements", None) is not None:
        from carene.fits.tankfile import MEASURED_SPEED, apply_measurement_map

        # The tank's own columns and units; components it did not measure stay absent.
        raw = apply_measurement_map(raw, campaign.measurements, campaign.factors,
                                    campaign.held_columns, str(path))
        extra = [c for c in extra if c in raw.columns] + [MEASURED_SPEED]
    if measured and "wetted_area_m2" in raw.columns and "wetted_area_m2" not in extra:
        # Optional, but a number where given (the drag check divides by it).
        extra.append("wetted_area_m2")
    frame = validate_run_sheet(raw, campaign.factors, str(path), extra_columns=extra,
                               held=getattr(campaign, "held_columns", None))
    check_runs(frame, campaign, str(path), measured)
    return frame


def check_reduction_inputs(frame, source: str) -> None:
    """What the reduction's formulas need of measurements beyond :func:`check_runs`: every
    water temperature within the ITTC water formulas' range
    (:data:`carene.fits.water.T_RANGE_C`), every wetted area (where the file has the column)
    positive."""
    from carene.fits.water import T_RANGE_C

    temps = frame["water_temp_C"].to_numpy(float)
    bad = np.flatnonzero((temps < T_RANGE_C[0]) | (temps > T_RANGE_C[1]))
    if bad.size:
        raise InputError(f"water_temp_C = {temps[bad[0]]:g} °C is outside the formulas' range "
                         f"{T_RANGE_C[0]:g} to {T_RANGE_C[1]:g} °C", source, int(bad[0]) + 2)
    if "wetted_area_m2" in frame.columns:
        bad = np.flatnonzero(~(frame["wetted_area_m2"].to_numpy(float) > 0))
        if bad.size:
            raise InputError("wetted_area_m2 must be positive", source, int(bad[0]) + 2)


def form_factor_verdict(k: float) -> tuple[str | None, str | None]:
    """``(error, warning)`` for a form factor 1 + k found by Prohaska: an error outside
    :data:`FORM_FACTOR_REFUSED`, a warning outside :data:`FORM_FACTOR_PLAUSIBLE`."""
    if not math.isfinite(k) or _outside(k, FORM_FACTOR_REFUSED):
        return (f"Prohaska's 1 + k = {k:.4g} is outside {FORM_FACTOR_REFUSED[0]:g} to "
                f"{FORM_FACTOR_REFUSED[1]:g}: the drag, speeds or wetted area are in the wrong "
                "units, or the low-speed runs are not what they seem (give --form-factor to "
                "reduce anyway)", None)
    if _outside(k, FORM_FACTOR_PLAUSIBLE):
        return None, (f"1 + k = {k:.4f} is outside the usual {FORM_FACTOR_PLAUSIBLE[0]:g} to "
                      f"{FORM_FACTOR_PLAUSIBLE[1]:g} for a yacht hull")
    return None, None


def check_boat(boat, loc) -> None:
    """The physical sense of a boat file: waterline length, displacement against the hull's
    volume (block coefficient), wetted area, the heel limit, the masthead above the sails'
    centres of effort."""
    src, h, s = boat.source, boat.hull, boat.sails
    if _outside(h["lwl_m"], SHIP_LWL_M):
        raise InputError(f"hull.lwl_m = {h['lwl_m']:g} m; expected {SHIP_LWL_M[0]:g} to "
                         f"{SHIP_LWL_M[1]:g} m (full scale)", src, loc.line("hull", "lwl_m"))
    _hull_form("mass.displacement_kg", h["lwl_m"], h.get("bwl_m"), h.get("tc_m"),
               boat.mass.displacement_kg, None, RHO["sea"], src,
               loc.line("mass", "displacement_kg"))
    if "wetted_area_m2" in h:
        _hull_form("hull.wetted_area_m2", h["lwl_m"], None, None, boat.mass.displacement_kg,
                   h["wetted_area_m2"], RHO["sea"], src, loc.line("hull", "wetted_area_m2"))
    if _outside(s.max_heel_deg, MAX_HEEL_DEG):
        raise InputError(f"sails.max_heel_deg = {s.max_heel_deg:g}; expected {MAX_HEEL_DEG[0]:g}"
                         f" to {MAX_HEEL_DEG[1]:g} degrees", src, loc.line("sails", "max_heel_deg"))
    ce = max(s.main_ce_m, s.jib_ce_m)
    if s.mast_height_m <= ce:
        raise InputError(f"sails.mast_height_m = {s.mast_height_m:g} m is not above the sails' "
                         f"centres of effort ({ce:g} m); expected the masthead higher than "
                         f"{ce:g} m above the waterline", src, loc.line("sails", "mast_height_m"))


def check_finite_option(value: float, option: str) -> float:
    """A command-line number: NaN and infinity refused (one line naming the option)."""
    if not math.isfinite(value):
        raise InputError(f"{option} must be a finite number, got {value}")
    return value
