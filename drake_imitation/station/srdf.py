"""What robot descriptions' SRDFs say about an arm: self-collision (the
pairs, and a check of the arm's own contacts at its initial pose), and
the passive joints.

Robot descriptions ship an SRDF beside the URDF (as MoveIt expects) whose
`disable_collisions` pairs name the links that touch by construction (a
shoulder housing inside the upper arm). Drake does not read SRDF, so
without these filters such a pair is simulated as a contact of kilonewtons
whose friction holds the joints still. `disabled_pairs` reads them and
`filter_pairs` makes them Drake collision filters; `self_contacts` finds
the pairs of an arm's bodies in contact at a configuration, which loading
refuses at the initial pose (the message points to the SRDF).
"""

import xml.etree.ElementTree as ElementTree

from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

from drake_imitation.errors import ScenarioError


def disabled_pairs(path, field):
    """The (link1, link2) pairs of an SRDF's `disable_collisions`.

    Raises:
        ScenarioError: a file that is not SRDF XML, naming `field`.
    """
    try:
        root = ElementTree.parse(path).getroot()
    except (OSError, ElementTree.ParseError) as e:
        raise ScenarioError(f"{field}: {path}: not an SRDF file: {e}") from None
    pairs = []
    for element in root.iter("disable_collisions"):
        a, b = element.get("link1"), element.get("link2")
        if not a or not b:
            raise ScenarioError(
                f"{field}: {path}: a disable_collisions element lacks "
                f"link1 or link2"
            )
        pairs.append((a, b))
    return pairs


def passive_joints(path, field):
    """The joint names of an SRDF's `passive_joint` elements: joints no
    actuator drives (MoveIt leaves them out of planning).

    Raises:
        ScenarioError: a file that is not SRDF XML, or an element without
            a name, naming `field`.
    """
    try:
        root = ElementTree.parse(path).getroot()
    except (OSError, ElementTree.ParseError) as e:
        raise ScenarioError(f"{field}: {path}: not an SRDF file: {e}") from None
    names = [element.get("name") for element in root.iter("passive_joint")]
    if not all(names):
        raise ScenarioError(
            f"{field}: {path}: a passive_joint element lacks its name"
        )
    return names


def filter_pairs(plant, scene_graph, arm, pairs, field, context=None):
    """Excludes collisions between the geometries of each pair of the
    arm's bodies (after `Finalize`; in `context`'s SceneGraph if given,
    else in the model's).

    Raises:
        ScenarioError: a pair naming a link the arm does not have.
    """
    manager = (
        scene_graph.collision_filter_manager()
        if context is None
        else scene_graph.collision_filter_manager(context)
    )
    for a, b in pairs:
        sets = []
        for name in (a, b):
            if not plant.HasBodyNamed(name, arm):
                raise ScenarioError(
                    f"{field}: SRDF pair ({a}, {b}): the arm has no link "
                    f"{name!r}"
                )
            body = plant.GetBodyByName(name, arm)
            sets.append(GeometrySet(plant.GetCollisionGeometriesForBody(body)))
        manager.Apply(CollisionFilterDeclaration().ExcludeBetween(*sets))


def self_contacts(plant, scene_graph, arm, context):
    """(body A, body B, signed distance) of every pair of the arm's own
    bodies in contact (distance <= 0) at `context`'s configuration,
    collision filters respected. `context` is the plant and scene graph's
    diagram context."""
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context)
    )
    inspector = query.inspector()
    own = {int(b) for b in plant.GetBodyIndices(arm)}
    found = []
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.0):
        bodies = [
            plant.GetBodyFromFrameId(inspector.GetFrameId(g))
            for g in (pair.id_A, pair.id_B)
        ]
        if all(int(b.index()) in own for b in bodies):
            found.append((bodies[0].name(), bodies[1].name(), pair.distance))
    return found
