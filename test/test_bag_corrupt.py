"""A bag damaged in the middle is an error: one clear line, non-zero exit, named in the survey.

4 KB of garbage inside a real .mcap (and .db3) written by ``write_simulation``: rosbags either
stops short of the bag's own message count (zeros: the reader sees a harmless-looking end) or
fails on a record length (0xff: ``OverflowError`` deep in the reader). Neither may pass for a
complete recording.
"""

import shutil

import pytest
from plant_runs import simulation

from roll_predictor import cli
from roll_predictor.bag import io
from roll_predictor.bag.plan import load_parameters
from roll_predictor.survey.job import SurveyJob, survey_one

SUFFIX = {"mcap": ".mcap", "sqlite3": ".db3"}


@pytest.fixture(scope="module")
def clean_bags(tmp_path_factory):
    base = tmp_path_factory.mktemp("bags")
    sim = simulation("lane_change_80", "paper_loaded")
    return {storage: io.write_simulation(sim, base / storage, storage) for storage in SUFFIX}


def _corrupt(clean, tmp_path, storage, garbage, where=0.5):
    bag = tmp_path / f"{storage}_corrupt"
    shutil.copytree(clean[storage], bag)
    data_file = next(bag.glob(f"*{SUFFIX[storage]}"))
    data = bytearray(data_file.read_bytes())
    at = int(len(data) * where)
    data[at:at + 4096] = garbage
    data_file.write_bytes(bytes(data))
    return bag


CASES = [("mcap", b"\x00" * 4096, "read short"), ("mcap", b"\xff" * 4096, "OverflowError"),
         ("sqlite3", b"\x00" * 4096, "cannot be read")]


@pytest.mark.parametrize("storage, garbage, said", CASES, ids=[f"{s}-{g[:1].hex()}" for s, g, _
                                                                in CASES])
def test_a_corrupt_bag_is_one_line_and_a_non_zero_exit(clean_bags, tmp_path, capsys, storage,
                                                         garbage, said):
    bag = _corrupt(clean_bags, tmp_path, storage, garbage)
    status = cli.main(["replay", str(bag), "--fast", "--csv", str(tmp_path / "out.csv")])
    err = capsys.readouterr().err.strip()
    assert status != 0
    lines = [line for line in err.splitlines() if not line.startswith("replay: ")]  # progress
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("roll-predictor replay: error: bag ")
    assert said in lines[0] and str(bag) in lines[0]


def test_a_short_read_is_named_failed_in_the_survey(clean_bags, tmp_path):
    bag = _corrupt(clean_bags, tmp_path, "mcap", b"\x00" * 4096)
    result = survey_one(SurveyJob(str(bag), "corrupt", load_parameters()))
    assert result["status"] == "failed"
    assert "read short" in result["reason"] and "of the" in result["reason"]
    ok = survey_one(SurveyJob(str(clean_bags["mcap"]), "clean", load_parameters()))
    assert ok["status"] == "ok"


def test_replay_of_an_empty_directory_says_so(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli.main(["replay", str(empty), "--fast", "--csv", str(tmp_path / "x.csv")]) != 0
    err = capsys.readouterr().err
    assert "is empty" in err and "metadata file" not in err
