"""Which truth plant a run uses: the project's (``ours``) or the CommonRoad truck.

A plant is chosen by its configuration's type: :class:`~.dynamics.PlantConfig` makes the
project's :class:`~.dynamics.Plant`, :class:`~.commonroad.CommonRoadConfig` the
:class:`~.commonroad.CommonRoadPlant` (multi-body model of ``commonroad-vehicle-models``). Both
have the same interface (``run``, ``reset``), so scenarios, :func:`~.simulate.simulate` and the
held-steer oracle take either. Selector names (``--plant`` of ``roll-predictor simulate`` and of
the benchmarks): :data:`PLANT_NAMES`.
"""

from __future__ import annotations

from typing import Any, Union

from ..model.vehicle import PRESETS, VehicleParams
from .commonroad import CommonRoadConfig, CommonRoadPlant, commonroad_vehicle
from .dynamics import Plant, PlantConfig

#: ``ours``: the project's plant; ``commonroad``: the CommonRoad medium truck.
PLANT_NAMES: tuple[str, ...] = ("ours", "commonroad")
#: A plant's configuration (its type selects the plant).
PlantSettings = Union[PlantConfig, CommonRoadConfig]


def make_plant(vehicle: VehicleParams, config: PlantSettings) -> Any:
    """Return the plant that ``config`` configures, for ``vehicle``."""
    if isinstance(config, CommonRoadConfig):
        return CommonRoadPlant(vehicle, config)
    return Plant(vehicle, config)


def plant_name(config: PlantSettings) -> str:
    """Selector name of the plant ``config`` configures."""
    return "commonroad" if isinstance(config, CommonRoadConfig) else "ours"


def default_config(name: str) -> PlantSettings:
    """Default configuration of the plant named ``name`` (``ValueError`` if unknown)."""
    if name == "ours":
        return PlantConfig()
    if name == "commonroad":
        return CommonRoadConfig()
    raise ValueError(f"plant {name!r} is unknown; choose one of {list(PLANT_NAMES)}")


def plant_vehicles(name: str) -> dict[str, VehicleParams]:
    """Return the trucks a plant is run with: the presets (``ours``) or the CommonRoad one."""
    if name == "commonroad":
        return {"commonroad_medium_truck": commonroad_vehicle()}
    default_config(name)
    return dict(PRESETS)
