"""Does simpler contact geometry lower the plant's floor? (issue 16)

Measures `bench`'s `plant_floor_rtf` (the reproduction's station of
`scenarios/pick_and_place_robot.yaml` with the arm holding its start: the
same plant, scene and time step, no controller) with the shipped cup
(12 rim spheres) against cups with fewer collision spheres, interleaved
round by round so that the machine's load falls on all alike, and prints
medians and ratios to the shipped cup.

    python tools/contact_geometry.py [--rounds 5] [--duration 8]

A candidate is kept only if every scenario's metrics hold
(tools/scenario_metrics.py); this only says whether one is worth trying.
"""

import argparse
import dataclasses
import re
import statistics
import sys
import tempfile
from pathlib import Path

from drake_imitation.experiments.bench import _floor_rtf, _trial_scenario
from drake_imitation.station.models import MODELS_DIR

#: Candidates: name -> the collision elements of the shipped cup kept.
CANDIDATES = {
    "shipped (12 spheres)": r"(bottom|top)_rim_\d",
    "bottom rim only (6)": r"bottom_rim_\d",
    "bottom rim, every other (3)": r"bottom_rim_[024]",
}


def cup_variant(text, keep):
    """The cup's SDFormat text with only the collisions named `keep`."""

    def kept(match):
        return match.group(0) if re.fullmatch(keep, match.group(1)) else ""

    return re.sub(
        r'\s*<collision name="([^"]+)">.*?</collision>',
        kept,
        text,
        flags=re.S,
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="rounds")
    parser.add_argument(
        "--duration", type=float, default=8.0, help="simulated s per run"
    )
    args = parser.parse_args(argv)
    shipped = (MODELS_DIR / "cup.sdf").read_text()
    scenario = _trial_scenario()
    (cup_index,) = [
        i for i, o in enumerate(scenario.objects) if o.name == "cup"
    ]
    variants = {}
    with tempfile.TemporaryDirectory() as folder:
        for name, keep in CANDIDATES.items():
            path = Path(folder) / f"cup_{len(variants)}.sdf"
            path.write_text(cup_variant(shipped, keep))
            objects = list(scenario.objects)
            objects[cup_index] = dataclasses.replace(
                objects[cup_index], file=str(path)
            )
            variants[name] = dataclasses.replace(scenario, objects=objects)
        samples = {name: [] for name in variants}
        for _ in range(args.rounds):
            for name, variant in variants.items():
                samples[name].append(_floor_rtf(variant, args.duration))
    base = statistics.median(samples[next(iter(CANDIDATES))])
    print(f"plant_floor_rtf, {args.rounds} interleaved rounds, median:")
    for name, values in samples.items():
        median = statistics.median(values)
        print(f"  {name:30s} {median:6.2f}  x{median / base:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
