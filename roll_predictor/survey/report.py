"""The fleet report under ``OUT``: tables (CSV and Parquet), figures, one static HTML page.

Tables (SI units, radians; one CSV and one Parquet file each; NaN as empty / null):

* ``bags``: one row per bag (:data:`BAG_COLUMNS`), failed ones with their reason.
* ``events``: every warning event (``bag`` + :data:`.summary.EVENT_COLUMNS`).
* ``manoeuvres``: every manoeuvre (``bag`` + :data:`.summary.MANOEUVRE_COLUMNS`).
* ``rates``: warning events per 1000 km and per hour, by level.
* ``riskiest``: the fleet's riskiest manoeuvres, ranked, with their plot.

Figures: ``ltr_distribution.png`` (per-manoeuvre peak |LTR|) and ``riskiest/NN_<bag>.png``
(±``window`` s around each riskiest manoeuvre's peak, in the style of ``evaluate``).
``summary.json`` holds the totals and rates, ``index.html`` everything on one page that opens
from the disk (relative links, no script, no server).
"""

from __future__ import annotations

import csv
import html
import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..prediction.warning import LEVEL_NAMES
from .store import jsonable, read_window
from .summary import AY_EDGES, EVENT_COLUMNS, INPUTS, MANOEUVRE_COLUMNS, SPEED_EDGES, SurveyConfig

#: Columns of the ``bags`` table.
BAG_COLUMNS: tuple[str, ...] = (
    "name", "status", "reason", "bag", "bag_start", "bag_duration", "driving_time", "distance",
    "mean_speed", "max_speed", "ay_p95", "ay_max", "ltr_max", "ltr_max_start",
    "ltr_peak_predicted_max",
    *(f"time_{name}" for name in LEVEL_NAMES), "warnings_caution", "warnings_critical",
    "manoeuvres", "steps", "active_fraction", *(f"received_{name}" for name in INPUTS),
    *(f"dropped_{name}" for name in INPUTS), "resets", "nis_mean", "nis_p95", "wall_time",
    "cpu_time", "host")
RATE_COLUMNS = ("level", "name", "events", "per_1000km", "per_hour")
RISKIEST_COLUMNS = ("rank", "bag", *MANOEUVRE_COLUMNS, "plot")
#: Stamps [s] the tables keep for tools; the HTML shows the time into the bag instead
#: (``start``, ``peak``) and the bag's start as a date (``bag_start``).
_STAMP_COLUMNS = ("t_start", "t_peak")

_HISTOGRAM_LABELS = {
    "speed_hist": ("speed [km/h]", [v * 3.6 for v in SPEED_EDGES]),
    "ay_hist": ("|a_y| [m/s^2]", list(AY_EDGES))}


def _cell(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_table(out: Path, name: str, rows: Sequence[Mapping[str, Any]],
                columns: Sequence[str]) -> tuple[Path, Path]:
    """Write ``name.csv`` and ``name.parquet`` with ``columns`` (missing cells empty)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    records = [{c: _cell(r.get(c)) for c in columns} for r in rows]
    csv_path, parquet_path = out / f"{name}.csv", out / f"{name}.parquet"
    with open(csv_path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(columns)
        writer.writerows([["" if r[c] is None else r[c] for c in columns] for r in records])
    data = {c: [r[c] for r in records] for c in columns}
    pq.write_table(pa.table(data) if records else pa.table({c: pa.array([], pa.null())
                                                            for c in columns}), parquet_path)
    return csv_path, parquet_path


def riskiest_figures(out: Path, fleet: Mapping[str, Any], config: SurveyConfig) -> None:
    """Plot each riskiest manoeuvre's window; sets its ``plot`` (relative to ``out``)."""
    from ..plots import evaluation_figure

    for event in fleet["riskiest"]:
        rows = read_window(out, event["bag"], f"m{event['index']}")
        rows = {k: v.astype(float) for k, v in rows.items()}
        rel = f"riskiest/{event['rank']:02d}_{event['bag'].replace('/', '__')}.png"
        title = (f"#{event['rank']} {event['bag']} at {event['start']:.1f} s (t = 0 at the "
                 f"peak): |LTR| {event['ltr_peak']:.2f}, predicted "
                 f"{event['ltr_peak_predicted']:.2f}, {event['speed'] * 3.6:.0f} km/h, "
                 f"level {event['max_level']}")
        evaluation_figure(rows, {"t": []}, out / rel, title=title,
                          ltr_limit=config.ltr_limit, t0=event["t_peak"])
        event["plot"] = rel


def _fmt(value: Any) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def html_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str],
               limit: int | None = None) -> str:
    """Return an HTML table of ``rows`` (at most ``limit``, with a note of the rest)."""
    shown = rows if limit is None else rows[:limit]
    columns = [c for c in columns if c not in _STAMP_COLUMNS]
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(r.get(c)))}</td>" for c in columns)
                   + "</tr>" for r in shown)
    more = (f"<p>{len(rows) - len(shown)} more rows in the CSV / Parquet table.</p>"
            if len(shown) < len(rows) else "")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>{more}"


def _profile_rows(total: Mapping[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for key, (label, edges) in _HISTOGRAM_LABELS.items():
        for k, seconds in enumerate(total[key]):
            rows.append({"profile": label, "bin": f"{edges[k]:g} – {edges[k + 1]:g}",
                         "hours": seconds / 3600.0})
    return rows


_STYLE = """body{font-family:sans-serif;margin:1.5em;max-width:1300px}
table{border-collapse:collapse;font-size:12px;margin-bottom:1em}
th,td{border:1px solid #bbb;padding:2px 6px;text-align:right}th{background:#eee}
td:first-child{text-align:left}img{max-width:100%;border:1px solid #ddd}
.failed{color:#a00}.risky img{width:49%;margin:0 0.5% 0.5em 0}"""


def write_html(out: Path, results: Sequence[Mapping[str, Any]], fleet: Mapping[str, Any],
               tables: Mapping[str, Sequence[Mapping[str, Any]]], wall: float) -> Path:
    """Write ``index.html`` (tables and figures by relative link)."""
    total = fleet["totals"]
    links = " · ".join(f'{n} (<a href="{n}.csv">CSV</a>, <a href="{n}.parquet">Parquet</a>)'
                       for n in tables)
    failed = "".join(f'<li class="failed">{html.escape(f["bag"])}: {html.escape(f["reason"])}'
                     "</li>" for f in fleet["failed"]) or "<li>none</li>"
    risky = "".join(
        f'<a href="{html.escape(e["plot"])}"><img src="{html.escape(e["plot"])}" '
        f'alt="#{e["rank"]} {html.escape(e["bag"])} at {e["start"]:.1f} s"></a>'
        for e in fleet["riskiest"] if e.get("plot"))
    overview = (f"{total['bags']} bags ({total['bags_ok']} surveyed, {total['bags_failed']} "
                f"failed); {total['driving_time'] / 3600:.2f} truck-hours, "
                f"{total['distance'] / 1000:.1f} km, {total['manoeuvres']} manoeuvres; max "
                f"estimated |LTR| {_fmt(total['ltr_max'])}; mean NIS {_fmt(total['nis_mean'])} "
                f"over {_fmt(total['nis_dof'])} channels on average; "
                f"{total['resets']} filter resets; survey wall time {wall:.1f} s")
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>roll_predictor fleet survey</title>
<style>{_STYLE}</style></head><body>
<h1>Fleet survey</h1><p>{html.escape(overview)}</p><p>Tables: {links}</p>
<h2>Warnings</h2>
<p>Events of level 1 are runs of caution or higher, of level 2 runs of critical.</p>
{html_table(tables["rates"], RATE_COLUMNS)}
<h2>Bags that could not be surveyed</h2><ul>{failed}</ul>
<h2>Per-manoeuvre peak |LTR|</h2><img src="ltr_distribution.png" alt="peak LTR distribution">
<h2>Riskiest manoeuvres</h2>
{html_table(tables["riskiest"], RISKIEST_COLUMNS)}
<div class="risky">{risky}</div>
<h2>Driving profile</h2>{html_table(_profile_rows(total), ("profile", "bin", "hours"))}
<h2>Bags</h2>{html_table(tables["bags"], BAG_COLUMNS, limit=500)}
<h2>Warning events</h2>{html_table(tables["events"], ("bag", *EVENT_COLUMNS), limit=500)}
</body></html>
"""
    path = out / "index.html"
    path.write_text(page, encoding="utf-8")
    return path


def write_report(out: str | Path, results: Sequence[Mapping[str, Any]],
                 fleet: Mapping[str, Any], config: SurveyConfig, wall: float) -> list[Path]:
    """Write every table, figure, ``summary.json`` and ``index.html``; the paths written."""
    from ..plots import ltr_distribution_figure
    from .aggregate import tagged

    out = Path(out)
    riskiest_figures(out, fleet, config)
    tables = {"bags": list(results), "rates": fleet["rates"], "riskiest": fleet["riskiest"],
              "events": tagged(results, "events"),
              "manoeuvres": tagged(results, "manoeuvre_list")}
    columns = {"bags": BAG_COLUMNS, "rates": RATE_COLUMNS, "riskiest": RISKIEST_COLUMNS,
               "events": ("bag", *EVENT_COLUMNS), "manoeuvres": ("bag", *MANOEUVRE_COLUMNS)}
    paths: list[Path] = []
    for name, rows in tables.items():
        paths.extend(write_table(out, name, rows, columns[name]))
    paths.append(ltr_distribution_figure(fleet["ltr_peaks"], out / "ltr_distribution.png",
                                         config.ltr_limit))
    summary = {k: v for k, v in fleet.items() if k != "ltr_peaks"}
    summary["wall_time"] = wall
    (out / "summary.json").write_text(json.dumps(jsonable(summary), indent=1),
                                      encoding="utf-8")
    paths.append(out / "summary.json")
    paths.append(write_html(out, results, fleet, tables, wall))
    return paths
