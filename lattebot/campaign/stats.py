"""A campaign's statistics: success rate with its Wilson interval, cycle times, failures, factors."""

from __future__ import annotations

import math
import re
from collections import Counter, defaultdict

import numpy as np

#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054
#: Bins per continuous factor in the summary and the figures.
FACTOR_BINS = 5


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval (no continuity correction) of a binomial proportion; (0, 1) for n = 0."""
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"successes {successes} not in 0 .. {n}")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def reason_kind(reason: str) -> str:
    """A failure reason with its numbers replaced by '#', so that failures of one kind group together."""
    return re.sub(r"[-+]?\d+(?:\.\d+)?", "#", reason)


def _rate(recs: list[dict]) -> dict:
    k = sum(bool(r["success"]) for r in recs)
    lo, hi = wilson(k, len(recs))
    return {"n": len(recs), "served": k, "rate": round(k / len(recs), 4) if recs else None,
            "wilson95": [round(lo, 4), round(hi, 4)]}


def factor_value(rec: dict, factor: str) -> object:
    """The value of a varied factor in one record's scenario."""
    s = rec["scenario"]
    if factor == "cup_offset_x":
        return s["cup_offset"][0]
    if factor == "cup_offset_y":
        return s["cup_offset"][1]
    return s[factor]


def per_factor(records: list[dict], factor: str) -> list[dict]:
    """Success by the factor's value: each category, or :data:`FACTOR_BINS` equal-width bins."""
    values = [factor_value(r, factor) for r in records]
    if all(isinstance(v, (bool, str)) for v in values):
        groups: dict = defaultdict(list)
        for v, r in zip(values, records):
            groups[v].append(r)
        return [{"value": v, **_rate(g)} for v, g in sorted(groups.items(), key=lambda kv: str(kv[0]))]
    x = np.asarray(values, dtype=float)
    lo, hi = float(x.min()), float(x.max())
    edges = np.linspace(lo, hi, FACTOR_BINS + 1) if hi > lo else np.array([lo, hi])
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    out = []
    for b in range(len(edges) - 1):
        g = [r for r, i in zip(records, idx) if i == b]
        out.append({"range": [round(float(edges[b]), 6), round(float(edges[b + 1]), 6)], **_rate(g)})
    return out


def summarise(records: list[dict], varied: tuple[str, ...], campaign: dict) -> dict:
    """What ``summary.json`` holds."""
    outcomes = Counter(r["outcome"] for r in records)
    accepted = [r for r in records if r["outcome"] != "refused"]
    served = [r for r in records if r["success"]]
    cycle = np.array([r["cycle_time_s"] for r in served], dtype=float)
    failures: dict = defaultdict(list)
    for r in records:
        if not r["success"]:
            failures[(r["outcome"], r.get("failure_step", ""), reason_kind(r.get("failure_reason", "")))].append(r)
    by_step = Counter(r.get("failure_step", "") or r["outcome"] for r in records if not r["success"])
    wall = [r.get("wall_time_s") for r in records if r.get("wall_time_s") is not None]
    return {
        "campaign": campaign,
        "episodes": len(records),
        "outcomes": dict(sorted(outcomes.items())),
        "success": _rate(records),
        "success_of_accepted": {**_rate(accepted),
                                "note": "episodes the brew accepted (refused before any motion left out)"},
        "cycle_time_s": ({"median": round(float(np.median(cycle)), 2), "p90": round(float(np.percentile(cycle, 90)), 2),
                          "max": round(float(cycle.max()), 2), "n": int(cycle.size)} if cycle.size else None),
        "failures_by_step": dict(by_step.most_common()),
        "failures": [{"outcome": o, "step": s, "reason": why, "count": len(rs),
                      "first_reason": rs[0].get("failure_reason", ""), "episodes": [r["index"] for r in rs[:20]]}
                     for (o, s, why), rs in sorted(failures.items(), key=lambda kv: -len(kv[1]))],
        "factors": {f: per_factor(records, f) for f in varied},
        "episode_wall_time_s": ({"total": round(float(np.sum(wall)), 1), "median": round(float(np.median(wall)), 2)}
                                if wall else None),
    }
