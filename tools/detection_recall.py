"""Marker recall and wrong ids on frames degraded like a webcam's.

The frames are one demonstration of `scenarios/pick_and_place_markers.yaml`
rendered by its Drake camera (`bench.rendered_sequence`), each degraded in
turn as `degradation.WEBCAM_DEGRADATIONS` says (low light, noise, motion
blur, JPEG 50, all together, all together at 0.6 scale: markers 15-40 px
wide). The markers a detector should find in a frame are those the default
detector finds, at their true place, in the undegraded render (the rest
are hidden or edge-on). Printed, per degradation: the expected markers'
widths (pixels), and for each detector the recall (expected markers found
at their true place) and wrong ids (detections where their marker is not):

- default: `MarkerDetector` with the house's `DetectorParameters`;
- webcam: with `markers.WEBCAM_PARAMETERS`;
- webcam + 2nd pass: the tracker (`CompoundTracker`, webcam parameters)
  run over the degraded sequence with a second, 2x upscaled pass on the
  predicted region of each compound none of whose markers it found.

    PYTHONPATH=. python tools/detection_recall.py [--frames N] [--every K]
"""

import argparse

import numpy as np

from drake_imitation.core.capture.degradation import (
    WEBCAM_DEGRADATIONS,
    degrade,
    scale_camera_matrix,
    scale_points,
    score_detections,
    true_marker_corners,
)
from drake_imitation.core.capture.markers import (
    WEBCAM_PARAMETERS,
    MarkerDetector,
)
from drake_imitation.experiments.bench import rendered_sequence


def measure(frames, tracker, degradations, *, seed=0, log=print):
    """The table's rows: per degradation, (name, widths, expected, and per
    detector (found, wrong))."""
    marker_set = tracker.marker_set
    K, X_WC = tracker.camera_matrix, tracker.X_WC
    lengths = marker_set.lengths
    default = MarkerDetector(marker_set.dictionary)
    webcam = MarkerDetector(marker_set.dictionary, parameters=WEBCAM_PARAMETERS)
    truths, expected = [], []
    for _, pixels, poses in frames:
        corners = true_marker_corners(poses, X_WC, K, lengths)
        ids, found, _ = default.detect_corners(pixels)
        right, _ = score_detections(ids, found, corners, set(corners))
        truths.append(corners)
        expected.append(right)
    rows = []
    for g in degradations:
        rng = np.random.default_rng(seed)
        images = [degrade(pixels, g, rng) for _, pixels, _ in frames]
        scaled = [
            {i: scale_points(c, g.scale) for i, c in corners.items()}
            for corners in truths
        ]
        widths = [
            np.linalg.norm(np.roll(c, -1, axis=0) - c, axis=1).mean()
            for corners, ids in zip(scaled, expected, strict=True)
            for i, c in corners.items()
            if i in ids
        ]
        counts = {}
        for name, detector in (("default", default), ("webcam", webcam)):
            found = wrong = 0
            for image, corners, ids in zip(
                images, scaled, expected, strict=True
            ):
                got, c, _ = detector.detect_corners(image)
                right, bad = score_detections(got, c, corners, ids)
                found, wrong = found + len(right), wrong + len(bad)
            counts[name] = (found, wrong)
        tracking = tracker.with_settings(
            camera_matrix=scale_camera_matrix(K, g.scale),
            detector_parameters=WEBCAM_PARAMETERS,
            second_pass_scale=2.0,
        )
        state = tracking.initial_state()
        found = wrong = 0
        for (t, _, _), image, corners, ids in zip(
            frames, images, scaled, expected, strict=True
        ):
            tracking.process(state, image, t)
            got = [d.id for d in state.detections]
            c = np.array([d.corners for d in state.detections]).reshape(
                -1, 4, 2
            )
            right, bad = score_detections(got, c, corners, ids)
            found, wrong = found + len(right), wrong + len(bad)
        counts["webcam + 2nd pass"] = (found, wrong)
        row = (
            g.name,
            (min(widths), max(widths)) if widths else (np.nan, np.nan),
            sum(len(ids) for ids in expected),
            counts,
        )
        rows.append(row)
        if log is not None:
            log(format_row(row))
    return rows


def format_row(row):
    name, (low, high), expected, counts = row
    cells = [name, f"{low:.0f}-{high:.0f}", str(expected)]
    for found, wrong in counts.values():
        cells.append(f"{found / max(1, expected):.3f} / {wrong}")
    return " | ".join(cells)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--frames", type=int, default=0, help="first N frames only (0: all)"
    )
    parser.add_argument(
        "--every", type=int, default=1, help="every K-th frame (1: all)"
    )
    parser.add_argument("--seed", type=int, default=0, help="noise seed")
    args = parser.parse_args(argv)
    _, frames, capture = rendered_sequence()
    frames = frames[: args.frames or None : args.every]
    print(f"{len(frames)} frames of 640x480")
    header = ["degradation", "marker px", "expected"] + [
        f"{n} recall / wrong"
        for n in ("default", "webcam", "webcam + 2nd pass")
    ]
    print(" | ".join(header))
    print(" | ".join("---" for _ in header))
    measure(frames, capture["tracker"], WEBCAM_DEGRADATIONS, seed=args.seed)


if __name__ == "__main__":
    main()
