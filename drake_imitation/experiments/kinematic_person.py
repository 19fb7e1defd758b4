"""The kinematic person: a demonstration performed without physics.

`demonstration.person: kinematic` (the default) plays the planned joints
and the grasp rule (`core.tasks.carrying`) instead of simulating the
world: the arm is exactly where the plan puts it and a carried object
moves with the hand (`perform_kinematically`). Its replay is its world
drawn, not simulated: a plant, a SceneGraph and a MeshcatVisualizer
(`station.build_visual_world`) posed at every frame of the replay
(`replay_kinematic`).
"""

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.rotations import matrix_to_quaternion
from drake_imitation.core.tasks.carrying import DRAW_SPEED, carry
from drake_imitation.experiments.replay import (
    FRAMES_PER_SECOND,
    situation_points,
)
from drake_imitation.station.station import build_visual_world
from drake_imitation.systems.grasp import GraspLatch
from drake_imitation.systems.person import person_trajectories


def perform_kinematically(
    scenario, kinematics, motion, joints, placements, duration
):
    """A demonstration performed without physics: the planned joints, the
    hand where they put it, and the objects moved by the grasp rule
    (`carrying.carry`, stepped at the grasp latch's period), sampled at the
    capture rate from time 0 to `duration`, as the simulated world's
    recorder samples it.

    Args:
        scenario: The `Scenario`.
        kinematics: The demonstrator's `PlantKinematics`.
        motion: The planned `human_motion` (time, hand command).
        joints: (N, m) joint positions at `motion.time`.
        placements: mapping object name -> (3,) starting position.
        duration: Seconds recorded: the motion's and its settling time.

    Returns:
        (`Demonstration`, poses): poses are (time (K,), joints (K, m),
        object positions (K, n, 3), object rotations (K, n, 3, 3)) at
        every grasp step, in `scenario.objects` order.
    """
    q_of, grip_of = person_trajectories(motion.time, joints, motion.gripper)
    step = GraspLatch.DEFAULT_UPDATE_PERIOD
    fine = np.arange(int(np.floor(duration / step + 1e-9)) + 1) * step
    q = q_of.vector_values(fine).T
    tool = [kinematics.pose(qk) for qk in q]
    names = [obj.name for obj in scenario.objects]
    positions, rotations, _ = carry(
        np.array([p for p, _ in tool]),
        np.array([R for _, R in tool]),
        grip_of.vector_values(fine)[0] >= 0.5,
        np.array([placements[n] for n in names]),
        np.array([obj.free for obj in scenario.objects]),
        reach=scenario.grasp.reach,
        draw_speed=DRAW_SPEED,
        step=step,
    )
    rate = scenario.demonstration.sample_rate
    times = np.arange(int(np.floor(duration * rate + 1e-9)) + 1) * (1.0 / rate)
    k = np.round(times / step).astype(int)  # the grasp steps sampled
    demo = Demonstration(
        time=times,
        end_effector=np.array([tool[i][0] for i in k]),
        objects={n: positions[k, i] for i, n in enumerate(names)},
        joints=q[k],
        gripper=np.clip(grip_of.vector_values(times)[0], 0.0, 1.0),
        orientation=matrix_to_quaternion(np.array([tool[i][1] for i in k])),
        object_orientations={
            n: matrix_to_quaternion(rotations[k, i])
            for i, n in enumerate(names)
        },
    )
    return demo, (fine, q, positions, rotations)


def replay_kinematic(replay, scenario, placements, board, demo, poses):
    """Records a kinematic demonstration into `replay` (a
    `replay.DemonstrationReplay`): its world (`build_visual_world`, the
    demonstrator's) posed at each replay frame.

    Args:
        replay: The `DemonstrationReplay`.
        scenario: The `Scenario`.
        placements: mapping object name -> (3,) starting position.
        board: The demonstration's `whiteboard.Board`, or None.
        demo: The `Demonstration` (its hand path is drawn).
        poses: The poses `perform_kinematically` returns with it.
    """
    fine, q, positions, rotations = poses
    world = build_visual_world(
        scenario,
        scenario.demonstrator,
        placements,
        field="demonstrator",
        meshcat=replay.meshcat,
        meshcat_prefix=replay.prefix(len(replay.windows)),
        board=board,
    )
    plant = world.plant
    context = world.diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    visualizer_context = world.visualizer.GetMyContextFromRoot(context)
    free = [
        (i, body)
        for i, (obj, body) in enumerate(
            zip(scenario.objects, world.object_bodies, strict=True)
        )
        if obj.free
    ]
    replay.begin()
    stride = max(1, round(1.0 / (FRAMES_PER_SECOND * (fine[1] - fine[0]))))
    for k in range(0, len(fine), stride):
        context.SetTime(fine[k])
        plant.SetPositions(plant_context, world.arm, q[k])
        for i, body in free:
            plant.SetFreeBodyPose(
                plant_context,
                body,
                RigidTransform(
                    RotationMatrix(rotations[k, i]), positions[k, i]
                ),
            )
        world.visualizer.ForcedPublish(visualizer_context)
    replay.end(
        fine[-1],
        demo,
        situation_points(scenario.demonstrator, placements),
        world,
    )
