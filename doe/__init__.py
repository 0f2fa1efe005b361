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


import sys as _sys
import types as _types


class _Package(_types.ModuleType):
    """The package, whose ``schedule`` is the function :func:`carene.doe.schedule.schedule`,
    as when the package imported it eagerly: importing the submodule of the same name binds
    the submodule on its package (the import system's ``setattr``), which hid the function
    (``from carene.doe import schedule`` gave the module). The submodule stays in
    ``sys.modules``, where ``from carene.doe.schedule import ...`` finds it."""

    @property
    def schedule(self):
        from .schedule import schedule

        return schedule

    @schedule.setter
    def schedule(self, value):
        pass


_sys.modules[__name__].__class__ = _Package


def __getattr__(name):
    import importlib

    if name in _NAMES:
        return getattr(importlib.import_module(f"{__name__}.{_NAMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
