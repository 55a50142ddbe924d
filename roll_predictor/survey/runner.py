"""``roll-predictor survey``: find the bags, skip the done ones, run the rest on Dask, report.

Each bag's result is written the moment it arrives (:mod:`.store`); the fleet summary and
report (:mod:`.aggregate`, :mod:`.report`) are made from the stored results of every bag
found, those of this run and those an earlier run into the same ``--out`` already did.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from .. import __version__
from ..bag.progress import Progress
from .aggregate import fleet_summary
from .discover import find_bags, fingerprint
from .job import SurveyJob, failed, survey_one
from .report import write_report
from .store import read_result, write_result
from .summary import SurveyConfig


@dataclass
class SurveyOutcome:
    """What a survey did: results of every bag found, the fleet summary, counts, paths."""

    results: list[dict[str, Any]]
    fleet: dict[str, Any]
    surveyed: list[str]
    skipped: list[str]
    wall_time: float
    paths: list[Path]


def settings(flat: Mapping[str, Any], remaps: Sequence[str], config: SurveyConfig
             ) -> dict[str, Any]:
    """Return what besides the bag decides its result (part of its fingerprint)."""
    return {"version": __version__, "params": dict(flat), "remaps": list(remaps),
            "config": asdict(config)}


def plan_jobs(bags: Sequence[tuple[str, Path]], flat: Mapping[str, Any],
              remaps: Sequence[str], out: str | Path, config: SurveyConfig
              ) -> tuple[list[SurveyJob], dict[str, dict[str, Any]]]:
    """Split ``(name, bag)`` pairs into jobs to do and stored results done and unchanged.

    A bag whose stored result failed is tried again.
    """
    common = settings(flat, remaps, config)
    jobs, done = [], {}
    for name, bag in bags:
        key = fingerprint(bag, common)
        stored = read_result(out, name)
        if stored is not None and stored.get("fingerprint") == key \
                and stored.get("status") == "ok":
            done[name] = stored
        else:
            jobs.append(SurveyJob(str(bag), name, dict(flat), tuple(remaps), key, config))
    return jobs, done


def survey(inputs: Sequence[str | Path], flat: Mapping[str, Any], out: str | Path,
           remaps: Sequence[str] = (), config: SurveyConfig = SurveyConfig(),
           workers: int | None = None, scheduler: str | None = None,
           progress: Progress | None = None) -> SurveyOutcome:
    """Survey every bag under ``inputs`` into ``out`` (see the module docstring).

    ``workers`` local worker processes (default one per core) or the cluster of
    ``scheduler``; nothing is started when every bag is already done.
    """
    start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bags = find_bags(inputs)
    jobs, done = plan_jobs(bags, flat, remaps, out, config)
    if not bags:
        raise ValueError(f"no rosbag2 found under {[str(i) for i in inputs]}")
    results = dict(done)
    progress = progress or Progress()
    progress.register(list(done) + [job.name for job in jobs])
    for name in done:
        progress.update(name, 1, 1)

    def arrived(job: SurveyJob, result: dict[str, Any]) -> None:
        write_result(out, result)
        results[job.name] = {k: v for k, v in result.items() if k != "windows"}
        progress.update(job.name, 1, 1)

    if jobs:
        from .distribute import dask_client, run_all

        with dask_client(workers, scheduler) as client:
            run_all(client, survey_one, jobs, arrived,
                    lambda job, exc: arrived(job, failed(job, exc)))
    progress.close()
    ordered = [results[name] for name, _ in bags]
    fleet = fleet_summary(ordered, config.top)
    wall = time.perf_counter() - start
    paths = write_report(out, ordered, fleet, config, wall)
    return SurveyOutcome(ordered, fleet, [j.name for j in jobs], list(done), wall, paths)
