"""Fleet summary from per-bag survey results (plain Python: no Dask, no files).

Totals are the sums of the per-bag :data:`.summary.ADDITIVE` fields and histograms over the
bags that completed; the rates are warning events per 1000 km of distance and per hour of
driving time, by level (level 1 counts events of caution or higher, level 2 critical ones,
:mod:`.summary`). The per-manoeuvre peak |LTR| of every manoeuvre forms the distribution; the
riskiest manoeuvres of the fleet are the ``top`` with the highest peak |LTR|.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from ..prediction.warning import CAUTION, CRITICAL, LEVEL_NAMES
from .summary import ADDITIVE

#: Histogram fields of a bag result that add up element-wise.
HISTOGRAMS: tuple[str, ...] = ("speed_hist", "ay_hist")

#: Warning levels of the rate table: (level, name, per-bag count field).
RATE_LEVELS: tuple[tuple[int, str, str], ...] = (
    (CAUTION, LEVEL_NAMES[CAUTION], "warnings_caution"),
    (CRITICAL, LEVEL_NAMES[CRITICAL], "warnings_critical"))

#: Metres in 1000 km and seconds in an hour.
_KKM, _HOUR = 1.0e6, 3600.0


def completed(results: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """Return the results of bags that were surveyed (``status`` ``ok``)."""
    return [r for r in results if r.get("status") == "ok"]


def totals(results: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Sum the additive fields and histograms over the completed bags."""
    ok = completed(results)
    out: dict[str, Any] = {name: sum(r[name] for r in ok) for name in ADDITIVE}
    for name in HISTOGRAMS:
        bins = [r[name] for r in ok]
        out[name] = [sum(column) for column in zip(*bins)] if bins else []
    return out


def _per(count: float, amount: float, unit: float) -> float:
    return count / (amount / unit) if amount > 0 else math.nan


def rates(total: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Warning events per 1000 km and per hour, one row per level."""
    return [{"level": level, "name": name, "events": total[field],
             "per_1000km": _per(total[field], total["distance"], _KKM),
             "per_hour": _per(total[field], total["driving_time"], _HOUR)}
            for level, name, field in RATE_LEVELS]


def tagged(results: Sequence[Mapping[str, Any]], key: str) -> list[dict[str, Any]]:
    """Return the records under ``key`` (``events``, ``manoeuvre_list``) with ``bag``."""
    return [{"bag": r["name"], **record} for r in completed(results) for record in r[key]]


def riskiest(results: Sequence[Mapping[str, Any]], top: int) -> list[dict[str, Any]]:
    """Return the ``top`` manoeuvres with the highest peak |LTR|, with their rank."""
    ranked = sorted((m for m in tagged(results, "manoeuvre_list")
                     if math.isfinite(m["ltr_peak"])),
                    key=lambda m: (-m["ltr_peak"], m["bag"], m["t_start"]))
    return [{"rank": k + 1, **m} for k, m in enumerate(ranked[:top])]


def fleet_summary(results: Sequence[Mapping[str, Any]], top: int = 10) -> dict[str, Any]:
    """Totals, rates, failures, peak-|LTR| distribution and riskiest manoeuvres of a fleet."""
    ok = completed(results)
    total = totals(results)
    nis_steps = total["nis_steps"]
    total.update(
        bags=len(results), bags_ok=len(ok), bags_failed=len(results) - len(ok),
        ltr_max=max((r["ltr_max"] for r in ok if math.isfinite(r["ltr_max"])),
                    default=math.nan),
        nis_mean=total["nis_sum"] / nis_steps if nis_steps else math.nan,
        nis_dof=total["dof_sum"] / nis_steps if nis_steps else math.nan)
    return {"totals": total, "rates": rates(total),
            "failed": [{"bag": r["name"], "path": r["bag"], "reason": r["reason"]}
                       for r in results if r.get("status") != "ok"],
            "ltr_peaks": sorted(m["ltr_peak"] for m in tagged(results, "manoeuvre_list")
                                if math.isfinite(m["ltr_peak"])),
            "riskiest": riskiest(results, top)}
