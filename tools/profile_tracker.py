"""Where the marker tracker's time goes, and whether a change moved its
outputs.

The bench's moving sequence (`bench.rendered_sequence`: one demonstration of
`scenarios/pick_and_place_markers.yaml` filmed by its Drake camera) is
rendered once and kept in a pickle (`--frames`), with the station's tracker
settings, so that two source trees (`PYTHONPATH=<tree>`) track exactly the
same frames. Then:

- `--profile`: cProfile of one pass of `CompoundTracker.process` over the
  sequence (the top functions by their own time and by cumulative time);
- always: the median seconds of the tracker and of bare `cv2.aruco`
  detection (grey conversion and `detectMarkers`, the tracker's
  `DetectorParameters`) over `--repeats` interleaved passes, wall clock
  (as `bench` measures) and CPU time (`time.process_time`: less moved by
  other processes on a loaded machine, but it counts OpenCV's detection
  threads too);
- `--trees A B ...`: the timing above in one process per source tree,
  the trees taking turns for `--rounds` rounds (side by side under the
  same load); prints each tree's medians of tracker_fps,
  marker_detector_fps and tracker_over_detector (`bench`'s names);
- `--dump out.npz`: every frame's outputs (each marker's X_WM and
  X_WM_single, each compound's X_WS, covariance and measurement, each
  Kalman filter's state and covariance) for `--compare a.npz b.npz`, which
  prints the largest difference of each kind.

    PYTHONPATH=. python tools/profile_tracker.py --frames /tmp/seq.pkl \
        --profile --dump /tmp/new.npz
    python tools/profile_tracker.py --compare /tmp/old.npz /tmp/new.npz
    python tools/profile_tracker.py --frames /tmp/seq.pkl \
        --trees /path/to/main /path/to/branch --rounds 3
"""

import argparse
import cProfile
import json
import os
import pickle
import pstats
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def load_sequence(path):
    """(frames, tracker arguments) from `path`, rendered there first if it
    does not exist."""
    path = Path(path)
    if not path.exists():
        from drake_imitation.experiments.bench import rendered_sequence

        _, frames, capture = rendered_sequence()
        tracker = capture["tracker"]
        arguments = dict(
            zip(
                ("marker_set", "camera_matrix", "X_WC", "rate"),
                tracker._arguments,
                strict=True,
            )
        )
        arguments.update(tracker._settings)
        with path.open("wb") as f:
            pickle.dump((frames, arguments), f)
    with path.open("rb") as f:
        return pickle.load(f)


def outputs(state):
    """mapping key -> array of one frame's outputs of `state`."""
    out = {}
    for i, m in state.markers.items():
        out[f"marker{i}.X_WM"] = m.X_WM
        out[f"marker{i}.X_WM_single"] = m.X_WM_single
        out[f"marker{i}.used"] = np.array(float(m.used))
    for n, c in state.compounds.items():
        out[f"{n}.X_WS"] = c["X_WS"]
        if c["covariance"] is not None:
            out[f"{n}.covariance"] = c["covariance"]
        if c.get("measurement") is not None:
            _, z, R = c["measurement"]
            out[f"{n}.measurement"] = np.concatenate([z, R.ravel()])
    for n, f in state.filters.items():
        out[f"{n}.x"] = f.x
        out[f"{n}.P"] = f.P
    return out


def track(tracker, frames, record=None):
    """Seconds of one pass over `frames` from a fresh state; each frame's
    `outputs` appended to `record` (a dict) if given."""
    state = tracker.initial_state()
    seconds = 0.0
    for k, (t, pixels, _) in enumerate(frames):
        start = time.perf_counter()
        tracker.process(state, pixels, t)
        seconds += time.perf_counter() - start
        if record is not None:
            for key, value in outputs(state).items():
                record[f"{k:04d}/{key}"] = np.asarray(value, dtype=float)
    return seconds


def compare(a, b):
    """Prints the largest difference of each kind of output of two dumps
    (and the keys only one has)."""
    a, b = np.load(a), np.load(b)
    only = sorted(set(a.files) ^ set(b.files))
    worst = {}
    for key in sorted(set(a.files) & set(b.files)):
        kind = key.split("/", 1)[1]
        kind = kind.split(".", 1)[1] if kind.startswith("marker") else kind
        d = float(np.max(np.abs(a[key] - b[key]), initial=0.0))
        if d >= worst.get(kind, (-1.0, ""))[0]:
            worst[kind] = (d, key)
    for kind, (d, key) in sorted(worst.items()):
        print(f"{kind:28s} max |diff| {d:.3e}  ({key})")
    print(f"keys in one dump only: {len(only)} {only[:10]}")


def side_by_side(args):
    """`--trees`: each tree's process in turn, `--rounds` times; prints
    the medians over its rounds of `bench`'s three tracker figures."""
    n = len(load_sequence(args.frames)[0])  # rendered before any timing
    runs = {tree: [] for tree in args.trees}
    for _ in range(args.rounds):
        for tree in args.trees:
            command = [sys.executable, __file__, "--frames", args.frames]
            command += ["--repeats", str(args.repeats), "--json"]
            command += ["--regions"] if args.regions else []
            env = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()))
            out = subprocess.run(
                command, env=env, capture_output=True, text=True, check=True
            ).stdout
            runs[tree].append(json.loads(out.strip().splitlines()[-1]))
    for tree, results in runs.items():
        median = {
            k: statistics.median(r[k] for r in results) for k in results[0]
        }
        print(
            f"{tree}: tracker_fps {n / median['tracker_s']:.1f}, "
            f"marker_detector_fps {n / median['detector_s']:.1f}, "
            f"tracker_over_detector "
            f"{median['detector_s'] / median['tracker_s']:.3f}; in CPU "
            f"time (process_time): tracker {n / median['tracker_cpu_s']:.1f} "
            f"frames/s, detector {n / median['detector_cpu_s']:.1f}, ratio "
            f"{median['detector_cpu_s'] / median['tracker_cpu_s']:.3f} "
            f"(medians of {len(results)} rounds of {args.repeats} passes; "
            f"{n} frames)"
        )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--frames",
        default="/tmp/tracker_sequence.pkl",
        help="pickle of the rendered sequence (rendered there if missing)",
    )
    parser.add_argument(
        "--repeats", type=int, default=3, help="interleaved timing passes"
    )
    parser.add_argument(
        "--profile", action="store_true", help="cProfile one tracker pass"
    )
    parser.add_argument(
        "--regions",
        action="store_true",
        help="track with the regions of interest (RegionPolicy())",
    )
    parser.add_argument("--dump", help="write every frame's outputs (.npz)")
    parser.add_argument(
        "--compare", nargs=2, metavar="NPZ", help="compare two dumps"
    )
    parser.add_argument(
        "--trees",
        nargs="+",
        metavar="DIR",
        help="time each source tree in its own process, taking turns",
    )
    parser.add_argument(
        "--rounds", type=int, default=3, help="turns of --trees"
    )
    parser.add_argument(
        "--json", action="store_true", help="print the timing as JSON"
    )
    args = parser.parse_args(argv)
    if args.compare:
        compare(*args.compare)
        return 0
    if args.trees:
        side_by_side(args)
        return 0
    import cv2

    from drake_imitation.core.capture.dictionaries import get_dictionary
    from drake_imitation.core.capture.regions import RegionPolicy
    from drake_imitation.core.capture.tracking import CompoundTracker

    frames, arguments = load_sequence(args.frames)
    if args.regions:
        arguments["regions"] = RegionPolicy()
    tracker = CompoundTracker(**arguments)
    bare = cv2.aruco.ArucoDetector(
        get_dictionary(tracker.marker_set.dictionary),
        tracker.detector.parameters,
    )
    track(tracker, frames[:20])  # warm (numba, caches)
    if args.dump:
        record = {}
        track(tracker, frames, record)
        np.savez(args.dump, **record)
    if args.profile:
        profile = cProfile.Profile()
        profile.enable()
        track(tracker, frames)
        profile.disable()
        stats = pstats.Stats(profile)
        stats.sort_stats("tottime").print_stats(25)
        stats.sort_stats("cumulative").print_stats(40)

    def detect_all():
        start = time.perf_counter()
        for _, pixels, _ in frames:
            bare.detectMarkers(cv2.cvtColor(pixels, cv2.COLOR_RGBA2GRAY))
        return time.perf_counter() - start

    def cpu(function, *arguments):
        start = time.process_time()
        function(*arguments)
        return time.process_time() - start

    tracked, detected, tracked_cpu, detected_cpu = [], [], [], []
    for _ in range(args.repeats):
        tracked.append(track(tracker, frames))
        detected.append(detect_all())
        tracked_cpu.append(cpu(track, tracker, frames))
        detected_cpu.append(cpu(detect_all))
    n = len(frames)
    tracker_s, detector_s = (
        statistics.median(tracked),
        statistics.median(detected),
    )
    cpu_ratio = statistics.median(detected_cpu) / statistics.median(tracked_cpu)
    if args.json:
        print(
            json.dumps(
                {
                    "tracker_s": tracker_s,
                    "detector_s": detector_s,
                    "tracker_cpu_s": statistics.median(tracked_cpu),
                    "detector_cpu_s": statistics.median(detected_cpu),
                }
            )
        )
        return 0
    print(
        f"{n} frames: tracker {1e3 * tracker_s / n:.2f} ms/frame "
        f"({n / tracker_s:.1f} fps), detector {1e3 * detector_s / n:.2f} "
        f"ms/frame ({n / detector_s:.1f} fps), tracker_over_detector "
        f"{detector_s / tracker_s:.3f}; in CPU time {cpu_ratio:.3f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
