"""Sweep throughput: trials per minute of the pick-and-place scenario on 1
and 2 local worker processes, and the speed-up (target: at least 1.8x).

    python tools/bench_sweep.py [--trials N] [--quick] [--json]

The same N trials (seeds of scenarios/pick_and_place.yaml) are swept once
on 1 worker and once on 2, each into a fresh temporary folder; trials per
minute count the whole `run_sweep` call (spawning the workers, importing
Drake, every trial), as a user waits for it. `--quick` uses the tests'
shortened trials (one demonstration of 2 s), where that overhead weighs
more. The median of the trials' own wall times shows how much the
workers slowed each other (shared cores, memory bandwidth).
"""

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from drake_imitation.experiments.sweep import read_results, run_sweep

SCENARIO = (
    Path(__file__).resolve().parent.parent
    / "scenarios"
    / ("pick_and_place.yaml")
)
QUICK = (
    "demonstration.num_demonstrations=1",
    "demonstration.duration=[2, 2]",
    "reproduction.extra_time=0.1",
)
TARGET_SPEEDUP = 1.8


def measure(workers, trials, settings):
    """Sweeps `trials` seeds on `workers` processes; returns figures."""
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench_sweep.") as tmp:
        start = time.perf_counter()
        summary = run_sweep(
            SCENARIO,
            settings,
            seeds=trials,
            out_dir=Path(tmp) / "sweep",
            workers=workers,
            progress=False,
        )
        wall = time.perf_counter() - start
        rows = read_results(summary.results)
    if summary.failed:
        errors = sorted({r["error"] for r in rows if r["status"] != "ok"})
        raise SystemExit(
            f"bench_sweep: {summary.failed} trials failed: {errors}"
        )
    return {
        "workers": workers,
        "trials": trials,
        "wall_s": wall,
        "trials_per_minute": 60.0 * trials / wall,
        "median_trial_s": statistics.median(float(r["wall_s"]) for r in rows),
        # The machine's 1-minute load average before and after: how many
        # runnable processes the workers shared the cores with.
        "load_average": [load_before, os.getloadavg()[0]],
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--trials",
        type=int,
        default=4,
        help="trials (seeds) per sweep (default 4)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="the tests' shortened trials"
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object"
    )
    args = parser.parse_args(argv)
    settings = QUICK if args.quick else ()
    one = measure(1, args.trials, settings)
    two = measure(2, args.trials, settings)
    figures = {
        "scenario": SCENARIO.name + (" (quick)" if args.quick else ""),
        "one_worker": one,
        "two_workers": two,
        "speedup": two["trials_per_minute"] / one["trials_per_minute"],
        "target_speedup": TARGET_SPEEDUP,
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    print(f"sweep of {args.trials} {figures['scenario']} trials")
    for r in (one, two):
        print(
            f"  {r['workers']} worker(s): {r['trials_per_minute']:.2f} "
            f"trials/min ({r['wall_s']:.1f} s; median trial "
            f"{r['median_trial_s']:.1f} s; load average "
            f"{r['load_average'][0]:.1f} -> {r['load_average'][1]:.1f} "
            f"on {os.cpu_count()} cores)"
        )
    print(
        f"  speed-up: {figures['speedup']:.2f}x (target >= {TARGET_SPEEDUP}x)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
