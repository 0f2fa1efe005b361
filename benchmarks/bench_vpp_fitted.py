"""How close the polar of the fitted hull comes to the polar of the Delft truth behind it.

The chain of the default campaign: the embedded virtual-tank measurements (512-run plan),
reduced to full scale (`carene scale`), fitted (`carene fit --order 3`, best order kept per
response), then sailed by the VPP on the default 9 x 31 grid; the same VPP sails the Delft
hull the virtual tank measured. Printed: the relative speed difference at the points both
converge, inside the box the hull was tested in and outside it, and the same for heel and
leeway in degrees.

Run: python benchmarks/bench_vpp_fitted.py
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

import numpy as np

from carene.fits.hull import FittedHull
from carene.reports.cli import main as carene
from carene.sim.boat import delft_hull, read_boat
from carene.sim.vpp import VPP, tabulate_delft, tabulate_fitted

ROOT = Path(__file__).resolve().parent.parent
TWS = np.arange(4.0, 21.0, 2.0)
TWA = np.arange(30.0, 181.0, 5.0)


def main() -> None:
    boat = read_boat(ROOT / "data" / "boat.toml")
    with tempfile.TemporaryDirectory() as d:
        full, hull = Path(d) / "full.csv", Path(d) / "hull.json"
        campaign = ROOT / "data" / "campaign.toml"
        with contextlib.redirect_stdout(io.StringIO()):
            assert carene(["scale", str(campaign), str(ROOT / "data" / "measured.csv"), "--out",
                           str(full), "--json"]) == 0
            assert carene(["fit", str(campaign), str(full), "--order", "3", "--out", str(hull),
                           "--json"]) == 0
        fitted = FittedHull.loads(hull.read_text())
    delft = delft_hull(boat)
    d_polar = VPP(boat, tabulate_delft(delft, boat.mass.displacement_kg)).polar(TWS, TWA)
    f_polar = VPP(boat, tabulate_fitted(fitted, delft, boat.mass.displacement_kg)).polar(TWS, TWA)
    both = d_polar["converged"].to_numpy() & f_polar["converged"].to_numpy()
    inside = both & ~f_polar["outside_tested_box"].to_numpy()
    outside = both & f_polar["outside_tested_box"].to_numpy()
    rel = f_polar["speed_kn"].to_numpy() / d_polar["speed_kn"].to_numpy() - 1
    print(f"points: {len(d_polar)}; converged: Delft {int(d_polar['converged'].sum())}, "
          f"fitted {int(f_polar['converged'].sum())}; both {int(both.sum())}, of which "
          f"{int(inside.sum())} inside the tested box")
    for label, m in (("inside the tested box", inside), ("outside it", outside)):
        if not m.any():
            continue
        r = np.abs(rel[m]) * 100
        dh = np.abs(f_polar["heel_deg"].to_numpy()[m] - d_polar["heel_deg"].to_numpy()[m])
        dl = np.abs(f_polar["leeway_deg"].to_numpy()[m] - d_polar["leeway_deg"].to_numpy()[m])
        print(f"{label:22s} speed: mean {r.mean():.2f} %, median {np.median(r):.2f} %, 95th "
              f"{np.quantile(r, 0.95):.2f} %, max {r.max():.2f} %; heel mean {dh.mean():.2f}°, "
              f"leeway mean {dl.mean():.2f}°")
    within = int((np.abs(rel[both]) <= 0.01).sum())
    print(f"within 1 %: {within} of {int(both.sum())} points")
    print("goal (issue: the VPP): within 1 % across the default grid")


if __name__ == "__main__":
    main()
