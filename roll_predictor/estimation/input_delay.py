"""Input delays: steering and speed stamped later than the moment they describe (CAN latency).

A CAN steering angle or wheel speed is often stamped when it reaches the computer, 0.1-0.3 s
after the moment it describes, while the IMU's stamps are the sensor's. Run the filter at an IMU
stamp with the latest such sample and it steers with the angle of 0.16 s ago: at turn entry on a
tractor (18 deg/s of road-wheel rate) that is 3 deg of road-wheel angle.

:class:`DelayLine` puts the samples back in the order of the moments they describe: a steering
sample stamped ``t`` describes ``t - steering.delay``, a speed sample ``t - speed.delay``, an
IMU sample its stamp. It holds every sample and releases them in that order once no earlier
one can still arrive: the samples up to ``T - D`` are complete when the newest IMU stamp is
``T`` and ``D`` is the largest delay (each input arrives in stamp order). So the filter runs
``D`` behind the newest IMU sample, with inputs that describe the same moment as its IMU
sample; the published estimate is ``D`` later than without delays (its stamp is the moment it
describes, and its age when published is ``D`` plus the processing time). This is chosen over
predicting the inputs ``D`` ahead: a steering angle extrapolated 0.16 s through hand-wheel lash
and a driver's corrections is a guess, and an estimate of the right moment, late, is what an
INS comparison and the load transfer need; the horizon prediction looks seconds ahead, so the
warning loses ``D`` of its lead time and nothing else. With both delays 0 (the default) there
is no delay line and nothing changes.
"""

from __future__ import annotations

import heapq
import itertools
from typing import Any, Iterator

#: Stamps are whole nanoseconds: a moment within this of the horizon [s] is complete (the
#: float difference of two stamps is not exact).
STAMP_RESOLUTION = 1e-9
#: Release order of samples describing the same moment: held inputs first, then the IMU step
#: (as :func:`roll_predictor.offline.events` orders samples that share a stamp).
ORDER = {"steering": 0, "speed": 1, "imu": 2}


class DelayLine:
    """Reorders samples by the moment they describe (see the module docstring).

    ``delays`` maps ``steering`` and ``speed`` to their delay [s] (>= 0).
    """

    def __init__(self, delays: dict[str, float]) -> None:
        self.delays = {"imu": 0.0, **delays}
        self.latency = max(self.delays.values())
        self._heap: list[tuple[float, int, int, str, Any]] = []
        self._count = itertools.count()
        #: The newest IMU stamp pushed [s].
        self.newest_imu = float("-inf")

    def __len__(self) -> int:
        return len(self._heap)

    def clear(self) -> None:
        """Forget every held sample (a reset, a time jump)."""
        self._heap.clear()
        self.newest_imu = float("-inf")

    def push(self, name: str, t: float, value: Any) -> float:
        """Hold sample ``value`` of input ``name`` stamped ``t`` [s]; returns its moment [s]."""
        moment = t - self.delays[name]
        heapq.heappush(self._heap, (moment, ORDER[name], next(self._count), name, value))
        if name == "imu":
            self.newest_imu = max(self.newest_imu, t)
        return moment

    def release(self) -> Iterator[tuple[str, float, Any]]:
        """Yield ``(input, moment, value)`` of the complete samples up to the first IMU sample.

        Complete: describing a moment at most :attr:`latency` before the newest IMU stamp.
        At most one IMU sample per call (one filter step per IMU sample received).
        """
        horizon = self.newest_imu - self.latency + STAMP_RESOLUTION
        heap = self._heap
        while heap and heap[0][0] <= horizon:
            moment, _, _, name, value = heapq.heappop(heap)
            yield name, moment, value
            if name == "imu":
                return
