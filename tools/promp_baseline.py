"""The ProMP baseline of the `experiments` baseline table alone, for a few
seeds: the row "ProMP, new placements inside the demonstrated ranges"
without the rest of the study (under a minute a seed instead of the full
run's 10 min).

Per seed, as `convergence.run_seed` does it: the convergence scenario's
person demonstrates `--demos` times (seed added to `demonstration.seed`),
the ProMP is fitted to them, planned for the seed's new placement
(`convergence.new_placements`) and played on the imitator arm
(`baselines.execute_path`). Prints each seed's placement error, success,
the cup's largest tilt while held and how far the plan passes from its
via-points, then the median. `experiments`' full table uses 8
demonstrations and seeds 0-9; `--quick` 3 demonstrations and seed 0.

    PYTHONPATH=. OPENBLAS_NUM_THREADS=1 python tools/promp_baseline.py \
        --demos 8 --seeds 0 1 2
"""

import argparse
import copy
from pathlib import Path

import numpy as np

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios/convergence.yaml"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--demos", type=int, default=8, help="demonstrations per seed"
    )
    parser.add_argument(
        "--seeds", type=int, nargs="+", default=[0], help="seeds to run"
    )
    parser.add_argument(
        "--scenario", type=Path, default=SCENARIO, help="study scenario"
    )
    args = parser.parse_args()

    from drake_imitation.experiments import convergence
    from drake_imitation.experiments.baselines import (
        execute_path,
        fit_baseline,
        grasp_phases,
        imitator_start,
        mean_offset,
    )
    from drake_imitation.experiments.metrics import placement_metrics
    from drake_imitation.experiments.recording import record_demonstrations
    from drake_imitation.station.loading import load_scenario

    scenario = load_scenario(args.scenario)
    start = imitator_start(scenario)
    carried, goal = scenario.demonstration.carried, scenario.demonstration.goal
    errors = []
    for seed in args.seeds:
        recorded = copy.deepcopy(scenario)
        recorded.demonstration.seed = scenario.demonstration.seed + seed
        recorded.demonstration.num_demonstrations = args.demos
        demos = [d for d, _ in record_demonstrations(recorded)]
        placements = convergence.new_placements(scenario, seed)
        world = convergence.with_placements(scenario, placements)
        path = fit_baseline("promp", demos, seed=seed).plan(
            start, placements, carried=carried, goal=goal
        )
        phase = path.time / path.time[-1]
        misses = []
        for name, s in zip((carried, goal), grasp_phases(demos), strict=True):
            via = np.asarray(placements[name]) + mean_offset(demos, name, s)
            planned = [
                np.interp(s, phase, path.end_effector[:, k]) for k in range(3)
            ]
            misses.append(1000 * np.linalg.norm(planned - via))
        run = execute_path(world, path)
        m = placement_metrics(world, run)
        errors.append(m["placement_error_m"])
        tilt = m["held_tilt_deg"]
        tilt = "never held" if tilt is None else f"{tilt:.1f} deg"
        print(
            f"seed {seed}: placement error "
            f"{1000 * m['placement_error_m']:.2f} mm, success {m['success']}, "
            f"held tilt {tilt}, plan off its "
            f"via-points {misses[0]:.2f} / {misses[1]:.2f} mm",
            flush=True,
        )
    print(f"median placement error {1000 * np.median(errors):.2f} mm")


if __name__ == "__main__":
    main()
