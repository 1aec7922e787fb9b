"""Monte Carlo campaigns: many disturbance realisations and initial errors, every controller on
the same seeds, run in parallel (local processes or a Dask cluster), resumable, summarised.

One *run* is one controller flying the paper's scenario (control-law.md section 13: spiral
reference, paper body, attitude loop) from a random initial position error under one seeded
disturbance realisation, simulated by :func:`offboard_fxt.sim.closed_loop.run_closed_loop` and
scored by the metrics of section 14. Run ``i`` of a campaign uses disturbance seed ``seed + i``
and an initial error drawn from the same seed, for every controller.


Modules: :mod:`~.spec` (settings, tasks, controller labels), :mod:`~.run` (one run),
:mod:`~.store` (finished runs on disk), :mod:`~.execute` (one loop over a
``concurrent.futures.Executor``), :mod:`~.report` (statistics, tables, ``runs.csv``) and
:mod:`~.figures` (PNG figures).

Layout of a campaign directory::

    campaign.json          settings (a restart with other settings is refused)
    runs/<ctrl>/NNNNN.json one finished run (written atomically; skipped on restart)
    runs.csv               one row per run
    summary.json / .md     median, p90 and worst of each metric per controller
    boxplots.png           distribution of each metric per controller
    settling_cdf.png       empirical CDF of the position settling time
    ic_spread.{json,md,png} settling time against initial error (``ic_spread`` campaigns)
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from offboard_fxt.errors import UserError
from offboard_fxt.sim.campaign.execute import execute, make_executor, run_tasks
from offboard_fxt.sim.campaign.report import (
    SUMMARY_METRICS,
    CampaignResult,
    _fmt,
    _stats,
    collect,
    ic_spread_markdown,
    ic_spread_table,
    summarize,
    summary_markdown,
    write_rows_csv,
)
from offboard_fxt.sim.campaign.run import (
    SETTLE_MIN_DWELL_S,
    StateDelay,
    build_controller,
    fixed_time_bound,
    run_one,
    settled_or_never,
)
from offboard_fxt.sim.campaign.spec import (
    IC_SPREAD_RANGE_M,
    VARIANTS,
    CampaignSpec,
    RunTask,
    check_controllers,
    controller_labels,
    ic_spread_magnitudes,
    initial_error,
    make_tasks,
    resolve_label,
)
from offboard_fxt.sim.campaign.store import RunStore

__all__ = [
    "IC_SPREAD_RANGE_M", "SETTLE_MIN_DWELL_S", "SUMMARY_METRICS", "VARIANTS", "CampaignResult",
    "CampaignSpec", "RunStore", "RunTask", "StateDelay", "_fmt", "_stats", "build_controller",
    "check_controllers", "collect", "controller_labels", "execute", "fixed_time_bound",
    "ic_spread_magnitudes", "ic_spread_markdown", "ic_spread_table", "initial_error",
    "make_executor", "make_tasks", "resolve_label", "run_campaign", "run_one", "run_tasks",
    "settled_or_never", "summarize", "summary_markdown", "write_rows_csv",
]


def run_campaign(
    controllers: Sequence[str],
    runs: int,
    spec: CampaignSpec,
    out_dir: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_done: Callable[[RunTask, dict[str, Any]], None] | None = None,
    figures: bool = True,
    command: str | None = None,
) -> CampaignResult:
    """Run (or resume) a campaign and write its outputs.

    Parameters
    ----------
    controllers : sequence of str
        Controller labels (factory names, or ``geometric-obs``).
    runs : int
        Runs per controller (per initial-error magnitude in ``ic_spread`` campaigns).
    spec : CampaignSpec
        Settings.
    out_dir : path
        Campaign directory (created; finished runs in it are kept and skipped).
    workers, scheduler, on_done
        See :func:`execute`.
    figures : bool
        Write the PNG figures.
    command : str, optional
        The command line, recorded in ``summary.md``.

    Returns
    -------
    CampaignResult
    """
    controllers = check_controllers(controllers)
    if runs < 1:
        raise UserError("--runs: must be at least 1")
    store = RunStore(Path(out_dir))
    store.check_spec(spec)
    tasks = make_tasks(controllers, runs, spec)
    execute(tasks, store, workers=workers, scheduler=scheduler, on_done=on_done)
    return collect(tasks, store, controllers, spec, figures=figures, command=command)
