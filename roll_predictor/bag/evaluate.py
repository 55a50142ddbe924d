"""Replay plus metrics against the truth, summaries, and parallel evaluation of many bags.

Metrics of one bag (estimates on active steps, truth interpolated onto the step stamps):

* ``beta``, ``roll``, ``ltr``: RMSE and maximum absolute error of the estimate.
* ``t_limit``: first time the truth |LTR| reaches :data:`LTR_LIMIT` (0.9), from the bag start.
* ``caution_lead`` / ``critical_lead``: ``t_limit`` minus the first time the warning level was
  at least caution / critical at or before it (:func:`roll_predictor.offline.lead_times`).
* ``false_warnings`` / ``false_critical``: warning episodes (maximal runs of level >= 1 / >= 2)
  after which the truth |LTR| did not reach the limit from the episode's start until
  ``prediction.horizon`` after its end.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import queue
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..offline import lead_times
from ..prediction.warning import runs, warnings_only
from . import csvout, io
from .fast import ProgressCallback, run_fast
from .plan import ReplayPlan, make_plan
from .progress import Progress

#: Truth |LTR| whose crossing the lead times are measured against.
LTR_LIMIT = 0.9

#: Summary fields, in table and CSV order, with (table header, scale, format).
SUMMARY_FIELDS: dict[str, tuple[str, float, str]] = {
    "duration": ("dur [s]", 1.0, "{:.1f}"),
    "active_fraction": ("active", 1.0, "{:.2f}"),
    "beta_rmse": ("beta rmse [deg]", math.degrees(1.0), "{:.3f}"),
    "beta_max_error": ("beta max [deg]", math.degrees(1.0), "{:.3f}"),
    "roll_rmse": ("roll rmse [deg]", math.degrees(1.0), "{:.3f}"),
    "roll_max_error": ("roll max [deg]", math.degrees(1.0), "{:.3f}"),
    "ltr_rmse": ("LTR rmse", 1.0, "{:.3f}"),
    "ltr_max_error": ("LTR max", 1.0, "{:.3f}"),
    "truth_ltr_peak": ("LTR peak", 1.0, "{:.2f}"),
    "t_limit": ("t(LTR 0.9) [s]", 1.0, "{:.2f}"),
    "caution_lead": ("caution lead [s]", 1.0, "{:.2f}"),
    "critical_lead": ("critical lead [s]", 1.0, "{:.2f}"),
    "false_warnings": ("false warn", 1.0, "{:.0f}"),
    "false_critical": ("false crit", 1.0, "{:.0f}"),
    "realtime_factor": ("x real time", 1.0, "{:.1f}"),
}


def replay_rows(plan: ReplayPlan, fast: bool = False, out_bag: str | None = None,
                storage: str = "mcap", domain_id: int | None = None,
                progress: ProgressCallback | None = None) -> tuple[list[csvout.Row], float]:
    """Replay through the node (default) or the core (``fast``); rows and wall time [s]."""
    if fast:
        if out_bag:
            raise ValueError("--bag records the node's outputs: it needs the node path "
                             "(drop --fast)")
        return run_fast(plan, progress)
    from .replay import run_node

    return run_node(plan, out_bag, storage, domain_id, progress)


# --------------------------------------------------------------------------- metrics
def _errors(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    err = estimate - truth
    err = err[np.isfinite(err)]
    if err.size == 0:
        return math.nan, math.nan
    return float(np.sqrt(np.mean(err ** 2))), float(np.max(np.abs(err)))


def episodes(level: np.ndarray, min_level: int) -> list[tuple[int, int]]:
    """Index ranges ``[start, end]`` of maximal runs with ``level >= min_level``."""
    return runs(level >= min_level)


def false_warnings(t: np.ndarray, level: np.ndarray, truth_ltr: np.ndarray, min_level: int,
                   horizon: float, limit: float = LTR_LIMIT) -> int:
    """Warning episodes not followed by truth |LTR| >= ``limit`` within ``horizon`` [s]."""
    count = 0
    for start, end in episodes(level, min_level):
        window = (t >= t[start]) & (t <= t[end] + horizon)
        count += not np.any(np.abs(truth_ltr[window]) >= limit)
    return count


def truth_on(rows: Mapping[str, np.ndarray], truth: Mapping[str, np.ndarray]
             ) -> dict[str, np.ndarray]:
    """Truth fields interpolated onto the rows' stamps ``t`` [s]."""
    return {k: np.interp(rows["t"], truth["t"], v) for k, v in truth.items() if k != "t"}


def metrics(rows: Mapping[str, np.ndarray], truth: Mapping[str, np.ndarray],
            horizon: float) -> dict[str, float]:
    """Accuracy, lead times and false warnings of one replay (see the module docstring)."""
    t, level = rows["t"], warnings_only(rows["warning_level"])
    at = truth_on(rows, truth)
    out: dict[str, float] = {"steps": int(t.size),
                             "duration": float(t[-1] - t[0]) if t.size else 0.0,
                             "active_fraction": float(np.mean(rows["active"] == 1.0))}
    for name in ("beta", "roll", "ltr"):
        out[f"{name}_rmse"], out[f"{name}_max_error"] = _errors(rows[name], at[name])
    out["truth_ltr_peak"] = float(np.max(np.abs(at["ltr"]))) if t.size else math.nan
    leads = lead_times({"t": t, "truth_ltr": at["ltr"], "level": level}, LTR_LIMIT)
    out["t_limit"] = leads["t_limit"] - t[0] if t.size else math.nan
    out["caution_lead"], out["critical_lead"] = leads["caution"], leads["critical"]
    out["false_warnings"] = false_warnings(t, level, at["ltr"], 1, horizon)
    out["false_critical"] = false_warnings(t, level, at["ltr"], 2, horizon)
    return out


# --------------------------------------------------------------------------- one bag
@dataclass(frozen=True)
class EvalJob:
    """One bag to evaluate (picklable, for a worker process)."""

    bag: str
    name: str
    flat: dict
    remaps: tuple[str, ...]
    out_dir: str
    fast: bool = False
    truth_csv: str | None = None
    domain_id: int | None = None


def load_truth(job: EvalJob) -> dict[str, np.ndarray]:
    """Truth of a job: its truth CSV, else the bag's ``/truth/state``."""
    if job.truth_csv:
        return io.read_truth_csv(job.truth_csv)
    truth = io.read_truth(job.bag)
    if truth is None:
        raise ValueError(f"bag {job.bag} has no {io.TRUTH_TOPIC}; give a truth CSV (--truth)")
    return truth


def evaluate_one(job: EvalJob, progress: ProgressCallback | None = None) -> dict[str, Any]:
    """Replay one bag, write ``<name>.csv`` and ``<name>.png``; return its summary."""
    from ..plots import evaluation_figure

    plan = make_plan(job.bag, job.flat, job.remaps)
    truth = load_truth(job)
    rows, wall = replay_rows(plan, job.fast, domain_id=job.domain_id, progress=progress)
    out = Path(job.out_dir)
    csv_path = csvout.write_rows(out / f"{job.name}.csv", rows)
    table = csvout.rows_table(rows)
    if table["t"].size == 0:
        raise ValueError(f"bag {job.bag}: no filter step (no IMU message was used)")
    summary: dict[str, Any] = {"name": job.name, "bag": job.bag,
                               "path": "fast" if job.fast else "node"}
    summary.update(metrics(table, truth, float(job.flat["prediction.horizon"])))
    summary["wall_time"] = wall
    summary["realtime_factor"] = plan.info.duration / wall if wall > 0 else math.nan
    png = evaluation_figure(table, truth, out / f"{job.name}.png",
                            title=f"{job.name} ({summary['path']} path)")
    summary.update(csv=str(csv_path), plot=str(png))
    return summary


def _worker(job: EvalJob, updates: Any) -> dict[str, Any]:
    return evaluate_one(job, lambda done, total: updates.put((job.name, done, total)))


# --------------------------------------------------------------------------- many bags
#: Suffixes dropped from bag directory names in output names.
_BAG_SUFFIXES = (".mcap", ".db3", ".sqlite3", ".bag")


def unique_names(bags: Sequence[str | Path]) -> list[str]:
    """Output names of the bags: the directory names, numbered when they repeat."""
    names: list[str] = []
    for bag in bags:
        path = Path(bag).resolve()
        base = (path.stem if path.suffix in _BAG_SUFFIXES else path.name) or "bag"
        name, k = base, 1
        while name in names:
            k += 1
            name = f"{base}_{k}"
        names.append(name)
    return names


def jobs_for(bags: Sequence[str | Path], flat: Mapping[str, Any], remaps: Sequence[str],
             out_dir: str | Path, fast: bool = False, truth_csv: str | None = None
             ) -> list[EvalJob]:
    """One :class:`EvalJob` per bag, each in its own ROS domain.

    Every bag is opened and matched first (:func:`.plan.make_plan`), so an unreadable bag or
    a missing input stops the run before any replay (``ValueError``).
    """
    if truth_csv and len(bags) != 1:
        raise ValueError("--truth takes one bag")
    for bag in bags:
        make_plan(bag, flat, remaps)
    base = int(os.environ.get("ROS_DOMAIN_ID", os.getpid() % 100))
    return [EvalJob(str(bag), name, dict(flat), tuple(remaps), str(out_dir), fast, truth_csv,
                    (base + 1 + i) % 101)
            for i, (bag, name) in enumerate(zip(bags, unique_names(bags)))]


def evaluate_bags(jobs: Sequence[EvalJob], workers: int | None = None,
                  progress: Progress | None = None) -> list[dict[str, Any]]:
    """Evaluate every job: in this process for one bag, else one spawned process per bag.

    ``workers`` bounds the processes running at once (default: the CPU count).
    """
    progress = progress or Progress()
    try:
        if len(jobs) == 1 or workers == 1:
            return [evaluate_one(job, _updater(progress, job.name)) for job in jobs]
        return _in_processes(jobs, workers or os.cpu_count() or 1, progress)
    finally:
        progress.close()


def _updater(progress: Progress, name: str) -> Callable[[int, int], None]:
    return lambda done, total: progress.update(name, done, total)


def _in_processes(jobs: Sequence[EvalJob], workers: int, progress: Progress
                  ) -> list[dict[str, Any]]:
    context = multiprocessing.get_context("spawn")
    with context.Manager() as manager:
        updates = manager.Queue()
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)),
                                 mp_context=context) as pool:
            futures = [pool.submit(_worker, job, updates) for job in jobs]
            while not all(f.done() for f in futures):
                _drain(updates, progress, timeout=0.2)
            _drain(updates, progress, timeout=0.0)
            return [f.result() for f in futures]


def _drain(updates: Any, progress: Progress, timeout: float) -> None:
    try:
        progress.update(*updates.get(timeout=timeout))
        while True:
            progress.update(*updates.get_nowait())
    except queue.Empty:
        return


# --------------------------------------------------------------------------- output
def _cell(name: str, value: Any) -> str:
    header, scale, fmt = SUMMARY_FIELDS[name]
    if value is None or not math.isfinite(float(value)):
        return "-"
    return fmt.format(float(value) * scale)


def format_table(summaries: Sequence[Mapping[str, Any]]) -> str:
    """Plain-text table, one row per bag (angles in degrees, times in seconds)."""
    headers = ["bag"] + [h for h, _, _ in SUMMARY_FIELDS.values()]
    body = [[str(s["name"])] + [_cell(k, s.get(k)) for k in SUMMARY_FIELDS] for s in summaries]
    widths = [max(len(r[i]) for r in [headers] + body) for i in range(len(headers))]
    lines = ["  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in
                       enumerate(zip(row, widths))) for row in [headers] + body]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_summary(summaries: Sequence[Mapping[str, Any]], out_dir: str | Path
                  ) -> tuple[Path, Path]:
    """Write ``summary.json`` and ``summary.csv`` (SI units, radians; NaN as null/empty)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    clean = [{k: _jsonable(v) for k, v in s.items()} for s in summaries]
    json_path = out / "summary.json"
    json_path.write_text(json.dumps({"ltr_limit": LTR_LIMIT, "bags": clean}, indent=2),
                         encoding="utf-8")
    columns = ["name", "bag", "path", "steps", *SUMMARY_FIELDS, "wall_time", "csv", "plot"]
    lines = [",".join(columns)]
    for s in clean:
        lines.append(",".join("" if s.get(c) is None else str(s.get(c)) for c in columns))
    csv_path = out / "summary.csv"
    csv_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return json_path, csv_path

