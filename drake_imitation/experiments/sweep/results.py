"""The sweep's results table (results.csv): one row per trial, rewritten
atomically after every trial."""

import csv
import json
from pathlib import Path

from drake_imitation.core.io.atomic_files import (
    atomic_path,
)
from drake_imitation.errors import ImitationError

RESULTS_FILE = "results.csv"


# Columns that differ between two runs of the same trial (timings and where
# it ran); every other column is a deterministic function of the trial.
TIMING_COLUMNS = (
    "wall_s",
    "worker",
    "learning_s",
    "controller_update_us",
    "realtime_factor",
    "tracker_fps",
    "planning_s",
)


# DESIGN.md's metric names, shown first among the metric columns.
_METRIC_ORDER = (
    "success",
    "placement_error_m",
    "min_clearance_m",
    "coverage",
    "num_demonstrations",
    "learning_s",
    "controller_update_us",
    "realtime_factor",
    "planning_s",
    "marker_position_rmse_m",
    "joint_angle_rmse_rad",
)


class ResultsTable:
    """`results.csv`: one row per trial, rewritten atomically on `add`.

    Columns: `trial_id`, one per `--set` key (its dotted name), `seed`,
    `status`, `error`, the scalar metrics, `wall_s`, `worker`. Rows read
    back from the file hold strings.
    """

    def __init__(self, path, params=()):
        self.path = Path(path)
        self.params = list(params)  # the --set keys, columns from the start
        self.rows = {}
        if self.path.exists():
            try:
                with self.path.open(newline="") as f:
                    for row in csv.DictReader(f):
                        self.rows[row["trial_id"]] = row
            except (csv.Error, KeyError, UnicodeDecodeError) as e:
                raise ImitationError(
                    f"{self.path}: not a results table of a sweep "
                    f"({e}); choose another --out"
                ) from None

    def status(self, trial_id):
        row = self.rows.get(trial_id)
        return None if row is None else row.get("status")

    def add(self, row, order=()):
        """Adds (or replaces) a row, then rewrites the file atomically.

        Args:
            row: dict with at least `trial_id`.
            order: Trial ids in the order rows are written; others follow.
        """
        self.rows[row["trial_id"]] = row
        self.write(order)

    def write(self, order=()):
        rank = {t: i for i, t in enumerate(order)}
        rows = sorted(
            self.rows.values(), key=lambda r: rank.get(r["trial_id"], len(rank))
        )
        columns = _columns(rows, self.params)
        with atomic_path(self.path) as tmp:
            with tmp.open("w", newline="") as f:
                writer = csv.DictWriter(
                    f, fieldnames=columns, extrasaction="ignore"
                )
                writer.writeheader()
                for row in rows:
                    writer.writerow({k: _cell(row.get(k)) for k in columns})


def _columns(rows, params=()):
    seen = list(dict.fromkeys(k for r in rows for k in r))
    params = list(dict.fromkeys([*params, *(k for k in seen if "." in k)]))
    metrics = [
        k
        for k in seen
        if k not in params
        and k not in ("trial_id", "seed", "status", "error", "wall_s", "worker")
    ]
    metrics.sort(
        key=lambda k: (
            _METRIC_ORDER.index(k)
            if k in _METRIC_ORDER
            else len(_METRIC_ORDER),
            k,
        )
    )
    return [
        "trial_id",
        *params,
        "seed",
        "status",
        "error",
        *metrics,
        "wall_s",
        "worker",
    ]


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    return json.dumps(value, sort_keys=True)


def result_row(trial, result):
    row = {"trial_id": trial.trial_id}
    for key, value in trial.overrides:
        row[key] = value
    row["seed"] = trial.seed
    row.update(result)
    return row


def read_results(path):
    """The rows of a results table, as dicts of strings."""
    return list(ResultsTable(path).rows.values())
