"""The fast path: bag messages straight into the core pipeline, no DDS.

Each message is turned into a sample exactly as the node's callbacks do (header stamp, or the
receive time for an unset stamp and for Float64 inputs, which the node stamps with its sim-time
clock = the bag time), fed with :func:`roll_predictor.offline.feed`, and each step's outputs
go through the node's output conversions (the values its messages carry, decoded as a reader
of them does), so the rows equal the node path's. Imu and Float64 inputs are decoded from their
CDR bytes by :mod:`.cdr` (the same values as rosbags gives, several times faster).
"""

from __future__ import annotations

import time
from typing import Any, Callable, Iterator

from .. import message_values as cv
from ..offline import feed
from ..pipeline import RollPipeline, StepResult
from . import cdr, io
from .csvout import Row, make_row, roll_moment_arm_cells
from .plan import ReplayPlan

#: ``progress(done, total)``, called every :data:`PROGRESS_EVERY` input messages.
ProgressCallback = Callable[[int, int], None]
PROGRESS_EVERY = 500


def _stamped(msg: Any, recv_ns: int) -> float:
    stamp = msg.header.stamp
    return io.ns_seconds(recv_ns) if cv.is_zero_stamp(stamp) else cv.stamp_seconds(stamp)


def message_sample(name: str, msgtype: str, msg: Any, recv_ns: int, joint: str,
                   rotation: Any, imu_std: cv.ImuStd | None = None
                   ) -> tuple[float, Any] | None:
    """``(t [s], value)`` for :func:`roll_predictor.offline.feed`, None if the node drops it.

    ``value`` is ``(omega, acc, std)`` for the IMU (vectors in the IMU frame, covariance stds
    in vehicle axes, by ``imu_std`` when given: one for the whole bag), the raw steering value,
    or the speed [m/s].
    """
    if name == "imu":
        omega, acc = cv.imu_vectors(msg)
        std = cv.imu_std(msg, rotation) if imu_std is None else imu_std(msg)
        return _stamped(msg, recv_ns), (omega, acc, std)
    if msgtype == io.FLOAT64_TYPE:
        return io.ns_seconds(recv_ns), float(msg.data)
    if name == "steering":
        try:
            return _stamped(msg, recv_ns), cv.joint_position(msg, joint)
        except LookupError:
            return None
    speed = cv.odometry_speed(msg) if msgtype.endswith("Odometry") else cv.twist_speed(msg)
    return _stamped(msg, recv_ns), speed


def samples(plan: ReplayPlan, rotation: Any, progress: ProgressCallback | None = None
            ) -> Iterator[tuple[float, str, Any]]:
    """Yield ``(t, input, value)`` of the plan's input messages in bag order."""
    joint, total = str(plan.flat["steering.joint_name"]), plan.message_count
    messages = io.read_messages(plan.bag, plan.sources, deserialize=True,
                                decoders=cdr.DECODERS)
    imu_std = cv.ImuStd(rotation)
    for i, (topic, msgtype, recv_ns, msg) in enumerate(messages):
        if progress is not None and i % PROGRESS_EVERY == 0:
            progress(i, total)
        name = plan.sources[topic]
        sample = message_sample(name, msgtype, msg, recv_ns, joint, rotation, imu_std)
        if sample is not None:
            yield sample[0], name, sample[1]
    if progress is not None:
        progress(total, total)


def step_row(result: StepResult, configured_arm: float, load_estimation: bool) -> Row:
    """Return the CSV row of one step, made through the node's output conversions.

    ``configured_arm`` [m] is the configured vehicle's h_s, written when ``load_estimation``
    is off (:func:`.csvout.roll_moment_arm_cells`).
    """
    prediction = dict(zip(cv.PREDICTION_FIELDS, cv.prediction_values(result)))
    load = (dict(zip(cv.ROLL_MOMENT_ARM_FIELDS, cv.roll_moment_arm_values(result)))
            if load_estimation else None)
    arm = roll_moment_arm_cells(load, configured_arm)
    if not result.active:
        return make_row(prediction, None, None, arm)
    roll = dict(zip(cv.ROLL_FIELDS, cv.roll_values(result)))
    return make_row(prediction, cv.StateFields.of(result).decoded(), float(result.ay), arm,
                    roll)


def replay_steps(plan: ReplayPlan, progress: ProgressCallback | None = None
                 ) -> tuple[RollPipeline, Iterator[tuple[StepResult, Row]]]:
    """Return the pipeline ``plan`` configures and a lazy iterator over its steps and rows.

    The pipeline's input health (``health``, ``resets``) is complete once the iterator is.
    """
    pipeline = plan.configs.pipeline()
    arm, enabled = pipeline.vehicle.roll_moment_arm, pipeline.load is not None
    inputs = samples(plan, pipeline.inputs.rotation, progress)
    steps = (step for t, name, value in inputs
             if (step := feed(pipeline, t, name, value)) is not None)
    return pipeline, ((step, step_row(step, arm, enabled)) for step in steps)


def run_fast(plan: ReplayPlan, progress: ProgressCallback | None = None
             ) -> tuple[list[Row], float]:
    """Replay ``plan`` through the core; returns the rows and the wall time [s] taken."""
    start = time.perf_counter()
    rows = [row for _, row in replay_steps(plan, progress)[1]]
    return rows, time.perf_counter() - start
