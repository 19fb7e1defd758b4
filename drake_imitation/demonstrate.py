"""Recording demonstrations: the simulated person does the task.

For each demonstration the objects are placed at random within the
scenario's ranges, the person plans a hand motion (`human_motion`), finds
joint angles for it (`inverse_kinematics`), and performs it in the
simulated world, where the grasp latch makes the cup follow the hand. The
recorder captures what happened at the capture rate.
"""

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_imitation.demonstrator import SimulatedDemonstrator
from drake_imitation.human_motion import pick_and_place_motion
from drake_imitation.inverse_kinematics import solve_path
from drake_imitation.station import (
    build_station,
    initial_positions,
    make_arm_kinematics,
)

# Extra time recorded after the motion ends, seconds.
_SETTLE = 0.4


def sample_placements(rng, placements):
    """One position per object, uniform in its box."""
    return {
        name: rng.uniform(box.low, box.high)
        for name, box in sorted(placements.items())
    }


def record_demonstrations(scenario):
    """Runs the scenario's demonstrations.

    Args:
        scenario: A `Scenario`.

    Returns:
        list of (`Demonstration`, placements dict) pairs.
    """
    config = scenario.demonstration
    arm = scenario.demonstrator
    rng = np.random.default_rng(config.seed)
    kinematics = make_arm_kinematics(arm, "demonstrator")
    q_home = initial_positions(arm, kinematics.num_positions, "demonstrator")
    home = kinematics.position(q_home)
    out = []
    for _ in range(config.num_demonstrations):
        placements = sample_placements(rng, config.placements)
        noise = rng.normal(0.0, config.placement_noise, size=(2, 3))
        noise[:, 2] = 0.0
        goal = placements[config.goal] + [0.0, 0.0, config.place_height]
        motion = pick_and_place_motion(
            rng, home=home, grasp=placements[config.carried] + noise[0],
            place=goal + noise[1],
            duration=rng.uniform(*config.duration),
            speed_variation=config.speed_variation,
            path_deviation=config.path_deviation,
            lift_height=config.lift_height,
            approach_height=config.approach_height,
        )
        joints = solve_path(kinematics, motion.hand, q_home, posture=q_home)
        station = build_station(
            scenario, arm, placements,
            lambda builder, kin, names, joints=joints, motion=motion:
                builder.AddNamedSystem("demonstrator", SimulatedDemonstrator(
                    motion.time, joints, motion.gripper)),
            field="demonstrator", record_rate=config.sample_rate,
        )
        simulator = Simulator(station.diagram)
        simulator.Initialize()
        simulator.AdvanceTo(motion.time[-1] + _SETTLE)
        out.append((station.recorder.demonstration(), placements))
    return out
