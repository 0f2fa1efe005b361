"""The helm: controllers that set the rudder command, and schedules of them.

All controllers share one law, written into the ODE (so a run between two scheduled changes
is one integrator call) and selected by weights in its parameter vector::

    rudder = w_awa (K (AWA* - AWA) + K_i I) + w_hdg (K_psi wrap(psi - psi*) + K_r r)
    I' = w_awa (AWA* - AWA) - w_hdg I / (1 s)

(while the heading is held, as through a tack, the integral of the tack before decays: it
would hold the rudder the wrong way on the new tack).

- :class:`ApparentWindHold`: proportional (``K_i = 0``, the paper's helmsman) or PI on the
  apparent wind angle as a masthead instrument reads it (signed: positive on port tack).
- :class:`HeadingHold`: proportional on the heading with rate damping; a heading on the
  other tack makes it a tack (or a gybe).

Signs: a positive rudder angle turns the bow to starboard. Gains are in degrees of rudder per
degree of error (``K_r`` per degree per second). A gain of the wrong sign is positive
feedback and is refused; so is a gain large enough to slam the rudder from stop to stop on a
tenth of a degree of error.

:func:`tack_schedule` builds the usual manoeuvre: hold the apparent wind on one tack, at ``t``
turn through the wind by heading hold onto the heading of the other tack, and after ``turn_s``
hold the same apparent wind there. No controller depends on the state at a switch, so a whole
schedule is piecewise-constant parameters of one integrator call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Controller", "ApparentWindHold", "HeadingHold", "tack_schedule", "SimulationError"]

MAX_GAIN = 150.0     # deg/deg: 15 degrees of rudder on 0.1 degree of error


class SimulationError(ValueError):
    """A simulation that cannot be set up (bad gains, bad duration, missing inertia)."""


def _check_gain(name, value, positive=True):
    if not np.isfinite(value) or value < 0 or (positive and value == 0):
        raise SimulationError(f"{name} = {value:g} makes the helm unstable: a "
                              f"{'positive' if positive else 'non-negative'} gain is expected "
                              "(a negative one is positive feedback)")
    if value > MAX_GAIN:
        raise SimulationError(f"{name} = {value:g} is unstable in practice (the rudder would "
                              f"slam between its stops); expected at most {MAX_GAIN:g}")


class Controller:
    """Base of the controllers: ``params()`` gives the law's 8 weights."""

    def params(self) -> list:  # pragma: no cover - abstract
        raise NotImplementedError

    def initial_integral(self, rudder_rad) -> float:
        return 0.0

    @staticmethod
    def command(p, awa, psi, r, integral, ca):
        """The rudder command and the integral's rate, as expressions."""
        e_awa = p[1] - awa
        e_psi = ca.atan2(ca.sin(psi - p[5]), ca.cos(psi - p[5]))
        cmd = p[0] * (p[2] * e_awa + p[3] * integral) + p[4] * (p[6] * e_psi + p[7] * r)
        return cmd, p[0] * e_awa - p[4] * integral


@dataclass(frozen=True)
class ApparentWindHold(Controller):
    """Hold the apparent wind angle (degrees, signed: + wind from port, port tack)."""

    awa_deg: float
    gain: float = 1.0
    integral_gain_per_s: float = 0.0

    def __post_init__(self):
        _check_gain("the apparent-wind gain", self.gain)
        _check_gain("the apparent-wind integral gain", self.integral_gain_per_s, positive=False)
        if not 0 < abs(self.awa_deg) < 180:
            raise SimulationError(f"the apparent wind angle to hold must lie within 0 and 180 "
                                  f"degrees either side, got {self.awa_deg:g}")

    def params(self):
        return [1.0, np.radians(self.awa_deg), self.gain, self.integral_gain_per_s,
                0.0, 0.0, 0.0, 0.0]

    def initial_integral(self, rudder_rad):
        # bumpless: the integral starts holding the rudder where it is
        return rudder_rad / self.integral_gain_per_s if self.integral_gain_per_s > 0 else 0.0


@dataclass(frozen=True)
class HeadingHold(Controller):
    """Hold a heading (degrees, 0 north, 90 west)."""

    heading_deg: float = 0.0
    gain: float = 1.0
    rate_gain_s: float = 1.0

    def __post_init__(self):
        _check_gain("the heading gain", self.gain)
        _check_gain("the yaw-rate gain", self.rate_gain_s, positive=False)

    def params(self):
        return [0.0, 0.0, 0.0, 0.0, 1.0, np.radians(self.heading_deg), self.gain,
                self.rate_gain_s]


#: Seconds of heading hold through a tack, unless told (the race's tacks, a tack's default).
TURN_S = 8.0


def tack_schedule(awa_deg: float, tacks, turn_s: float = TURN_S, gain: float = 1.0,
                  integral_gain_per_s: float = 0.0, turn_gain: float = 1.0) -> tuple:
    """Hold ``awa_deg`` (signed), and at each ``(time_s, heading_deg)`` of ``tacks`` turn by
    heading hold onto ``heading_deg`` for ``turn_s``, then hold the apparent wind angle of
    the other tack."""
    tacks = sorted((float(t), float(h)) for t, h in tacks)
    for (a, _), (b, _) in zip(tacks, tacks[1:]):
        if b - a <= turn_s:
            raise SimulationError(f"tacks at {a:g} s and {b:g} s are closer than the turn "
                                  f"({turn_s:g} s)")
    sched = [(0.0, ApparentWindHold(awa_deg, gain, integral_gain_per_s))]
    sign = 1.0
    for t, heading in tacks:
        sign = -sign
        sched.append((t, HeadingHold(heading, gain=turn_gain, rate_gain_s=1.0)))
        sched.append((t + turn_s, ApparentWindHold(sign * awa_deg, gain, integral_gain_per_s)))
    return tuple(sched)
