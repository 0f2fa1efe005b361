"""The time-domain simulator: one boat, or several sailing in each other's wind.

Each boat carries 14 states: position ``x0, y0`` (m, earth frame, X0 north, Y0 west), heave
``z`` (m), Euler angles ``phi, theta, psi`` (rad), body velocities ``u, v, w`` (m/s), body
rates ``p, q, r`` (rad/s), the rudder angle (rad) and the controller's integral. Its
accelerations are Kirchhoff's equations (:mod:`carene.sim.rigid_body`) under the sum of its
force models (:mod:`carene.sim.forces`); the rudder is a servo with stops, a rate limit and a
lag; the helm is the controllers' common law of :mod:`carene.sim.control`, written into the
ODE, its weights piecewise-constant inputs on the output grid: a whole run, with every
scheduled change of controller, is one integrator call.

Integration is CasADi's CVODES (variable-order BDF with Newton iterations on each boat's
exact Jacobian, the boats' weak coupling left out of the Newton matrix only: stiff roll and
heave dynamics are stable at any output step), over the output grid in compiled code. The
right-hand side is a scalar graph with the hull tables called between its parts in an MX
graph, so that a Jacobian evaluates each table's Jacobian once; a kind of boat is built once
for all its boats (and kept for the next simulator of it). A run
stops
honestly: past ``capsize_heel_deg`` of heel, or if the integrator fails or a state stops being
finite, the result ends at the last good sample and says when and why.

Nothing here reads or writes files.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .control import Controller, SimulationError
from .forces import Controls, Motion, default_models
from .interaction import Interaction
from .rigid_body import euler_rates, rigid_body_mass, rot_x, rot_y, rot_z

__all__ = ["BoatSetup", "Wind", "Simulator", "SimResult", "N_STATES", "STATE_NAMES",
           "SimulationError"]

STATE_NAMES = ("x0_m", "y0_m", "z_m", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
               "rudder", "integral")
N_STATES = len(STATE_NAMES)
N_LAW = 8              # the controllers' law, per boat (inputs on the output grid)
N_TRIM = 3             # reef, flat, crew hike, per boat (parameters)

#: Kinds of boats built (see ``Simulator._kind``), by the ids of their boat, table and
#: models (held, so that the ids stay theirs) and righting arm: the last few are kept.
_KINDS: OrderedDict = OrderedDict()
_KINDS_KEPT = 2
#: Simulators built in several threads share ``_KINDS`` and a kind's lazily built parts.
_KINDS_LOCK = threading.RLock()


class _TableProbe:
    """A hull table's stand-in while a boat's scalar graph is built: each call returns a new
    symbol for the table's forces and keeps it with the inputs it was called on."""

    def __init__(self, table, ca):
        self.box, self.calls, self._ca = table.box, [], ca

    def __call__(self, x):
        h = self._ca.SX.sym("h", 5)
        self.calls.append((h, x))
        return h


@dataclass(frozen=True)
class Wind:
    """Steady, uniform true wind: speed (m/s) and the direction it blows from (degrees,
    0 from north, 90 from west: the heading convention)."""

    speed_mps: float
    from_deg: float = 0.0

    def velocity(self):
        a = np.radians(self.from_deg)
        return -self.speed_mps * np.cos(a), -self.speed_mps * np.sin(a)


@dataclass(frozen=True)
class BoatSetup:
    """One boat in a simulation.

    ``controllers`` is a schedule ``((t_start_s, Controller), ...)`` starting at 0;
    ``initial`` maps state names (see ``STATE_NAMES``, angles in radians) to start values
    (the rest start at 0: at rest, upright). ``models`` replaces the default force models
    (a dict by name, see :func:`carene.sim.forces.default_models`).
    """

    name: str
    boat: object
    table: object
    controllers: tuple
    initial: dict = field(default_factory=dict)
    reef: float = 1.0
    flat: float = 1.0
    crew: float = 1.0          # fraction of full hiking, always to windward
    gz: str | None = None      # righting arm: None takes the boat file's (curve, else linear)
    models: dict | None = None


class SimResult:
    """Tracks (one row per boat and output time) and how the run ended.

    ``columns`` holds the tracks as numpy arrays by column (what the command line writes,
    :func:`carene.columns.columns_csv`, without importing pandas); ``tracks`` is their
    DataFrame, made when first asked for.
    """

    def __init__(self, columns: dict, completed: bool, message: str, end_time_s: float,
                 states: np.ndarray = None):
        self.columns = columns
        self.completed, self.message, self.end_time_s = completed, message, end_time_s
        self.states = states     # (14 x boats, samples), the integrator's states

    @cached_property
    def tracks(self):
        """The tracks as a DataFrame (``columns``' columns, in order)."""
        import pandas as pd

        return pd.DataFrame(self.columns)

    def boat(self, name):
        return self.tracks[self.tracks["boat"] == name].reset_index(drop=True)

    def boat_columns(self, name) -> dict:
        """The columns of boat ``name``'s rows."""
        rows = self.columns["boat"] == name
        return {k: v[rows] for k, v in self.columns.items()}


class Simulator:
    """Build the ODE of a fleet once; run it for any schedule of controllers.

    Parameters
    ----------
    boats : sequence of BoatSetup
    wind : Wind
    interaction : Interaction or None
        The opponents' disturbance of the wind (None or inactive: boats sail independently).
    dt_s : float
        Output step (s); the integrator chooses its own steps inside it.
    capsize_heel_deg : float
        Heel past which a run stops as a capsize.
    tol, abstol : float
        The integrator's relative and absolute tolerances (``abstol`` defaults to ``tol``:
        a micrometre, a microradian, a micrometre a second in SI states; it was ``tol``
        / 100 until the race's speed-up of issue 20, which moved the race's lead by 1.3 mm
        in 56 m and took 40 % of the steps, mostly spent resolving heave and pitch
        transients of a few micrometres).
    exact_newton : bool
        Give the integrator's Newton iterations the exact Jacobian of the fleet. By default
        each boat's block only: the boats' coupling through the disturbed wind (a few
        centimetres a second, smooth) is left out of the Newton matrix, not of the
        right-hand side, so the answer is the same to the integrator's tolerance and a
        Jacobian costs a single boat's twice (it is most of the integration's time).
    """

    def __init__(self, boats, wind: Wind, interaction: Interaction | None = None,
                 dt_s: float = 0.5, capsize_heel_deg: float = 75.0, tol: float = 1e-6,
                 abstol: float | None = None, exact_newton: bool = False):
        import casadi as ca

        if dt_s <= 0:
            raise SimulationError(f"the output step must be positive, got {dt_s}")
        for b in boats:
            if b.boat.inertia is None:
                raise SimulationError(f"boat {b.name!r} ({b.boat.source}) has no [inertia]: "
                                      "the simulator needs kxx_m, kyy_m, kzz_m")
        self.boats, self.wind, self.dt = list(boats), wind, float(dt_s)
        self.interaction = interaction if interaction is not None and interaction.active else None
        self.capsize = np.radians(capsize_heel_deg)
        n = len(self.boats)
        X = ca.SX.sym("x", N_STATES * n)
        U = ca.SX.sym("u", N_LAW * n)
        P = ca.SX.sym("p", N_TRIM * n + 2)          # + wind speed and direction
        tws, twd = P[-2], P[-1]
        free_air = ca.vertcat(-tws * ca.cos(twd), -tws * ca.sin(twd))
        # Each kind of boat (its boat, table, models and righting arm) is built once, as
        # functions of its own states, law and trim and of the air it sails in, then called
        # for each boat of that kind: two identical boats cost one construction (the same
        # expressions, node for node, as building each boat's anew).
        self._kinds = {}
        kinds = [self._kind(b, ca) for b in self.boats]

        def own(i, states):
            return (states[N_STATES * i:N_STATES * (i + 1)],
                    ca.vertcat(U[N_LAW * i:N_LAW * (i + 1)], P[N_TRIM * i:N_TRIM * (i + 1)]))

        # The interaction reads the boats' states through a second symbol: the right-hand
        # side is rhs(x, x), and the integrator's Newton matrix may leave the coupling out.
        XS = ca.SX.sym("x_seen", N_STATES * n)
        airs = [free_air for _ in range(n)]
        if self.interaction is not None:
            seen = [own(i, XS) for i in range(n)]
            # First pass in the free wind: every boat's sail lift, for the others' disturbance.
            first = []
            for i in range(n):
                k = kinds[i]
                if k["sails"] is None:
                    first.append({"flow": (0.0, 0.0), "lift": 0.0, "drag": 0.0, "h_eff": 0.0,
                                  "ce_z": 0.0, "ce_xy": k["ce_xy"](seen[i][0])})
                    continue
                o = k["sails"](*seen[i], free_air)
                first.append({"flow": (o[0], o[1]), "lift": o[2], "drag": o[3], "h_eff": o[4],
                              "ce_z": k["ce_z"], "ce_xy": (o[5], o[6])})
            airs = []
            for i in range(n):
                ax, ay = free_air[0], free_air[1]
                for j in range(n):
                    if j == i:
                        continue
                    dx, dy = self.interaction.disturbance(
                        first[i]["ce_xy"], first[j]["ce_xy"], first[j]["flow"], first[j]["lift"],
                        first[j]["drag"], self.boats[j].boat.sails.mast_height_m, ca,
                        effective_height_m=first[j]["h_eff"], at_height_m=first[i]["ce_z"])
                    ax, ay = ax + dx, ay + dy
                airs.append(ca.vertcat(ax, ay))
        # The hull tables' forces enter the scalar graph as inputs (H), their inputs come out
        # of it (hull_in), and the tables are called between the two in an MX graph: the
        # Jacobian then evaluates each table's given Jacobian once (the B-splines'
        # derivatives, :func:`carene.sim.vpp._with_jacobian`), where B-spline calls inside
        # the scalar graph were differentiated direction by direction (and CasADi derived
        # the splines' derivatives again, 0.1 s a table). The right-hand side's values are
        # the same to the bit.
        sizes = [k["n_hull"] for k in kinds]
        H = ca.SX.sym("h", sum(sizes))
        starts = np.cumsum([0] + sizes)
        rhs, outs, hull_in = [], [], []
        for i in range(n):
            x_i, p_i = own(i, X)
            f, o = kinds[i]["rhs"](x_i, p_i, airs[i], H[starts[i]:starts[i + 1]])
            rhs.append(f)
            outs.append(o)
            hull_in.append(kinds[i]["hull_in"](x_i, p_i))
        ode_split = ca.vertcat(*rhs)
        split = ca.Function("rhs_split", [X, XS, U, P, H], [ode_split])
        inputs = ca.Function("hull_in", [X, U, P], [ca.vertcat(*hull_in)])
        xm, um, pm = (ca.MX.sym(k, v.shape[0]) for k, v in (("x", X), ("u", U), ("p", P)))
        h_in = inputs(xm, um, pm)
        hm = ca.vertcat(*[kinds[i]["table"](h_in[starts[i]:starts[i + 1]])
                          for i in range(n) if sizes[i]])
        ode = split(xm, xm, um, pm, hm)
        self._rhs = ca.Function("rhs", [xm, um, pm], [ode])
        self._out_names = kinds[0]["out_names"]
        out = ca.substitute(ca.vertcat(*outs), XS, X)
        if ca.depends_on(out, H):
            out = ca.Function("outputs_h", [X, U, P, H], [out])(xm, um, pm, hm)
            self._outputs = ca.Function("outputs", [xm, um, pm], [out])
        else:
            self._outputs = ca.Function("outputs", [X, U, P], [out])
        self._dae_exact = {"x": xm, "u": um, "p": pm, "ode": ode}
        self._dae = self._dae_exact
        if self.interaction is not None and not exact_newton:
            self._dae = {"x": xm, "u": um, "p": pm,
                         "ode": split(xm, ca.stop_diff(xm, 1), um, pm, hm)}
        self._opts = {"abstol": tol if abstol is None else abstol, "reltol": tol,
                      "max_num_steps": 20000,
                      "disable_internal_warnings": True, "show_eval_warnings": False}
        # The Jacobian (for the helm's stability) and the one-step integrator (to say when a
        # failed run failed) are built when first asked for: a race needs neither, and each
        # cost 0.03-0.04 s to build.
        self._jac = None
        self._step = None
        self._maps = {}
        self._output_maps = {}
        self._n = n

    # ------------------------------------------------------------------ building blocks
    def _kind(self, setup, ca):
        """The functions of a kind of boat (see ``__init__``), built at its first boat:
        ``rhs(x, p, air) -> (state rates, outputs)``; with sails, ``sails(x, p, air) ->
        (flow x, y, lift, drag, effective height, centre of effort x, y)`` in the free wind
        (the interaction's first pass); ``ce_xy(x)``; ``ce_z``; ``out_names``."""
        key = (id(setup.boat), id(setup.table), id(setup.models), setup.gz)
        with _KINDS_LOCK:
            if key not in self._kinds:
                # built by an earlier simulator of the same (frozen) boat and table on the
                # default models (the helm's check, then the race): the functions depend on
                # nothing else. Models of one's own (a mutable dict) are built each time.
                refs = (setup.boat, setup.table)
                held = _KINDS.get(key) if setup.models is None else None
                if held is not None and all(a is b for a, b in zip(held[0], refs)):
                    _KINDS.move_to_end(key)
                    kind = held[1]
                else:
                    kind = self._build_kind(setup, ca)
                    if setup.models is None:
                        _KINDS[key] = (refs, kind)
                        while len(_KINDS) > _KINDS_KEPT:
                            _KINDS.popitem(last=False)
                self._kinds[key] = kind
            kind = self._kinds[key]
            if self.interaction is not None and kind["sails"] is None \
                    and kind["part"]["models"].get("sails") is not None:
                part, (x, p, air) = kind["part"], kind["symbols"]
                first = self._sails_only(part, air, ca)
                kind["sails"] = ca.Function("sails_free", [x, p, air], [ca.vertcat(
                    first["flow"][0], first["flow"][1], first["lift"], first["drag"],
                    first["h_eff"], *part["ce_xy"])])
                kind["ce_z"] = first["ce_z"]
            return kind

    def _build_kind(self, setup, ca):
        x = ca.SX.sym("x", N_STATES)
        p = ca.SX.sym("p", N_LAW + N_TRIM)
        air = ca.SX.sym("air", 2)
        # the default models' hull table read through a probe: its forces an input h
        probe = _TableProbe(setup.table, ca) if setup.models is None \
            and hasattr(setup.table, "function") else None
        part = self._boat_parts(setup, x, p, ca, probe)
        f, o = self._boat_rhs(part, air, ca)
        if probe is not None and len(probe.calls) == 1:
            h, h_in = probe.calls[0]
        else:
            if probe is not None and probe.calls:      # read twice: the tables in the graph
                part = self._boat_parts(setup, x, p, ca)
                f, o = self._boat_rhs(part, air, ca)
            h, h_in = ca.SX(0, 1), ca.SX(0, 1)
        kind = {"rhs": ca.Function("boat_rhs", [x, p, air, h], [f, ca.vertcat(*o.values())]),
                "hull_in": ca.Function("hull_in", [x, p], [h_in]), "n_hull": h.shape[0],
                "table": setup.table.function if h.shape[0] else None,
                "out_names": list(o.keys()), "sails": None,
                "ce_xy": ca.Function("ce_xy", [x], [ca.vertcat(*part["ce_xy"])]), "ce_z": 0.0,
                # what the interaction's first pass is built from, when a simulator asks
                "part": part, "symbols": (x, p, air)}
        return kind

    def _boat_parts(self, setup, x, p, ca, table=None):
        phi, theta, psi = x[3], x[4], x[5]
        nu, omega = x[6:9], x[9:12]
        r_hb = ca.mtimes(rot_y(theta, ca), rot_x(phi, ca))
        motion = Motion(nu, omega, phi, theta, psi, x[2], r_hb, ca)
        mass = rigid_body_mass(setup.boat)
        models = setup.models if setup.models is not None else default_models(
            setup.boat, setup.table if table is None else table, mass, setup.gz)
        sails = models.get("sails")
        ce = sails.centre_of_effort() if sails is not None else (0.0, 0.0, 0.0)
        # centre of effort in the earth plane
        r_eh = rot_z(psi, ca)
        ce_h = ca.mtimes(r_hb, ca.vertcat(*ce))
        ce_e = ca.mtimes(r_eh, ce_h)
        return {"setup": setup, "x": x, "p": p, "motion": motion, "mass": mass,
                "models": models, "ce_xy": (x[0] + ce_e[0], x[1] + ce_e[1]), "r_eh": r_eh}

    @staticmethod
    def _to_h(air_e, psi, ca):
        c, s = ca.cos(psi), ca.sin(psi)
        return ca.vertcat(c * air_e[0] + s * air_e[1], -s * air_e[0] + c * air_e[1])

    def _sails_only(self, part, air_e, ca):
        sails = part["models"].get("sails")
        if sails is None:
            return {"flow": (0.0, 0.0), "lift": 0.0, "drag": 0.0, "h_eff": 0.0, "ce_z": 0.0}
        m, p = part["motion"], part["p"]
        held = part.get("sail_wrench")
        if held is not None and held[0] is air_e:
            # the right-hand side's own wrench of the sails in this air (the same
            # expressions as building it again, 0.025 s: the sails' tables are large graphs)
            w = held[1]
        else:
            air_h = self._to_h(air_e, m.psi, ca)
            w = sails.wrench(m, Controls(part["x"][12], p[8], p[9], 0.0), air_h)
        rel_h = w.info["air_rel"]              # the air past the centre of effort, RH
        c, s = ca.cos(m.psi), ca.sin(m.psi)
        flow = (c * rel_h[0] - s * rel_h[1], s * rel_h[0] + c * rel_h[1])
        return {"flow": flow, "lift": w.info["tack"] * w.info["lift"], "drag": w.info["sail_drag"],
                "h_eff": w.info.get("h_eff", part["setup"].boat.sails.mast_height_m),
                "ce_z": sails.centre_of_effort()[2]}

    def _boat_rhs(self, part, air_e, ca):
        setup, x, p, m = part["setup"], part["x"], part["p"], part["motion"]
        st = setup.boat.steering
        air_h = self._to_h(air_e, m.psi, ca)
        # The helm reads the apparent wind at the masthead instrument (the sails' info).
        sails = part["models"].get("sails")
        probe = sails.wrench(m, Controls(x[12], p[8], p[9], 0.0), air_h) if sails is not None else None
        if probe is not None:
            part["sail_wrench"] = (air_e, probe)      # for the interaction's first pass
        awa = probe.info["awa"] if probe is not None else 0.0
        # The crew sits to windward of the true wind as the boat heads (not of the masthead's
        # apparent wind, which roll rate swings about through a tack): it crosses the boat
        # once, smoothly, as the bow passes through the wind.
        # (tanh of the wind's sideways component over a tenth of the wind, regularised so
        # that no wind at all leaves the crew amidships without a singular derivative)
        wind = ca.sqrt(air_h[0] ** 2 + air_h[1] ** 2 + 1e-6)
        side = ca.tanh(-air_h[1] / (np.sin(np.radians(10.0)) * wind))
        controls = Controls(x[12], p[8], p[9], p[10] * side)
        force, moment, info = [0.0] * 3, [0.0] * 3, {}
        for name, model in part["models"].items():
            w = probe if (name == "sails" and probe is not None) else model.wrench(m, controls, air_h)
            force = [a + b for a, b in zip(force, w.force)]
            moment = [a + b for a, b in zip(moment, w.moment)]
            info.update(w.info)
        f_b = ca.mtimes(m.R_hb.T, ca.vertcat(*force))
        m_b = ca.mtimes(m.R_hb.T, ca.vertcat(*moment))
        dnu, domega = part["mass"].accelerations(m.nu, m.omega, f_b, m_b, ca)
        pos_rate = ca.mtimes(part["r_eh"], ca.mtimes(m.R_hb, m.nu))
        angles = euler_rates(m.phi, m.theta, m.omega, ca)
        command, integral_rate = Controller.command(p[:8], awa, m.psi, m.omega[2], x[13], ca)
        lim = np.radians(st.rudder_max_deg)
        command = ca.fmin(ca.fmax(command, -lim), lim)
        rate = np.radians(st.rudder_rate_deg_s)
        d_rudder = ca.fmin(ca.fmax((command - x[12]) / st.rudder_time_s, -rate), rate)
        rhs = ca.vertcat(pos_rate[0], pos_rate[1], pos_rate[2], angles, dnu, domega, d_rudder,
                         integral_rate)
        speed, beta = m.horizontal()
        out = {"speed_mps": speed, "leeway": beta, "awa": awa,
               "aws_mps": info.get("aws", 0.0), "twa_course": self._twa(air_e, m, ca),
               "tws_local_mps": ca.sqrt(air_e[0] ** 2 + air_e[1] ** 2),
               "twd_local": ca.atan2(-air_e[1], -air_e[0]),
               "lift_N": info.get("lift", 0.0),
               "outside": info.get("outside", 0.0)}
        return rhs, out

    @staticmethod
    def _twa(air_e, m, ca):
        """True wind angle from the course of the centre of gravity (+ wind from port)."""
        _, beta = m.horizontal()
        course = m.psi - beta
        return ca.atan2(ca.sin(ca.atan2(-air_e[1], -air_e[0]) - course),
                        ca.cos(ca.atan2(-air_e[1], -air_e[0]) - course))

    # ------------------------------------------------------------------ running
    def parameters(self) -> np.ndarray:
        """The fixed parameters: each boat's trim and crew, then the wind."""
        p = []
        for setup in self.boats:
            p += [setup.reef, setup.flat, setup.crew]
        return np.array(p + [self.wind.speed_mps, np.radians(self.wind.from_deg)])

    def law(self, t_s: float) -> np.ndarray:
        """The controllers' law of every boat at time ``t_s`` (its schedule's entry)."""
        return np.concatenate([self._active(b, t_s).params() for b in self.boats])

    def laws(self, times_s) -> np.ndarray:
        """:meth:`law` at each of ``times_s`` (columns): each boat's schedule is looked up
        once per entry, not once per time."""
        times_s = np.asarray(times_s, float)
        cols = []
        for b in self.boats:
            sched = sorted(b.controllers, key=lambda s: s[0])
            starts = np.array([s for s, _ in sched])
            idx = np.searchsorted(starts, times_s + 1e-9, side="right") - 1
            if np.any(idx < 0):
                t = float(times_s[np.argmax(idx < 0)])
                raise SimulationError(f"boat {b.name!r} has no controller at t = {t:g} s")
            table = np.array([c.params() for _, c in sched], float).T
            cols.append(table[:, idx])
        return np.vstack(cols)

    def rhs(self, x, t_s: float = 0.0) -> np.ndarray:
        return np.asarray(self._rhs(x, self.law(t_s), self.parameters())).ravel()

    def jacobian(self, x, t_s: float = 0.0) -> np.ndarray:
        """``d(rhs)/dx`` at the state ``x`` under the law in force at ``t_s``."""
        if self._jac is None:
            import casadi as ca

            d = self._dae_exact
            self._jac = ca.Function("jacobian_x", [d["x"], d["u"], d["p"]],
                                    [ca.jacobian(d["ode"], d["x"])])
        return np.asarray(self._jac(x, self.law(t_s), self.parameters()))

    def outputs(self, x, t_s: float = 0.0) -> dict:
        o = np.asarray(self._outputs(x, self.law(t_s), self.parameters())).ravel()
        k = len(self._out_names)
        return [dict(zip(self._out_names, o[k * i:k * (i + 1)])) for i in range(self._n)]

    def initial_state(self) -> np.ndarray:
        x0 = np.zeros(N_STATES * self._n)
        for i, b in enumerate(self.boats):
            for k, v in b.initial.items():
                if k not in STATE_NAMES:
                    raise SimulationError(f"unknown initial state {k!r}; expected one of "
                                          f"{', '.join(STATE_NAMES)}")
                x0[N_STATES * i + STATE_NAMES.index(k)] = v
            ctrl = self._active(b, 0.0)
            x0[N_STATES * i + 13] = ctrl.initial_integral(x0[N_STATES * i + 12])
        return x0

    def _bad(self, xs):
        """Index of the first bad column (capsize or not finite), or None."""
        finite = np.all(np.isfinite(xs), axis=0)
        heel = np.abs(xs[3::N_STATES][: self._n])
        capsized = np.any(heel > self.capsize, axis=0)
        bad = np.flatnonzero(~finite | capsized)
        if not len(bad):
            return None
        k = int(bad[0])
        if not finite[k]:
            return k, "the state stopped being finite (divergence)"
        i = int(np.argmax(heel[:, k]))
        return k, (f"{self.boats[i].name} capsized (heel {np.degrees(xs[N_STATES * i + 3, k]):.0f}° "
                   f"past {np.degrees(self.capsize):.0f}°)")

    def run(self, duration_s: float, x0=None) -> SimResult:
        """Integrate from ``x0`` (default: each boat's ``initial``) for ``duration_s``,
        following each boat's controller schedule, in one integrator call per law."""
        if not duration_s > 0:
            raise SimulationError(f"the duration must be positive, got {duration_s:g}")
        x = self.initial_state() if x0 is None else np.asarray(x0, float)
        n = max(1, int(round(duration_s / self.dt)))
        # the law on each output interval is the one in force at its start
        u = self.laws(self.dt * np.arange(n))
        p = self.parameters()
        # One integrator call from each change of law to the next: a controller switching
        # (a tack's helm) is a jump in the right-hand side, and a BDF history carried across
        # it can fail where a fresh start steps through (the paper's race at its tack).
        changes = np.flatnonzero(np.any(u[:, 1:] != u[:, :-1], axis=0)) + 1
        cuts = [0, *changes.tolist(), n]
        cols, bad, xk = [], None, x
        for a, b in zip(cuts[:-1], cuts[1:]):
            xs, seg_bad = self._integrate(xk, u[:, a:b], p)
            if seg_bad is not None:
                cols.append(xs[:, :seg_bad[0]])
                bad = (a + seg_bad[0], seg_bad[1])
                break
            cols.append(xs)
            xk = xs[:, -1]
        xs = np.hstack(cols)
        times = self.dt * np.arange(0, n + 1)
        message, completed = "completed", True
        if bad is not None:
            k, why = bad
            xs = xs[:, :k]
            times = times[:k + 1]
            message, completed = f"stopped at t = {(k + 1) * self.dt:g} s: {why}", False
        xs = np.hstack([x[:, None], xs])
        return SimResult(self._tracks(times, xs, np.hstack([u[:, :1], u[:, :xs.shape[1] - 1]])),
                         completed, message, float(times[-1]), xs)

    def _integrate(self, x, u, p):
        """The states at the end of each of ``u``'s intervals, and the first bad one."""
        import casadi as ca

        n = u.shape[1]
        if n not in self._maps:
            grid = list(self.dt * np.arange(1, n + 1))
            self._maps[n] = ca.integrator(f"run{n}", "cvodes", self._dae, 0.0, grid, self._opts)
        try:
            xs = np.asarray(self._maps[n](x0=x, u=u, p=p)["xf"])
            return xs, self._bad(xs)
        except RuntimeError:
            # CVODES gave up somewhere (a corner of a force model it could not step across in
            # one go): go again in windows, restarting the integrator at each, and step by
            # step only through a window that still fails, to say when.
            return self._windows(x, u, p)

    def _windows(self, x, u, p, width: int = 20):
        import casadi as ca

        if ("window", width) not in self._maps:
            grid = list(self.dt * np.arange(1, width + 1))
            self._maps["window", width] = ca.integrator("window", "cvodes", self._dae, 0.0, grid,
                                                        self._opts)
        window = self._maps["window", width]
        cols, n = [], u.shape[1]
        for a in range(0, n, width):
            b = min(a + width, n)
            try:
                if b - a < width:
                    raise RuntimeError("a short last window")
                xs = np.asarray(window(x0=x, u=u[:, a:b], p=p)["xf"])
                bad = self._bad(xs)
            except RuntimeError:
                xs, bad = self._step_until_failure(x, u[:, a:b], p)
            if bad is not None:
                cols.append(xs[:, :bad[0]])
                return np.hstack(cols), (a + bad[0], bad[1])
            cols.append(xs)
            x = xs[:, -1]
        return np.hstack(cols), None

    def _step_until_failure(self, x, u, p):
        """Step by step, to say when a run failed."""
        if self._step is None:
            import casadi as ca

            self._step = ca.integrator("step", "cvodes", self._dae, 0.0, self.dt, self._opts)
        cols = []
        for k in range(u.shape[1]):
            try:
                nxt = np.asarray(self._step(x0=x, u=u[:, k], p=p)["xf"]).ravel()
            except RuntimeError:
                return (np.array(cols).T if cols else np.zeros((len(x), 0)),
                        (k, "the integrator failed (the motion diverged)"))
            cols.append(nxt)
            x = nxt
            bad = self._bad(nxt[:, None])
            if bad is not None:
                return np.array(cols).T, (k, bad[1])
        return np.array(cols).T, None

    @staticmethod
    def _active(setup, t):
        ctrl = None
        for start, c in sorted(setup.controllers, key=lambda s: s[0]):
            if start <= t + 1e-9:
                ctrl = c
        if ctrl is None:
            raise SimulationError(f"boat {setup.name!r} has no controller at t = {t:g} s")
        return ctrl

    def _tracks(self, times, xs, u) -> dict:
        """The tracks' columns (see :class:`SimResult`): each boat's rows in turn."""
        p = self.parameters()
        m = xs.shape[1]
        if m not in self._output_maps:
            self._output_maps[m] = self._outputs.map(m)
        outs = np.asarray(self._output_maps[m](xs, u, p))
        k = len(self._out_names)
        frames = []
        for i, b in enumerate(self.boats):
            s = xs[N_STATES * i:N_STATES * (i + 1)]
            o = outs[k * i:k * (i + 1)]
            d = dict(zip(self._out_names, o))
            frames.append({
                "time_s": times, "boat": np.full(len(times), b.name, dtype=object),
                "x0_m": s[0], "y0_m": s[1], "heave_m": s[2],
                "heel_deg": np.degrees(s[3]), "trim_deg": np.degrees(s[4]),
                "heading_deg": np.degrees(s[5]), "u_mps": s[6], "v_mps": s[7],
                "p_deg_s": np.degrees(s[9]), "r_deg_s": np.degrees(s[11]),
                "rudder_deg": np.degrees(s[12]), "speed_mps": d["speed_mps"],
                "leeway_deg": np.degrees(d["leeway"]), "awa_deg": np.degrees(d["awa"]),
                "aws_mps": d["aws_mps"], "twa_deg": np.degrees(d["twa_course"]),
                "tws_local_mps": d["tws_local_mps"],
                "twd_local_deg": np.degrees(d["twd_local"]), "sail_lift_N": d["lift_N"],
                "outside_hull_model": d["outside"] > 0.5})
        t = {c: np.concatenate([f[c] for f in frames]) for c in frames[0]}
        # distance made good to windward (along the direction the wind comes from)
        a = np.radians(self.wind.from_deg)
        t["windward_m"] = t["x0_m"] * np.cos(a) + t["y0_m"] * np.sin(a)
        return t
