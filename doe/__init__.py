"""Test plans for tank campaigns: factors, orthogonal designs, their properties, run sheets.

No physics lives here. See :mod:`carene.doe.planner` for how a plan is chosen,
:mod:`carene.doe.properties` for how it is checked, :mod:`carene.doe.schedule` for the run sheet.

The names below are imported on first use: reading a campaign (``carene fit``) needs neither
the planner (its exchange and threadpoolctl) nor the run sheet's pandas at import.
"""

_NAMES = {"Campaign": "campaign", "read_campaign": "campaign", "InputError": "errors",
          "Factor": "factors", "Plan": "planner", "make_plan": "planner",
          "RunSheet": "schedule", "schedule": "schedule"}

__all__ = ["Campaign", "Factor", "InputError", "Plan", "RunSheet", "make_plan", "read_campaign",
           "schedule"]


def __getattr__(name):
    import importlib

    if name in _NAMES:
        return getattr(importlib.import_module(f"{__name__}.{_NAMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
