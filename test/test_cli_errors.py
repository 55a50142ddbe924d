"""The command line on broken input: one line on stderr and a non-zero exit, never a traceback.

Corrupt or unreadable bags for ``replay`` and ``evaluate``; ``identify`` on driving that
identifies nothing.
"""

import shutil

import pytest
from plant_runs import simulation

from roll_predictor.cli import EXIT_NOT_IDENTIFIED, EXIT_USAGE, main
from roll_predictor.model.vehicle import PRESETS, load_yaml
from roll_predictor.plant import simulate, standstill, write_csv


def _one_error_line(capsys, command):
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"roll-predictor {command}: error: "), err
    return lines[0]


# ------------------------------------------------------------------ bags
@pytest.fixture(scope="module")
def good_bags(tmp_path_factory):
    pytest.importorskip("rosbags")
    from roll_predictor.bag.io import write_simulation

    run = simulate(standstill(duration=1.0), PRESETS["paper_loaded"], seed=0)
    root = tmp_path_factory.mktemp("good")
    return {storage: write_simulation(run, root / storage, storage)
            for storage in ("mcap", "sqlite3")}


def _broken(good_bags, tmp_path, kind):
    """Copy a good bag and break it as ``kind`` says; return (bag dir, expected text)."""
    storage = "sqlite3" if kind == "garbage db3" else "mcap"
    bag = tmp_path / kind.replace(" ", "_")
    shutil.copytree(good_bags[storage], bag)
    data = next(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))
    if kind == "truncated mcap":
        data.write_bytes(data.read_bytes()[:2000])
        return bag, "File end magic is invalid"
    if kind == "empty mcap":
        data.write_bytes(b"")
        return bag, "seems to be empty"
    if kind == "corrupt metadata":
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
        return bag, "metadata.yaml"
    if kind == "garbage db3":
        data.write_bytes(b"this is not an sqlite database" * 100)
        return bag, "cannot be read"
    raise AssertionError(kind)


KINDS = ("truncated mcap", "empty mcap", "corrupt metadata", "garbage db3")


@pytest.mark.parametrize("kind", KINDS)
def test_replay_of_a_broken_bag_is_one_line_and_exit_2(good_bags, tmp_path, capsys, kind):
    bag, expected = _broken(good_bags, tmp_path, kind)
    code = main(["replay", str(bag), "--fast", "--csv", str(tmp_path / "out.csv")])
    line = _one_error_line(capsys, "replay")
    assert code == EXIT_USAGE and f"bag {bag} cannot be read" in line and expected in line
    assert not (tmp_path / "out.csv").exists()


def test_replay_of_a_good_bag_still_works(good_bags, tmp_path, capsys):
    assert main(["replay", str(good_bags["mcap"]), "--fast",
                 "--csv", str(tmp_path / "out.csv")]) == 0
    assert (tmp_path / "out.csv").stat().st_size > 0


def test_evaluate_stops_on_a_broken_bag_before_replaying_any(good_bags, tmp_path, capsys):
    bag, expected = _broken(good_bags, tmp_path, "truncated mcap")
    out = tmp_path / "eval"
    code = main(["evaluate", str(good_bags["mcap"]), str(bag), "--fast", "--out", str(out)])
    line = _one_error_line(capsys, "evaluate")
    assert code == EXIT_USAGE and str(bag) in line and expected in line
    assert not out.exists()  # the good bag was not replayed first


# ------------------------------------------------------------------ identify
@pytest.fixture(scope="module")
def straight_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("straight") / "run"
    write_csv(simulation("straight", "paper_loaded", seed=1), path)
    return path


def test_identify_on_straight_driving_fails_and_writes_nothing(straight_csv, tmp_path,
                                                               capsys):
    out = tmp_path / "vehicle.yaml"
    code = main(["identify", str(straight_csv), "--preset", "paper_loaded", "-o", str(out)])
    assert code == EXIT_NOT_IDENTIFIED != 0
    line = _one_error_line(capsys, "identify")
    assert "nothing identified" in line and "too little excitation" in line
    for name in ("front_cornering_stiffness", "rear_cornering_stiffness", "roll_stiffness"):
        assert name in line
    assert "nothing written" in line and not out.exists()


def test_identify_writes_the_base_vehicle_when_asked(straight_csv, tmp_path, capsys):
    out = tmp_path / "vehicle.yaml"
    code = main(["identify", str(straight_csv), "--preset", "paper_loaded", "-o", str(out),
                 "--allow-unidentified"])
    assert code == 0 and load_yaml(out) == PRESETS["paper_loaded"]
    assert "no (kept base)" in capsys.readouterr().out


def test_identify_with_everything_fixed_says_there_is_nothing_to_fit(straight_csv, tmp_path,
                                                                     capsys):
    code = main(["identify", str(straight_csv), "--fit", "roll_stiffness",
                 "--fix", "roll_stiffness=250000", "-o", str(tmp_path / "v.yaml")])
    assert code == EXIT_NOT_IDENTIFIED
    assert "nothing to fit" in _one_error_line(capsys, "identify")
