"""Running a study: its chunks of flights through the campaign machinery, then one table.

Each :class:`~offboard_fxt.study.grid.StudyTask` (a chunk of flights of one controller) is one
task of :func:`offboard_fxt.sim.campaign.execute` (a thread, local worker processes or a Dask
scheduler); its rows are saved as it finishes (``runs/<controller>/<key>.json`` under the output
directory), so an interrupted study resumes where it stopped. The table is every flight's row
in flight order: ``table.csv`` and ``table.parquet`` (units in the Parquet schema's field
metadata and in ``table.units.json``).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from offboard_fxt.study.grid import AXES, Flight, StudySpec, StudyTask, make_tasks
from offboard_fxt.study.metrics import COLUMNS, flight_metrics
from offboard_fxt.study.tuning import study_tuning

ID_UNITS: dict[str, str] = {"controller": "", **{a.name: a.unit for a in AXES.values()},
                            "seed": "", "duration_s": "s", "rate_hz": "Hz", "omega_rad_s": "1/s",
                            "path": ""}
"""Identifying columns of the table and their units (``path``: ``batched`` or ``single``;
``omega_rad_s``: the bandwidth the tuning rule placed)."""

UNITS: dict[str, str] = {**ID_UNITS, **COLUMNS}
"""Every column of the table, in order, with its unit."""


def flight_row(flight: Flight, log: dict, path: str) -> dict[str, Any]:
    """The table row of one flown flight."""
    row = flight.row()
    row["omega_rad_s"] = study_tuning(flight.controller, flight.vehicle).omega_rad_s
    row["path"] = path
    row.update(flight_metrics(log, mass_kg=log["mass_kg"], g_m_s2=log["g_m_s2"],
                              hover_thrust=log["hover_thrust"]))
    return row


def run_task(task: StudyTask) -> dict[str, Any]:
    """Fly one chunk (batched or one by one) and return its rows (``{"rows": [...]}``)."""
    from offboard_fxt.flights.batch import fly_batch
    from offboard_fxt.flights.single import fly_single

    if task.batched:
        logs = fly_batch(task.flights)
        path = "batched"
    else:
        logs = [fly_single(f) for f in task.flights]
        path = "single"
    return {"rows": [flight_row(f, log, path) for f, log in zip(task.flights, logs, strict=True)]}


def run_study(spec: StudySpec, out: Path, *, batched: bool = True, workers: int | None = None,
              scheduler: str | None = None,
              on_done: Callable[[StudyTask, dict], None] | None = None) -> tuple[list[dict], int]:
    """Fly every unfinished flight of ``spec`` and return the table's rows.

    Parameters
    ----------
    spec : StudySpec
    out : Path
        Output directory (resumable store; refuses a directory holding another study).
    batched : bool
        Use the batched simulator (else the single-flight reference path).
    workers, scheduler
        See :func:`offboard_fxt.sim.campaign.execute`.
    on_done : callable, optional
        Called ``on_done(task, result)`` as each chunk is saved.

    Returns
    -------
    rows : list of dict
        Every flight's row, in flight order.
    n_new : int
        Chunks simulated now.
    """
    from offboard_fxt.sim.campaign import RunStore, execute

    store = RunStore(out)
    store.check_spec(spec)
    tasks = make_tasks(spec.flights(), spec.chunk, batched)
    n_new = execute(tasks, store, workers=workers, scheduler=scheduler, on_done=on_done, fn=run_task)
    rows = [r for t in tasks for r in store.load(t)["rows"]]
    return rows, n_new


def pending(spec: StudySpec, out: Path, batched: bool = True) -> tuple[list[StudyTask], int]:
    """The study's tasks and how many are already saved in ``out``."""
    from offboard_fxt.sim.campaign import RunStore

    store = RunStore(out)
    tasks = make_tasks(spec.flights(), spec.chunk, batched)
    return tasks, sum(store.done(t) for t in tasks)


def write_table(rows: Sequence[dict], out: Path) -> dict[str, Path]:
    """``table.csv``, ``table.parquet`` and ``table.units.json`` of the rows.

    Returns
    -------
    dict
        ``csv``, ``parquet``, ``units`` paths.
    """
    from offboard_fxt.errors import UserError

    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise UserError("the study's Parquet table needs pyarrow: pip install 'offboard-fxt[study]'") from None
    out.mkdir(parents=True, exist_ok=True)
    cols = list(UNITS)
    paths = {"csv": out / "table.csv", "parquet": out / "table.parquet", "units": out / "table.units.json"}
    with open(paths["csv"], "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if isinstance(r[k], float) and math.isnan(r[k]) else r[k]) for k in cols})
    fields = []
    arrays = []
    for c in cols:
        vals = [r[c] for r in rows]
        if all(isinstance(v, bool) for v in vals):
            typ = pa.bool_()
        elif all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
            typ = pa.int64()
        elif all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
            typ = pa.float64()
        else:
            typ = pa.string()
        fields.append(pa.field(c, typ, metadata={"unit": UNITS[c]}))
        arrays.append(pa.array(vals, type=typ))
    pq.write_table(pa.Table.from_arrays(arrays, schema=pa.schema(fields)), paths["parquet"])
    paths["units"].write_text(json.dumps(UNITS, indent=2) + "\n")
    return paths
