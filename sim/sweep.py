"""Polar sweeps that outgrow one process: many boats, many hulls, bootstrap replicas.

A sweep is a list of :class:`PolarJob` (a boat, its hull: the Delft hull of its particulars,
a fitted hull, or a replica's models) solved independently: on local processes by default
(``concurrent.futures``, one VPP per job, every worker builds its own), or on a Dask cluster
when its scheduler's address is given (``dask.distributed``, imported only then). Results are
one long polar table with the job's label, every point with its status as the VPP gives it;
:func:`polar_spread` summarises replicas point by point.

Nothing here reads files: jobs carry objects (boats, hulls), which pickle to the workers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

__all__ = ["PolarJob", "solve_polar", "run_sweep", "polar_spread", "sweep_jobs",
           "bootstrap_jobs", "mismatches"]


@dataclass(frozen=True)
class PolarJob:
    label: str
    boat: object
    tws_kn: tuple
    twa_deg: tuple
    hull: object = None             # a FittedHull (or a bootstrap replica of one); None: Delft
    meta: dict = field(default_factory=dict)
    # a hull not tested for the boat: "refuse" (ValueError) or "warn" (sailed, see
    # carene.sim.vpp.tabulate_fitted)
    mismatch: str = "refuse"


def mismatches(boats, hulls) -> list[tuple[str, str, list[str]]]:
    """Each pair of a boat (label, Boat) and a fitted hull (label, FittedHull) where the hull
    was not tested for the boat (:func:`carene.sim.vpp.hull_boat_mismatch`: its ship LWL,
    its displacements), as ``(boat label, hull label, problems)``: what a sweep would refuse
    in its workers, found before any polar is solved."""
    from .boat import delft_hull
    from .vpp import hull_boat_mismatch

    out = []
    for label, boat in boats:
        lwl_m = delft_hull(boat).geometry.lwl_m
        for name, hull in hulls:
            problems = hull_boat_mismatch(hull, lwl_m, boat.mass.displacement_kg)
            if problems:
                out.append((label, name, problems))
    return out


def sweep_jobs(boats, hulls, tws_kn, twa_deg, mismatch: str = "refuse") -> list[PolarJob]:
    """Each boat (label, Boat) on each hull (label, FittedHull), or on its own Delft hull
    when no hull is given; labelled ``"<boat> | <hull>"``. ``mismatch``: a hull not tested
    for its boat refused or sailed (warned: :func:`mismatches`)."""
    jobs = []
    for label, boat in boats:
        if not hulls:
            jobs.append(PolarJob(f"{label} | delft", boat, tuple(tws_kn), tuple(twa_deg)))
        for name, hull in hulls:
            jobs.append(PolarJob(f"{label} | {name}", boat, tuple(tws_kn), tuple(twa_deg), hull,
                                 mismatch=mismatch))
    return jobs


def bootstrap_jobs(boats, name: str, hull, n: int, seed: int, tws_kn, twa_deg,
                   factors=None, table=None) -> list[PolarJob]:
    """Each boat on one fitted hull (replica 0) and on ``n`` bootstrap replicas of it
    (:func:`carene.fits.bootstrap.hull_replicas`, the responses the VPP sails), the replica's
    number in the job's ``replica`` column. ``factors`` and ``table``: the campaign's factors
    and reduced measurements, for a version-1 hull file that does not keep its runs."""
    from dataclasses import replace

    from carene.fits.bootstrap import hull_replicas
    from .vpp import FITTED_RESPONSES

    wanted = [r for r in ("ct_ship",) + FITTED_RESPONSES if r in hull.models]
    replicas = hull_replicas(hull, n, seed, wanted, factors, table)
    tws_kn, twa_deg = tuple(tws_kn), tuple(twa_deg)
    jobs = []
    for label, boat in boats:
        jobs.append(PolarJob(f"{label} | {name}", boat, tws_kn, twa_deg, hull, {"replica": 0}))
        jobs += [PolarJob(f"{label} | {name} | replica {k + 1}", boat, tws_kn, twa_deg,
                          replace(hull, models=m), {"replica": k + 1})
                 for k, m in enumerate(replicas)]
    return jobs


def solve_polar(job: PolarJob) -> pd.DataFrame:
    """One job's polar (runs in a worker)."""
    from .boat import delft_hull
    from .vpp import VPP, tabulate_delft, tabulate_fitted

    delft = delft_hull(job.boat)
    disp = job.boat.mass.displacement_kg
    table = (tabulate_delft(delft, disp) if job.hull is None else
             tabulate_fitted(job.hull, delft, disp, mismatch=job.mismatch))
    polar = VPP(job.boat, table).polar(list(job.tws_kn), list(job.twa_deg))
    polar.insert(0, "job", job.label)
    for k, v in job.meta.items():
        polar[k] = v
    return polar


def run_sweep(jobs, workers: int | None = None, scheduler: str | None = None,
              on_done=None) -> pd.DataFrame:
    """Solve every job; ``on_done(label)`` after each (for a progress bar).

    ``workers``: local processes (default: the machine's cores; 1 runs in this process).
    ``scheduler``: a Dask scheduler address (``tcp://host:8786``) instead of local processes.
    """
    from .parallel import parallel_map

    jobs = list(jobs)
    out = parallel_map(solve_polar, jobs, workers, scheduler,
                       (lambda i: on_done(jobs[i].label)) if on_done else None)
    order = {j.label: i for i, j in enumerate(jobs)}
    frame = pd.concat(out, ignore_index=True)
    frame["_order"] = frame["job"].map(order)
    return frame.sort_values(["_order", "tws_kn", "twa_deg"], kind="stable").drop(
        columns="_order").reset_index(drop=True)


def polar_spread(polars: pd.DataFrame) -> pd.DataFrame:
    """Per TWS and TWA over the jobs (replicas): converged count, mean and standard deviation
    of the speed, its 5 and 95 % quantiles, and the spread of heel and leeway."""
    ok = polars[polars["converged"]]
    g = ok.groupby(["tws_kn", "twa_deg"])
    out = g["speed_kn"].agg(n="count", speed_mean_kn="mean", speed_sd_kn="std",
                            speed_q05_kn=lambda s: np.quantile(s, 0.05),
                            speed_q95_kn=lambda s: np.quantile(s, 0.95))
    out["heel_sd_deg"] = g["heel_deg"].std()
    out["leeway_sd_deg"] = g["leeway_deg"].std()
    return out.reset_index()
