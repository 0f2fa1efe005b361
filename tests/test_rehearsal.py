"""The rehearsal of a campaign (issue 21) on a small campaign: a perfect tank measures the
truth, so every plan's error at its untested configurations is the model's own bias; a
saturated plan ranks last; the command writes its table, figure and cache, and a re-run with
more seeds adds to the cache."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def small_campaign_text() -> str:
    """The default campaign with fewer levels (5 x 3 x 2 x 3 x 2 = 180 cells), planned for
    the order-2 model (48 parameters) in 120 configurations."""
    text = (ROOT / "data" / "campaign.toml").read_text()
    subs = {r"^speed_mps = .*$": "speed_mps = [1.0, 1.5, 2.0, 2.5, 3.0]",
            r"^heel_deg = .*$": "heel_deg = [0.0, 10.0, 20.0]",
            r"^trim_deg = .*$": "trim_deg = [0.0, 1.0]",
            r"^leeway_deg = .*$": "leeway_deg = [0.0, 3.0, 6.0]",
            r"^runs = .*$": "runs = 120", r"^order = .*$": "order = 2",
            r"^order3_degree = .*$": ""}
    for pat, rep in subs.items():
        text, n = re.subn(pat, rep, text, count=1, flags=re.M)
        assert n == 1, pat
    return text


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    from carene.doe.campaign import parse_campaign

    d = tmp_path_factory.mktemp("rehearse")
    path = d / "campaign.toml"
    path.write_text(small_campaign_text())
    return path, parse_campaign(path.read_text(), str(path))


def test_perfect_tank_held_out_error_is_the_models_bias(small):
    """With a perfect tank the measured CT is the truth at the tested configurations, so the
    held-out error is the bias of the model fitted to the truth there: computed here directly
    (fit_effects on the true CT of the tested cells), it equals the rehearsal's. The 48-run
    (saturated) plan ranks last."""
    from carene.doe.properties import n_parameters
    from carene.fits.effects import fit_effects
    from carene.sim.delft import DelftHull
    from carene.sim.rehearsal import candidate_plans, rehearse
    from carene.sim.tank import truth_on_grid
    from carene.fits.scaling import ScaleSettings, to_full_scale

    _, c = small
    p = n_parameters([f.n_levels for f in c.factors], 2)
    assert p == 48
    cands, notes = candidate_plans(c, budgets=(p,))
    cands = [x for x in cands if x.source in ("campaign", "budget")]
    result = rehearse(c, cands, seeds=(1,), perturbed=False, workers=1, perfect=True)
    runs = result.runs.set_index("plan")
    assert (runs["tank_ct_rms %"] < 1e-6).all()          # a perfect tank measures the truth

    hull = DelftHull.from_particulars(c.model)
    truth = truth_on_grid(hull, c.factors, c.virtual_tank.get("water_temp_C", 15.0),
                          c.tank.water)
    cols = [f.column for f in c.factors]
    for cand in cands:
        rec = runs.loc[cand.label]
        settings = ScaleSettings(c.model.scale, c.model.lwl_m, c.model.wetted_area_m2,
                                 model_water=c.tank.water)
        ct = to_full_scale(truth, settings, rec["form_factor"])["ct_ship"].to_numpy()
        grid_codes = np.column_stack([f.codes(truth[f.column].to_numpy()) for f in c.factors])
        cell = {tuple(r): i for i, r in enumerate(grid_codes)}
        # The runs of the plan as scheduled (the daily reference runs repeat a configuration
        # and weigh in the least squares as they do in the campaign).
        from carene.doe.planner import Plan
        from carene.doe.schedule import outside_plan
        import carene

        sheet = carene.schedule(Plan(c.factors, cand.codes, "", "", False, (), (), 0, None),
                                c).table
        sheet = sheet[~outside_plan(sheet["change"])]
        rows = [cell[tuple(r)] for r in np.column_stack(
            [f.codes(sheet[f.column].to_numpy(float)) for f in c.factors])]
        is_tested = np.zeros(len(grid_codes), dtype=bool)
        is_tested[rows] = True
        x = truth[cols].to_numpy(float)
        model = fit_effects(c.factors, x[rows], ct[rows], 2, "even")
        bias = model.predict(x[~is_tested]) / ct[~is_tested] - 1
        assert rec["heldout_ct_mean %"] == pytest.approx(100 * np.mean(np.abs(bias)), rel=1e-6)
    plans = result.plans
    worst = plans.sort_values("rank").iloc[-1]
    assert worst["configurations"] == p                   # the saturated plan ranks last


def test_rehearse_command_writes_table_figure_and_adds_seeds(small, tmp_path, cli):
    path, _ = small
    out = tmp_path / "r.csv"
    args = ("rehearse", path, "--budgets", "60", "--no-perturbed", "--workers", "1", "--out",
            out, "--plot", tmp_path / "r.png", "--json")
    code, stdout, err = cli(*args, "--seeds", "1")
    assert code == 0, err
    d = json.loads(stdout)
    assert "only as good as" in d["caveat"] and d["metric"] == "heldout_ct_mean %"
    assert (tmp_path / "r.png").read_bytes()[:4] == b"\x89PNG"
    cache = tmp_path / "r.cache"
    first = set(cache.iterdir())
    assert len(first) == 2                                # two plans, one seed
    code, stdout, err = cli(*args, "--seeds", "2", "--force")
    assert code == 0, err
    assert first < set(cache.iterdir()) and len(set(cache.iterdir())) == 4
    plans = json.loads(stdout)["plans"]
    assert all(p["seeds"] == 2 for p in plans)
    # the terminal names the metric in words, not its column (heldout_ct_mean; the newcomer)
    code, stdout, err = cli(*args[:-1], "--seeds", "2", "--force")
    assert code == 0, err
    text = " ".join(stdout.split())
    assert "the mean CT error at the untested combinations <= 1 %" in text
    assert "heldout_ct_mean <=" not in text


def _square(x):
    return x * x


def test_parallel_map_keeps_the_order_and_ends_its_workers():
    import multiprocessing as mp

    from carene.sim.parallel import parallel_map

    seen = []
    out = parallel_map(_square, range(6), workers=2, on_result=lambda i, r: seen.append((i, r)))
    assert out == [0, 1, 4, 9, 16, 25] and sorted(seen) == [(i, i * i) for i in range(6)]
    assert not [p for p in mp.active_children() if p.is_alive()]


@pytest.mark.skipif(__import__("importlib").util.find_spec("distributed") is None,
                    reason="dask.distributed is not installed")
def test_parallel_map_on_a_dask_cluster():
    """A live scheduler with two worker processes, reached by its address as a remote
    cluster would be: the same results in the same order."""
    from dask.distributed import LocalCluster

    from carene.sim.parallel import parallel_map

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        done = []
        out = parallel_map(_square, range(5), scheduler=cluster.scheduler_address,
                           on_done=done.append)
    assert out == [0, 1, 4, 9, 16] and sorted(done) == list(range(5))


def test_cache_key_follows_the_boat_and_the_code(small, monkeypatch):
    """A cached record is reused only for the same work: two boats of one name, or the same job
    after an edit of carene's code, get different keys (the key used to hash the boat's name
    and the version number)."""
    import dataclasses

    from carene.sim import rehearsal
    from carene.sim.boat import read_boat

    _, c = small
    cand = rehearsal.candidate_plans(c, budgets=())[0][0]
    boat = read_boat(ROOT / "data" / "boat.toml")
    heavier = dataclasses.replace(boat, mass=dataclasses.replace(boat.mass, displacement_kg=boat.mass.displacement_kg * 1.1))
    assert heavier.name == boat.name
    job = rehearsal.RehearsalJob(c, cand, 1, boat=boat)
    assert job.key() == rehearsal.RehearsalJob(c, cand, 1, boat=boat).key()
    assert job.key() != rehearsal.RehearsalJob(c, cand, 1, boat=heavier).key()
    before = job.key()
    monkeypatch.setattr(rehearsal, "_code_digest", lambda: "edited")
    assert job.key() != before


def test_rehearsed_polar_sails_the_hulls_own_pitch_moment():
    """The VPP solves the trim from the pitch balance: the rehearsal fits the pitch moment
    with the rest, so that its fitted polar trims as the truth's. On the default campaign
    with a perfect tank (the model's bias alone) the polar at 10 kn is within the chain's
    1 % of the truth's (0.8 % at worst); fitted without the pitch moment it was 1.8 % off,
    and the default rehearsal's 95th percentile 5.6 % instead of 0.8 %."""
    from carene.doe.campaign import read_campaign
    from carene.sim import rehearsal
    from carene.sim.boat import read_boat

    c = read_campaign(ROOT / "data" / "campaign.toml")
    cand = [x for x in rehearsal.candidate_plans(c, budgets=())[0] if x.source == "campaign"][0]
    boat = read_boat(ROOT / "data" / "boat.toml")
    rec = rehearsal.rehearse_job(rehearsal.RehearsalJob(
        c, cand, 1, boat=boat, perfect=True, tws_kn=(10.0,), twa_deg=(45.0, 90.0, 135.0)))
    assert rec["polar_converged"] == rec["polar_inside"] == 3
    assert rec["polar_max %"] < 1.0


def test_rehearsal_tows_the_model_as_the_campaign_stimulates_it(small):
    """The rehearsal tows with the campaign's boundary layer, as `carene tank` does: a model
    declared unstimulated (``turbulence_stimulation = "none"``) runs laminar over its keel and
    rudder (Re below 5e5 at model scale), Prohaska reads a 1 + k out of the reduction's band
    (0.67 for the true 1.08, README), and the rehearsal says so instead of ranking plans on a
    tow the tank would not make. It used to tow every campaign stimulated (1 + k = 1.08)."""
    from carene.doe.campaign import parse_campaign
    from carene.inputs import InputError
    from carene.sim import rehearsal

    path, c = small
    text = re.sub(r"^turbulence_stimulation = .*$", 'turbulence_stimulation = "none"',
                  path.read_text(), count=1, flags=re.M)
    laminar = parse_campaign(text, str(path))
    assert laminar.model.turbulence_stimulation == "none"
    cand = rehearsal.candidate_plans(laminar, budgets=())[0][0]
    rec = rehearsal.rehearse_job(rehearsal.RehearsalJob(laminar, cand, 1, perfect=True))
    assert "1 + k" in rec["error"] and "laminar" in rec["error"] and "form_factor" not in rec
    stimulated = rehearsal.rehearse_job(rehearsal.RehearsalJob(c, cand, 1, perfect=True))
    assert "error" not in stimulated and abs(stimulated["form_factor"] - 1.08) < 1e-3
    with pytest.raises(InputError, match="no rehearsed plan"):
        rehearsal.rehearse(laminar, [cand], seeds=(1,), perturbed=False, workers=1, perfect=True)


def test_a_campaign_with_held_factors_rehearses(tmp_path, cli):
    """The heel-leeway example holds trim and displacement: the truth's run sheet lacked
    their columns and `carene rehearse` ended in a KeyError's traceback (the review). Its
    full factorial leaves no combination untested: the table says so instead of "nan", and
    no plan is said to miss a target that is not defined."""
    example = ROOT / "data" / "campaign_heel_leeway.toml"
    out = tmp_path / "r.csv"
    code, stdout, err = cli("rehearse", example, "--seeds", "1", "--budgets", "45", "--out",
                            out)
    assert code == 0, err
    assert "none untested" in stdout and "nan" not in stdout
    # its CV is 5-fold, carene fit's 10 (one label read 10.9 % and 4.1 %; the newcomer)
    assert "5-fold CV CT %" in stdout
    assert "the held-out CT error is not defined" in " ".join(stdout.split())
    import pandas as pd

    plans = pd.read_csv(out)
    assert (plans["configurations"] == 45).all() and plans["heldout_ct_mean %"].isna().all()
    assert plans["ct_ship cv %"].notna().all()
    # its summaries are strict JSON: the undefined error is null, not NaN (which json wrote
    # and no strict parser reads; the newcomer)
    def refuse(c):
        raise ValueError(f"{c} is not JSON")

    code, stdout, err = cli("rehearse", example, "--seeds", "1", "--budgets", "45", "--out",
                            out, "--force", "--json")
    assert code == 0, err
    assert json.loads(stdout, parse_constant=refuse)
    assert json.loads((tmp_path / "r.summary.json").read_text(), parse_constant=refuse)
    # the default ladder's budgets all plan the full factorial again: rehearsed once, said
    # (six identical rows; the newcomer)
    code, stdout, err = cli("rehearse", example, "--seeds", "1", "--out", out, "--force",
                            "--json")
    assert code == 0, err
    d = json.loads(stdout)
    assert len(d["plans"]) == 2                        # the campaign's, on each truth
    assert sum("rehearsed once" in n for n in d["notes"]) == 5
