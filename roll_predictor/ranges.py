"""Range check of one numeric configuration value, with the message the parameter tables use."""

from __future__ import annotations

import math


def check_number(prefix: str, name: str, value: object, low: float, high: float,
                 unit: str = "") -> None:
    """Raise ``ValueError`` naming ``prefix.name`` unless ``value`` is a number in [low, high].

    Booleans are not numbers here; NaN and infinities are out of range. ``unit`` is appended
    to the message (SI unit of the range).
    """
    ok = (not isinstance(value, bool) and isinstance(value, (int, float))
          and math.isfinite(value) and low <= value <= high)
    if not ok:
        raise ValueError(f"{prefix}.{name} = {value!r} must be a number in "
                         f"[{low}, {high}] {unit}".rstrip())
