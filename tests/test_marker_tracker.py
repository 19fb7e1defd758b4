"""The MarkerTracker in isolation (its color_image input fixed to images
rendered by Drake), and the whole capture chain on a moving arm: marker
positions, compound poses and joint angles against ground truth."""

import time

import numpy as np
import pytest
from marker_scene import Q0, Scene
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import ImageRgba8U

from drake_imitation.core.capture.arm_model import (
    ArmLengths,
    ArmModel,
    forward_kinematics,
)
from drake_imitation.core.capture.compounds import rotation_angle
from drake_imitation.errors import ImitationError
from drake_imitation.station.marker_capture import arm_model_for
from drake_imitation.systems.camera import CameraConfig
from drake_imitation.systems.marker_tracker import MarkerTracker

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

ARM = ("upper_arm", "forearm", "hand")


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    return Scene(tmp_path_factory.mktemp("markers"))


def isolated_tracker(scene):
    tracker = MarkerTracker.from_camera(scene.marker_set, scene.camera)
    context = tracker.CreateDefaultContext()
    return tracker, context


def step(tracker, context, image, t):
    context.SetTime(t)
    tracker.get_input_port().FixValue(context, image)
    state = context.get_mutable_state()
    tracker.CalcForcedUnrestrictedUpdate(context, state)


def test_outputs_on_a_fixed_image(scene):
    image = scene.render(Q0)
    truth = scene.true_marker_poses()
    tracker, context = isolated_tracker(scene)
    step(tracker, context, image, 0.0)
    markers = tracker.GetOutputPort("marker_poses").Eval(context)
    compounds = tracker.GetOutputPort("compound_poses").Eval(context)
    filtered = tracker.GetOutputPort("filtered_positions").Eval(context)
    stats = tracker.GetOutputPort("tracking_stats").Eval(context)
    # One marker of each compound faces the camera at Q0 (the others are
    # turned away or occluded by the forearm).
    assert set(compounds) == {"upper_arm", "forearm", "hand", "cup", "target"}
    assert all(c.seen for c in compounds.values())
    assert len(markers) >= 5
    errors = [
        np.linalg.norm(m.X_WM[:3, 3] - truth[i][:3, 3])
        for i, m in markers.items()
    ]
    print("marker position errors (m):", np.round(errors, 4))
    assert np.sqrt(np.mean(np.square(errors))) < 0.01
    for m in markers.values():
        assert 0 < m.visibility <= 1
        assert m.covariance.shape == (6, 6)
    for name, c in compounds.items():
        body = scene.plant.GetBodyByName(scene.marker_set.bodies[name][1])
        X_true = scene.plant.EvalBodyPoseInWorld(
            scene.plant_context, body
        ).GetAsMatrix4()
        assert np.linalg.norm(c.X_WS[:3, 3] - X_true[:3, 3]) < 0.02, name
        assert rotation_angle(c.X_WS[:3, :3].T @ X_true[:3, :3]) < 0.1, name
        p, P = filtered[name]
        np.testing.assert_allclose(p, c.X_WS[:3, 3])  # first frame
        assert P.shape == (3, 3)
        assert c.frames == 1 and c.frames_lost == 0
    assert stats["frames"] == 1 and stats["frames_dropped"] == 0
    assert stats["unknown_markers"] == 0


def test_dropped_frame_and_hidden_compound_degrade_gracefully(scene):
    tracker, context = isolated_tracker(scene)
    image = scene.render(Q0)
    step(tracker, context, image, 0.0)
    step(tracker, context, ImageRgba8U(0, 0), 1 / 30)  # a dropped frame
    blank = ImageRgba8U(640, 480)
    blank.mutable_data[:] = 200
    for k in range(2, 32):  # everything hidden for a second
        step(tracker, context, blank, k / 30)
    compounds = tracker.GetOutputPort("compound_poses").Eval(context)
    stats = tracker.GetOutputPort("tracking_stats").Eval(context)
    assert stats["frames"] == 32 and stats["frames_dropped"] == 1
    for c in compounds.values():
        assert not c.seen and c.initialized
        assert np.isfinite(c.position).all()
        assert c.frames_lost == 31
        assert np.trace(c.position_covariance) > 1e-3
    step(tracker, context, image, 32 / 30)
    again = tracker.GetOutputPort("compound_poses").Eval(context)
    assert all(c.seen for c in again.values())


def test_stray_marker_is_counted(tmp_path):
    # A tracker that knows only the objects: the arm's markers are strays.
    scene = Scene(tmp_path)
    from drake_imitation.core.capture.rig import MarkerSet

    objects_only = MarkerSet(
        scene.marker_set.dictionary,
        {
            n: c
            for n, c in scene.marker_set.compounds.items()
            if n in ("cup", "target")
        },
        {
            n: b
            for n, b in scene.marker_set.bodies.items()
            if n in ("cup", "target")
        },
    )
    tracker = MarkerTracker.from_camera(objects_only, scene.camera)
    context = tracker.CreateDefaultContext()
    step(tracker, context, scene.render(Q0), 0.0)
    stats = tracker.GetOutputPort("tracking_stats").Eval(context)
    assert stats["unknown_markers"] >= 3
    assert set(tracker.GetOutputPort("marker_poses").Eval(context)) == {12, 13}


def test_periodic_update_in_a_simulator(scene):
    tracker, _ = isolated_tracker(scene)
    simulator = Simulator(tracker)
    context = simulator.get_mutable_context()
    tracker.get_input_port().FixValue(context, scene.render(Q0))
    simulator.AdvanceTo(0.5)
    stats = tracker.GetOutputPort("tracking_stats").Eval(context)
    # t = 0, 1/30, ..., 14/30: the update due at 0.5 s is the next step's.
    assert stats["frames"] == 15


def moving_arm(t):
    """A reach like the pick-and-place's: from Q0 towards the cup."""
    q1 = np.array([0.7, 0.35, 0.3, 1.2, 0.4, 0.2, 0.1])
    s = 0.5 - 0.5 * np.cos(np.pi * min(t / 1.5, 1.0))
    return (1 - s) * Q0 + s * q1


def test_capture_of_a_moving_arm(tmp_path):
    """Noise-free and with pixel noise (sigma 2) and 30 % dropped frames."""
    results = {}
    for label, config in (
        ("clean", CameraConfig()),
        ("noisy", CameraConfig(noise_sigma=2.0, drop_probability=0.3, seed=3)),
    ):
        scene = Scene(tmp_path / label, camera_config=config)
        tracker, context = isolated_tracker(scene)
        model = arm_model_for([0.0, 0.0, 1.12], calibration_frames=5)
        marker_err, q_err, ee_err, busy = [], [], [], 0.0
        for k in range(46):  # 1.5 s at 30 Hz
            t = k / 30
            q = moving_arm(t)
            image = scene.render(q, t)
            start = time.perf_counter()
            step(tracker, context, image, t)
            busy += time.perf_counter() - start
            truth = scene.true_marker_poses()
            for i, m in (
                tracker.GetOutputPort("marker_poses").Eval(context).items()
            ):
                marker_err.append(
                    np.linalg.norm(m.X_WM[:3, 3] - truth[i][:3, 3])
                )
            c = tracker.GetOutputPort("compound_poses").Eval(context)
            if not all(c[n].initialized for n in ARM):
                continue
            q_hat = model.joint_angles(
                c["forearm"].position,
                c["hand"].position,
                c["hand"].X_WS[:3, :3],
                c["upper_arm"].X_WS[:3, :3],
            )
            ee = model.end_effector(c["hand"].position, c["hand"].X_WS[:3, :3])
            X = forward_kinematics(q, [0.0, 0.0, 1.12], ArmLengths())
            if k >= 5:
                q_err.append(q_hat - q)
                ee_err.append(np.linalg.norm(ee - X["tool"][:3, 3]))
        stats = tracker.GetOutputPort("tracking_stats").Eval(context)
        results[label] = dict(
            marker_rmse=np.sqrt(np.mean(np.square(marker_err))),
            joint_rmse=np.sqrt(np.mean(np.square(q_err))),
            joint_rmse_each=np.sqrt(np.mean(np.square(q_err), axis=0)),
            ee_rmse=np.sqrt(np.mean(np.square(ee_err))),
            fps=46 / busy,
            dropped=stats["frames_dropped"],
            lengths=model.lengths,
        )
        print(label, results[label])
    clean = results["clean"]
    # Measured with the default 35 deg camera: markers 7.0 mm clean, 7.1 mm
    # noisy (each marker's position from its compound's joint fit; 10.6 mm
    # from each marker alone): the grazing table-top markers (cup, target)
    # err most; joints 0.012 and 0.015 rad.
    assert clean["marker_rmse"] < 0.01
    assert clean["joint_rmse"] < 0.05
    assert clean["ee_rmse"] < 0.02
    noisy = results["noisy"]
    assert noisy["dropped"] > 5
    assert noisy["marker_rmse"] < 0.01
    assert noisy["joint_rmse"] < 0.05
    assert isinstance(ArmModel, type)


def test_recorder_in_a_diagram_builds_a_demonstration(tmp_path):
    """add_marker_capture wired into a world; a static arm at Q0 filmed for
    0.8 s; the recorder's Demonstration and its accuracy against truth."""
    from marker_scene import CUP, TARGET, marker_set
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_imitation.station.marker_capture import add_marker_capture
    from drake_imitation.station.models import make_parser
    from drake_imitation.systems.camera import add_markers_to_plant

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = make_parser(plant)
    (arm,) = parser.AddModels(url="package://drake_imitation/human_arm.sdf")
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName("base", arm),
        RigidTransform([0.0, 0.0, 1.12]),
    )
    for url, name, p in (
        ("cup.sdf", "cup", CUP),
        ("target_pad.sdf", "target_pad", TARGET),
    ):
        (m,) = parser.AddModels(url=f"package://drake_imitation/{url}")
        plant.WeldFrames(
            plant.world_frame(),
            plant.GetFrameByName(name, m),
            RigidTransform(p),
        )
    plant.set_gravity_enabled(arm, False)  # it holds still at Q0
    markers = marker_set()
    mounts = add_markers_to_plant(plant, markers, tmp_path)
    plant.Finalize()
    plant.SetDefaultPositions(arm, Q0)
    capture = add_marker_capture(
        builder,
        plant,
        scene_graph,
        markers,
        mounts,
        arm_model_for([0.0, 0.0, 1.12], calibration_frames=2),
        ["cup", "target"],
        record_rate=5.0,
    )
    recorder = capture.recorder
    for port, value in (
        ("gripper_command", [0.0]),
        ("arm_positions", Q0),
        ("object_positions", np.concatenate([CUP, TARGET])),
    ):
        source = builder.AddSystem(ConstantVectorSource(np.asarray(value)))
        builder.Connect(source.get_output_port(), recorder.GetInputPort(port))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.81)
    context = simulator.get_context()
    demo = recorder.demonstration(context)
    assert demo.time.shape == (5,)  # 0, 0.2, ..., 0.8 (+ 0.1 ms)
    assert set(demo.objects) == {"cup", "target"}
    accuracy = recorder.accuracy(context)
    print(accuracy)
    assert accuracy["joint_angle_rmse_rad"] < 0.05
    assert accuracy["marker_position_rmse_m"] < 0.012
    assert accuracy["object_position_rmse_m"] < 0.015
    assert accuracy["frames"] == 25  # 0, 1/30, ..., 0.8
    assert all(v == 0 for v in accuracy["compound_lost_fraction"].values())
    # Smoothed over all frames by default; the causal estimates stay.
    assert accuracy["smoothed"] is True
    causal = recorder.accuracy(context, smooth=False)
    assert causal["smoothed"] is False
    assert causal["joint_angle_rmse_rad"] < 0.05
    online = recorder.demonstration(context, smooth=False)
    np.testing.assert_allclose(online.time, demo.time)
    assert np.abs(online.end_effector - demo.end_effector).max() < 0.01


def test_joint_chain_learns_the_forearm_and_steadies_the_hand(tmp_path):
    """With the arm's chain (`joints`), the tracker learns where the wrist
    sits on the forearm (0.27 m down its axis in models/human_arm.sdf) and
    the hand's tracked origin gets no worse, usually better, than from its
    markers alone (measured: the point to 0.3 mm; hand 2.3 mm RMS with the
    chain, 4.0 mm alone, default 35 deg camera)."""
    scene = Scene(tmp_path)
    chain = {"forearm": "upper_arm", "hand": "forearm"}
    trackers = {}
    for label, joints in (("alone", None), ("chain", chain)):
        tracker = MarkerTracker.from_camera(
            scene.marker_set, scene.camera, joints=joints
        )
        trackers[label] = (tracker, tracker.CreateDefaultContext())
    errors = {label: [] for label in trackers}
    body = scene.plant.GetBodyByName("hand")
    for k in range(40):
        t = k / 30
        image = scene.render(moving_arm(t), t)
        p_true = scene.plant.EvalBodyPoseInWorld(
            scene.plant_context, body
        ).translation()
        for label, (tracker, context) in trackers.items():
            step(tracker, context, image, t)
            c = tracker.GetOutputPort("compound_poses").Eval(context)
            if c["hand"].seen:
                errors[label].append(
                    np.linalg.norm(c["hand"].X_WS[:3, 3] - p_true)
                )
    tracker, context = trackers["chain"]
    state = context.get_abstract_state(0).get_value()
    point = np.median(np.array(state.joints["hand"]), axis=0)
    print("learned wrist point in the forearm frame:", point)
    np.testing.assert_allclose(point, [0.0, 0.0, -0.27], atol=0.005)
    rmse = {k: np.sqrt(np.mean(np.square(v))) for k, v in errors.items()}
    print("hand origin rmse:", rmse)
    assert rmse["chain"] <= rmse["alone"] + 1e-4
    with pytest.raises(ImitationError, match="not in the marker set"):
        MarkerTracker.from_camera(
            scene.marker_set, scene.camera, joints={"hand": "elbow"}
        )


def outputs(tracker, context):
    """The tracker's four outputs, as comparable numbers."""
    markers = tracker.GetOutputPort("marker_poses").Eval(context)
    compounds = tracker.GetOutputPort("compound_poses").Eval(context)
    filtered = tracker.GetOutputPort("filtered_positions").Eval(context)
    stats = tracker.GetOutputPort("tracking_stats").Eval(context)
    return (
        {i: (m.X_WM, m.X_WM_single, m.used) for i, m in markers.items()},
        {n: (c.X_WS, c.seen, c.marker_ids) for n, c in compounds.items()},
        filtered,
        {k: v for k, v in stats.items() if k != "processing_s"},
    )


@pytest.fixture(scope="module")
def moving_frames(scene):
    """2 s of the reaching arm at 30 Hz, rendered once."""
    return [
        (k / 30, scene.render(moving_arm(k / 30), k / 30)) for k in range(60)
    ]


def test_without_regions_the_outputs_are_the_whole_image_trackers(
    scene, moving_frames
):
    """The no-ROI mode is the tracker as it was: a `RegionPolicy` that
    searches every whole image gives exactly the default's outputs, frame
    by frame (the whole-image path is the one untouched)."""
    from drake_imitation.core.capture.regions import RegionPolicy

    default = MarkerTracker.from_camera(scene.marker_set, scene.camera)
    every = MarkerTracker.from_camera(
        scene.marker_set, scene.camera, regions=RegionPolicy(full_frame_every=1)
    )
    c_default, c_every = (t.CreateDefaultContext() for t in (default, every))
    for t, image in moving_frames[:20]:
        step(default, c_default, image, t)
        step(every, c_every, image, t)
        a, b = outputs(default, c_default), outputs(every, c_every)
        for i in a[0]:
            for x, y in zip(a[0][i], b[0][i], strict=True):
                np.testing.assert_array_equal(x, y)
        assert a[0].keys() == b[0].keys()
        for n in a[1]:
            np.testing.assert_array_equal(a[1][n][0], b[1][n][0])
            assert a[1][n][1:] == b[1][n][1:]
            np.testing.assert_array_equal(a[2][n][0], b[2][n][0])
            np.testing.assert_array_equal(a[2][n][1], b[2][n][1])
        extra = {"full_frames"}
        assert {k: v for k, v in b[3].items() if k not in extra} == a[3]
    assert b[3]["full_frames"] == 20


def test_regions_track_the_moving_arm_like_the_whole_image(
    scene, moving_frames
):
    """With regions of interest most frames are searched in the predicted
    regions only, and every compound's track stays where the whole-image
    tracker's is (the same markers found, corners alike)."""
    from drake_imitation.core.capture.regions import RegionPolicy

    default = MarkerTracker.from_camera(scene.marker_set, scene.camera)
    roi = MarkerTracker.from_camera(
        scene.marker_set, scene.camera, regions=RegionPolicy()
    )
    c_default, c_roi = (t.CreateDefaultContext() for t in (default, roi))
    worst = 0.0
    for t, image in moving_frames:
        step(default, c_default, image, t)
        step(roi, c_roi, image, t)
        a, b = outputs(default, c_default), outputs(roi, c_roi)
        for n in a[1]:
            assert a[1][n][1:] == b[1][n][1:], (t, n)
            worst = max(worst, np.linalg.norm(a[2][n][0] - b[2][n][0]))
    stats = b[3]
    print("worst filtered position difference (m):", worst, stats)
    assert worst < 1e-4
    assert stats["full_frames"] <= 10  # the first, then every 30th or lost
    assert stats["region_pixels"] < 0.6 * 640 * 480 * (
        60 - stats["full_frames"]
    )


def test_region_settings_are_checked(scene):
    with pytest.raises(ImitationError, match="second_pass_scale"):
        MarkerTracker.from_camera(
            scene.marker_set, scene.camera, second_pass_scale=0.0
        )
    with pytest.raises(ImitationError, match="not one of OpenCV"):
        MarkerTracker.from_camera(
            scene.marker_set,
            scene.camera,
            detector_parameters={"adaptiveThreshWinSize": 5},
        )
