"""carene: towing-tank campaigns for sailing yachts, from the test plan to the sailing boat.

The chain in the field's words (:mod:`carene.api`), imported on first use so that
``import carene`` and the command line start fast::

    import carene
    campaign = carene.read_campaign("campaign.toml")
    plan = carene.make_plan(campaign)
    sheet = carene.schedule(plan, campaign)
    runs, _ = carene.virtual_tank(campaign, sheet)
    hull = carene.fit_hull(carene.reduce(campaign, runs), campaign)
    polar = carene.sail(carene.read_boat("boat.toml"), hull)

Subpackages: :mod:`carene.doe` (plans, run sheets), :mod:`carene.fits` (reduction, scaling,
effects model), :mod:`carene.sim` (VPP, dynamics), :mod:`carene.reports` (tables, figures,
the ``carene`` command line), :mod:`carene.data` (embedded defaults and public data) and
:mod:`carene.inputs` (reading the files a person writes).
"""

#: carene's version: the one source of it (pyproject.toml reads it from here, so that the
#: installed package's metadata says the same); a constant, since looking it up in the
#: metadata (importlib.metadata) was 0.03 s of every command's start-up.
__version__ = "0.1.0"

_API = ("read_campaign", "make_plan", "schedule", "virtual_tank", "read_measurements", "reduce",
        "fit_hull", "load_hull", "read_boat", "hull_table", "sail", "race", "write_report",
        "compare_dsyhs", "upwind_start", "tank_faults")
_CLASSES = {"FittedHull": "carene.fits.hull", "Reduction": "carene.fits.reduction",
            "Plan": "carene.doe.planner", "RunSheet": "carene.doe.schedule",
            "Polar": "carene.sim.polar", "InputError": "carene.inputs"}

__all__ = ["__version__", *_API, *_CLASSES]


def __getattr__(name):
    import importlib

    if name in _API:
        return getattr(importlib.import_module("carene.api"), name)
    if name in _CLASSES:
        return getattr(importlib.import_module(_CLASSES[name]), name)
    raise AttributeError(f"module 'carene' has no attribute {name!r}")
