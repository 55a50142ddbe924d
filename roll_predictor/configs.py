"""The core's six configurations as one named bundle (what :class:`RollPipeline` is built from).

:func:`roll_predictor.params.configs_from_parameters` makes it from the node's flat parameters;
the node, the replay paths and the command line pass it on whole. Field names are the
parameter groups of :data:`roll_predictor.params.GROUPS` and the keyword arguments of
:class:`~roll_predictor.pipeline.RollPipeline` and its ``configure``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Iterable

from .estimation.estimator import EstimatorConfig
from .inputs import InputConfig
from .learning.settings import LoadEstimationConfig
from .model.vehicle import VehicleParams
from .pipeline import RollPipeline
from .prediction.horizon import PredictionConfig
from .prediction.warning import WarningConfig


@dataclass(frozen=True)
class Configs:
    """Vehicle, estimator, prediction, warning, input and load-estimation configurations."""

    vehicle: VehicleParams
    estimator: EstimatorConfig = EstimatorConfig()
    prediction: PredictionConfig = PredictionConfig()
    warning: WarningConfig = WarningConfig()
    inputs: InputConfig = InputConfig()
    load_estimation: LoadEstimationConfig = LoadEstimationConfig()

    def by_group(self, groups: Iterable[str] | None = None) -> dict[str, Any]:
        """``{group: configuration}`` of all groups, or of those in ``groups`` only."""
        wanted = None if groups is None else set(groups)
        return {f.name: getattr(self, f.name) for f in fields(self)
                if wanted is None or f.name in wanted}

    def pipeline(self) -> RollPipeline:
        """Return a new :class:`RollPipeline` with these configurations."""
        return RollPipeline(**self.by_group())


#: Names of the six configurations, in :class:`Configs` order.
CONFIG_GROUPS: tuple[str, ...] = tuple(f.name for f in fields(Configs))
