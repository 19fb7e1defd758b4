"""The metrics baseline of the shipped scenarios.

The baseline is tests/data/scenario_metrics.json. This is the one place
for what it holds and how a run is compared with it:
tests/test_scenario_metrics.py and tools/scenario_metrics.py both use it.
The tolerances are the project's (DEVELOPERS.md): success equal, placement
and clearance within 1 mm, coverage within 0.01. A metric that is None in
one and a number in the other has moved.
"""

import json
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.yaml"))
BASELINE_PATH = ROOT / "tests" / "data" / "scenario_metrics.json"

# metric -> absolute tolerance (None: must be equal).
TOLERANCES = {
    "success": None,
    "placement_error_m": 1e-3,
    "min_clearance_m": 1e-3,
    "coverage": 0.01,
    "incremental_success": None,
    "incremental_placement_error_m": 1e-3,
    "incremental_min_clearance_m": 1e-3,
}


def run_scenario(path, out):
    """Runs one shipped scenario in full; returns its baseline metrics."""
    from drake_imitation.experiments.experiment import simulate
    from drake_imitation.station.loading import load_scenario

    metrics = simulate(load_scenario(path), out)
    return {k: metrics[k] for k in TOLERANCES if k in metrics}


def load_baseline():
    return json.loads(BASELINE_PATH.read_text())


def write_baseline(baseline):
    BASELINE_PATH.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(dict(sorted(baseline.items())), indent=2, sort_keys=True)
    BASELINE_PATH.write_text(text + "\n")


def compare(name, got, expected):
    """Lines naming every metric of `got` that moved from `expected`."""
    if expected is None:
        return [f"{name}: not in {BASELINE_PATH.name}"]
    problems = []
    for key in sorted(set(got) | set(expected)):
        a, b = got.get(key), expected.get(key)
        tolerance = TOLERANCES.get(key)
        if a is None or b is None or tolerance is None:
            same = a == b
        else:
            same = math.isclose(a, b, rel_tol=0.0, abs_tol=tolerance)
        if not same:
            problems.append(f"{name}.{key}: {b} in the baseline, now {a}")
    return problems
