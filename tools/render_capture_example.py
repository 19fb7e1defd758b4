"""Renders the shipped capture example, scenarios/capture/, from scratch.

    python tools/render_capture_example.py            # into scenarios/capture
    python tools/render_capture_example.py --out DIR  # elsewhere

Our simulated person (scenarios/pick_and_place_markers.yaml's arm, cup,
target and camera) wears the rig of scenarios/capture/rig.yaml and does
the pick-and-place `--demos` times, resting `--rest` s at the start
posture before each and after the last; the objects are moved to the next
demonstration's places while the person rests (a cut). Drake's camera
(RgbdSensor, RenderEngineVtk, 640x480, 30 Hz) renders every frame as the
mean of 3 renders over a 1/75 s exposure (motion blur), adds Gaussian
pixel noise, and `cv2.VideoWriter` encodes it (mp4v). Written:

- demo.mp4, demo.mp4.timestamps.csv (every frame's time; the `--drop`
  fraction of the frames is left out: lost frames);
- camera.yaml (the rendered images' intrinsics, OpenCV FileStorage);
- grasps.csv (the true grasp and release times, as an annotator would
  note them, to 0.1 s);
- ground_truth/demo_NNN.npz: the simulated truth of each demonstration
  (`Demonstration`, 30 Hz, its time axis the video's clock).

rig.yaml is not written: the rendered markers are checked against it.
Everything is seeded (`--seed`); a run takes a few minutes.
"""

import argparse
import csv
import shutil
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pydrake.systems.analysis import Simulator  # noqa: E402

from drake_imitation.core.capture.camera_file import (  # noqa: E402
    CameraCalibration,
    save_camera,
)
from drake_imitation.core.capture.rig import write_marker_mesh  # noqa: E402
from drake_imitation.core.capture.rig_file import load_rig  # noqa: E402
from drake_imitation.core.demonstration import Demonstration  # noqa: E402
from drake_imitation.core.tasks.inverse_kinematics import (  # noqa: E402
    solve_path,
)
from drake_imitation.experiments.recording import (  # noqa: E402
    _plan_pick_and_place,
)
from drake_imitation.station.loading import load_scenario  # noqa: E402
from drake_imitation.station.models import (  # noqa: E402
    initial_positions,
    make_arm_kinematics,
)
from drake_imitation.station.station import build_station  # noqa: E402
from drake_imitation.station.wiring import with_person  # noqa: E402
from drake_imitation.systems.person import (  # noqa: E402
    SimulatedDemonstrator,
)

BASE = ROOT / "scenarios" / "pick_and_place_markers.yaml"
RIG = ROOT / "scenarios" / "capture" / "rig.yaml"
#: Sub-renders per frame and the exposure they span (s).
SUBFRAMES = 3
EXPOSURE_S = 1.0 / 75.0
#: Hold at the end of each demonstration's motion (s), as the recorder's.
SETTLE_S = 0.4


def world_marker_sdf(folder, rig):
    """An SDF model holding the rig's world markers as textured plates,
    welded to the world at their rig poses; returns its path."""
    links = []
    for i in rig.world.ids:
        obj = write_marker_mesh(
            folder, rig.marker_set.dictionary, i, rig.world.lengths[i]
        )
        X = np.asarray(rig.world.X_SM[i])
        rpy = _rpy(X[:3, :3])
        pose = " ".join(f"{v:.6f}" for v in (*X[:3, 3], *rpy))
        links.append(
            f'<visual name="marker_{i}"><pose>{pose}</pose><geometry>'
            f"<mesh><uri>{obj.name}</uri></mesh></geometry></visual>"
        )
    sdf = folder / "world_markers.sdf"
    sdf.write_text(
        '<?xml version="1.0"?><sdf version="1.9"><model name="world_markers">'
        '<link name="world_markers">' + "".join(links) + "</link></model></sdf>"
    )
    return sdf


def _rpy(R):
    from pydrake.math import RollPitchYaw, RotationMatrix

    return RollPitchYaw(RotationMatrix(R)).vector()


def render_scenario(folder, rig):
    """The base scenario with the world markers added (a directive)."""
    data = yaml.safe_load(BASE.read_text())
    sdf = world_marker_sdf(folder, rig)
    data["directives"] += [
        {
            "add_model": {
                "name": "world_markers",
                "file": "file://" + str(sdf),
            }
        },
        {
            "add_weld": {
                "parent": "world",
                "child": "world_markers::world_markers",
            }
        },
    ]
    path = folder / "render.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_scenario(path)


def check_rig(tracker_set, rig):
    """The rendered markers must be the rig file's."""
    for name, compound in rig.marker_set.compounds.items():
        rendered = tracker_set.compounds[name]
        assert rendered.ids == compound.ids, (name, rendered.ids)
        for i in compound.ids:
            assert np.allclose(rendered.X_SM[i], compound.X_SM[i], atol=1e-6), (
                name,
                i,
            )
            assert abs(rendered.lengths[i] - compound.lengths[i]) < 1e-9


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", default=str(ROOT / "scenarios" / "capture"), help="folder"
    )
    parser.add_argument("--demos", type=int, default=4, help="how many")
    parser.add_argument("--seed", type=int, default=1, help="demos' seed")
    parser.add_argument("--rest", type=float, default=1.0, help="rest, s")
    parser.add_argument(
        "--noise", type=float, default=2.0, help="pixel noise, grey levels"
    )
    parser.add_argument(
        "--drop", type=float, default=0.05, help="fraction of lost frames"
    )
    args = parser.parse_args(argv)
    out = Path(args.out)
    rig = load_rig(RIG)
    tmp = Path(tempfile.mkdtemp(prefix="render_capture_"))
    try:
        render(args, out, rig, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def render(args, out, rig, tmp):
    scenario = render_scenario(tmp, rig)
    scenario.capture.cache_dir = str(tmp / "markers")
    config = scenario.demonstration
    config.seed = args.seed
    arm = scenario.demonstrator
    rate = scenario.capture.camera.rate
    rng = np.random.default_rng(config.seed)
    noise_rng = np.random.default_rng([args.seed, 7])
    kinematics = make_arm_kinematics(arm, "demonstrator")
    q_home = initial_positions(arm, kinematics.num_positions, "demonstrator")
    home, rest = kinematics.position(q_home), kinematics.rotation(q_home)
    camera = scenario.capture.camera
    size = (camera.width, camera.height)
    video_tmp = tmp / "demo.mp4"
    writer = cv2.VideoWriter(
        str(video_tmp), cv2.VideoWriter_fourcc(*"mp4v"), rate, size
    )
    assert writer.isOpened()
    truths, frame, K = [], 0, None
    for k in range(args.demos):
        placements, motion, _ = _plan_pick_and_place(rng, scenario, home, rest)
        joints = solve_path(
            kinematics,
            motion.hand,
            q_home,
            posture=q_home,
            orientations=motion.orientation,
            free_roll=motion.free_roll,
        )
        last = k == args.demos - 1
        lead = args.rest
        t = np.concatenate([[0.0], motion.time + lead])
        q = np.vstack([joints[:1], joints])
        g = np.concatenate([motion.gripper[:1], motion.gripper])
        end = t[-1] + SETTLE_S + (args.rest if last else 0.0)
        station = build_station(
            scenario,
            arm,
            placements,
            field="demonstrator",
            record_rate=rate,
            capture=scenario.capture,
            capture_seed_offset=k,
        )
        check_rig(station.marker_capture.tracker.tracking._set, rig)
        K = station.marker_capture.camera.camera_matrix
        world = with_person(station, SimulatedDemonstrator(t, q, g))
        simulator = Simulator(world.diagram)
        simulator.Initialize()
        context = simulator.get_mutable_context()
        port = station.diagram.GetOutputPort("camera.rgb_image")
        n = int(np.floor(end * rate))
        offset = frame - 1  # video frame = offset + j for sim time j / rate
        for j in range(1, n + 1):
            centre = j / rate
            acc = np.zeros((size[1], size[0], 3))
            for s in range(SUBFRAMES):
                ts = centre + EXPOSURE_S * (s / (SUBFRAMES - 1) - 0.5)
                station.advance(simulator, ts)
                image = port.Eval(station.diagram.GetMyContextFromRoot(context))
                acc += np.asarray(image.data)[:, :, :3]
            rgb = acc / SUBFRAMES + noise_rng.normal(0, args.noise, acc.shape)
            rgb = np.clip(rgb + 0.5, 0, 255).astype(np.uint8)
            writer.write(np.ascontiguousarray(rgb[:, :, ::-1]))
            frame += 1
        truth = station.recorder.demonstration(context)
        shift = offset / rate
        keep = truth.time <= n / rate + 1e-9
        truths.append(
            Demonstration(
                time=truth.time[keep] + shift,
                end_effector=truth.end_effector[keep],
                objects={m: v[keep] for m, v in truth.objects.items()},
                joints=truth.joints[keep],
                gripper=truth.gripper[keep],
                orientation=truth.orientation[keep],
                object_orientations={
                    m: v[keep] for m, v in truth.object_orientations.items()
                },
            )
        )
        print(
            f"demonstration {k}: video {shift:.2f}-{(offset + n) / rate:.2f}"
            f" s, {n} frames",
            file=sys.stderr,
        )
    writer.release()
    out.mkdir(parents=True, exist_ok=True)
    (out / "ground_truth").mkdir(exist_ok=True)
    shutil.copyfile(video_tmp, out / "demo.mp4")
    drop_rng = np.random.default_rng([args.seed, 11])
    lost = drop_rng.random(frame) < args.drop
    lost[0] = lost[-1] = False
    with open(out / "demo.mp4.timestamps.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["frame", "time_s"])
        for i in range(frame):
            if not lost[i]:
                w.writerow([i, f"{i / rate:.6f}"])
    save_camera(
        out / "camera.yaml",
        CameraCalibration(size[0], size[1], np.asarray(K), np.zeros(5)),
    )
    with open(out / "grasps.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["time_s", "event"])
        for truth in truths:
            closed = truth.gripper >= 0.5
            for i in np.flatnonzero(np.diff(closed.astype(int))):
                event = "grasp" if closed[i + 1] else "release"
                w.writerow([f"{truth.time[i + 1]:.1f}", event])
    for k, truth in enumerate(truths):
        truth.save(out / "ground_truth" / f"demo_{k:03d}.npz")
    size_mb = (out / "demo.mp4").stat().st_size / 1e6
    print(
        f"{out}: {frame} frames ({int(lost.sum())} lost), {size_mb:.1f} MB",
        file=sys.stderr,
    )


if __name__ == "__main__":
    main()
