"""The tracker with and without regions of interest on a moving sequence.

One demonstration of `scenarios/pick_and_place_markers.yaml`, simulated and
filmed by its Drake camera once (`bench.rendered_sequence`), tracked by the
station's own tracker in each mode in turn; prints a table of accuracy
against the rendered truth (the `MarkerRecorder.accuracy`-style figures:
every used marker's position error; each compound's Kalman position error
and the frames it was measured in) and speed.

    PYTHONPATH=. python tools/tracker_regions.py [--repeats N]
"""

import argparse

from drake_imitation.core.capture.regions import RegionPolicy
from drake_imitation.experiments.bench import (
    rendered_sequence,
    sequence_tracker,
    track_sequence,
)

MODES = {
    "whole image (default)": {},
    "regions": {"regions": RegionPolicy()},
    "regions + 2x second pass": {
        "regions": RegionPolicy(),
        "second_pass_scale": 2.0,
    },
}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--repeats", type=int, default=1, help="passes per mode (fastest kept)"
    )
    args = parser.parse_args(argv)
    _, frames, _ = rendered_sequence()
    print(f"{len(frames)} frames of 640x480\n")
    rows = []
    for name, settings in MODES.items():
        tracking = sequence_tracker(**settings)
        runs = [track_sequence(tracking, frames) for _ in range(args.repeats)]
        best = min(runs, key=lambda r: r["seconds"])
        rows.append((name, best))
    names = list(rows[0][1]["compound_position_rmse_m"])
    header = ["mode", "fps", "full frames", "marker mm"] + [
        f"{n} mm / seen" for n in names
    ]
    print(" | ".join(header))
    print(" | ".join("---" for _ in header))
    for name, r in rows:
        stats = r["stats"]
        full = stats.get("full_frames", stats["frames"])
        cells = [
            name,
            f"{len(frames) / r['seconds']:.1f}",
            f"{full}/{stats['frames']}",
            f"{1e3 * r['marker_position_rmse_m']:.3f}",
        ] + [
            f"{1e3 * r['compound_position_rmse_m'][n]:.3f} / "
            f"{r['compound_seen_fraction'][n]:.3f}"
            for n in names
        ]
        print(" | ".join(cells))


if __name__ == "__main__":
    main()
