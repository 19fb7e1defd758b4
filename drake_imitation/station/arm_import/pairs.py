"""The collision pairs a simulation never needs, derived as MoveIt's setup
assistant does (links adjacent in the chain, and pairs in collision in
every, or in none, of many random configurations), written as SRDF."""

from collections import Counter
from xml.sax.saxutils import quoteattr

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

from drake_imitation.station.arm_import.descriptions import _comment_safe
from drake_imitation.station.arm_import.report import DisabledPair


def _derive_pairs(loaded, samples, seed):
    """The pairs of the arm's links with collision geometry that need no
    collision check: adjacent in the kinematic chain (links without
    geometry skipped, so their neighbours are adjacent), in collision at
    every one of `samples` random configurations within the joint limits
    (Drake's own filters removed), or at none."""
    plant, arm = loaded.plant, loaded.arm
    geometry = {
        plant.get_body(b).name(): plant.GetCollisionGeometriesForBody(
            plant.get_body(b)
        )
        for b in plant.GetBodyIndices(arm)
    }
    solid = sorted(name for name, ids in geometry.items() if ids)
    adjacent = _adjacent_pairs(plant, arm, set(solid))
    candidates = [
        (a, b)
        for i, a in enumerate(solid)
        for b in solid[i + 1 :]
        if (a, b) not in adjacent
    ]
    counts = _contact_counts(loaded, geometry, solid, samples, seed)
    pairs = [DisabledPair(a, b, "Adjacent") for a, b in sorted(adjacent)]
    pairs += [
        DisabledPair(a, b, "Always")
        for a, b in candidates
        if counts[a, b] == samples
    ]
    pairs += [
        DisabledPair(a, b, "Never") for a, b in candidates if counts[a, b] == 0
    ]
    return pairs


def _adjacent_pairs(plant, arm, solid):
    """Sorted name pairs of bodies with geometry joined by a joint, or by a
    chain of bodies without geometry (the world excluded)."""
    world = plant.world_body().name()
    neighbours = {}
    for index in plant.GetJointIndices(arm):
        joint = plant.get_joint(index)
        a, b = joint.parent_body().name(), joint.child_body().name()
        if world in (a, b):
            continue
        neighbours.setdefault(a, set()).add(b)
        neighbours.setdefault(b, set()).add(a)
    pairs = set()
    for start in solid:
        seen, frontier = {start}, list(neighbours.get(start, ()))
        while frontier:
            body = frontier.pop()
            if body in seen:
                continue
            seen.add(body)
            if body in solid:
                pairs.add(tuple(sorted((start, body))))
            else:
                frontier += neighbours.get(body, ())
    return pairs


def _sampling_ranges(plant, arm):
    """(position index, low, high) of each one-position joint: its limits,
    a rotation's cut to one turn, a translation's to 2 m."""
    ranges = []
    for index in plant.GetJointIndices(arm):
        joint = plant.get_joint(index)
        if joint.num_positions() != 1:
            continue
        low = float(joint.position_lower_limits()[0])
        high = float(joint.position_upper_limits()[0])
        span = 2 * np.pi if joint.type_name() in ("revolute", "screw") else 2.0
        if np.isfinite(low):
            high = min(high, low + span)
        elif np.isfinite(high):
            low = high - span
        else:
            low, high = -span / 2, span / 2
        ranges.append((joint.position_start(), low, high))
    return ranges


def _contact_counts(loaded, geometry, solid, samples, seed):
    """In how many of the random configurations each pair of bodies (name
    pair, sorted) is in contact, every pair of the arm's geometries
    allowed to collide."""
    plant, scene_graph, diagram = (
        loaded.plant,
        loaded.scene_graph,
        loaded.diagram,
    )
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    scene_context = scene_graph.GetMyMutableContextFromRoot(context)
    everything = GeometrySet([g for name in solid for g in geometry[name]])
    scene_graph.collision_filter_manager(scene_context).Apply(
        CollisionFilterDeclaration().AllowWithin(everything)
    )
    body_of = {g: name for name in solid for g in geometry[name]}
    ranges = _sampling_ranges(plant, loaded.arm)
    rng = np.random.default_rng(seed)
    draws = rng.uniform(
        [r[1] for r in ranges], [r[2] for r in ranges], (samples, len(ranges))
    )
    q = plant.GetPositions(plant_context)
    counts = Counter()
    for draw in draws:
        for (start, _, _), value in zip(ranges, draw, strict=True):
            q[start] = value
        plant.SetPositions(plant_context, q)
        query = scene_graph.get_query_output_port().Eval(scene_context)
        touching = set()
        for id_a, id_b in _contacts(query):
            a, b = body_of.get(id_a), body_of.get(id_b)
            if a and b and a != b:
                touching.add(tuple(sorted((a, b))))
        counts.update(touching)
    return counts


def _contacts(query):
    """The geometry pairs in contact: by signed distance (<= 0), or by
    point-pair penetration where a shape pair has no signed distance."""
    try:
        return [
            (p.id_A, p.id_B)
            for p in query.ComputeSignedDistancePairwiseClosestPoints(0.0)
            if p.distance <= 0.0
        ]
    except RuntimeError:
        return [(p.id_A, p.id_B) for p in query.ComputePointPairPenetration()]


def _srdf_text(robot, pairs, model, samples, seed):
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- Derived by drake-imitation import-arm from "
        f"{_comment_safe(model.path.name)}, as MoveIt's setup assistant "
        f"does: links adjacent in the kinematic chain, and links in "
        f"collision in all (Always) or none (Never) of {samples} random "
        f"configurations within the joint limits (seed {seed}). -->",
        f"<robot name={quoteattr(robot)}>",
    ]
    lines += [
        f"  <disable_collisions link1={quoteattr(p.link1)} "
        f"link2={quoteattr(p.link2)} reason={quoteattr(p.reason)}/>"
        for p in pairs
    ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
