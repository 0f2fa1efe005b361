"""carene: towing-tank campaigns for sailing yachts, from the test plan to the sailing boat.

Subpackages: :mod:`carene.doe` (plans, run sheets), :mod:`carene.fits` (reduction, scaling,
effects model), :mod:`carene.sim` (VPP, dynamics), :mod:`carene.reports` (tables, figures,
the ``carene`` command line) and :mod:`carene.data` (embedded defaults and public data).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("carene")
except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
    __version__ = "0.0.0"
