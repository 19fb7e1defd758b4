"""Every shipped scenario run in full, against the committed metrics baseline.

    python tools/scenario_metrics.py            # compare with the baseline
    python tools/scenario_metrics.py --write    # regenerate the baseline
    python tools/scenario_metrics.py --only whiteboard u_obstacle

The baseline is tests/data/scenario_metrics.json: for every shipped
scenario (scenarios/*.yaml), the metrics that a change must not move by
accident (success, placement error, coverage, clearance, and their
incremental twins in a global run). tests/test_scenario_metrics.py runs
the same comparison in the suite. A change that moves results on purpose
regenerates the file with --write in the same commit and says why.
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from scenario_baseline import (  # noqa: E402
    BASELINE_PATH,
    SCENARIO_FILES,
    compare,
    load_baseline,
    run_scenario,
    write_baseline,
)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--write",
        action="store_true",
        help="write the baseline instead of comparing",
    )
    parser.add_argument(
        "--only",
        nargs="+",
        metavar="NAME",
        help="scenario stems to run (default: all)",
    )
    args = parser.parse_args(argv)
    files = [p for p in SCENARIO_FILES if not args.only or p.stem in args.only]
    baseline = {} if args.write and not args.only else load_baseline()
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in files:
            start = time.perf_counter()
            got = run_scenario(path, Path(tmp) / path.stem)
            wall = time.perf_counter() - start
            print(f"{path.stem}: {json.dumps(got)} ({wall:.0f} s)", flush=True)
            if args.write:
                baseline[path.stem] = got
            else:
                problems += compare(path.stem, got, baseline.get(path.stem))
    if args.write:
        write_baseline(baseline)
        print(f"wrote {BASELINE_PATH.relative_to(ROOT)}")
        return 0
    for line in problems:
        print("moved:", line)
    print(
        "baseline holds" if not problems else f"{len(problems)} metric(s) moved"
    )
    return 1 if problems else 0


if __name__ == "__main__":
    from drake_imitation.experiments.progress import drake_info

    with drake_info(True):  # each parser warning once, as the CLI says it
        sys.exit(main())
