"""Test plans for tank campaigns: factors, orthogonal designs, their properties, run sheets.

No physics lives here. See :mod:`carene.doe.planner` for how a plan is chosen,
:mod:`carene.doe.properties` for how it is checked, :mod:`carene.doe.schedule` for the run sheet.
"""

from .campaign import Campaign, read_campaign
from .errors import InputError
from .factors import Factor
from .planner import Plan, make_plan
from .schedule import RunSheet, schedule

__all__ = ["Campaign", "Factor", "InputError", "Plan", "RunSheet", "make_plan", "read_campaign",
           "schedule"]
