"""Per-bag results on disk under ``OUT/bags/``: written as they arrive, read back on a rerun.

``<name>.npz`` holds the event windows (``<window>/<column>`` arrays), ``<name>.json`` the
rest of the result (NaN as null). The JSON is written last, each file through a temporary
name and an atomic rename, so a result file that exists is complete: a killed run loses only
the bags in flight, and a rerun skips every bag whose recorded fingerprint still matches.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

BAGS_DIR = "bags"


def _safe(name: str) -> str:
    return name.replace("/", "__")


def result_paths(out: str | Path, name: str) -> tuple[Path, Path]:
    """``(json, npz)`` paths of bag ``name``'s result under ``out``."""
    base = Path(out) / BAGS_DIR / _safe(name)
    return base.with_name(base.name + ".json"), base.with_name(base.name + ".npz")


def jsonable(value: Any) -> Any:
    """``value`` with non-finite floats as None and numpy scalars as Python ones."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return jsonable(value.item())
    return value


def _unjson(value: Any) -> Any:
    if value is None:
        return math.nan
    if isinstance(value, dict):
        return {k: _unjson(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_unjson(v) for v in value]
    return value


def _replace(path: Path, write: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def write_result(out: str | Path, result: Mapping[str, Any]) -> Path:
    """Write one bag's result (windows, then the JSON that marks it done); the JSON path."""
    json_path, npz_path = result_paths(out, result["name"])
    json_path.parent.mkdir(parents=True, exist_ok=True)
    windows = result.get("windows", {})
    arrays = {f"{key}/{col}": values for key, window in windows.items()
              for col, values in window.items()}

    def save(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    _replace(npz_path, save)
    body = {k: v for k, v in result.items() if k != "windows"}
    body["window_keys"] = sorted(windows)
    text = json.dumps(jsonable(body), indent=1, allow_nan=False)
    _replace(json_path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return json_path


def read_result(out: str | Path, name: str) -> dict[str, Any] | None:
    """Bag ``name``'s result without its windows (None if there is none or it is unreadable)."""
    json_path, _ = result_paths(out, name)
    try:
        return _unjson(json.loads(json_path.read_text(encoding="utf-8")))
    except (OSError, ValueError):
        return None


def read_window(out: str | Path, name: str, key: str) -> dict[str, np.ndarray]:
    """Event window ``key`` of bag ``name`` (``{column: array}``)."""
    _, npz_path = result_paths(out, name)
    prefix = f"{key}/"
    with np.load(npz_path) as data:
        return {k[len(prefix):]: data[k] for k in data.files if k.startswith(prefix)}
