import os

# One BLAS thread, as the command line sets (reports/main.py: one_blas_thread), before numpy is
# first imported: the campaign's matrices are small, and on the shared 2-core machine
# OpenBLAS's threads made an order-1 fit of the embedded measurements take 26 s in a test
# instead of 1.8 s.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# The cache of hull tables (carene.hull_cache) in a folder of the session's own: the tests
# never read or write the user's cache.
import atexit  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402

os.environ["CARENE_CACHE_DIR"] = tempfile.mkdtemp(prefix="carene-test-cache-")
atexit.register(shutil.rmtree, os.environ["CARENE_CACHE_DIR"], True)

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

os.environ.setdefault("COLUMNS", "200")
ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"


@pytest.fixture(scope="session")
def default_campaign():
    from carene.doe.campaign import read_campaign

    return read_campaign(ROOT / "data" / "campaign.toml")


@pytest.fixture(scope="session")
def default_plan(default_campaign):
    from carene.doe.planner import make_plan

    c = default_campaign
    return make_plan(c.factors, c.plan.runs, c.plan.order, c.plan.seed,
                     order3_degree=c.plan.order3_degree)


@pytest.fixture(scope="session")
def paper_plan(default_campaign):
    """The paper's budget: 128 configurations planned for the order-2 model, on its four
    speeds (1, 1.5, 2, 2.5 m/s)."""
    from dataclasses import replace

    from carene.doe.planner import make_plan

    factors = list(default_campaign.factors)
    factors[0] = replace(factors[0], levels=(1.0, 1.5, 2.0, 2.5))
    return make_plan(factors, 128, 2, default_campaign.plan.seed)


@pytest.fixture(scope="module")
def vpp():
    """The VPP of the embedded First Class 8 on its Delft hull (a module's own: tests that
    sail it in their module share it)."""
    from carene.sim.boat import delft_hull, read_boat
    from carene.sim.vpp import VPP, tabulate_delft

    boat = read_boat(ROOT / "data" / "boat.toml")
    return VPP(boat, tabulate_delft(delft_hull(boat), boat.mass.displacement_kg))


@pytest.fixture
def cli(capsys):
    """Run the carene command line in-process: returns (exit status, stdout, stderr)."""
    from carene.reports.cli import main

    def run(*args):
        code = main([str(a) for a in args])
        out = capsys.readouterr()
        return code, out.out, out.err

    return run
