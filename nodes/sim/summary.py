"""Summary statistics of a docking sweep (the object ``agv-sim run --json`` prints)."""

from __future__ import annotations

from collections import Counter
from typing import Any, Dict, List, Sequence

import numpy as np

from nodes.control.pid import FloatArray
from nodes.sim.engine import TrialResults


def _quantiles(values: FloatArray, keys: Sequence[str]) -> Dict[str, Any]:
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return {k: None for k in keys}
    table = {"p50": 50.0, "p95": 95.0, "max": 100.0}
    return {k: float(np.percentile(values, table[k])) for k in keys}


def _concat(results: List[TrialResults], name: str) -> FloatArray:
    if not results:
        return np.zeros(0)
    parts = []
    for r in results:
        value = getattr(r, name)
        parts.append(np.full(len(r.outcome), np.nan) if value is None else np.asarray(value, float))
    return np.concatenate(parts)


def summarise(results: List[TrialResults], wall_seconds: float) -> Dict[str, Any]:
    """Counts, success rate and error/time quantiles over all trials of ``results``.

    Final errors are absolute, from the simulator's true pose at rest, over docked trials;
    time and distance quantiles are over docked trials too.
    """
    outcomes = [o for r in results for o in r.outcome]
    docked = np.array([o == "docked" for o in outcomes], dtype=bool)
    n = len(outcomes)
    walls = Counter(r.trials.wall for r in results for _ in r.outcome)
    l_mask = np.concatenate([r.trials.is_l for r in results]) if results else np.zeros(0, bool)

    def over_docked(name: str, keys: Sequence[str], mask: Any = None) -> Dict[str, Any]:
        values = np.abs(_concat(results, name))
        sel = docked if mask is None else docked & mask
        return _quantiles(values[sel], keys)

    summary: Dict[str, Any] = {
        "trials": n,
        "walls": dict(walls),
        "docked": int(docked.sum()),
        "success_rate": float(docked.mean()) if n else 0.0,
        "collisions": int(_concat(results, "collided").sum()),
        "outcomes": dict(Counter(outcomes)),
        "distance_error_mm": over_docked("distance_error_mm", ("p50", "p95", "max")),
        "angle_error_rad": over_docked("angle_error_rad", ("p50", "p95", "max")),
        "docking_time_s": over_docked("docking_time_s", ("p50", "p95")),
        "docking_distance_mm": over_docked("docking_distance_mm", ("p50", "p95")),
        "wall_seconds": float(wall_seconds),
        "trials_per_second": float(n / wall_seconds) if wall_seconds > 0 else None,
    }
    if l_mask.any():
        summary["front_error_mm"] = over_docked("front_error_mm", ("p50", "p95", "max"), l_mask)
    summary.update(fault_summary(results, docked))
    retries = np.nan_to_num(_concat(results, "retries")) if n else np.zeros(0)
    summary["retries"] = {
        "trials_retried": int((retries > 0).sum()),
        "total": int(retries.sum()),
        "docked_after_retry": int(((retries > 0) & docked).sum()),
    }
    return summary


def fault_summary(results: List[TrialResults], docked: np.ndarray) -> Dict[str, Any]:
    """How the injected faults ended: over the trials whose first fault began while the
    controller was still docking (``fault_trials``), those that still docked, and over the
    others (they ended in a failure state) the time from the onset to the controller's
    first stop command and the path driven from the onset to the end."""
    keys = ("p50", "p95", "max")
    onset = _concat(results, "fault_onset_s")
    end = _concat(results, "docking_time_s")
    if len(onset) != len(docked):  # results without fault columns
        onset = np.full(len(docked), np.nan)
    hit = np.isfinite(onset) & (onset < end)
    failed = hit & ~docked
    summary: Dict[str, Any] = {
        "fault_trials": int(hit.sum()),
        "docked_after_fault": int((hit & docked).sum()),
    }
    for name in ("detection_latency_s", "travel_after_fault_mm"):  # None where none failed
        summary[name] = _quantiles(_concat(results, name)[failed], keys)
    return summary


def format_table(summary: Dict[str, Any]) -> str:
    """A short human-readable table of a summary."""

    def fmt(q: Dict[str, Any], unit: str, digits: int) -> str:
        parts = [f"{k} {v:.{digits}f}" if v is not None else f"{k} -" for k, v in q.items()]
        return ", ".join(parts) + f" {unit}"

    walls = ", ".join(f"{k}: {v}" for k, v in summary["walls"].items())
    outcomes = ", ".join(f"{k}: {v}" for k, v in sorted(summary["outcomes"].items()))
    lines = [
        f"trials            {summary['trials']}  ({walls})",
        f"docked            {summary['docked']}  ({100 * summary['success_rate']:.1f} %)",
        f"outcomes          {outcomes}",
        f"collisions        {summary['collisions']}",
        f"|distance error|  {fmt(summary['distance_error_mm'], 'mm', 2)}",
        f"|angle error|     {fmt(summary['angle_error_rad'], 'rad', 4)}",
    ]
    if "front_error_mm" in summary:
        lines.append(f"|front error| (L) {fmt(summary['front_error_mm'], 'mm', 2)}")
    retries = summary.get("retries", {})
    if retries.get("total"):
        lines.append(
            f"retries           {retries['total']} in {retries['trials_retried']} trials, "
            f"{retries['docked_after_retry']} of them docked"
        )
    if summary.get("fault_trials"):
        lines += [
            f"fault trials      {summary['fault_trials']} "
            f"({summary['docked_after_fault']} docked anyway)",
            f"detection latency {fmt(summary['detection_latency_s'], 's', 3)}",
            f"travel after fault {fmt(summary['travel_after_fault_mm'], 'mm', 1)}",
        ]
    lines += [
        f"docking time      {fmt(summary['docking_time_s'], 's', 2)}",
        f"docking distance  {fmt(summary['docking_distance_mm'], 'mm', 0)}",
        f"wall time         {summary['wall_seconds']:.2f} s "
        f"({summary['trials_per_second'] or 0:.0f} trials/s)",
    ]
    return "\n".join(lines)
