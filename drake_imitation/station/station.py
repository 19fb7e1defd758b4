"""The simulated world as one Drake Diagram with named ports, built from a
scenario.

Plant (discrete, with contact) + SceneGraph + the static scene from model
directives + one arm under joint-level position control + the related
objects + the grasp latch and its welds + the obstacle-constraint source +
the recorders and the clearance monitor, the marker capture when filmed,
and Meshcat when asked. No commander: the station exports its ports, and
`wiring` connects the relation controller, the plan follower or the
simulated person to them (manipulation's `MakeHardwareStation` and
Drake's hardware_sim work the same way). The arm's kinematics come from a
separate controller plant holding only the arm, the usual Drake pattern.

A station is simulated with `Station.advance`, which keeps the plant's
grasp welds in line with the grasp latch (`grasp.GraspLatch.apply`).
"""

import dataclasses

import numpy as np
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    PdControllerGains,
)
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain

from drake_imitation.errors import ScenarioError
from drake_imitation.station.models import (
    add_arm,
    add_board,
    add_directives,
    add_object_model,
    add_obstacle,
    add_sponge,
    end_effector_frame,
    initial_positions,
    make_arm_kinematics,
    single_body,
)
from drake_imitation.station.srdf import disabled_pairs, filter_pairs
from drake_imitation.systems.body_positions import (
    add_object_positions,
    add_object_quaternions,
)
from drake_imitation.systems.clearance import ClearanceMonitor
from drake_imitation.systems.contact_monitor import ContactMonitor
from drake_imitation.systems.grasp import (
    GraspLatch,
    add_grasp_welds,
    advance_with_grip,
)
from drake_imitation.systems.obstacle_source import ObstacleConstraintSource
from drake_imitation.systems.plant_kinematics import PlantKinematics
from drake_imitation.systems.recorder import (
    DemonstrationRecorder,
    FramePoseRecorder,
)


@dataclasses.dataclass
class Station:
    """A built world and the handles a run needs.

    Attributes:
        diagram: The Diagram.
        plant: Its MultibodyPlant.
        scene_graph: Its SceneGraph.
        arm: The arm's model instance.
        kinematics: `PlantKinematics` of the arm's end effector.
        object_names: Relation names, in `object_positions` order.
        object_bodies: Body of each object, same order.
        arm_name: The arm's name in the port names (`field`).
        grasp: The `GraspLatch` (with the plant's grasp welds).
        recorder: The `DemonstrationRecorder`.
        poses: The `FramePoseRecorder` of the end effector (frame
            "end_effector") and the objects (by name), at the recorder's
            rate.
        obstacle_source: The `ObstacleConstraintSource`.
        clearance: The `ClearanceMonitor`.
        contacts: The `ContactMonitor` (the arm against the static scene
            and itself).
        visualizer: MeshcatVisualizer or None.
        marker_capture: The `marker_capture.MarkerCapture` (camera,
            tracker, `MarkerRecorder`) of a world filmed for marker
            capture, or None.
    """

    diagram: object
    plant: object
    scene_graph: object
    arm: object
    kinematics: PlantKinematics
    object_names: list
    object_bodies: list
    arm_name: str
    grasp: GraspLatch
    recorder: DemonstrationRecorder
    poses: FramePoseRecorder
    obstacle_source: ObstacleConstraintSource
    clearance: ClearanceMonitor
    contacts: ContactMonitor
    visualizer: object = None
    marker_capture: object = None

    def advance(self, simulator, t, on_time=None):
        """`simulator.AdvanceTo(t)` of a diagram holding this station, in
        steps of the grasp latch's update period, with the plant's grasp
        welds brought in line with the latch (`GraspLatch.apply`) before
        each step: the one way to simulate a station, or a grasp would
        never hold (and a new Context's welds start active). `on_time`
        is called with the simulated time after each step (progress)."""
        advance_with_grip(simulator, self.grasp, t, on_time)


def object_marker_compounds(capture, object_names, first_id=12):
    """The objects' marker compounds of a `scenario.CaptureConfig`.

    Each object gets ids from `first_id` on, in `object_names` order: its
    top marker (if any), then the 4 markers of its cuff (if any), all in
    one compound named after the object, fixed to the object's body (so
    the tracked position is the body origin, the point the reproduction
    reads from the plant).

    Returns:
        (mapping name -> `MarkerCompound`, next free id).
    """
    from drake_imitation.core.capture.compounds import (
        MarkerCompound,
        cuff_compound,
        transform,
    )
    from drake_imitation.core.capture.rig import PLATE_THICKNESS

    compounds, next_id = {}, first_id
    for name in object_names:
        config = capture.objects[name]
        X_SM, lengths = {}, {}
        if config.top_length > 0:
            X_SM[next_id] = transform(
                p=[0.0, 0.0, config.top_height + 0.5 * PLATE_THICKNESS]
            )
            lengths[next_id] = float(config.top_length)
            next_id += 1
        if config.cuff_length > 0:
            cuff = cuff_compound(
                name,
                range(next_id, next_id + 4),
                half_width=config.cuff_half_width,
                axial_offset=config.cuff_height,
                axis_direction=+1.0,
                marker_length=config.cuff_length,
            )
            X_SM.update(cuff.X_SM)
            lengths.update(cuff.lengths)
            next_id += 4
        compounds[name] = MarkerCompound(name, X_SM, lengths)
    return compounds, next_id


def _marker_set(plant, arm, capture, objects, bodies):
    """The `MarkerSet` of the demonstrator (3 cuffs) and the objects."""
    from drake_imitation.core.capture.rig import MarkerSet, arm_compounds

    compounds, owners = arm_compounds(plant.GetModelInstanceName(arm))
    names = [o.name for o in objects]
    extra, _ = object_marker_compounds(capture, names)
    for name, body in zip(names, bodies, strict=True):
        compounds[name] = extra[name]
        owners[name] = (
            plant.GetModelInstanceName(body.model_instance()),
            body.name(),
        )
    return MarkerSet(capture.dictionary, compounds, owners)


def camera_config(capture, seed_offset=0):
    """The `systems.camera.CameraConfig` of a `scenario.CaptureConfig`."""
    from drake_imitation.systems.camera import CameraConfig

    c = capture.camera
    return CameraConfig(
        position=tuple(c.position),
        target=tuple(c.target),
        up=tuple(c.up),
        width=c.width,
        height=c.height,
        fov_y=float(np.radians(c.fov_y_deg)),
        rate=c.rate,
        noise_sigma=c.noise_sigma,
        blur_sigma=c.blur_sigma,
        drop_probability=c.drop_probability,
        seed=c.seed + seed_offset,
    )


def build_station(
    scenario,
    arm_config,
    placements,
    *,
    field,
    record_rate,
    meshcat=None,
    meshcat_prefix="visualizer",
    obstacles=(),
    obstacle_constraints=True,
    board=None,
    capture=None,
    capture_seed_offset=0,
    grasp_period=GraspLatch.DEFAULT_UPDATE_PERIOD,
):
    """Builds the world for one demonstration or one reproduction, as one
    Diagram with named ports and no controller (manipulation's
    `MakeHardwareStation` pattern): `station.wiring` connects a commander
    to it, and a test can drive it with `FixValue` on its inputs.

    Ports (`<arm>` is `field`, "imitator" or "demonstrator"):

    - inputs: `<arm>.desired_state` ([q, v] for the arm's PD position
      control), `gripper_command` (1: closed).
    - outputs: `<arm>.state` ([q, v]), `<arm>.positions` (q),
      `object_positions` (3n, in `object_names` order),
      `object_quaternions` (4n, their rotations (w, x, y, z)),
      `held_objects` (n, 1.0 where held), `obstacle_constraints` (the whole-body
      `ClearanceConstraints`), `body_poses`, `query_object`, and with
      marker capture `camera.rgb_image`.

    Args:
        scenario: The `Scenario` (static scene, objects, grasp, time step).
        arm_config: The `ArmConfig` of the arm acting in this world.
        placements: mapping object name -> (3,) position of its body origin.
        field: Scenario field of the arm: the arm's name in the port
            names, and in error messages.
        record_rate: Hz of the `DemonstrationRecorder`.
        meshcat: A Meshcat to visualise in, or None.
        meshcat_prefix: The visualizer's path in the Meshcat scene (under
            /drake), so several worlds can share one scene.
        obstacles: `scenario.ObstacleConfig`s in this world.
        obstacle_constraints: Whether the robot sees the obstacles (else
            they are only in the world, and measured).
        board: A `whiteboard.Board` to add (and a sponge on the arm), or
            None.
        capture: A `scenario.CaptureConfig` to film this world with
            (markers on the arm and the objects, a camera, the
            `MarkerTracker` and a `MarkerRecorder` sampling at
            `record_rate`, beside the ground-truth recorder), or None.
        capture_seed_offset: Added to the camera's seed (one per
            demonstration).
        grasp_period: Seconds between the `GraspLatch`'s evaluations of
            the grasp rule, and between `Station.advance`'s steps (the
            reproduction's: its controller's period, the rate its gripper
            command changes at).

    Returns:
        A `Station`.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=scenario.time_step,
            discrete_contact_approximation="sap",
        ),
        builder,
    )
    scene = add_scene(
        plant,
        scenario,
        arm_config,
        placements,
        field=field,
        obstacles=obstacles,
        board=board,
    )
    arm, tool, bodies = scene.arm, scene.tool, scene.object_bodies
    graspable = [obj.free for obj in scenario.objects]
    obstacle_geometries, wiping = scene.obstacle_geometries, scene.wiping
    plant.set_gravity_enabled(arm, False)  # ideal gravity compensation
    for i in plant.GetJointActuatorIndices():  # (a fixed joint's removed)
        actuator = plant.get_mutable_joint_actuator(i)
        if actuator.model_instance() == arm:
            actuator.set_controller_gains(
                PdControllerGains(p=arm_config.kp, d=arm_config.kd)
            )
    welds = add_grasp_welds(
        plant, tool.body(), list(zip(bodies, graspable, strict=True))
    )
    marker_set = mounts = None
    if capture is not None:
        from drake_imitation.systems.camera import add_markers_to_plant

        marker_set = _marker_set(plant, arm, capture, scenario.objects, bodies)
        mounts = add_markers_to_plant(
            plant, marker_set, capture.cache_dir or None
        )
    plant.Finalize()
    m = plant.num_positions(arm)
    if plant.num_actuated_dofs(arm) != m:  # a joint of several dofs
        raise ScenarioError(
            f"{field}.file: every joint of the arm must be a one-dof joint "
            f"under position control; {m - plant.num_actuated_dofs(arm)} "
            f"positions have no actuator"
        )
    plant.SetDefaultPositions(arm, initial_positions(arm_config, m, field))
    if arm_config.srdf:  # the pairs the robot description disables
        pairs = disabled_pairs(arm_config.srdf, f"{field}.srdf")
        filter_pairs(plant, scene_graph, arm, pairs, f"{field}.srdf")
    _exclude_arm_object_collisions(plant, scene_graph, arm, bodies, graspable)
    if wiping is not None:
        # The sponge's contact with the board is geometric (whiteboard.py):
        # no contact forces between the board and the sponge or its body.
        board_geometry, sponge = wiping
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(
                GeometrySet([board_geometry]),
                GeometrySet(
                    [sponge, *plant.GetCollisionGeometriesForBody(tool.body())]
                ),
            )
        )
    arm_bodies = [plant.get_body(b) for b in plant.GetBodyIndices(arm)]
    _check_base_clear(
        plant,
        scene_graph,
        arm_config,
        arm_bodies[0],
        obstacles,
        obstacle_geometries,
    )

    kinematics = make_arm_kinematics(arm_config, field)
    names = [o.name for o in scenario.objects]
    grasp = builder.AddNamedSystem(
        "grasp",
        GraspLatch(
            tool.body().index(),
            tool.GetFixedPoseInBodyFrame(),
            [(b.index(), g) for b, g in zip(bodies, graspable, strict=True)],
            scenario.grasp,
            update_period=grasp_period,
            welds=welds,
        ),
    )
    object_positions = add_object_positions(
        builder, plant, bodies, [placements[n] for n in names]
    )
    # Objects are placed (welded or at the start) without rotation.
    object_quaternions = add_object_quaternions(
        builder, plant, bodies, [[1.0, 0.0, 0.0, 0.0]] * len(bodies)
    )
    demux = builder.AddNamedSystem("arm_state", Demultiplexer([m, m]))
    obstacle_source = builder.AddNamedSystem(
        "obstacle_constraints",
        ObstacleConstraintSource(
            plant,
            arm_bodies,
            tool.body(),
            bodies,
            list(zip(obstacle_geometries, obstacles, strict=True))
            if obstacle_constraints
            else [],
        ),
    )
    carried = [b for b, free in zip(bodies, graspable, strict=True) if free]
    clearance = builder.AddNamedSystem(
        "clearance",
        ClearanceMonitor(
            plant, arm_bodies + carried, obstacle_geometries, rate=record_rate
        ),
    )
    contacts = builder.AddNamedSystem(
        "contacts", ContactMonitor(plant, arm, rate=record_rate)
    )
    for system in (obstacle_source, clearance, contacts):
        builder.Connect(
            scene_graph.get_query_output_port(),
            system.GetInputPort("geometry_query"),
        )
    recorder = builder.AddNamedSystem(
        "recorder", DemonstrationRecorder(kinematics, names, record_rate)
    )
    poses = builder.AddNamedSystem(
        "frame_poses",
        FramePoseRecorder(
            [
                (
                    "end_effector",
                    tool.body().index(),
                    tool.GetFixedPoseInBodyFrame(),
                )
            ]
            + [
                (n, b.index(), RigidTransform())
                for n, b in zip(names, bodies, strict=True)
            ],
            len(names),
            record_rate,
        ),
    )

    filmed = None
    if capture is not None:
        from drake_imitation.station.marker_capture import (
            add_marker_capture,
            arm_model_for,
        )

        filmed = add_marker_capture(
            builder,
            plant,
            scene_graph,
            marker_set,
            mounts,
            arm_model_for(
                arm_config.base_position,
                arm_config.base_rpy_deg,
                hand_length=capture.hand_length,
                calibration_frames=capture.calibration_frames,
            ),
            names,
            camera_config=camera_config(capture, capture_seed_offset),
            record_rate=record_rate,
            truth_kinematics=kinematics,
            static_compounds=[o.name for o in scenario.objects if not o.free],
        )

    connect = builder.Connect
    connect(plant.get_state_output_port(arm), demux.get_input_port())
    connect(
        plant.get_body_poses_output_port(), grasp.GetInputPort("body_poses")
    )
    connect(
        plant.get_body_poses_output_port(), poses.GetInputPort("body_poses")
    )
    for port in (
        obstacle_source.GetInputPort("held_objects"),
        poses.GetInputPort("held_objects"),
    ):
        connect(grasp.GetOutputPort("held_objects"), port)
    recorders = [recorder] + ([filmed.recorder] if filmed else [])
    for system in recorders:  # the ground truth of both
        connect(demux.get_output_port(0), system.GetInputPort("arm_positions"))
        connect(object_positions, system.GetInputPort("object_positions"))
    connect(object_quaternions, recorder.GetInputPort("object_quaternions"))
    builder.ExportInput(
        _desired_state_in_position_order(builder, plant, arm),
        f"{field}.desired_state",
    )
    builder.ExportInput(
        grasp.GetInputPort("gripper_command"), "gripper_command"
    )
    for system in recorders:
        builder.ConnectInput(
            "gripper_command", system.GetInputPort("gripper_command")
        )
    for port, name in (
        (plant.get_state_output_port(arm), f"{field}.state"),
        (demux.get_output_port(0), f"{field}.positions"),
        (object_positions, "object_positions"),
        (object_quaternions, "object_quaternions"),
        (grasp.GetOutputPort("held_objects"), "held_objects"),
        (
            obstacle_source.GetOutputPort("obstacle_constraints"),
            "obstacle_constraints",
        ),
        (plant.get_body_poses_output_port(), "body_poses"),
        (scene_graph.get_query_output_port(), "query_object"),
    ):
        builder.ExportOutput(port, name)
    if filmed is not None:
        builder.ExportOutput(filmed.camera.image_output, "camera.rgb_image")

    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            scene_graph,
            meshcat,
            MeshcatVisualizerParams(prefix=meshcat_prefix),
        )
    diagram = builder.Build()
    diagram.set_name("drake_imitation_station")
    return Station(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        arm=arm,
        kinematics=kinematics,
        arm_name=field,
        object_names=names,
        object_bodies=bodies,
        grasp=grasp,
        recorder=recorder,
        poses=poses,
        obstacle_source=obstacle_source,
        clearance=clearance,
        contacts=contacts,
        visualizer=visualizer,
        marker_capture=filmed,
    )


@dataclasses.dataclass
class Scene:
    """The models of a world on its plant (`add_scene`).

    Attributes:
        arm: The arm's model instance.
        tool: The arm's end-effector frame (`models.end_effector_frame`).
        object_bodies: The body of each of `scenario.objects`, in order.
        obstacle_geometries: The collision GeometryId of each obstacle.
        wiping: (the board's, the sponge's collision GeometryId) with a
            board, else None.
    """

    arm: object
    tool: object
    object_bodies: list
    obstacle_geometries: list
    wiping: tuple | None


def add_scene(
    plant, scenario, arm_config, placements, *, field, obstacles=(), board=None
):
    """Adds a world's models to `plant` (before Finalize): the static scene
    of the directives, the arm (welded at its base, its frames checked),
    the objects at `placements` (each free object floating from there,
    the others welded), the obstacles, and with a board the whiteboard and
    the sponge on the end effector. `build_station` and
    `build_visual_world` build their worlds with it, so a replay shows
    the world that was simulated.

    Returns:
        A `Scene`.
    """
    parser = add_directives(plant, scenario.directives)
    arm = add_arm(plant, arm_config, field)
    bodies = []
    for i, obj in enumerate(scenario.objects):
        object_field = f"objects[{i}].file"
        (body_index,) = single_body(
            plant,
            add_object_model(parser, obj.file, object_field),
            object_field,
        )
        body = plant.get_body(body_index)
        X = RigidTransform(np.asarray(placements[obj.name], dtype=float))
        if obj.free:
            plant.SetDefaultFloatingBaseBodyPose(body, X)
        else:
            plant.WeldFrames(plant.world_frame(), body.body_frame(), X)
        bodies.append(body)
    obstacle_geometries = [add_obstacle(plant, o) for o in obstacles]
    tool = end_effector_frame(plant, arm)
    wiping = None
    if board is not None:
        wiping = (
            add_board(plant, board),
            add_sponge(plant, tool, scenario.whiteboard.sponge_radius),
        )
    return Scene(arm, tool, bodies, obstacle_geometries, wiping)


@dataclasses.dataclass
class VisualWorld:
    """A world built to be drawn, not simulated (`build_visual_world`).

    Attributes:
        diagram: The Diagram (plant, SceneGraph, MeshcatVisualizer).
        plant: Its MultibodyPlant (continuous: nothing steps it).
        arm: The arm's model instance.
        object_bodies: The body of each of `scenario.objects`, in order.
        visualizer: The MeshcatVisualizer.
    """

    diagram: object
    plant: object
    arm: object
    object_bodies: list
    visualizer: object


def build_visual_world(
    scenario,
    arm_config,
    placements,
    *,
    field,
    meshcat,
    meshcat_prefix,
    board=None,
):
    """The world of `build_station` (same arguments, `add_scene`) as a
    plant, a SceneGraph and a MeshcatVisualizer only: no controller
    plant, grasp, recorders or monitors. A world whose motion is known
    (the kinematic person's) is drawn by setting the plant's positions in
    a Context and publishing the visualizer.

    Returns:
        A `VisualWorld`.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=0.0), builder
    )
    scene = add_scene(
        plant, scenario, arm_config, placements, field=field, board=board
    )
    plant.Finalize()
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder,
        scene_graph,
        meshcat,
        MeshcatVisualizerParams(prefix=meshcat_prefix),
    )
    diagram = builder.Build()
    diagram.set_name("drake_imitation_visual_world")
    return VisualWorld(
        diagram, plant, scene.arm, scene.object_bodies, visualizer
    )


def _desired_state_in_position_order(builder, plant, arm):
    """The input taking [q, v] in the arm's position order. The plant's
    desired-state port orders its actuators by index, which a robot
    description may list in another order (the SO-101 lists its gripper
    first): then a permutation is put in front of it."""
    port = plant.get_desired_state_input_port(arm)
    positions = plant.GetPositionsFromArray(
        arm, np.arange(plant.num_positions(), dtype=float)
    ).astype(int)
    order = [
        list(positions).index(
            plant.get_joint_actuator(i).joint().position_start()
        )
        for i in plant.GetJointActuatorIndices(arm)
    ]
    m = len(order)
    if order == list(range(m)):
        return port
    permutation = np.zeros((2 * m, 2 * m))
    for k, j in enumerate(order):
        permutation[k, j] = permutation[m + k, m + j] = 1.0
    gain = builder.AddNamedSystem("actuator_order", MatrixGain(permutation))
    builder.Connect(gain.get_output_port(), port)
    return gain.get_input_port()


def _check_base_clear(
    plant, scene_graph, arm_config, base, obstacles, geometries
):
    """An obstacle inside the robot's base is a scenario error."""
    base_geometries = plant.GetCollisionGeometriesForBody(base)
    if not geometries or not base_geometries:
        return
    context = scene_graph.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(
        _geometry_context(plant, scene_graph, plant_context, context)
    )
    for config, gid in zip(obstacles, geometries, strict=True):
        for base_gid in base_geometries:
            d = query.ComputeSignedDistancePairClosestPoints(
                gid, base_gid
            ).distance
            if d <= 0:
                raise ScenarioError(
                    f"reproduction.obstacles: {config.name!r} at "
                    f"{list(config.position)} is inside the base of the "
                    f"robot ({arm_config.file})"
                )


def _geometry_context(plant, scene_graph, plant_context, context):
    """Poses of the plant's default configuration written into a SceneGraph
    context (the base and the obstacles are welded: any q will do)."""
    poses = plant.get_geometry_pose_output_port().Eval(plant_context)
    scene_graph.get_source_pose_port(plant.get_source_id()).FixValue(
        context, poses
    )
    return context


def _exclude_arm_object_collisions(plant, scene_graph, arm, bodies, graspable):
    """The gripper overlaps what it holds: no contact arm <-> graspable."""
    arm_geometries = [
        g
        for b in plant.GetBodyIndices(arm)
        for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))
    ]
    held_geometries = [
        g
        for b, free in zip(bodies, graspable, strict=True)
        if free
        for g in plant.GetCollisionGeometriesForBody(b)
    ]
    if arm_geometries and held_geometries:
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(
                GeometrySet(arm_geometries), GeometrySet(held_geometries)
            )
        )
