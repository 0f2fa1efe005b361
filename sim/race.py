"""Built-in scenarios: the reference paper's two-boat beat, and a tack.

**The paper's race** (Roncin, sec. 6): a steady true wind of 5 knots; two identical boats
beat to windward, each steered by a proportional controller on the apparent wind angle of
the best VMG (from the VPP of the same hull); both start at rest; the left one (looking
upwind) starts 4 m (half a length) to windward of the other. The paper does not give the
boats' crosswind separation; carene's default is two lengths. Both boats start on starboard
tack, where the left boat is ahead and to leeward of the other: the "safe leeward position".
By default both tack halfway, after which the other boat holds that position. The output is
both tracks and the lead to windward over time.

**A tack**: one boat in steady upwind sailing (started on the VPP's equilibrium) tacks once;
the same boat sailing on without tacking is the reference. The distance lost to windward and
the time to recover its speed measure the tack.

The VPP gives the targets: the true wind angle of best VMG at this wind speed, its apparent
wind angle as the masthead instrument reads it (from the heading, i.e. the VPP's apparent
angle less the leeway), the sail trim and the crew's position.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .control import TURN_S, ApparentWindHold, SimulationError, tack_schedule
from .interaction import Interaction
from .simulator import BoatSetup, SimResult, Simulator, Wind
from .vpp import KNOT

__all__ = ["upwind_target", "steady_initial_state", "paper_race", "race_simulator", "tack_test", "RaceResult",
           "TackResult", "helm_stability", "check_helm", "windward_lead",
           "windward_lead_from_tracks"]


def upwind_target(vpp, tws_kn: float, twa_deg=None) -> dict:
    """The VPP's best-VMG upwind point at ``tws_kn``: :meth:`VPP.best_vmg_point` (the TWA
    an unknown, VMG maximised) started from the best converged point of a scan of
    ``twa_deg`` (default 30 to 60 degrees by 5), so the angle does not depend on the scan.
    Where the optimisation does not converge the scan's best point is given, with
    ``optimised`` False."""
    twa_deg = np.arange(30.0, 61.0, 5.0) if twa_deg is None else np.asarray(twa_deg, float)
    # the polar's rows, not its table (pandas, 0.19 s to import for a scan of seven points)
    ok = [r for r in vpp.polar_rows([tws_kn], twa_deg) if r["converged"]]
    if not ok:
        raise SimulationError(f"the VPP found no upwind equilibrium at {tws_kn:g} kn")
    # the first of the fastest to windward (as pandas' idxmax took it; NaN never the best)
    vmg = np.array([r["vmg_kn"] for r in ok], float)
    start_twa = float(ok[int(np.nanargmax(vmg))]["twa_deg"])
    start = vpp.point(tws_kn * KNOT, start_twa)
    best = vpp.best_vmg_point(tws_kn * KNOT, start["_x"], start_twa, upwind=True) \
        if start["converged"] else start
    optimised = bool(best["converged"]) and best is not start
    if not optimised:
        best = start
    best = {k: v for k, v in best.items() if k != "_x"}
    best["optimised"] = optimised
    best["instrument_awa_deg"] = best["awa_deg"] - best["leeway_deg"]
    return best


def steady_initial_state(point: dict, tack: int, wind_from_deg: float = 0.0) -> dict:
    """Initial states (radians) of a boat sailing the VPP ``point`` on a tack (+1 port,
    -1 starboard), with the wind from ``wind_from_deg``."""
    s = float(tack)
    beta = s * np.radians(point["leeway_deg"])
    phi = s * np.radians(point["heel_deg"])
    course = np.radians(wind_from_deg) - s * np.radians(point["twa_deg"])
    v = point["speed_kn"] * KNOT
    # horizontal velocity (V cos beta, -V sin beta) carried into the heeled body frame
    vy_h = -v * np.sin(beta)
    # the trim the VPP solved from the pitch balance (the simulator's pitch angle is the
    # trim, positive bow down, as the VPP's), the same on either tack
    return {"psi": course + beta, "phi": phi, "theta": np.radians(point.get("trim_deg", 0.0)),
            "u": v * np.cos(beta), "v": vy_h * np.cos(phi), "w": -vy_h * np.sin(phi),
            "rudder": s * np.radians(point["rudder_deg"])}


def helm_stability(boat, table, target: dict, tws_kn: float, gain: float,
                   integral_gain_per_s: float = 0.0) -> float:
    """The largest real part (1/s) of the closed loop's eigenvalues about the VPP's
    equilibrium ``target``, with the apparent-wind helm of these gains.

    The helm's set point is placed where its command is the equilibrium's rudder (so that
    neither the rate limit nor the stops are active and the linearisation is the loop's);
    positions, which nothing feeds back, and an unused integral are left out.
    """
    init = steady_initial_state(target, +1)
    awa = target["instrument_awa_deg"]
    rudder = np.degrees(init["rudder"])
    if integral_gain_per_s > 0:
        ctrl = ApparentWindHold(awa, gain, integral_gain_per_s)
    else:
        ctrl = ApparentWindHold(awa + rudder / gain, gain)
    setup = BoatSetup("helm", boat, table, ((0.0, ctrl),), initial=init, reef=target["reef"],
                      flat=target["flat"], crew=target["crew"])
    sim = Simulator([setup], Wind(tws_kn * KNOT, 0.0))
    x = sim.initial_state()
    keep = [i for i in range(2, 14) if i != 13 or integral_gain_per_s > 0]
    jac = sim.jacobian(x)[np.ix_(keep, keep)]
    return float(np.max(np.linalg.eigvals(jac).real))


def check_helm(boat, table, target: dict, tws_kn: float, gain: float,
               integral_gain_per_s: float = 0.0) -> float:
    """:func:`helm_stability`, refusing gains that make the loop unstable."""
    growth = helm_stability(boat, table, target, tws_kn, gain, integral_gain_per_s)
    if growth > 1e-6:
        raise SimulationError(
            f"helm gains K = {gain:g}, K_i = {integral_gain_per_s:g}/s make the boat unstable "
            f"about its upwind equilibrium at {tws_kn:g} kn (an oscillation growing at "
            f"{growth:.3f}/s); expected gains that damp it (try a smaller K)")
    return growth


def windward_lead(result: SimResult, leader: str, other: str):
    """The ``leader``'s lead to windward over ``other`` against time (and its gain), a
    DataFrame (``time_s``, ``lead_m``, ``gain_m``)."""
    import pandas as pd

    return pd.DataFrame(_lead_columns(result.columns, leader, other))


def windward_lead_from_tracks(tracks, leader: str, other: str):
    """:func:`windward_lead` from a DataFrame of tracks."""
    import pandas as pd

    cols = {c: tracks[c].to_numpy() for c in ("boat", "time_s", "windward_m")}
    return pd.DataFrame(_lead_columns(cols, leader, other))


def _lead_columns(columns: dict, leader: str, other: str) -> dict:
    a, b = columns["boat"] == leader, columns["boat"] == other
    wa, wb = columns["windward_m"][a], columns["windward_m"][b]
    n = min(len(wa), len(wb))
    lead = wa[:n] - wb[:n]
    return {"time_s": columns["time_s"][a][:n], "lead_m": lead, "gain_m": lead - lead[0]}


class RaceResult:
    """The race: both boats' run (``result``), the left boat's lead to windward against
    time (``lead_columns``: ``time_s``, ``lead_m``, ``gain_m``; ``lead``, their DataFrame,
    made when first asked for), the VPP's best-VMG ``target`` and the ``interaction``."""

    def __init__(self, result: SimResult, lead_columns: dict, target: dict,
                 interaction: Interaction | None):
        self.result, self.lead_columns = result, lead_columns
        self.target, self.interaction = target, interaction

    @cached_property
    def lead(self):
        import pandas as pd

        return pd.DataFrame(self.lead_columns)

    @property
    def start_lead_m(self) -> float:
        return float(self.lead_columns["lead_m"][0])

    @property
    def final_lead_m(self) -> float:
        return float(self.lead_columns["lead_m"][-1])

    @property
    def final_gain_m(self) -> float:
        return float(self.lead_columns["gain_m"][-1])


def race_simulator(boat, table, target: dict, tws_kn: float = 5.0, duration_s: float = 250.0,
                   windward_m: float = 4.0, separation_lengths: float = 2.0, tacks_s=(125.0,),
                   interaction: Interaction | None = Interaction(), gain: float = 2.0,
                   dt_s: float = 0.5, gz: str | None = None) -> Simulator:
    """The simulator of the reference paper's race (see :func:`paper_race`), not yet run."""
    awa = target["instrument_awa_deg"]
    lwl = float(boat.hull["lwl_m"])
    heading = np.radians(target["twa_deg"])           # starboard tack, wind from the north
    tacks = [t for t in sorted(tacks_s) if 0 < t < duration_s]
    course = target["twa_deg"] - target["leeway_deg"]       # heading of best VMG
    schedule = tack_schedule(-awa, [(t, course * (-1) ** (k + 1)) for k, t in enumerate(tacks)],
                             gain=gain)
    setups = []
    for name, x0, y0 in (("left", windward_m, separation_lengths * lwl), ("right", 0.0, 0.0)):
        setups.append(BoatSetup(name, boat, table, schedule,
                                initial={"x0_m": x0, "y0_m": y0, "psi": heading},
                                reef=target["reef"], flat=target["flat"], crew=target["crew"],
                                gz=gz))
    return Simulator(setups, Wind(tws_kn * KNOT, 0.0), interaction, dt_s=dt_s)


def paper_race(boat, table, target: dict, tws_kn: float = 5.0, duration_s: float = 250.0,
               windward_m: float = 4.0, separation_lengths: float = 2.0, tacks_s=(125.0,),
               interaction: Interaction | None = Interaction(), gain: float = 2.0,
               dt_s: float = 0.5, gz: str | None = None) -> RaceResult:
    """The reference paper's race (see the module notes). ``target`` is
    :func:`upwind_target`'s point; ``interaction=None`` sails the boats independently."""
    if not duration_s > 0:
        raise SimulationError(f"the duration must be positive, got {duration_s:g}")
    sim = race_simulator(boat, table, target, tws_kn, duration_s, windward_m,
                         separation_lengths, tacks_s, interaction, gain, dt_s, gz)
    res = sim.run(duration_s)
    return RaceResult(res, _lead_columns(res.columns, "left", "right"), target,
                      interaction if interaction is not None and interaction.active else None)


@dataclass
class TackResult:
    result: SimResult
    reference: SimResult
    tack_at_s: float
    distance_lost_m: float
    speed_before_mps: float
    speed_min_mps: float
    recovery_s: float           # time after the tack to regain 99 % of the speed (nan: never)
    final_speed_ratio: float


def tack_test(boat, table, target: dict, tws_kn: float, tack_at_s: float = 20.0,
              duration_s: float = 90.0, gain: float = 1.0, turn_s: float = TURN_S,
              dt_s: float = 0.25, gz: str | None = None,
              integral_gain: float = 0.2) -> TackResult:
    """Tack once from steady upwind sailing on port tack; the same boat not tacking is the
    reference. The helm holds the apparent wind angle with ``gain`` and ``integral_gain``
    (1/s)."""
    if not duration_s > tack_at_s + turn_s:
        raise SimulationError(f"the duration ({duration_s:g} s) must outlast the tack "
                              f"(at {tack_at_s:g} s, {turn_s:g} s to turn)")
    awa = target["instrument_awa_deg"]
    init = steady_initial_state(target, +1)
    # the controller's steady rudder for a proportional helm is part of its equilibrium:
    # start with the integral holding the VPP's rudder
    kw = dict(reef=target["reef"], flat=target["flat"], crew=target["crew"], initial=init, gz=gz)
    wind = Wind(tws_kn * KNOT, 0.0)
    pi = float(integral_gain)
    heading = target["twa_deg"] - target["leeway_deg"]        # on starboard tack
    tacking = BoatSetup("tacking", boat, table,
                        tack_schedule(awa, [(tack_at_s, heading)], turn_s, gain, pi), **kw)
    steady = BoatSetup("reference", boat, table, ((0.0, ApparentWindHold(awa, gain, pi)),), **kw)
    res = Simulator([tacking], wind, dt_s=dt_s).run(duration_s)
    ref = Simulator([steady], wind, dt_s=dt_s).run(duration_s)
    t, r = res.boat("tacking"), ref.boat("reference")
    before = float(t.loc[t["time_s"] <= tack_at_s, "speed_mps"].iloc[-1])
    after = t[t["time_s"] > tack_at_s]
    low = after["speed_mps"].idxmin()
    rec = after.loc[low:]
    back = rec[rec["speed_mps"] >= 0.99 * before]
    recovery = float(back["time_s"].iloc[0] - tack_at_s) if len(back) else float("nan")
    n = min(len(t), len(r))
    lost = float(r["windward_m"].iloc[n - 1] - t["windward_m"].iloc[n - 1])
    return TackResult(res, ref, tack_at_s, lost, before, float(after["speed_mps"].min()),
                      recovery, float(t["speed_mps"].iloc[-1] / before))
