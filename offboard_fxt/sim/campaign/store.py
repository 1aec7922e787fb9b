"""Finished runs of a campaign directory (resumable: a finished run is never simulated again)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from offboard_fxt.errors import UserError
from offboard_fxt.sim.campaign.spec import CampaignSpec, RunTask


class RunStore:
    """Finished runs of a campaign directory: one JSON file each, written atomically."""

    def __init__(self, out_dir: Path) -> None:
        self.root = Path(out_dir)
        self.runs_dir = self.root / "runs"

    def path(self, task: RunTask) -> Path:
        """File of a task's result."""
        return self.runs_dir / task.controller / f"{task.key}.json"

    def done(self, task: RunTask) -> bool:
        """Whether the task already has a result on disk.

        Raises
        ------
        UserError
            When its file is there but is not a run result (cut off, edited, another file):
            it is named, so it can be deleted and the run simulated again.
        """
        p = self.path(task)
        if not p.is_file():
            return False
        self.load(task)
        return True

    def save(self, task: RunTask, row: dict[str, Any]) -> None:
        """Write a row (tmp file + rename, so an interrupted write leaves no partial result)."""
        p = self.path(task)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(".tmp")
        tmp.write_text(json.dumps(row, sort_keys=True))
        os.replace(tmp, p)

    def load(self, task: RunTask) -> dict[str, Any]:
        """Row of a finished task.

        Raises
        ------
        UserError
            When the file is not a run result (invalid JSON or not a mapping).
        """
        p = self.path(task)
        try:
            row = json.loads(p.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise UserError(f"{p}: not a finished run ({exc}); delete it to simulate that run "
                            "again") from None
        if not isinstance(row, dict):
            raise UserError(f"{p}: not a finished run (expected a JSON mapping); delete it to "
                            "simulate that run again")
        return row

    def check_spec(self, spec: CampaignSpec) -> None:
        """Record the settings, or refuse a directory holding a campaign with other settings."""
        self.root.mkdir(parents=True, exist_ok=True)
        f = self.root / "campaign.json"
        mine = spec.to_dict()
        if f.is_file():
            try:
                theirs = json.loads(f.read_text())
            except json.JSONDecodeError:
                raise UserError(f"{f}: not a campaign settings file (invalid JSON)") from None
            if not isinstance(theirs, dict) or any(k not in theirs for k in mine):
                # another command's settings (a study's in a campaign folder, or the reverse)
                raise UserError(f"{self.root} holds another kind of run (its {f.name} has other "
                                "fields); use another --out")
            diff = [k for k in mine if theirs.get(k) != mine[k]]
            if diff:
                what = ", ".join(f"{k}={theirs.get(k)!r} (now {mine[k]!r})" for k in diff)
                raise UserError(
                    f"{self.root} holds a campaign with other settings: {what}; "
                    "use another --out or the same settings"
                )
        else:
            other = sorted(p.name for p in self.root.iterdir())
            if other:
                # written first, so a folder with files and without it holds some other output
                raise UserError(f"{self.root} holds files that are not a campaign's "
                                f"({', '.join(other[:3])}{', ...' if len(other) > 3 else ''}); "
                                "use another --out")
            f.write_text(json.dumps(mine, indent=2, sort_keys=True))

