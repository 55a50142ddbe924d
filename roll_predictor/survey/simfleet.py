"""A simulated fleet for the survey's tests and benchmark.

Bags of random driving, a few with near-limit curves, and the recordings a real fleet also
has (a corrupt one, one without steering).

Every bag is ``simulate``'s ``normal_driving`` of the chosen length (:func:`roll_predictor.
plant.scenarios.random_normal_driving`, its own seed), written as rosbag2 by
:func:`roll_predictor.bag.io.write_simulation`, storage alternating mcap / sqlite3.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from ..bag import io
from ..model.vehicle import PRESETS
from ..plant import simulate
from ..plant.scenarios import random_normal_driving


@dataclass(frozen=True)
class TruckDay:
    """One bag of a simulated fleet (picklable: a worker can write it)."""

    path: str
    duration: float
    seed: int
    near_limit: int = 0
    storage: str = "mcap"
    preset: str = "paper_loaded"


def write_bag(day: TruckDay) -> str:
    """Simulate and write one :class:`TruckDay`; returns its path."""
    scenario = random_normal_driving(day.duration, near_limit=day.near_limit)
    result = simulate(scenario, PRESETS[day.preset], seed=day.seed)
    return str(io.write_simulation(result, day.path, day.storage))


def fleet_plan(root: str | Path, bags: int, duration: float, near_limit_bags: int = 0,
               near_limit: int = 2, trucks: int = 4) -> list[TruckDay]:
    """Plan ``bags`` truck-days under ``root/truckNN/dayNNN``.

    The first ``near_limit_bags`` have ``near_limit`` near-limit curves each.
    """
    root = Path(root)
    return [TruckDay(str(root / f"truck{k % trucks:02d}" / f"day{k:03d}"), duration, seed=k,
                     near_limit=near_limit if k < near_limit_bags else 0,
                     storage=("mcap", "sqlite3")[k % 2])
            for k in range(bags)]


def corrupt_copy(bag: str | Path, path: str | Path) -> Path:
    """Copy ``bag`` to ``path`` with its storage files cut to half their length."""
    path = Path(path)
    shutil.copytree(bag, path)
    for storage in path.iterdir():
        if storage.suffix in (".mcap", ".db3"):
            data = storage.read_bytes()
            storage.write_bytes(data[:len(data) // 2])
    return path


def copy_without(bag: str | Path, path: str | Path, topics: Iterable[str],
                 storage: str = "mcap") -> Path:
    """Copy ``bag`` to a new bag ``path`` leaving out ``topics``."""
    info = io.bag_info(bag)
    keep = [t for t in info.topics if t not in set(topics)]
    with io.BagWriter(path, storage) as writer:
        for topic, msgtype, ns, raw in io.read_messages(bag, keep):
            writer.write(topic, msgtype, ns, bytes(raw))
    return Path(path)
