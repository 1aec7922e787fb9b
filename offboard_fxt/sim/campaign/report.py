"""Summary of a finished campaign: statistics per controller, ``runs.csv``, ``summary.json`` /
``summary.md`` and the ``ic_spread`` table."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from offboard_fxt.sim.campaign.run import SETTLE_MIN_DWELL_S, settled_or_never
from offboard_fxt.sim.campaign.spec import (
    IC_SPREAD_RANGE_M,
    CampaignSpec,
    RunTask,
    ic_spread_magnitudes,
)
from offboard_fxt.sim.campaign.store import RunStore

#: Metrics summarised (all "lower is better"), with their unit for tables.
SUMMARY_METRICS: dict[str, str] = {
    "settle_time_pos_s": "s",
    "rmse_pos_m": "m",
    "peak_pos_m": "m",
    "iae_pos": "m s",
    "rmse_att_rad": "rad",
    "chatter_index": "N m/s",
    "max_abs_torque": "N m",
    "energy_torque": "N^2 m^2 s",
}

# --------------------------------------------------------------------------- summary
@dataclass
class CampaignResult:
    """Rows of a finished campaign and their summary.

    Attributes
    ----------
    spec : CampaignSpec
        Settings.
    controllers : list of str
        Controller labels, in the order asked.
    rows : list of dict
        One row per run.
    summary : dict
        ``summary[controller][metric] = {"median", "p90", "worst", "n", "n_missing"}``.
    ic_table : dict
        ``ic_spread`` campaigns: ``ic_table[controller] = [{"e0_m", "median_s", "worst_s",
        "n_not_settled"}, ...]`` per magnitude (empty otherwise).
    fixed_time_bound_s : float or None
        FxT's position bound of Theorem 6 for the gains used (from the FxT runs' metrics).
    files : dict
        Paths of the written outputs.
    """

    spec: CampaignSpec
    controllers: list[str]
    rows: list[dict[str, Any]]
    summary: dict[str, dict[str, dict[str, Any]]]
    ic_table: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    fixed_time_bound_s: float | None = None
    files: dict[str, str] = field(default_factory=dict)


def _stats(values: list[Any]) -> dict[str, Any]:
    """Median, p90 and worst (max) of the finite values; missing ones (never settled,
    non-finite) count as worse than any value, so p90/worst become None (= "not reached")
    when they fall among them."""
    n = len(values)
    fin = np.sort(np.array([float(v) for v in values if v is not None and math.isfinite(v)]))
    missing = n - len(fin)

    def q(p: float):
        if n == 0:
            return None
        # rank among all runs with the missing ones sorted last (as +inf)
        r = p * (n - 1)
        lo, hi = math.floor(r), math.ceil(r)
        if hi >= len(fin):
            return None
        return float(fin[lo] + (fin[hi] - fin[lo]) * (r - lo))

    return {
        "median": q(0.5),
        "p90": q(0.9),
        "worst": (float(fin[-1]) if len(fin) else None) if missing == 0 else None,
        "n": n,
        "n_missing": missing,
    }


def summarize(rows: list[dict[str, Any]], controllers: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Median, p90 and worst of each :data:`SUMMARY_METRICS` entry per controller."""
    out: dict[str, dict[str, Any]] = {}
    for c in controllers:
        mine = [r for r in rows if r["controller"] == c]
        out[c] = {m: _stats([r.get(m) for r in mine]) for m in SUMMARY_METRICS}
        out[c]["diverged"] = {"count": sum(bool(r.get("diverged")) for r in mine), "n": len(mine)}
    return out


def ic_spread_table(rows, controllers, m: int) -> dict[str, list[dict[str, Any]]]:
    """Settling time against initial-error magnitude, per controller."""
    mags = ic_spread_magnitudes(m)
    out: dict[str, list[dict[str, Any]]] = {}
    for c in controllers:
        out[c] = []
        for lev, e0 in enumerate(mags):
            vals = [r.get("settle_time_pos_s") for r in rows if r["controller"] == c and r["level"] == lev]
            s = _stats(vals)
            fin = [v for v in vals if v is not None]
            out[c].append({
                "e0_m": float(e0),
                "median_s": s["median"],
                "worst_s": s["worst"],
                "best_s": float(min(fin)) if fin else None,
                "n": s["n"],
                "n_not_settled": s["n_missing"],
            })
    return out


def _fmt(v: Any, none: str = "-") -> str:
    if v is None:
        return none
    if isinstance(v, float):
        a = abs(v)
        return f"{v:.3g}" if 1e-3 <= a < 1e4 or a == 0 else f"{v:.2e}"
    return str(v)


def summary_markdown(result: CampaignResult, command: str | None = None) -> str:
    """The summary as a markdown table (median / p90 / worst per metric, one row per controller)."""
    s = result.spec
    n = max((v["settle_time_pos_s"]["n"] for v in result.summary.values()), default=0)
    lines = [
        f"Monte Carlo campaign: case {s.case}, {n} runs per controller, {s.duration_s:g} s each, "
        f"control {s.control_rate_hz:g} Hz, latency {s.latency_ms:g} ms, "
        + ("" if s.thrust_max_n is None else f"thrust <= {s.thrust_max_n:g} N, ")
        + (f"initial errors {IC_SPREAD_RANGE_M[0]:g}-{IC_SPREAD_RANGE_M[1]:g} m ({s.ic_spread} magnitudes)"
           if s.ic_spread else f"initial errors uniform in +-{s.ic_error_m:g} m per axis")
        + f", seeds {s.seed}..{s.seed + max(n - 1, 0)}.",
        "",
    ]
    if command:
        lines += [f"Command: `{command}`", ""]
    lines.append("Each cell: median / p90 / worst. `never`: not settled (inside the band for the last "
                 f"{SETTLE_MIN_DWELL_S:g} s) within the run, counted as worst; `-`: no value.")
    lines.append("")
    head = "| controller | " + " | ".join(f"{m} [{u}]" for m, u in SUMMARY_METRICS.items()) + " | diverged |"
    lines += [head, "|" + "---|" * (len(SUMMARY_METRICS) + 2)]
    for c in result.controllers:
        cells = []
        for m in SUMMARY_METRICS:
            st = result.summary[c][m]
            none = "never" if m.startswith("settle") else "-"
            cells.append(" / ".join(_fmt(st[k], none) for k in ("median", "p90", "worst")))
        dv = result.summary[c]["diverged"]
        lines.append(f"| {c} | " + " | ".join(cells) + f" | {dv['count']}/{dv['n']} |")
    if result.fixed_time_bound_s is not None:
        lines += ["", f"FxT position fixed-time bound (Theorem 6, ideal): {result.fixed_time_bound_s:.3g} s."]
    if result.ic_table:
        lines += ["", ic_spread_markdown(result)]
    return "\n".join(lines) + "\n"


def ic_spread_markdown(result: CampaignResult) -> str:
    """Settling time [s] against initial error: median (worst) per controller and magnitude."""
    first = next(iter(result.ic_table.values()))
    mags = [r["e0_m"] for r in first]
    lines = [
        "Position settling time [s] against initial error |e0| (median, worst in brackets; "
        "never = not settled within the run):",
        "",
        "| controller | " + " | ".join(f"{m:g} m" for m in mags) + " |",
        "|" + "---|" * (len(mags) + 1),
    ]
    for c, rows in result.ic_table.items():
        cells = [f"{_fmt(r['median_s'], 'never')} ({_fmt(r['worst_s'], 'never')})" for r in rows]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_rows_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """All rows, one per run, with the union of keys as columns (empty = not available)."""
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})


def collect(tasks: Sequence[RunTask], store: RunStore, controllers: Sequence[str],
            spec: CampaignSpec, *, figures: bool = True, command: str | None = None) -> CampaignResult:
    """Load every finished task, summarise, and write ``runs.csv``, ``summary.json``,
    ``summary.md`` and the figures into the store's directory."""
    rows = [store.load(t) for t in tasks if store.done(t)]
    for r in rows:  # runs stored by an earlier version may hold a settling time at the very end
        for k in ("settle_time_pos_s", "settle_time_att_s"):
            if k in r:
                r[k] = settled_or_never(r[k], spec.duration_s)
    summary = summarize(rows, controllers)
    bounds = [r.get("fixed_time_bound_s") for r in rows if r["controller"] == "fxt"]
    bound = next((b for b in bounds if b is not None), None)
    result = CampaignResult(spec, list(controllers), rows, summary, fixed_time_bound_s=bound)
    if spec.ic_spread:
        result.ic_table = ic_spread_table(rows, controllers, spec.ic_spread)
    out = store.root
    write_rows_csv(rows, out / "runs.csv")
    result.files["runs_csv"] = str(out / "runs.csv")
    payload = {
        "settings": spec.to_dict(),
        "controllers": list(controllers),
        "fixed_time_bound_s": bound,
        "summary": summary,
    }
    if result.ic_table:
        payload["ic_spread"] = result.ic_table
        (out / "ic_spread.json").write_text(json.dumps(result.ic_table, indent=2))
        (out / "ic_spread.md").write_text(ic_spread_markdown(result) + "\n")
        result.files["ic_spread_md"] = str(out / "ic_spread.md")
    (out / "summary.json").write_text(json.dumps(payload, indent=2))
    (out / "summary.md").write_text(summary_markdown(result, command))
    result.files["summary_json"] = str(out / "summary.json")
    result.files["summary_md"] = str(out / "summary.md")
    if figures and rows:
        from offboard_fxt.sim.campaign.figures import write_figures

        result.files.update(write_figures(result, out))
    return result


