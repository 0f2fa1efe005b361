"""Polar sweeps on local processes, and bootstrap replicas of a fit."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from carene.doe.factors import Factor
from carene.fits.bootstrap import bootstrap_fits
from carene.fits.effects import fit_effects
from carene.sim.boat import read_boat
from carene.sim.sweep import PolarJob, polar_spread, run_sweep

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "data" / "boat.toml"


def test_processes_give_the_polars_one_process_gives():
    boat = read_boat(BOAT)
    jobs = [PolarJob(f"job{k}", boat, (6.0, 12.0), (40.0, 90.0)) for k in range(2)]
    done = []
    local = run_sweep(jobs, workers=1)
    pooled = run_sweep(jobs, workers=2, on_done=done.append)
    assert sorted(done) == ["job0", "job1"]
    assert list(pooled["job"]) == list(local["job"])
    np.testing.assert_allclose(pooled["speed_kn"], local["speed_kn"], rtol=1e-9)
    assert pooled["converged"].all()


def test_a_scheduler_without_dask_says_what_to_install(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dask.distributed", None)   # as if not installed
    boat = read_boat(BOAT)
    with pytest.raises(RuntimeError, match="dask.distributed"):
        run_sweep([PolarJob("a", boat, (6.0,), (40.0,))], scheduler="tcp://127.0.0.1:8786")


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                    reason="dask.distributed is not installed")
def test_a_dask_cluster_gives_the_polars_one_process_gives():
    """A live scheduler with two worker processes (dask's LocalCluster), reached by its
    address as a remote cluster would be."""
    from dask.distributed import LocalCluster

    boat = read_boat(BOAT)
    jobs = [PolarJob(f"job{k}", boat, (6.0, 12.0), (40.0, 90.0)) for k in range(3)]
    local = run_sweep(jobs, workers=1)
    done = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        remote = run_sweep(jobs, scheduler=cluster.scheduler_address, on_done=done.append)
    assert sorted(done) == ["job0", "job1", "job2"]
    assert list(remote["job"]) == list(local["job"])
    np.testing.assert_allclose(remote["speed_kn"], local["speed_kn"], rtol=1e-9)


def _factors():
    return [Factor("a", (0.0, 1.0, 2.0, 3.0)), Factor("b", (0.0, 1.0, 2.0))]


def test_residual_bootstrap_spreads_as_the_noise_does():
    """On a 4 x 3 full factorial repeated 5 times, y = a + 2 b + noise (sd 0.1): the
    replicas' grand mean spreads as sigma / sqrt(N), and a noise-free response not at all."""
    f = _factors()
    a, b = np.meshgrid(f[0].levels, f[1].levels, indexing="ij")
    x = np.tile(np.column_stack([a.ravel(), b.ravel()]), (5, 1))
    rng = np.random.default_rng(3)
    clean = x[:, 0] + 2 * x[:, 1]
    noisy = clean + rng.normal(0, 0.1, len(x))
    reps = bootstrap_fits(f, x, {"noisy": (noisy, 1, "none"), "clean": (clean, 1, "none")},
                          n=400, seed=1)
    means = np.array([r["noisy"].mean for r in reps])
    assert np.std(means) == pytest.approx(0.1 / np.sqrt(len(x)), rel=0.2)
    assert np.mean(means) == pytest.approx(fit_effects(f, x, noisy, 1).mean, abs=0.01)
    clean_means = np.array([r["clean"].mean for r in reps])
    assert np.ptp(clean_means) < 1e-12


def test_polar_spread_by_point():
    import pandas as pd

    polars = pd.DataFrame({"tws_kn": [6.0] * 4, "twa_deg": [40.0] * 4,
                           "speed_kn": [4.0, 4.2, 4.4, 9.9], "heel_deg": 5.0, "leeway_deg": 3.0,
                           "converged": [True, True, True, False]})
    s = polar_spread(polars).iloc[0]
    assert s["n"] == 3 and s["speed_mean_kn"] == pytest.approx(4.2)
    assert s["speed_sd_kn"] == pytest.approx(0.2)


RESPONSES = ["ct", "side_force_N", "heel_moment_Nm", "yaw_moment_Nm"]


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """The default campaign reduced and fitted by the library (order 2, 3 folds), with the
    files the command line reads: the reduced table and the hull file."""
    import carene
    from carene.outputs import to_csv

    c = carene.read_campaign(ROOT / "data" / "campaign.toml")
    red = carene.reduce(c, carene.read_measurements(ROOT / "data" / "measured.csv", c))
    hull = carene.fit_hull(red, c, order=2, folds=3, responses=RESPONSES)
    folder = tmp_path_factory.mktemp("sweep")
    (folder / "full.csv").write_text(to_csv(red.table))
    hull.save(folder / "hull.json")
    return hull, folder


def test_bootstrap_replicas_keep_the_design_and_redraw_the_scatter(fitted):
    """Each replica refits every sailed response on the hull's own runs (kept in the file)
    with its residuals redrawn: the replicas' grand means scatter about the fit's by about
    the residuals' standard deviation over sqrt(N), and their polars converge."""
    from carene.sim.sweep import bootstrap_jobs

    hull, _ = fitted
    jobs = bootstrap_jobs([("boat", read_boat(BOAT))], "hull", hull, 6, 0, (8.0,), (40.0, 90.0))
    assert [j.meta["replica"] for j in jobs] == list(range(7)) and jobs[0].hull is hull
    assert [j.label for j in jobs[:2]] == ["boat | hull", "boat | hull | replica 1"]
    ct = hull.models["ct_ship"]
    se = np.std(ct.residuals) / np.sqrt(len(ct.residuals))
    means = np.array([j.hull.models["ct_ship"].mean for j in jobs[1:]])
    assert np.ptp(means) > 0 and np.all(np.abs(means - ct.mean) < 5 * se)
    for j in jobs[1:]:   # the design and the model kept: same order and symmetry
        assert set(j.hull.models) == set(hull.models)
        assert j.hull.models["ct_ship"].order == ct.order
    polars = run_sweep(jobs[:3], workers=1)
    assert len(polars) == 6 and polars["converged"].all()
    sp = polar_spread(polars[polars["replica"] > 0])
    assert (sp["n"] == 2).all() and (sp["speed_sd_kn"] >= 0).all()


def test_sweep_command_with_bootstrap(tmp_path, cli, fitted):
    """The command's wiring: jobs and points counted, the spread written, one-line errors."""
    _, folder = fitted
    campaign = ROOT / "data" / "campaign.toml"
    out, spread = tmp_path / "sweep.csv", tmp_path / "spread.csv"
    code, stdout, err = cli("sweep", BOAT, "--hull", folder / "hull.json", "--bootstrap", "2",
                            "--campaign", campaign, "--fullscale", folder / "full.csv",
                            "--tws", "8", "--twa", "40", "--workers", "1", "--out", out,
                            "--spread", spread, "--json")
    assert code == 0, err
    s = json.loads(stdout)
    assert s["jobs"] == 3 and s["points"] == 3 and s["converged"] == 3
    assert s["speed_sd_kn"]["max"] >= 0
    assert spread.read_text().startswith("tws_kn,twa_deg,n,")
    assert len(pd_read(out)) == 3
    code, _, err = cli("sweep", BOAT, "--bootstrap", "3", "--out", tmp_path / "x.csv")
    assert code == 2 and "--bootstrap needs" in err and err.count("\n") == 1
    code, _, err = cli("sweep", BOAT, "--spread", spread, "--out", tmp_path / "y.csv")
    assert code == 2 and "--spread needs --bootstrap" in err


def pd_read(path):
    import pandas as pd

    return pd.read_csv(path)


def _heavy_boat(tmp_path, old="displacement_kg = 1800.0", new="displacement_kg = 2300.0",
                name="heavy.toml"):
    """The data's boat with one line changed (default: 2300 kg), written as ``name``."""
    text = BOAT.read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("extra", [("--workers", "1"), ("--workers", "2"), ("--json",)])
def test_sweep_refuses_a_hull_not_tested_for_a_boat_in_one_line(tmp_path, cli, fitted, extra):
    """A boat 2300 kg on a hull tested at 1605 to 2006 kg (ship scale), or 10 % longer than
    its ship LWL: the one-line error on the hull file naming the boat and --allow-mismatch,
    exit 2, before any polar is solved (was a worker's traceback, exit 1)."""
    _, folder = fitted
    hull, out = folder / "hull.json", tmp_path / "sw.csv"
    for boat in (_heavy_boat(tmp_path),
                 _heavy_boat(tmp_path, "lwl_m = 7.10", "lwl_m = 7.85", "long.toml")):
        code, stdout, err = cli("sweep", boat, "--hull", hull, "--tws", "8", "--twa", "40",
                                "--out", out, *extra)
        text = (json.loads(stdout)["error"] if extra == ("--json",) else err)
        assert code == 2 and "Traceback" not in err
        assert "not tested for the boat" in text and str(boat) in text
        assert "--allow-mismatch" in text and "mismatch='warn'" not in text
        if extra != ("--json",):
            assert err.startswith(f"error: {hull}: ") and err.count("\n") == 1
        assert not out.exists()


def test_sweep_checks_every_pair_before_solving(tmp_path, cli, fitted, monkeypatch):
    """The refusal comes before the first polar (the solver is never called) and counts the
    other pairs that do not fit."""
    import carene.sim.sweep as sweep

    _, folder = fitted
    monkeypatch.setattr(sweep, "run_sweep", lambda *a, **k: pytest.fail("solved"))
    long = _heavy_boat(tmp_path, "lwl_m = 7.10", "lwl_m = 7.85", "long.toml")
    code, _, err = cli("sweep", BOAT, _heavy_boat(tmp_path), long, "--hull", folder / "hull.json",
                       "--tws", "8", "--twa", "40", "--out", tmp_path / "sw.csv")
    assert code == 2 and "heavy.toml" in err and "and 1 more boat and hull pair\n" in err


def test_sweep_sails_a_mismatch_when_allowed_and_warns(tmp_path, cli, fitted):
    """--allow-mismatch: the boat sails the hull, the summary keeps the figures, the
    terminal warns with them."""
    _, folder = fitted
    boat, hull = _heavy_boat(tmp_path), folder / "hull.json"
    args = ("sweep", boat, "--hull", hull, "--tws", "8", "--twa", "40", "--workers", "1",
            "--allow-mismatch")
    code, stdout, err = cli(*args, "--out", tmp_path / "a.csv", "--json")
    assert code == 0, err
    s = json.loads(stdout)
    assert s["points"] == 1 and s["converged"] == 1
    (m,) = s["hull_mismatch"]
    assert m["boat"] == str(boat) and m["hull"] == str(hull)
    assert len(m["problems"]) == 1 and "displacement 2300 kg" in m["problems"][0]
    code, stdout, err = cli(*args, "--out", tmp_path / "b.csv")
    assert code == 0, err
    assert "1 polar, 1 of 1 point converged" in stdout
    assert "warning" in stdout and "2300 kg" in stdout and "--allow-mismatch" in stdout


def test_each_way_to_sail_a_mismatch_is_named_by_its_caller(tmp_path, cli, fitted):
    """The refusal names how its caller sails the hull anyway: the library mismatch='warn',
    carene vpp --allow-mismatch, carene simulate (which has no such option) that it cannot."""
    from carene.sim.boat import delft_hull
    from carene.sim.vpp import tabulate_fitted

    hull, folder = fitted
    boat = _heavy_boat(tmp_path)
    big = read_boat(boat)
    with pytest.raises(ValueError, match="mismatch='warn'") as e:
        tabulate_fitted(hull, delft_hull(big), big.mass.displacement_kg)
    assert "carene" not in str(e.value)
    code, _, err = cli("vpp", boat, "--hull", folder / "hull.json", "--tws", "8", "--twa", "40")
    assert code == 2 and "(sail it anyway with --allow-mismatch)" in err
    assert "mismatch='warn'" not in err
    for cmd in ("race", "tack"):
        code, _, err = cli("simulate", cmd, boat, "--hull", folder / "hull.json")
        assert code == 2 and err.count("\n") == 1 and "not tested for this boat" in err
        assert "--allow-mismatch" not in err and "mismatch='warn'" not in err
        assert "cannot sail it" in err
