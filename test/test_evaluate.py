"""Evaluation: metrics against the truth of simulated bags, summaries, parallel processes."""

import io as stdio
import json
import math

import numpy as np
import pytest

pytest.importorskip("rclpy")

from plant_runs import simulation  # noqa: E402

from roll_predictor import cli  # noqa: E402
from roll_predictor.bag import evaluate as ev  # noqa: E402
from roll_predictor.bag import io  # noqa: E402
from roll_predictor.bag.plan import load_parameters  # noqa: E402
from roll_predictor.bag.progress import Progress  # noqa: E402


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    return {name: io.write_simulation(simulation(name, "paper_loaded"), root / f"{name}.mcap")
            for name in ("fishhook", "lane_change_80")}


@pytest.fixture(scope="module")
def fishhook_node(bags, tmp_path_factory):
    out = tmp_path_factory.mktemp("out_node")
    jobs = ev.jobs_for([bags["fishhook"]], load_parameters(), (), out)
    stream = stdio.StringIO()
    return ev.evaluate_bags(jobs, progress=Progress(stream))[0], out, stream.getvalue()


def test_fishhook_metrics_through_the_node(fishhook_node):
    summary, out, progress = fishhook_node
    assert summary["name"] == "fishhook" and summary["path"] == "node"
    assert summary["truth_ltr_peak"] > 0.9
    assert summary["roll_rmse"] < math.radians(0.5)
    assert summary["roll_max_error"] < math.radians(1.0)
    assert summary["ltr_rmse"] < 0.05
    assert summary["caution_lead"] >= 1.0 and summary["critical_lead"] >= 1.0
    assert summary["false_warnings"] == 0
    assert (out / "fishhook.csv").stat().st_size > 0
    assert (out / "fishhook.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "fishhook: 100 %" in progress  # plain lines when not a TTY


def test_two_bags_in_parallel_one_table(bags, fishhook_node, tmp_path, capsys):
    out = tmp_path / "out"
    status = cli.main(["evaluate", str(bags["lane_change_80"]), str(bags["fishhook"]),
                       "--fast", "--jobs", "2", "--out", str(out)])
    assert status == 0
    text = capsys.readouterr().out
    table = text.split("wrote")[0].strip().splitlines()
    assert table[0].startswith("bag") and "roll rmse [deg]" in table[0]
    assert [line.split()[0] for line in table[2:]] == ["lane_change_80", "fishhook"]
    summary = json.loads((out / "summary.json").read_text())
    assert [b["name"] for b in summary["bags"]] == ["lane_change_80", "fishhook"]
    assert summary["ltr_limit"] == 0.9
    lines = (out / "summary.csv").read_text().splitlines()
    assert lines[0].startswith("name,bag,path,steps") and len(lines) == 3
    for name in ("lane_change_80", "fishhook"):
        assert (out / f"{name}.png").exists() and (out / f"{name}.csv").exists()
    # The fast path in another process scores exactly like the node path.
    fast = summary["bags"][1]
    node = fishhook_node[0]
    for key in ("beta_rmse", "roll_rmse", "ltr_max_error", "caution_lead", "critical_lead"):
        assert fast[key] == node[key], key
    assert (out / "fishhook.csv").read_bytes() == (fishhook_node[1] / "fishhook.csv").read_bytes()


def test_false_warnings_and_episodes():
    t = np.arange(0.0, 10.0, 0.5)
    level = np.zeros(t.size, dtype=int)
    level[2:4] = 1  # 1.0-1.5 s: followed by the crossing at 4.0 s (within 3 s)
    level[12:14] = 2  # 6.0-6.5 s: nothing follows
    ltr = np.where(np.isclose(t, 4.0), 0.95, 0.1)
    assert ev.episodes(level, 1) == [(2, 3), (12, 13)]
    assert ev.false_warnings(t, level, ltr, 1, horizon=3.0) == 1
    assert ev.false_warnings(t, level, ltr, 2, horizon=3.0) == 1
    assert ev.false_warnings(t, level, ltr, 1, horizon=1.0) == 2


def test_names_and_truth_errors(bags, tmp_path):
    assert ev.unique_names(["a/run.mcap", "b/run.mcap", "c/other"]) == ["run", "run_2", "other"]
    with pytest.raises(ValueError, match="one bag"):
        ev.jobs_for(list(bags.values()), load_parameters(), (), tmp_path, truth_csv="x.csv")
    bare = tmp_path / "bare"
    with io.BagWriter(bare) as out:
        for topic, msgtype, ns, raw in io.read_messages(bags["fishhook"]):
            if topic != io.TRUTH_TOPIC:
                out.write(topic, msgtype, ns, raw)
    assert cli.main(["evaluate", str(bare), "--fast", "--out", str(tmp_path)]) == cli.EXIT_USAGE
    truth = io.read_truth(bags["fishhook"])
    csv = tmp_path / "truth.csv"
    names = ["t", "beta", "roll", "ltr"]
    np.savetxt(csv, np.column_stack([truth[n] for n in names]), delimiter=",",
               header=",".join(names), comments="")
    job = ev.jobs_for([bare], load_parameters(), (), tmp_path / "o", True, str(csv))[0]
    summary = ev.evaluate_one(job)
    assert summary["caution_lead"] >= 1.0 and summary["roll_rmse"] < math.radians(0.5)
