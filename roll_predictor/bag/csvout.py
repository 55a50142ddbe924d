"""The replay CSV: one row per filter step, written the same way by the node and fast paths.

Columns (SI units, radians): :data:`COLUMNS`. ``t`` is the IMU header stamp [s]; the estimate
columns (``beta`` ... ``ay``, ``speed``) come from ``~/state`` and ``~/lateral_acceleration``
and are empty on inactive steps; ``ltr`` ... ``active`` come from ``~/prediction`` (empty for
NaN: no estimate, or no crossing of the limit within the horizon for ``time_to_rollover``).
``roll_moment_arm`` and ``roll_moment_arm_std`` [m] come from ``~/roll_moment_arm`` with
``load_estimation.enabled`` (the online estimate of h_s); when it is disabled the column holds
the configured vehicle's ``roll_moment_arm`` and the std column is empty. ``roll`` is the body
roll on the suspension relative to the road (what drives the load transfer), ``bank`` the road
bank (> 0 left side up) and ``roll_gravity = roll + bank`` the roll relative to the
gravity-aligned frame (what an INS shows), all from ``~/roll`` (the same sign convention;
``roll_gravity`` is also the orientation of ``~/state``), empty on inactive steps.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

#: The columns every replay CSV starts with, in this order (fixed interface).
REQUIRED_COLUMNS: tuple[str, ...] = ("t", "beta", "yaw_rate", "roll_rate", "roll", "ay", "ltr",
                                     "ltr_peak_predicted", "time_to_rollover", "warning_level")
#: Extra columns after the required ones.
EXTRA_COLUMNS: tuple[str, ...] = ("t_peak", "exceedance_probability", "active", "speed",
                                  "roll_moment_arm", "roll_moment_arm_std", "roll_gravity",
                                  "bank")
COLUMNS = REQUIRED_COLUMNS + EXTRA_COLUMNS

#: Integer columns (written without a decimal point).
_INTEGER = frozenset({"warning_level", "active"})

Row = tuple[float, ...]


def make_row(prediction: Mapping[str, float], state: Mapping[str, float] | None,
             ay: float | None, roll_moment_arm: tuple[float, float] = (math.nan, math.nan),
             roll: Mapping[str, float] | None = None) -> Row:
    """One CSV row from one step's outputs.

    Args:
        prediction: ``~/prediction`` fields (``roll_predictor.ros.conversions.parse_prediction``).
        state: ``beta, r, phi_dot, speed`` of ``~/state`` (``state_from_message``), None on an
            inactive step.
        ay: ``accel.linear.y`` of ``~/lateral_acceleration`` [m/s²], None when inactive.
        roll_moment_arm: ``(h_s, std)`` [m]: of ``~/roll_moment_arm`` with load estimation,
            else the configured h_s and NaN (:func:`roll_moment_arm_cells`).
        roll: ``roll, bank, roll_gravity`` of ``~/roll`` (``parse_roll``), None when inactive.
    """
    nan = math.nan
    s, b = state or {}, roll or {}
    return (prediction["stamp"], s.get("beta", nan), s.get("r", nan), s.get("phi_dot", nan),
            b.get("roll", nan), nan if ay is None else ay, prediction["ltr"],
            prediction["ltr_peak_predicted"], prediction["time_to_rollover"],
            prediction["warning_level"], prediction["t_peak"],
            prediction["exceedance_probability"], prediction["active"], s.get("speed", nan),
            *roll_moment_arm, b.get("roll_gravity", nan), b.get("bank", nan))


def roll_moment_arm_cells(message: Mapping[str, float] | None, configured: float
                          ) -> tuple[float, float]:
    """Return a row's ``(roll_moment_arm, roll_moment_arm_std)`` [m].

    From the ``~/roll_moment_arm`` fields (``parse_roll_moment_arm``) when load estimation is
    enabled (``message`` given), else ``(configured, NaN)``.
    """
    if message is None:
        return float(configured), math.nan
    return message["roll_moment_arm"], message["roll_moment_arm_std"]


def _text(name: str, value: float) -> str:
    """One cell: the reference the fast formatting of :func:`write_rows` reproduces."""
    if not math.isfinite(value):
        return ""
    return str(int(value)) if name in _INTEGER else repr(float(value))


#: A full row of :data:`COLUMNS` as ``_LINE % floats``: ``%d`` is ``str(int(v))``, ``%r`` the
#: shortest round-trip repr; no cell needs csv quoting (digits, ``.``, ``e``, ``+``, ``-``).
_LINE = ",".join("%d" if name in _INTEGER else "%r" for name in COLUMNS) + "\n"
#: Lines formatted per write (bounds the memory of the text buffer).
_CHUNK = 4096


def _blank_non_finite(text: str) -> str:
    """Empty the cells ``%r`` wrote for -inf, inf and NaN (no finite repr holds these)."""
    return text.replace("-inf", "").replace("inf", "").replace("nan", "")


def write_rows(path: str | Path, rows: Iterable[Sequence[float]]) -> Path:
    """Write the header and ``rows`` (shortest round-trip floats, NaN as empty)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(COLUMNS)
        lines: list[str] = []
        for row in rows:
            try:
                lines.append(_LINE % tuple(map(float, row)))
            except (TypeError, ValueError, OverflowError):
                # a non-finite integer cell, or not a row of len(COLUMNS) numbers: cell by cell
                fh.write(_blank_non_finite("".join(lines)))
                lines.clear()
                writer.writerow([_text(n, v) for n, v in zip(COLUMNS, row)])
                continue
            if len(lines) == _CHUNK:
                fh.write(_blank_non_finite("".join(lines)))
                lines.clear()
        fh.write(_blank_non_finite("".join(lines)))
    return path


def rows_table(rows: Sequence[Sequence[float]]) -> dict[str, np.ndarray]:
    """``{column: float array}`` of ``rows``, as :func:`read_rows` gives them back from the file.

    Non-finite values become NaN (the file writes them as empty cells); every other value
    round-trips exactly (shortest round-trip floats, integer columns hold integers).
    """
    table = np.array(rows, dtype=float).reshape(-1, len(COLUMNS))
    table[~np.isfinite(table)] = np.nan
    return {name: table[:, i] for i, name in enumerate(COLUMNS)}


def read_rows(path: str | Path) -> dict[str, np.ndarray]:
    """Read a replay CSV into ``{column: float array}`` (empty cells as NaN)."""
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        cells = [[float(c) if c else math.nan for c in line] for line in reader]
    table = np.array(cells, dtype=float).reshape(-1, len(header))
    return {name: table[:, i] for i, name in enumerate(header)}
