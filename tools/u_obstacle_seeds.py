"""The U-shaped obstacle (Fig. 10) over several seeds: incremental vs global.

    python tools/u_obstacle_seeds.py [--seeds 10] [--json OUT.json]

For every seed the demonstrations are recorded anew (the demonstrator's
seed) and the planner samples anew (the planner's seed); the task model
is reproduced once incrementally and once globally in the same situation.
Prints one row per seed and the success counts.
"""

import argparse
import copy
import json
import sys
from pathlib import Path

from drake_imitation.errors import PlanningError
from drake_imitation.experiments.experiment import (
    global_plan,
    learn_from_scenario,
    run_reproduction,
)
from drake_imitation.experiments.metrics import measure
from drake_imitation.experiments.recording import record_demonstrations
from drake_imitation.station.loading import load_scenario

SCENARIO = (
    Path(__file__).resolve().parent.parent / "scenarios" / ("u_obstacle.yaml")
)


def run_seed(seed):
    scenario = load_scenario(SCENARIO)
    scenario.demonstration.seed = seed
    scenario.reproduction.planner.seed = seed
    model = learn_from_scenario(
        [d for d, _ in record_demonstrations(scenario)], scenario
    )
    incremental = copy.deepcopy(scenario)
    incremental.reproduction.mode = "incremental"
    inc = measure(incremental, run_reproduction(incremental, model))
    row = {
        "seed": seed,
        "incremental_success": inc["success"],
        "incremental_placement_error_m": inc["placement_error_m"],
        "incremental_min_clearance_m": inc["min_clearance_m"],
    }
    try:
        plan, found = global_plan(scenario, model)
    except PlanningError as e:
        return {**row, "global_success": False, "global_error": str(e)}
    glob = measure(scenario, run_reproduction(scenario, model, plan=plan))
    return {
        **row,
        "global_success": glob["success"],
        "global_placement_error_m": glob["placement_error_m"],
        "global_min_clearance_m": glob["min_clearance_m"],
        "planning_s": found.planning_s,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    rows = []
    for seed in range(1, args.seeds + 1):
        row = run_seed(seed)
        rows.append(row)
        print(
            " ".join(
                f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                for k, v in row.items()
            ),
            flush=True,
        )
    inc = sum(r["incremental_success"] for r in rows)
    glob = sum(r["global_success"] for r in rows)
    print(
        f"incremental succeeded on {inc} of {len(rows)} seeds, global on "
        f"{glob} of {len(rows)}"
    )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0 if glob == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
