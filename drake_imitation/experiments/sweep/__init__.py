"""Sweeps: a grid of simulations over scenario settings and seeds.

    drake-imitation sweep SCENARIO.yaml --set KEY=V1,V2 [--set ...]
        --seeds N --out DIR [--workers N] [--dask ADDRESS]

Every combination of the `--set` values, times `--seeds` seeds, is one
*trial*: the scenario with those settings, run by
`experiment.simulate` into its own folder `DIR/trials/<trial-id>/`. Each
finished trial becomes one row of `DIR/results.csv` (rewritten atomically
after every trial, so a killed sweep loses no finished trial); a trial that
raises is a row with its error text. A re-run with the same `DIR` skips the
trials already in the table (or whose folder holds a `metrics.json`).

Keys are dotted paths into the `Scenario` dataclasses
(`learning.bandwidth`, `demonstration.num_demonstrations`,
`reproduction.placements.cup`, `reproduction.obstacles[0].alpha`); each
value is YAML (`0.2`, `true`, `[0.4, -0.1, 0.77]`). Every key and value is
checked against the field's type, and every combination is validated as a
scenario, before any trial starts.

Trial `k` of `--seeds N` (k = 0 .. N-1) adds k to the scenario's
`demonstration.seed` and `capture.camera.seed`, so `--seeds 1` runs the
scenario's own seed, as `drake-imitation simulate` does.

Trials run on local worker processes (spawned: Drake is not fork-safe once
imported) or on a Dask cluster, whose workers must see the scenario's
model files and `DIR` at the same paths (a shared file system).
"""

from drake_imitation.experiments.sweep.grid import (
    TRIALS_DIR,
    Trial,
    expand_grid,
    run_trial,
    trial_id,
)
from drake_imitation.experiments.sweep.results import (
    RESULTS_FILE,
    TIMING_COLUMNS,
    ResultsTable,
    read_results,
)
from drake_imitation.experiments.sweep.run import (
    MANIFEST_FILE,
    SweepSummary,
    run_sweep,
)
from drake_imitation.experiments.sweep.settings import (
    Setting,
    parse_set_option,
    read_scenario_yaml,
    resolve_setting,
)

__all__ = [
    "MANIFEST_FILE",
    "RESULTS_FILE",
    "TIMING_COLUMNS",
    "TRIALS_DIR",
    "ResultsTable",
    "Setting",
    "SweepSummary",
    "Trial",
    "expand_grid",
    "parse_set_option",
    "read_results",
    "read_scenario_yaml",
    "resolve_setting",
    "run_sweep",
    "run_trial",
    "trial_id",
]
