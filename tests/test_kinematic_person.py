"""The kinematic person (`demonstration.person: kinematic`, the default)
records what the dynamic one (a position-controlled arm in the simulated
world) records, to the arm's tracking error."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from drake_imitation.core.rotations import geodesic_angle, quaternion_to_matrix
from drake_imitation.experiments.recording import record_demonstrations
from drake_imitation.station.loading import load_scenario

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def _both(name):
    scenario = load_scenario(SCENARIOS / name)
    scenario.demonstration.num_demonstrations = 1
    demos = {}
    for person in ("kinematic", "dynamic"):
        s = dataclasses.replace(
            scenario,
            demonstration=dataclasses.replace(
                scenario.demonstration, person=person
            ),
        )
        ((demos[person], _),) = record_demonstrations(s)
    return demos["kinematic"], demos["dynamic"]


def _angles(a, b):
    return np.degrees(
        geodesic_angle(quaternion_to_matrix(a), quaternion_to_matrix(b))
    )


# The arm's tracking error bounds how far the two people's hands (and a
# carried object) differ, m.
TRACKING = 0.003


@pytest.mark.parametrize("name", ["pick_and_place.yaml", "whiteboard.yaml"])
def test_kinematic_and_dynamic_people_record_the_same(name):
    kinematic, dynamic = _both(name)
    assert np.array_equal(kinematic.time, dynamic.time)
    hand = np.linalg.norm(kinematic.end_effector - dynamic.end_effector, axis=1)
    assert hand.max() < TRACKING
    assert np.abs(kinematic.joints - dynamic.joints).max() < 0.02
    assert np.array_equal(kinematic.gripper, dynamic.gripper)
    assert _angles(kinematic.orientation, dynamic.orientation).max() < 1.0
    for name_, track in kinematic.objects.items():
        gap = np.linalg.norm(track - dynamic.objects[name_], axis=1)
        # While carried it follows the hand (to the arm's tracking error);
        # where it rests at the end, within a millimetre.
        assert gap.max() < TRACKING, name_
        assert gap[-1] < 0.001, name_
        angles = _angles(
            kinematic.object_orientations[name_],
            dynamic.object_orientations[name_],
        )
        assert angles.max() < 1.0, name_


# One Meshcat for the visual worlds (each holds a server port).
_MESHCAT = {}


def _illustration(plant, scene_graph, context):
    """(frame name, geometry name, shape, world pose) of every
    illustration geometry, sorted: what a Meshcat replay draws."""
    from pydrake.geometry import Role

    inspector = scene_graph.model_inspector()
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context)
    )
    return sorted(
        (
            inspector.GetName(inspector.GetFrameId(g)),
            inspector.GetName(g),
            repr(inspector.GetShape(g)),
            np.round(query.GetPoseInWorld(g).GetAsMatrix4(), 12).tolist(),
        )
        for g in inspector.GetAllGeometryIds(Role.kIllustration)
    )


@pytest.mark.parametrize("name", ["pick_and_place.yaml", "whiteboard.yaml"])
def test_the_replay_draws_the_world_the_station_simulates(name):
    """The kinematic person's replay poses a `build_visual_world`; it
    draws what the demonstrator's station holds, where it holds it."""
    from drake_imitation.experiments.recording import (
        corner_placements,
        sample_board,
        sample_placements,
    )
    from drake_imitation.station.station import (
        build_station,
        build_visual_world,
    )

    scenario = load_scenario(SCENARIOS / name)
    rng = np.random.default_rng(0)
    board = None
    if scenario.task == "whiteboard":
        board = sample_board(rng, scenario.whiteboard.demonstrated)
        placements = corner_placements(board)
    else:
        placements = sample_placements(rng, scenario.demonstration.placements)
    worlds = []
    for build in ("station", "visual"):
        common = dict(field="demonstrator", board=board)
        if build == "station":
            world = build_station(
                scenario,
                scenario.demonstrator,
                placements,
                record_rate=5.0,
                **common,
            )
        else:
            from pydrake.geometry import Meshcat

            world = build_visual_world(
                scenario,
                scenario.demonstrator,
                placements,
                meshcat=_MESHCAT.setdefault("m", Meshcat()),
                meshcat_prefix="test",
                **common,
            )
        context = world.diagram.CreateDefaultContext()
        plant = world.plant
        plant_context = plant.GetMyMutableContextFromRoot(context)
        q = np.linspace(-0.4, 0.6, plant.num_positions(world.arm))
        plant.SetPositions(plant_context, world.arm, q)
        scene_graph = world.diagram.GetSubsystemByName("scene_graph")
        worlds.append(_illustration(plant, scene_graph, context))
    station, visual = worlds
    assert len(station) > 5
    assert visual == station
