"""Connecting a commander to the station's ports: one small function per
mode, each saying exactly which ports it connects.

- `with_relation_controller`: the incremental reproduction (Sec. V-A, B):
  the controller reads the arm's positions, the objects, what is held and
  the whole-body obstacle constraints.
- `with_plan_follower`: the global reproduction (Sec. V-C) plays its plan
  open loop.
- `with_person`: the simulated person demonstrates, open loop too.

Each returns a `World`: the Diagram to simulate (the station and the
commander), and handles to both.
"""

import dataclasses

from pydrake.systems.framework import DiagramBuilder


@dataclasses.dataclass
class World:
    """A station with its commander.

    Attributes:
        diagram: The Diagram to simulate.
        station: The `station.Station` (its systems' handles read their
            logs from this diagram's contexts).
        commander: The commander system, inside `diagram`.
    """

    diagram: object
    station: object
    commander: object


def _world(station, name, commander, inputs):
    """The station and `commander`: its `desired_state` and
    `gripper_command` outputs drive the station, and each (station output,
    commander input) of `inputs` is connected."""
    builder = DiagramBuilder()
    inner = builder.AddNamedSystem("station", station.diagram)
    commander = builder.AddNamedSystem(name, commander)
    arm = station.arm_name
    builder.Connect(
        commander.GetOutputPort("desired_state"),
        inner.GetInputPort(f"{arm}.desired_state"),
    )
    builder.Connect(
        commander.GetOutputPort("gripper_command"),
        inner.GetInputPort("gripper_command"),
    )
    for output, input_ in inputs:
        builder.Connect(
            inner.GetOutputPort(output), commander.GetInputPort(input_)
        )
    diagram = builder.Build()
    diagram.set_name(f"{station.diagram.get_name()}_with_{name}")
    return World(diagram=diagram, station=station, commander=commander)


def with_relation_controller(station, controller):
    """The `RelationController` in closed loop with the station."""
    arm = station.arm_name
    return _world(
        station,
        "relation_controller",
        controller,
        [
            (f"{arm}.positions", "arm_positions"),
            ("object_positions", "object_positions"),
            ("object_quaternions", "object_quaternions"),
            ("held_objects", "held_objects"),
            ("obstacle_constraints", "obstacle_constraints"),
        ],
    )


def with_plan_follower(station, follower):
    """The `PlanFollower` playing a global plan, open loop."""
    return _world(station, "plan_follower", follower, [])


def with_person(station, person):
    """The `SimulatedDemonstrator` (the person), open loop."""
    return _world(station, "demonstrator", person, [])
