"""Survey one bag: the shipped fast path, then :func:`.summary.summarize` (no Dask here).

The fast path is :func:`roll_predictor.bag.fast.replay_steps`; a worker calls
:func:`survey_one`, and so can a test.

A bag that cannot be surveyed (unreadable or corrupt storage, a missing or mistyped input
topic, no usable IMU message) gives a result with ``status`` ``failed`` and the ``reason``;
:func:`survey_one` never raises for a bag's content, so one bad recording never stops a fleet.
"""

from __future__ import annotations

import math
import socket
import time
from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np

from ..bag.fast import replay_steps
from ..bag.plan import make_plan
from ..pipeline import RollPipeline, StepResult
from .summary import STEP_COLUMNS, SurveyConfig, summarize

#: Row columns (:data:`roll_predictor.bag.csvout.COLUMNS`) copied into the step table.
_ROW_COLUMNS = ("t", "active", "yaw_rate", "roll", "ay", "ltr", "ltr_peak_predicted",
                "time_to_rollover", "warning_level")


@dataclass(frozen=True)
class SurveyJob:
    """One bag to survey (picklable for a worker).

    Attributes:
        bag: the bag directory.
        name: its name in the outputs (:func:`.discover.find_bags`).
        flat: checked node parameters (:func:`roll_predictor.bag.plan.load_parameters`).
        remaps: ``FROM:=TO`` topic remaps.
        fingerprint: :func:`.discover.fingerprint` of the bag and the settings.
        config: how the bag is summarised.
    """

    bag: str
    name: str
    flat: dict
    remaps: tuple[str, ...] = ()
    fingerprint: str = ""
    config: SurveyConfig = field(default_factory=SurveyConfig)


def step_table(steps: Iterable[tuple[StepResult, tuple]]) -> dict[str, np.ndarray]:
    """:data:`.summary.STEP_COLUMNS` arrays of ``(step, CSV row)`` pairs.

    The estimate and prediction columns are the rows' (the node's output conversions); the
    held inputs, NIS and its channel count come from the step results.
    """
    from ..bag.csvout import COLUMNS

    index = [COLUMNS.index(name) for name in _ROW_COLUMNS]
    rows, extra = [], []
    for step, row in steps:
        rows.append([row[i] for i in index])
        extra.append((step.speed, step.steer, step.nis if step.active else math.nan,
                      len(step.accepted)))
    table = np.array(rows, dtype=float).reshape(-1, len(index))
    more = np.array(extra, dtype=float).reshape(-1, 4)
    out = {name: table[:, k] for k, name in enumerate(_ROW_COLUMNS)}
    out.update(input_speed=more[:, 0], steer=more[:, 1], nis=more[:, 2], dof=more[:, 3])
    return {name: out[name] for name in STEP_COLUMNS}


def pipeline_health(pipeline: RollPipeline) -> dict[str, Any]:
    """Received and dropped messages per input and resets of a pipeline that has run."""
    return {"received": {n: h.received for n, h in pipeline.inputs.health.items()},
            "dropped": {n: dict(h.dropped) for n, h in pipeline.inputs.health.items()},
            "resets": dict(pipeline.resets)}


def _reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"


def failed(job: SurveyJob, exc: BaseException) -> dict[str, Any]:
    """Return the result of a bag whose survey raised ``exc`` (or whose worker died)."""
    return {"name": job.name, "bag": job.bag, "fingerprint": job.fingerprint,
            "status": "failed", "reason": _reason(exc)}


def survey_one(job: SurveyJob) -> dict[str, Any]:
    """Replay ``job.bag`` through the core and summarise it; a failure is reported, not raised.

    Returns the :func:`.summary.summarize` fields plus ``name``, ``bag``, ``fingerprint``,
    ``status`` (``ok`` / ``failed``), ``reason`` (empty when ok), ``wall_time`` and
    ``cpu_time`` [s] (of the worker process) and ``host``.
    """
    start, cpu = time.perf_counter(), time.process_time()
    head = {"name": job.name, "bag": job.bag, "fingerprint": job.fingerprint,
            "host": socket.gethostname()}
    try:
        plan = make_plan(job.bag, job.flat, job.remaps)
        pipeline, steps = replay_steps(plan)
        table = step_table(steps)
        result = summarize(table, pipeline_health(pipeline), plan.info.duration, job.config)
    except Exception as exc:  # noqa: BLE001 - any failure of one bag is that bag's result
        result = {"status": "failed", "reason": _reason(exc)}
    else:
        result.update(status="ok", reason="")
    result.update(head, wall_time=time.perf_counter() - start,
                  cpu_time=time.process_time() - cpu)
    return result
