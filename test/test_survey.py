"""Fleet survey: per-bag summaries, fleet sums, failures reported, resume.

The folder is surveyed on a two-worker Dask LocalCluster, the reference per-bag results in
this process.
"""

import json
import math
import os
import warnings

import numpy as np
import pytest

from roll_predictor import cli
from roll_predictor.bag.plan import load_parameters
from roll_predictor.survey import simfleet
from roll_predictor.survey.aggregate import fleet_summary
from roll_predictor.survey.discover import find_bags
from roll_predictor.survey.job import SurveyJob, survey_one
from roll_predictor.survey.runner import survey
from roll_predictor.survey.store import jsonable
from roll_predictor.survey.summary import (
    ADDITIVE,
    STEP_COLUMNS,
    SurveyConfig,
    manoeuvre_spans,
    step_durations,
    summarize,
)

pytest.importorskip("distributed")

DURATION = 16.0  # s per bag: small, two of them with a near-limit curve


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    root = tmp_path_factory.mktemp("fleet") / "fleet"
    days = simfleet.fleet_plan(root, 3, DURATION, near_limit_bags=2, near_limit=1, trucks=2)
    for day in days:
        simfleet.write_bag(day)
    simfleet.corrupt_copy(days[0].path, root / "broken" / "corrupt")
    simfleet.copy_without(days[1].path, root / "broken" / "no_steering",
                          ["/vehicle/steering_angle"])
    return root


@pytest.fixture(scope="module")
def cluster():
    """One two-worker LocalCluster for the module (``--scheduler`` of the surveys)."""
    import logging

    from distributed import LocalCluster

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Port .* is already in use")
        local = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                             dashboard_address=None, silence_logs=logging.ERROR)
    with local:
        yield local.scheduler_address


@pytest.fixture(scope="module")
def surveyed(fleet, cluster, tmp_path_factory):
    out = tmp_path_factory.mktemp("survey")
    return survey([fleet], load_parameters(), out, scheduler=cluster), out


@pytest.fixture(scope="module")
def reference(fleet):
    """Each bag surveyed in this process, without Dask."""
    flat = load_parameters()
    return {name: survey_one(SurveyJob(str(bag), name, flat)) for name, bag in find_bags([fleet])}


def _table(t, level, ay, ltr=None, speed=20.0):
    n = t.size
    table = {name: np.full(n, math.nan) for name in STEP_COLUMNS}
    table.update(t=t, active=np.ones(n), input_speed=np.full(n, speed), steer=np.zeros(n),
                 ay=ay, ltr=ay / 5.0 if ltr is None else ltr, ltr_peak_predicted=ay / 4.0,
                 warning_level=level.astype(float), nis=np.full(n, 2.0), dof=np.full(n, 3.0))
    return table


_HEALTH = {"received": {"imu": 10}, "dropped": {"imu": {"out-of-order": 2}},
           "resets": {"gap": 1}}


def test_levels_events_distance_from_a_known_table():
    t = np.arange(0.0, 20.0, 0.01)
    level = np.zeros(t.size, int)
    level[(t >= 5.0) & (t < 8.0)] = 1
    level[(t >= 6.0) & (t < 7.0)] = 2
    ay = np.where((t >= 4.0) & (t < 9.0), 3.0, 0.1)
    result = summarize(_table(t, level, ay), _HEALTH, 20.0)
    assert result["distance"] == pytest.approx(20.0 * 20.0, rel=1e-9)
    assert result["time_caution"] == pytest.approx(2.0, abs=0.011)
    assert result["time_critical"] == pytest.approx(1.0, abs=0.011)
    assert result["time_none"] == pytest.approx(17.0, abs=0.011)
    assert (result["warnings_caution"], result["warnings_critical"]) == (1, 1)
    caution, critical = result["events"]
    assert caution["level"] == 1 and caution["start"] == pytest.approx(5.0)
    assert caution["duration"] == pytest.approx(3.0, abs=0.011)
    assert critical["level"] == 2 and critical["duration"] == pytest.approx(1.0, abs=0.011)
    assert caution["ltr_peak"] == pytest.approx(0.6)
    assert caution["ltr_peak_predicted"] == pytest.approx(0.75)
    (manoeuvre,) = result["manoeuvre_list"]
    assert manoeuvre["start"] == pytest.approx(4.0) and manoeuvre["max_level"] == 2
    assert 4.0 <= manoeuvre["peak"] == manoeuvre["t_peak"] - t[0] <= 9.0  # into the bag
    assert result["bag_start"] == "1970-01-01T00:00:00.000+00:00"
    assert result["time_unavailable"] == 0.0
    assert manoeuvre["duration"] == pytest.approx(5.0, abs=0.011)
    assert result["ay_hist"][5] == pytest.approx(5.0, abs=0.011)  # the 3-4 m/s^2 bin
    assert sum(result["speed_hist"]) == pytest.approx(result["driving_time"])
    assert result["dropped_imu"] == 2 and result["resets"] == 1
    assert result["nis_mean"] == 2.0 and result["dof_sum"] == 3.0 * t.size
    assert set(result["windows"]) == {"m0"}
    window = result["windows"]["m0"]
    assert window["t"][0] >= manoeuvre["t_peak"] - 10.0 and window["t"].size > 0


def test_unavailable_steps_are_timed_apart_and_never_a_warning():
    t = np.arange(0.0, 20.0, 0.01)
    level = np.zeros(t.size, int)
    level[(t >= 5.0) & (t < 8.0)] = 3  # blind for 3 s
    level[(t >= 10.0) & (t < 11.0)] = 1
    result = summarize(_table(t, level, np.full(t.size, 0.1)), _HEALTH, 20.0)
    assert result["time_unavailable"] == pytest.approx(3.0, abs=0.011)
    assert result["time_none"] == pytest.approx(16.0, abs=0.011)
    assert (result["warnings_caution"], result["warnings_critical"]) == (1, 0)


def test_gaps_count_no_time_and_nearby_manoeuvres_merge():
    t = np.concatenate([np.arange(0.0, 5.0, 0.01), np.arange(10.0, 15.0, 0.01)])
    dt = step_durations(t, max_step=0.5)
    assert dt.sum() == pytest.approx(10.0, abs=0.011)
    ay = np.where((t > 1.0) & (t < 2.0) | (t > 2.5) & (t < 3.5) | (t > 11.0) & (t < 11.5),
                  2.0, 0.0)
    spans = manoeuvre_spans(t, ay, SurveyConfig(manoeuvre_gap=1.0, min_manoeuvre=1.0))
    assert [(round(t[i], 2), round(t[j], 2)) for i, j in spans] == [(1.01, 3.49)]


def test_config_names_the_bad_field():
    with pytest.raises(ValueError, match="survey.manoeuvre_ay"):
        SurveyConfig(manoeuvre_ay=-1.0)
    with pytest.raises(ValueError, match="survey.top"):
        SurveyConfig(top=2.5)


def test_corrupt_and_incomplete_bags_are_reported_the_others_complete(surveyed):
    outcome, out = surveyed
    status = {r["name"]: (r["status"], r["reason"]) for r in outcome.results}
    assert len(status) == 5
    assert status["fleet__broken__corrupt"][0] == "failed"
    assert status["fleet__broken__corrupt"][1]  # e.g. an mcap reader error
    assert status["fleet__broken__no_steering"][0] == "failed"
    assert "no steering topic /vehicle/steering_angle" in status["fleet__broken__no_steering"][1]
    ok = [name for name, (s, _) in status.items() if s == "ok"]
    assert sorted(ok) == ["fleet__truck00__day000", "fleet__truck00__day002",
                          "fleet__truck01__day001"]
    failed = {f["bag"] for f in outcome.fleet["failed"]}
    assert failed == {"fleet__broken__corrupt", "fleet__broken__no_steering"}
    page = (out / "index.html").read_text()
    assert "no steering topic" in page and "fleet__broken__corrupt" in page


def test_survey_equals_the_sum_of_its_per_bag_results(surveyed, reference):
    outcome, _ = surveyed
    by_name = {r["name"]: r for r in outcome.results}
    for name, ref in reference.items():
        got = by_name[name]
        assert got["status"] == ref["status"]
        if ref["status"] != "ok":
            continue
        for field in ADDITIVE + ("ltr_max", "nis_mean"):
            assert got[field] == pytest.approx(ref[field], rel=1e-12, nan_ok=True), field
        assert jsonable(got["events"]) == jsonable(ref["events"])
        assert jsonable(got["manoeuvre_list"]) == jsonable(ref["manoeuvre_list"])
    total = outcome.fleet["totals"]
    ok = [r for r in reference.values() if r["status"] == "ok"]
    for field in ADDITIVE:
        assert total[field] == pytest.approx(sum(r[field] for r in ok), rel=1e-12), field
    assert total["speed_hist"] == pytest.approx(np.sum([r["speed_hist"] for r in ok], axis=0))
    assert total["driving_time"] == pytest.approx(3 * DURATION, rel=0.01)
    assert total["ltr_max"] == max(r["ltr_max"] for r in ok)
    assert len(outcome.fleet["ltr_peaks"]) == sum(r["manoeuvres"] for r in ok) == \
        total["manoeuvres"]
    for rate in outcome.fleet["rates"]:
        events = sum(r[f"warnings_{rate['name']}"] for r in ok)
        assert rate["events"] == events
        assert rate["per_1000km"] == pytest.approx(events / (total["distance"] / 1e6))
        assert rate["per_hour"] == pytest.approx(events / (total["driving_time"] / 3600.0))
    # the near-limit curves are the riskiest manoeuvres
    top = outcome.fleet["riskiest"][0]
    assert top["ltr_peak"] > 0.6 and top["bag"] in ("fleet__truck00__day000",
                                                     "fleet__truck01__day001")
    assert fleet_summary(list(reference.values()), 10)["totals"]["bags_ok"] == 3


def test_outputs_tables_figures_page(surveyed):
    import pyarrow.parquet as pq

    outcome, out = surveyed
    for name in ("bags", "events", "manoeuvres", "rates", "riskiest"):
        csv_rows = (out / f"{name}.csv").read_text().strip().splitlines()
        table = pq.read_table(out / f"{name}.parquet")
        assert table.num_rows == len(csv_rows) - 1, name
    assert pq.read_table(out / "bags.parquet").num_rows == 5
    assert (out / "ltr_distribution.png").read_bytes()[:4] == b"\x89PNG"
    plots = [e["plot"] for e in outcome.fleet["riskiest"]]
    assert plots and all((out / p).read_bytes()[:4] == b"\x89PNG" for p in plots)
    page = (out / "index.html").read_text()
    assert all(f'src="{p}"' in page for p in plots) and 'src="ltr_distribution.png"' in page
    summary = json.loads((out / "summary.json").read_text())
    assert summary["totals"]["bags_ok"] == 3


def test_a_second_run_skips_what_is_done_and_redoes_what_changed(fleet, surveyed, cluster):
    outcome, out = surveyed
    flat = load_parameters()
    again = survey([fleet], flat, out, scheduler=cluster)
    assert sorted(again.skipped) == sorted(r["name"] for r in outcome.results
                                           if r["status"] == "ok")
    assert sorted(again.surveyed) == ["fleet__broken__corrupt", "fleet__broken__no_steering"]
    assert jsonable(again.fleet["totals"]) == jsonable(outcome.fleet["totals"])
    bag = fleet / "truck01" / "day001"
    storage = next(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))
    stat = storage.stat()
    os.utime(storage, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))
    third = survey([fleet], flat, out, scheduler=cluster)
    assert "fleet__truck01__day001" in third.surveyed
    assert "fleet__truck00__day000" in third.skipped


def test_cli_survey_on_its_own_local_cluster_prints_rates_and_failures(fleet, tmp_path, capsys):
    status = cli.main(["survey", str(fleet / "broken"), str(fleet / "truck00" / "day000"),
                       "--workers", "1", "--out", str(tmp_path)])
    assert status == 0
    text = capsys.readouterr().out
    assert "surveyed 3 bags" in text and "1 of 3 complete" in text
    assert "caution warnings:" in text and "per 1000 km" in text
    assert "failed broken__no_steering" in text
    assert cli.main(["survey", str(tmp_path / "nothing"), "--out", str(tmp_path)]) == 2
    assert cli.main(["survey", str(fleet), "--workers", "0", "--out", str(tmp_path)]) == 2


def test_evaluate_on_dask_gives_the_in_process_metrics(fleet, cluster, tmp_path, capsys):
    bags = [str(fleet / "truck00" / "day000"), str(fleet / "truck01" / "day001")]
    local, remote = tmp_path / "local", tmp_path / "dask"
    assert cli.main(["evaluate", *bags, "--fast", "--jobs", "1", "--out", str(local)]) == 0
    assert cli.main(["evaluate", *bags, "--fast", "--scheduler", cluster,
                     "--out", str(remote)]) == 0
    capsys.readouterr()
    timing = {"wall_time", "realtime_factor", "csv", "plot"}
    expected = json.loads((local / "summary.json").read_text())["bags"]
    got = json.loads((remote / "summary.json").read_text())["bags"]
    assert [{k: v for k, v in s.items() if k not in timing} for s in got] == \
        [{k: v for k, v in s.items() if k not in timing} for s in expected]
    assert (remote / "day001.csv").read_bytes() == (local / "day001.csv").read_bytes()
    assert cli.main(["evaluate", *bags, "--fast", "--jobs", "2", "--workers", "2",
                     "--out", str(remote)]) == 2
