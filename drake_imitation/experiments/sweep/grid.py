"""The grid of a sweep: every combination of the settings times the seeds,
each validated as a scenario before any trial starts; a trial's id, its
spec for a worker, and running one (in the worker)."""

import dataclasses
import hashlib
import json
import os
import socket
import time
from pathlib import Path

from drake_imitation.errors import ScenarioError
from drake_imitation.station.loading import (
    scenario_from_data,
)


@dataclasses.dataclass(frozen=True)
class Trial:
    """One point of the grid: the settings, and the seed offset."""

    trial_id: str
    # (key, value) per setting, in the order of the `--set` options.
    overrides: tuple
    # Added to demonstration.seed and capture.camera.seed.
    seed_offset: int
    # The resulting demonstration.seed.
    seed: int


def expand_grid(settings, seeds, raw, path):
    """Every trial of the grid `settings` x `seeds`, each one validated.

    Args:
        settings: `Setting`s; the first varies slowest.
        seeds: Number of seeds per combination (>= 1).
        raw, path: The scenario's YAML data and file.

    Returns:
        A list of `Trial`s, seeds varying fastest.

    Raises:
        ScenarioError: if a combination is not a valid scenario.
    """
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ScenarioError(f"--seeds: must be an integer >= 1, got {seeds!r}")
    keys = [s.key for s in settings]
    for i, key in enumerate(keys):
        if key in keys[:i]:
            raise ScenarioError(f"--set {key}: the key is given twice")
    trials = []
    for combination in _product([s.values for s in settings]):
        overrides = tuple(zip(keys, combination, strict=True))
        base_seed = scenario_from_data(raw, path, overrides).demonstration.seed
        for k in range(seeds):
            trials.append(
                Trial(
                    trial_id=trial_id(overrides, base_seed + k),
                    overrides=overrides,
                    seed_offset=k,
                    seed=base_seed + k,
                )
            )
    return trials


def _product(value_lists):
    combos = [()]
    for values in value_lists:
        combos = [c + (v,) for c in combos for v in values]
    return combos


def trial_id(overrides, seed):
    """A short stable name of a trial: a hash of its settings and seed."""
    text = json.dumps(
        {"set": {k: v for k, v in overrides}, "seed": seed},
        sort_keys=True,
        default=str,
    )
    return "t" + hashlib.sha1(text.encode()).hexdigest()[:10]


def trial_spec(trial, raw, path, out_dir):
    """What a worker needs to run `trial` (plain, picklable data)."""
    return {
        "trial_id": trial.trial_id,
        "raw": raw,
        "scenario_path": str(Path(path).resolve()),
        "overrides": list(trial.overrides),
        "seed_offset": trial.seed_offset,
        "out_dir": str(Path(out_dir).resolve() / TRIALS_DIR / trial.trial_id),
    }


def run_trial(spec):
    """Runs one trial (in a worker): build the scenario, `simulate`.

    Never raises for a failing trial: the error becomes the result.

    Returns:
        dict: `status` ("ok" or "failed"), `error` (type and message),
        the scalar metrics, `wall_s`, `worker` (host:pid).
    """
    from drake_imitation.experiments.experiment import simulate

    start = time.perf_counter()
    out = Path(spec["out_dir"])  # an attempt killed before: see simulate
    result = {"worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        scenario = scenario_from_data(
            spec["raw"],
            spec["scenario_path"],
            [tuple(o) for o in spec["overrides"]],
        )
        scenario.demonstration.seed += spec["seed_offset"]
        scenario.capture.camera.seed += spec["seed_offset"]
        metrics = simulate(scenario, out, overwrite=True)
    except Exception as e:  # a failed trial is a row, never a lost sweep
        result.update(status="failed", error=error_text(e))
    else:
        result.update(status="ok", error="", **scalar_metrics(metrics))
    result["wall_s"] = time.perf_counter() - start
    return result


def error_text(error):
    """One line: the exception's type and message."""
    message = " ".join(str(error).split())
    return (
        f"{type(error).__name__}: {message}"
        if message
        else (type(error).__name__)
    )


def scalar_metrics(metrics):
    """The metrics that fit a table cell (numbers, flags, text)."""
    return {
        k: v
        for k, v in metrics.items()
        if isinstance(v, (bool, int, float, str)) and k != "scenario"
    }


TRIALS_DIR = "trials"
