"""The command line's option values: parsed and checked, every fault one
:class:`~carene.inputs.InputError` naming the option (``--tws '4:2:1' runs backwards ...``).

Generic: a grid of values, a list of times, a choice among words; nothing here knows which
command asks.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

from carene.inputs import InputError


class _Blamed(InputError):
    """An error :func:`blame` already placed: an enclosing ``blame`` leaves it alone."""


@contextmanager
def blame(file=None, errors=ValueError, prefix: str = "", row: int | None = None, keep=()):
    """Turn the library's ``errors`` inside the block into the one-line error on ``file``
    (and ``row``), the message after ``prefix``; ``keep``: error types passed on as they
    are (an :class:`InputError` that already names its own file)."""
    try:
        yield
    except _Blamed:
        raise
    except keep:
        raise
    except errors as e:
        raise _Blamed(prefix + str(e), None if file is None else str(file), row) from None


def fail(message: str, file: str | None = None, row: int | None = None):
    """End the command with the one line ``error: <file>[:<row>]: <message>`` (status 2)."""
    raise _Blamed(message, file, row)


def one_of(value, choices, name: str):
    """``value`` if it is one of ``choices``, else ``<name> must be a, b or c, got 'x'``."""
    if value not in choices:
        words = [str(c) for c in choices]
        listed = words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]
        fail(f"{name} must be {listed}, got {value!r}")
    return value


def at_least(value, low, name: str):
    """``value`` if it is at least ``low``, else ``<name> must be at least <low>, got <v>``."""
    if value is not None and value < low:
        fail(f"{name} must be at least {low}, got {value}")
    return value


def positive(value: float, name: str, what: str = "positive"):
    """``value`` if it is above 0, else ``<name> must be <what>, got <value>``."""
    if not value > 0:
        fail(f"{name} must be {what}, got {value:g}")
    return value


#: The true wind speeds a command sails, knots: one range for the polar, the sweep and the
#: simulations (the polar took up to 60 kn, the simulations 40). 40 kn is the top of
#: Beaufort 8, a gale, well past any sail plan's working range (ORC's tables stop at 20 kn).
TWS_KN = (0.5, 40.0)


def grid(text: str, what: str, lo: float, hi: float, unit: str = "") -> list[float]:
    """``a:b:step`` or ``a,b,c`` into a list of values within [lo, hi] (in ``unit``), each
    once."""
    import numpy as np

    try:
        if ":" in text:
            a, b, step = (float(v) for v in text.split(":"))
        else:
            values = [float(v) for v in text.split(",")]
    except ValueError:
        fail(f"{what} must be start:stop:step or a comma-separated list, got {text!r}")
    if ":" in text:
        if not all(np.isfinite([a, b, step])):
            fail(f"{what} {text!r}: start, stop and step must be finite numbers")
        if step <= 0:
            fail(f"{what} {text!r}: the step must be positive, got {step:g}")
        if b < a:
            fail(f"{what} {text!r} runs backwards: start:stop:step needs start <= stop "
                 f"({b:g}:{a:g}:{step:g}?)")
        if (b - a) / step > 10000:
            fail(f"{what} {text!r} asks for more than 10000 values")
        # the values from start in steps up to stop, never past it (4:21:3 sailed 22 kn)
        n = int(np.floor((b - a) / step + 1e-9))
        values = list(np.arange(a, a + (n + 0.5) * step, step))
    if not all(np.isfinite(values)):
        fail(f"{what} {text!r}: every value must be a finite number")
    if not values or min(values) < lo or max(values) > hi:
        fail(f"{what} {text!r} must lie within {lo:g} to {hi:g}" + (f" {unit}" if unit else ""))
    seen = set()
    for v in values:
        if v in seen:
            # the same wind speed or angle listed twice was solved twice, its rows doubled
            fail(f"{what} {text!r} lists {v:g} more than once")
        seen.add(v)
    return [float(v) for v in values]


def suffixes(paths, formats: dict, what: str) -> list:
    """Output files whose suffix names their format (``formats``: suffix -> name)."""
    paths = list(paths)
    for path in paths:
        if path.suffix.lower() not in formats:
            fail(f"{what} {path}: the suffix names the format: "
                 + ", ".join(f"{k} ({v})" for k, v in formats.items()))
    return paths


def times(text: str, what: str) -> list[float]:
    """Comma-separated times in seconds, sorted; ``none`` (or nothing) for none."""
    if text.strip().lower() in ("", "none"):
        return []
    try:
        return sorted(float(t) for t in text.split(","))
    except ValueError:
        fail(f"{what} must be a comma-separated list of times in seconds or 'none', got {text!r}")


def budgets(text: str, what: str = "--budgets") -> list[int]:
    """A ladder of budgets (configurations, each at least 2), comma-separated; ``none``."""
    if text.strip().lower() in ("", "none"):
        return []
    try:
        ladder = [int(b) for b in text.split(",")]
    except ValueError:
        fail(f"{what} must be comma-separated whole numbers, got {text!r}")
    if any(b < 2 for b in ladder):
        fail(f"{what} must be at least 2 configurations each, got {text!r}")
    return ladder


def names(text: str | None) -> list[str] | None:
    """A comma-separated list of names, stripped (None stays None)."""
    return None if text is None else [s.strip() for s in text.split(",")]


def subset(chosen, names, what: str):
    """``chosen`` (None: all) if each is one of ``names``."""
    for nm in chosen or []:
        if nm not in names:
            fail(f"{what}: unknown factor {nm!r}; expected {', '.join(names)}")
    return chosen


def budget(runs, campaign, augment: bool = False) -> int:
    """The plan's budget of configurations: --runs, else the campaign's ``plan.runs``;
    positive (``augment``: --runs itself is needed, the configurations to add)."""
    if augment and (runs is None or runs < 1):
        fail("--augment needs --runs N, the configurations to add (N >= 1)")
    budget = runs if runs is not None else campaign.plan.runs
    if budget <= 0:
        fail(f"--runs must be positive, got {budget}")
    return budget


def order(option, campaign) -> int:
    """The model's order: the option, else the campaign's ``plan.order``; 1, 2 or 3."""
    the_order = option if option is not None else campaign.plan.order
    if the_order not in (1, 2, 3):
        fail(f"--order must be 1, 2 or 3, got {the_order}")
    return the_order


def order3_degree(option, campaign):
    """The smooth order-3 degree: the option (0 for full tables), else the campaign's."""
    if option is None:
        return campaign.plan.order3_degree
    if option < 0:
        fail(f"--order3-degree must be 0 (full tables) or a positive degree, got {option}")
    return option or None


def reduction(ship_water: str, ship_temp: float, line: str, form_factor, convention: str):
    """``carene scale``'s options: the ship's water and its temperature within the water
    formulas' range, the friction line, a plausible 1 + k, the convention (one that fixes
    1 + k takes no --form-factor)."""
    from carene.fits.scaling import CONVENTIONS
    from carene.fits.water import T_RANGE_C

    one_of(ship_water, ("sea", "fresh"), "--ship-water")
    one_of(line, ("ittc1957", "hughes"), "--line")
    if not T_RANGE_C[0] <= ship_temp <= T_RANGE_C[1]:
        fail(f"--ship-temp {ship_temp:g} °C is outside the formulas' range "
             f"{T_RANGE_C[0]:g} to {T_RANGE_C[1]:g} °C")
    from carene.sanity import FORM_FACTOR_REFUSED

    # a 1 + k given is held to the band a measured one is (0.5 was accepted and applied)
    lo, hi = FORM_FACTOR_REFUSED
    if form_factor is not None and not lo <= form_factor <= hi:
        fail(f"--form-factor must be a 1 + k between {lo:g} and {hi:g} (the band a "
             f"measured one is held to), got {form_factor:g}")
    fixed_k = CONVENTIONS[one_of(convention, CONVENTIONS, "--convention")][1]
    if fixed_k is not None and form_factor is not None:
        fail(f"--convention {convention} fixes 1 + k = {fixed_k:g}; leave out --form-factor")


def interaction(mode: str, k: float, separation: float, vortex_model: str = "lifting_line"):
    """The race's --interaction (vortex, wake, both, none) with its --k, --separation and
    --vortex-model (lifting_line or point), as a :class:`~carene.sim.interaction.Interaction`."""
    modes = {"vortex": (True, False), "wake": (False, True), "both": (True, True),
             "none": (False, False)}
    if mode not in modes:
        fail(f"--interaction {mode!r}: expected vortex, wake, both or none")
    if vortex_model not in ("lifting_line", "point"):
        fail(f"--vortex-model {vortex_model!r}: expected lifting_line or point")
    if not k >= 0:
        fail(f"--k must not be negative, got {k:g}")
    if not separation > 0:
        fail(f"--separation must be positive, got {separation:g}")
    from carene.sim.interaction import Interaction

    return Interaction(*modes[mode], k=k, model=vortex_model)


def sailing(tws: float, duration: float, gain: float, integral_gain: float | None = None) -> None:
    """A simulation's helm gains (:func:`gains`), --tws (:data:`TWS_KN`) and --duration
    (positive)."""
    gains(gain, integral_gain)
    if not duration > 0:
        fail(f"--duration must be positive, got {duration:g}")
    lo, hi = TWS_KN
    if not lo <= tws <= hi:
        fail(f"--tws {tws:g} must lie within {lo:g} to {hi:g} knots")


def tack_time(tack_at: float, duration: float, turn: float | None = None) -> None:
    """A tack's --tack-at: positive, before the end of the run; with ``turn`` (s), the turn
    ended before it too (said of the options: it was blamed on the boat file)."""
    if not tack_at > 0:
        fail(f"--tack-at must be positive, got {tack_at:g}")
    if not tack_at < duration:
        fail(f"--tack-at {tack_at:g} s must come before the end of the run (--duration "
             f"{duration:g} s)")
    if turn is not None and not duration > tack_at + turn:
        fail(f"--tack-at {tack_at:g} s and its {turn:g} s turn (--turn) must end before the "
             f"end of the run (--duration {duration:g} s)")


def tacks_apart(tacks, turn: float) -> None:
    """The race's tacks (--tack-at), each after the previous one's turn (``turn`` s)."""
    ts = sorted(tacks)
    for a, b in zip(ts, ts[1:]):
        if not b - a > turn:
            fail(f"--tack-at {a:g} and {b:g} s are closer than a tack's turn ({turn:g} s)")


def righting(gz: str):
    """The --gz choice as the simulator takes it (None: the boat file's own)."""
    from carene.sim.hydrostatics import KINDS

    if gz == "auto":
        return None
    if gz not in KINDS:
        fail(f"--gz {gz!r}: expected auto, {', '.join(KINDS)}")
    return gz


def gains(gain: float, integral_gain: float | None = None) -> None:
    """Refuse gains of the wrong sign before the costly set-up (the loop's stability about
    the equilibrium is checked once the VPP has found it). ``integral_gain`` None: the
    command has none (its error names --gain alone)."""
    from carene.sim.control import ApparentWindHold, SimulationError

    try:
        ApparentWindHold(20.0, gain, integral_gain or 0.0)
    except SimulationError as e:
        fail(f"{'--gain' if integral_gain is None else '--gain / --integral-gain'}: {e}")


def png(plot) -> None:
    """A --plot is a PNG file: another suffix is refused before the work (a race's figure
    was written as PNG bytes into ``race.txt``)."""
    if plot is not None and Path(plot).suffix.lower() != ".png":
        fail(f"--plot writes a PNG figure: give a file name ending in .png, got {plot}")
