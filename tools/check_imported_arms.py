#!/usr/bin/env python3
"""Loads the arms made by import_example_robot_data_arms.py in Drake and
prints what models/ARMS_REPORT.md states about them, as JSON.

For each arm: the time to build a MultibodyPlant + SceneGraph with it, its
joints (type, limits, URDF effort, damping, transmission, actuator), links
and masses, the end-effector frame's pose at the zero and "ready"
configurations, its reach, and which pairs of its own collision geometries
touch: at those two configurations with Drake's default collision filters,
and over random configurations with and without those filters.

    python tools/check_imported_arms.py [--json out.json] [--samples N]
"""

import argparse
import json
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, Role
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from scipy.optimize import minimize

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"

#: Per arm: its URDF and SRDF, base link, first (vertical) and second
#: (shoulder) joints, end-effector frame and a "ready" configuration
#: (joint name -> angle, others zero) with the tool pointing down.
ARMS = {
    "ur5": dict(
        urdf="ur5_robot.urdf",
        srdf="ur5.srdf",
        base="base_link",
        pan="shoulder_pan_joint",
        shoulder="shoulder_lift_joint",
        ee="tool0",
        ready={
            "shoulder_pan_joint": 0.0,
            "shoulder_lift_joint": -np.pi / 2,
            "elbow_joint": np.pi / 2,
            "wrist_1_joint": -np.pi / 2,
            "wrist_2_joint": -np.pi / 2,
            "wrist_3_joint": 0.0,
        },
    ),
    "xarm7": dict(
        urdf="xarm7.urdf",
        srdf="xarm7.srdf",
        base="link_base",
        pan="joint1",
        shoulder="joint2",
        ee="link_eef",
        ready={"joint4": np.pi / 2, "joint6": np.pi / 2},
    ),
    "so101": dict(
        urdf="so101.urdf",
        srdf=None,
        base="base_link",
        pan="shoulder_pan",
        shoulder="shoulder_lift",
        ee="gripper_frame_link",
        ready={"wrist_flex": np.pi / 2},
    ),
}


def srdf_pairs(path):
    """The SRDF's disable_collisions pairs, as frozensets of link names."""
    if path is None:
        return set()
    root = ET.parse(path).getroot()
    return {
        frozenset((e.get("link1"), e.get("link2")))
        for e in root.iter("disable_collisions")
    }


def urdf_facts(path):
    """The URDF's effort limits (joint -> N or N m) and the joints that
    have a <transmission>."""
    root = ET.parse(path).getroot()
    efforts = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("effort") is not None:
            efforts[joint.get("name")] = float(limit.get("effort"))
    transmissions = [
        t.find("joint").get("name") for t in root.iter("transmission")
    ]
    return efforts, transmissions


class Arm:
    """One arm in a MultibodyPlant + SceneGraph diagram, base welded."""

    def __init__(self, models_dir, name, weld=True):
        spec = ARMS[name]
        self.spec = spec
        start = time.perf_counter()
        builder = DiagramBuilder()
        config = MultibodyPlantConfig(
            time_step=0.001, discrete_contact_approximation="sap"
        )
        self.plant, self.scene_graph = AddMultibodyPlant(config, builder)
        plant = self.plant
        parser = Parser(plant)
        parser.package_map().AddPackageXml(str(models_dir / "package.xml"))
        (self.model,) = parser.AddModels(str(models_dir / name / spec["urdf"]))
        parsed = time.perf_counter()
        # A URDF with a link named "world" (UR5, xArm7) is welded by the
        # parser; the SO-101 has none and would float.
        self.welded_by_urdf = any(
            plant.get_joint(j).parent_body().index()
            == plant.world_body().index()
            for j in plant.GetJointIndices(self.model)
        )
        if weld and not self.welded_by_urdf:
            base = plant.GetBodyByName(spec["base"], self.model)
            plant.WeldFrames(plant.world_frame(), base.body_frame())
        plant.Finalize()
        finalized = time.perf_counter()
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.query().ComputePointPairPenetration()
        done = time.perf_counter()
        self.timings = dict(
            parse=parsed - start,
            weld_finalize=finalized - parsed,
            build_context_first_query=done - finalized,
            total=done - start,
        )
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.disabled = (
            srdf_pairs(models_dir / name / spec["srdf"])
            if spec["srdf"]
            else set()
        )

    def query(self):
        sg_context = self.scene_graph.GetMyContextFromRoot(self.context)
        return self.scene_graph.get_query_output_port().Eval(sg_context)

    def body(self, inspector, geometry_id):
        frame = inspector.GetFrameId(geometry_id)
        return self.plant.GetBodyFromFrameId(frame).name()

    def q(self, angles):
        """A configuration from joint name -> angle (others zero)."""
        q = np.zeros(self.plant.num_positions())
        for name, value in angles.items():
            joint = self.plant.GetJointByName(name, self.model)
            q[joint.position_start()] = value
        return q

    def contacts(self, q, max_distance=0.0):
        """Body pairs whose collision geometries penetrate or are closer
        than max_distance (m) at q: the smallest signed distance (m,
        negative when they penetrate) and whether ComputePointPairPenetration
        reports them too.

        The depths come from the signed-distance query: the point-pair
        query's depths between two meshes (convex hulls) were found off by
        up to a centimetre, either way, against it.
        """
        self.plant.SetPositions(self.plant_context, q)
        query = self.query()
        inspector = query.inspector()

        def key(id_a, id_b):
            pair = (self.body(inspector, id_a), self.body(inspector, id_b))
            return tuple(sorted(pair))

        pairs = {}
        for d in query.ComputeSignedDistancePairwiseClosestPoints(max_distance):
            entry = pairs.setdefault(key(d.id_A, d.id_B), {})
            entry["distance"] = min(entry.get("distance", np.inf), d.distance)
        point_pairs = {
            key(p.id_A, p.id_B) for p in query.ComputePointPairPenetration()
        }
        for pair in point_pairs:
            pairs.setdefault(pair, {})
        for pair, entry in pairs.items():
            entry["point_pair"] = pair in point_pairs
            entry["srdf_disabled"] = frozenset(pair) in self.disabled
        return pairs

    def proximity_geometries(self):
        inspector = self.query().inspector()
        all_ids = GeometrySet(inspector.GetAllGeometryIds())
        return inspector, list(
            inspector.GetGeometryIds(all_ids, Role.kProximity)
        )

    def drake_filtered_pairs(self):
        """Pairs of different bodies that Drake's default filters exclude."""
        inspector, ids = self.proximity_geometries()
        filtered = set()
        for i, a in enumerate(ids):
            for b in ids[i + 1 :]:
                pair = tuple(
                    sorted((self.body(inspector, a), self.body(inspector, b)))
                )
                if pair[0] != pair[1] and inspector.CollisionFiltered(a, b):
                    filtered.add(pair)
        return sorted(filtered)

    def remove_collision_filters(self):
        """Lets every pair of geometries of different bodies collide."""
        _, ids = self.proximity_geometries()
        sg_context = self.scene_graph.GetMyMutableContextFromRoot(self.context)
        self.scene_graph.collision_filter_manager(sg_context).Apply(
            CollisionFilterDeclaration().AllowWithin(GeometrySet(ids))
        )

    def random_q(self, count, seed):
        """Configurations uniform within the joint limits (ranges wider
        than [-pi, pi] sampled on [-pi, pi])."""
        lower = np.maximum(self.plant.GetPositionLowerLimits(), -np.pi)
        upper = np.minimum(self.plant.GetPositionUpperLimits(), np.pi)
        rng = np.random.default_rng(seed)
        return lower, upper, rng.uniform(lower, upper, size=(count, len(lower)))

    def ee_pose(self, q):
        self.plant.SetPositions(self.plant_context, q)
        frame = self.plant.GetFrameByName(self.spec["ee"], self.model)
        X = self.plant.CalcRelativeTransform(
            self.plant_context, self.plant.world_frame(), frame
        )
        R = X.rotation().matrix()
        return dict(
            p=X.translation().round(4).tolist(),
            x_axis=R[:, 0].round(3).tolist(),
            z_axis=R[:, 2].round(3).tolist(),
        )


def joint_rows(arm, efforts, transmissions):
    plant = arm.plant
    actuators = {}
    for index in plant.GetJointActuatorIndices(arm.model):
        actuator = plant.get_joint_actuator(index)
        actuators[actuator.joint().name()] = dict(
            index=int(index),
            name=actuator.name(),
            effort_limit=actuator.effort_limit(),
        )
    rows = []
    for index in plant.GetJointIndices(arm.model):
        joint = plant.get_joint(index)
        row = dict(
            name=joint.name(),
            type=joint.type_name(),
            parent=joint.parent_body().name(),
            child=joint.child_body().name(),
        )
        if joint.num_positions() == 1:
            row.update(
                lower=float(joint.position_lower_limits()[0]),
                upper=float(joint.position_upper_limits()[0]),
                velocity=float(joint.velocity_upper_limits()[0]),
                effort_urdf=efforts.get(joint.name()),
                damping=float(joint.default_damping()),
                transmission=joint.name() in transmissions,
                actuator=actuators.get(joint.name()),
            )
        rows.append(row)
    return rows


def reach(arm, samples):
    """The largest distance of the end-effector frame's origin from the
    first joint's (vertical) axis, and from the shoulder joint's origin,
    over random configurations refined by a local search."""
    plant, context = arm.plant, arm.plant_context
    ee = plant.GetFrameByName(arm.spec["ee"], arm.model)
    pan = plant.GetJointByName(arm.spec["pan"], arm.model).frame_on_child()
    shoulder = plant.GetJointByName(arm.spec["shoulder"], arm.model)
    shoulder = shoulder.frame_on_child()

    def horizontal(q):
        plant.SetPositions(context, q)
        p = plant.CalcRelativeTransform(context, pan, ee).translation()
        return np.hypot(p[0], p[1])  # the first joint turns about its z

    def from_shoulder(q):
        plant.SetPositions(context, q)
        p = plant.CalcRelativeTransform(context, shoulder, ee).translation()
        return np.linalg.norm(p)

    lower, upper, qs = arm.random_q(samples, seed=0)
    result = {}
    for name, fn in (
        ("horizontal", horizontal),
        ("from_shoulder", from_shoulder),
    ):
        values = np.array([fn(q) for q in qs])
        best = float(values.max())
        for i in np.argsort(values)[-5:]:
            found = minimize(
                lambda q, fn=fn: -fn(q),
                qs[i],
                bounds=list(zip(lower, upper, strict=True)),
                method="L-BFGS-B",
            )
            best = max(best, -float(found.fun))
        result[name] = best
    return result


def random_contacts(arm, count, seed):
    """How often each body pair penetrates over random configurations, and
    how deep (m, from the signed distance)."""
    _, _, qs = arm.random_q(count, seed)
    stats = {}
    any_contact = any_not_disabled = 0
    for q in qs:
        pairs = {
            pair: entry
            for pair, entry in arm.contacts(q).items()
            if entry.get("distance", 0.0) < 0 or entry["point_pair"]
        }
        any_contact += bool(pairs)
        any_not_disabled += any(not v["srdf_disabled"] for v in pairs.values())
        for pair, value in pairs.items():
            entry = stats.setdefault(
                " / ".join(pair),
                dict(count=0, depths=[], srdf_disabled=value["srdf_disabled"]),
            )
            entry["count"] += 1
            entry["depths"].append(-value.get("distance", 0.0))
    for entry in stats.values():
        depths = entry.pop("depths")
        entry["min_depth"], entry["max_depth"] = min(depths), max(depths)
    ordered = dict(sorted(stats.items(), key=lambda kv: -kv[1]["count"]))
    return dict(
        configurations=count,
        with_contact=any_contact,
        with_contact_not_in_srdf=any_not_disabled,
        pairs=ordered,
    )


def check(models_dir, name, samples):
    spec = ARMS[name]
    timings = [Arm(models_dir, name).timings for _ in range(3)]
    arm = Arm(models_dir, name)
    plant = arm.plant
    efforts, transmissions = urdf_facts(models_dir / name / spec["urdf"])
    zero = np.zeros(plant.num_positions())
    ready = arm.q(spec["ready"])
    report = dict(
        timings=timings,
        welded_by_urdf=arm.welded_by_urdf,
        positions_unwelded=Arm(
            models_dir, name, weld=False
        ).plant.num_positions(),
        positions=plant.GetPositionNames(
            arm.model, add_model_instance_prefix=False
        ),
        joints=joint_rows(arm, efforts, transmissions),
        actuators_in_order=[
            plant.get_joint_actuator(i).joint().name()
            for i in plant.GetJointActuatorIndices(arm.model)
        ],
        masses={
            plant.get_body(b).name(): plant.get_body(b).default_mass()
            for b in plant.GetBodyIndices(arm.model)
        },
        collision_geometries=len(arm.proximity_geometries()[1]),
        ready_q=ready.round(4).tolist(),
        ee=spec["ee"],
        ee_zero=arm.ee_pose(zero),
        ee_ready=arm.ee_pose(ready),
        contacts_zero=arm.contacts(zero, max_distance=0.005),
        contacts_ready=arm.contacts(ready, max_distance=0.005),
        srdf_pairs=sorted(tuple(sorted(p)) for p in arm.disabled),
        drake_filtered_pairs=arm.drake_filtered_pairs(),
        reach=reach(arm, samples),
        random=random_contacts(arm, samples // 10, seed=1),
    )
    arm.remove_collision_filters()
    report["unfiltered_zero"] = arm.contacts(zero)
    report["unfiltered_random"] = random_contacts(arm, samples // 10, seed=1)
    return report


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models-dir", type=Path, default=MODELS_DIR)
    parser.add_argument("--arms", nargs="*", default=list(ARMS))
    parser.add_argument("--samples", type=int, default=5000)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    report = {
        name: check(args.models_dir, name, args.samples) for name in args.arms
    }

    def default(value):
        return value.tolist() if isinstance(value, np.ndarray) else str(value)

    def keys_to_str(value):
        if isinstance(value, dict):
            return {
                " / ".join(k) if isinstance(k, tuple) else k: keys_to_str(v)
                for k, v in value.items()
            }
        if isinstance(value, list):
            return [keys_to_str(v) for v in value]
        return value

    text = json.dumps(keys_to_str(report), indent=1, default=default)
    if args.json:
        args.json.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
