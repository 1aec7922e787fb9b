"""The paper's claims, judged on the study's flights.

The paper claims that FxT, against the traditional SMC and the finite-time SMC (FT), settles
faster, chatters less and rejects disturbances better. Each claim is a metric and a direction;
per vehicle of the grid the median over the seeds of FxT is compared with each baseline's
(a flight that never settles counts as infinitely slow). FxT *wins* a vehicle against a
baseline when its median is lower. The verdict:

* **held**: FxT wins at least :data:`HELD_FRACTION` of the vehicles against every baseline;
* **holds only when ...**: not overall, but on one row or column of a grid plane (the vehicles
  of a plane sharing one axis value, e.g. ``lag_s = 0.01`` with the attitude bandwidth swept) it
  does, for each such row or column listed;
* **does not hold**: neither.

The numbers given: FxT's and each baseline's median over the vehicles, and the fraction of
vehicles FxT wins against each.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offboard_fxt.study.grid import AXES, StudySpec

HELD_FRACTION = 0.8
"""Fraction of the vehicles FxT must win against every baseline for a claim to hold."""

BASELINES = ("smc", "ft")
"""The paper's baselines."""


@dataclass(frozen=True)
class Claim:
    """One claim of the paper.

    Attributes
    ----------
    name : str
    metric : str
        Table column (lower is better).
    text : str
        The claim in words.
    disturbed_only : bool
        Judge only the vehicles with a disturbance.
    """

    name: str
    metric: str
    text: str
    disturbed_only: bool = False


CLAIMS = (
    Claim("faster settling", "settle_s", "FxT settles into 0.1 m sooner than SMC and FT"),
    Claim("less chattering", "chatter_axis_rad_s",
          "FxT's commanded thrust axis travels less (rad/s) than SMC's and FT's"),
    Claim("less chattering (thrust)", "chatter_thrust_1_s",
          "FxT's commanded thrust varies less (hover thrusts/s) than SMC's and FT's"),
    Claim("better rejection", "rmse_tail_m",
          "FxT's tracking error under a disturbance (RMSE over the second half) is lower than SMC's and FT's",
          disturbed_only=True),
)
"""The claims judged (the paper's three; chattering by two measures)."""


def _medians(rows, controller: str, metric: str) -> dict[tuple, float]:
    by: dict[tuple, list[float]] = {}
    for r in rows:
        if r["controller"] != controller:
            continue
        key = tuple(r[a] for a in AXES)
        v = float(r[metric])
        by.setdefault(key, []).append(math.inf if math.isnan(v) else v)
    return {k: float(np.median(v)) for k, v in by.items()}


def _wins(fx: dict, bl: dict, keys) -> float:
    keys = [k for k in keys if k in fx and k in bl]
    if not keys:
        return math.nan
    return sum(fx[k] < bl[k] for k in keys) / len(keys)


def _lines(spec: StudySpec, keys) -> list[tuple[str, object, str, list]]:
    """Rows and columns of the grid planes: (axis, value, swept axis, vehicle keys)."""
    names = list(AXES)
    base = tuple(getattr(spec.base, a) for a in names)
    have = set(keys)
    out = []
    for p in spec.planes:
        for a, vals, other in ((p.x, p.x_values, p.y), (p.y, p.y_values, p.x)):
            for val in vals:
                sub = [k for k in have if k[names.index(a)] == val and all(
                    k[i] == base[i] for i, n in enumerate(names) if n not in (p.x, p.y))]
                if len(sub) >= 2:
                    out.append((a, val, other, sorted(sub, key=str)))
    return out


def _where(conditions: Sequence[dict], spec: StudySpec) -> str:
    """The rows and columns a claim holds on, in words: a whole plane when every row of one of
    its axes holds, else the axis values per plane."""
    parts = []
    for p in spec.planes:
        for a, vals, other in ((p.x, p.x_values, p.y), (p.y, p.y_values, p.x)):
            held = [c["value"] for c in conditions if c["axis"] == a and c["swept"] == other]
            if not held:
                continue
            if len(held) == len(vals):
                parts.append(f"anywhere on the {p.x} x {p.y} plane")
                break
            parts.append(f"{a} in {{{', '.join(str(v) for v in held)}}} ({other} swept)")
    return "; ".join(dict.fromkeys(parts))


def judge(rows: Sequence[dict], claim: Claim, spec: StudySpec, fxt: str = "fxt",
          baselines: Sequence[str] = BASELINES) -> dict:
    """Verdict and numbers of one claim (see the module docstring)."""
    fx = _medians(rows, fxt, claim.metric)
    bls = {b: _medians(rows, b, claim.metric) for b in baselines}
    names = list(AXES)
    keys = [k for k in fx if not claim.disturbed_only or k[names.index("disturbance")] != "none"]
    wins = {b: _wins(fx, bls[b], keys) for b in baselines}
    overall = min(wins.values()) if wins else math.nan
    med = {fxt: float(np.median([fx[k] for k in keys]))}
    med.update({b: float(np.median([bls[b][k] for k in keys if k in bls[b]])) for b in baselines})
    conditions = []
    if not overall >= HELD_FRACTION:
        for a, val, other, sub in _lines(spec, keys):
            w = min(_wins(fx, bls[b], sub) for b in baselines)
            if w >= HELD_FRACTION:
                conditions.append({"axis": a, "value": val, "swept": other, "vehicles": len(sub),
                                   "wins": w})
    if overall >= HELD_FRACTION:
        verdict = "held"
    elif conditions:
        verdict = "holds only when " + _where(conditions, spec)
    else:
        verdict = "does not hold"
    return {"claim": claim.name, "metric": claim.metric, "text": claim.text, "verdict": verdict,
            "vehicles": len(keys), "median": med, "wins": wins, "conditions": conditions}


def judge_all(rows: Sequence[dict], spec: StudySpec) -> list[dict]:
    """Every claim of :data:`CLAIMS` (none unless fxt and the baselines were flown)."""
    flown = {r["controller"] for r in rows}
    if "fxt" not in flown or not all(b in flown for b in BASELINES):
        return []
    return [judge(rows, c, spec) for c in CLAIMS]


def _num(v: float) -> str:
    if not math.isfinite(v):
        return "never" if v > 0 else "-"
    return f"{v:.3g}"


def claims_markdown(results: Sequence[dict], command: str | None = None) -> str:
    """The claims table (markdown)."""
    lines = []
    if command:
        lines += [f"Regenerate: `{command}`", ""]
    if not results:
        return "\n".join(lines + ["The claims need flights of fxt, smc and ft."]) + "\n"
    head = "| claim | verdict | metric | vehicles | median fxt | " + " | ".join(
        f"median {b}" for b in BASELINES) + " | " + " | ".join(f"fxt wins vs {b}" for b in BASELINES) + " |"
    lines += [head, "|" + "---|" * (5 + 2 * len(BASELINES))]
    for r in results:
        cells = [r["claim"], r["verdict"], f"`{r['metric']}`", str(r["vehicles"]), _num(r["median"]["fxt"])]
        cells += [_num(r["median"][b]) for b in BASELINES]
        cells += [f"{100 * r['wins'][b]:.0f} %" for b in BASELINES]
        lines.append("| " + " | ".join(cells) + " |")
        for c in r["conditions"]:
            lines.append(f"| | {c['axis']} = {c['value']} ({c['swept']} swept): fxt wins "
                         f"{100 * c['wins']:.0f} % of {c['vehicles']} vehicles against both | | | | | | | |")
    lines += ["", f"A claim is held when FxT's median over the seeds is lower than the baseline's on at "
              f"least {100 * HELD_FRACTION:.0f} % of the vehicles against both SMC and FT, and holds only "
              "when it is so on the rows or columns of a grid plane listed; a flight that never "
              "settles counts as infinitely slow (median `never`)."]
    return "\n".join(lines) + "\n"


SUMMARY_COLUMNS = (("settle_s", "settle [s]"), ("rmse_tail_m", "RMSE 2nd half [m]"),
                   ("chatter_axis_rad_s", "axis travel [rad/s]"),
                   ("chatter_thrust_1_s", "thrust variation [1/s]"))
"""Per-controller medians of :func:`controller_summary_markdown`."""


def controller_summary_markdown(rows: Sequence[dict]) -> str:
    """Every controller over every flight: medians, limit-cycle, saturated and diverged shares."""
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    head = ["controller", "flights"] + [h for _, h in SUMMARY_COLUMNS] + [
        "limit cycle", "saturated ticks", "diverged"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in ctrls:
        rs = [r for r in rows if r["controller"] == c]
        cells = [c, str(len(rs))]
        for k, _ in SUMMARY_COLUMNS:
            v = np.array([float(r[k]) for r in rs])
            cells.append(_num(float(np.median(np.where(np.isnan(v), math.inf, v)))))
        cells.append(f"{100 * np.mean([r['limit_cycle'] for r in rs]):.0f} %")
        cells.append(f"{100 * np.mean([r['saturated_frac'] for r in rs]):.1f} %")
        cells.append(f"{sum(r['diverged'] for r in rs)}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_claims(rows: Sequence[dict], spec: StudySpec, out: Path,
                 command: str | None = None) -> dict[str, Path]:
    """``claims.json`` and ``claims.md`` in ``out``."""
    res = judge_all(rows, spec)
    out.mkdir(parents=True, exist_ok=True)
    pj, pm = out / "claims.json", out / "claims.md"
    pj.write_text(json.dumps(res, indent=2, default=str) + "\n")
    pm.write_text(claims_markdown(res, command) + "\nEvery controller over every flight (medians; "
                  "`never`: most flights did not settle):\n\n" + controller_summary_markdown(rows))
    return {"claims_json": pj, "claims_md": pm}
