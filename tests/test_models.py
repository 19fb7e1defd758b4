"""Checks of the SDFormat models in models/ (kinematics, limits, geometry)."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Role, Sphere
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    CoulombFriction,
)
from pydrake.multibody.tree import (
    BodyIndex,
    ModelInstanceIndex,
    RevoluteJoint,
)
from pydrake.systems.framework import DiagramBuilder

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
PACKAGE_XML = MODELS_DIR / "package.xml"

HUMAN_JOINTS = [
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "wrist_pronation",
    "wrist_flexion",
    "wrist_deviation",
]
SCHUNK_JOINTS = [f"joint{i}" for i in range(1, 7)]
ARM_JOINTS = {"human_arm": HUMAN_JOINTS, "schunk_arm": SCHUNK_JOINTS}
SHOULDER_JOINT = {"human_arm": "shoulder_flexion", "schunk_arm": "joint2"}


def _parser(plant):
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    return parser


def _load(name, weld=None):
    """Returns (plant, scene_graph, diagram, model) for one model file.

    If `weld` is a frame name, that frame is welded to the world.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.001)
    (model,) = _parser(plant).AddModels(
        url=f"package://drake_imitation/{name}.sdf"
    )
    if weld is not None:
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(weld, model))
    plant.Finalize()
    diagram = builder.Build()
    return plant, scene_graph, diagram, model


class Arm:
    """A finalized plant holding one arm welded at its base."""

    def __init__(self, name):
        self.name = name
        self.plant, self.scene_graph, self.diagram, self.model = _load(
            name, weld="base"
        )
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyContextFromRoot(self.context)
        self.tool = self.plant.GetFrameByName("tool", self.model)
        joint = self.plant.GetJointByName(SHOULDER_JOINT[name], self.model)
        # Shoulder point: origin of the shoulder joint's frame on its parent
        # (fixed while the joint moves).
        self.shoulder_frame = joint.frame_on_parent()

    def set_q(self, q):
        self.plant.SetPositions(self.plant_context, self.model, q)

    def shoulder(self):
        return self.shoulder_frame.CalcPoseInWorld(
            self.plant_context
        ).translation()

    def tool_position(self, q=None):
        if q is not None:
            self.set_q(q)
        return self.tool.CalcPoseInWorld(self.plant_context).translation()


@pytest.fixture(scope="module", params=["human_arm", "schunk_arm"])
def arm(request):
    return Arm(request.param)


@pytest.fixture(scope="module")
def human():
    return Arm("human_arm")


@pytest.fixture(scope="module")
def schunk():
    return Arm("schunk_arm")


def test_package_xml_names_the_package():
    text = PACKAGE_XML.read_text()
    assert 'format="2"' in text
    assert "<name>drake_imitation</name>" in text


@pytest.mark.parametrize(
    "name", ["human_arm", "schunk_arm", "cup", "table", "target_pad"]
)
def test_every_model_parses_with_valid_bodies(name):
    plant, scene_graph, _, model = _load(name)
    assert plant.GetModelInstanceName(model) == name
    inspector = scene_graph.model_inspector()
    for index in plant.GetBodyIndices(model):
        body = plant.get_body(index)
        assert body.default_mass() > 0, body.name()
        assert body.default_spatial_inertia().IsPhysicallyValid(), body.name()
        visuals = inspector.GetGeometries(
            plant.GetBodyFrameIdOrThrow(body.index()), Role.kIllustration
        )
        assert visuals, f"{body.name()} has no visual geometry"
        if name in ("human_arm", "schunk_arm"):
            collisions = plant.GetCollisionGeometriesForBody(body)
            assert collisions, f"{body.name()} has no collision geometry"


def test_all_models_fit_in_one_plant():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.001)
    parser = _parser(plant)
    for name in ["human_arm", "schunk_arm", "cup", "table", "target_pad"]:
        parser.AddModels(url=f"package://drake_imitation/{name}.sdf")
    for model, frame in [
        ("human_arm", "base"),
        ("schunk_arm", "base"),
        ("table", "table"),
    ]:
        instance = plant.GetModelInstanceByName(model)
        plant.WeldFrames(
            plant.world_frame(), plant.GetFrameByName(frame, instance)
        )
    plant.Finalize()
    # 7 + 6 arm joints + cup free body (7) + target pad free body (7).
    assert plant.num_positions() == 7 + 6 + 7 + 7
    assert plant.num_actuators() == 13


def test_arm_joints_and_limits(arm):
    plant, model = arm.plant, arm.model
    expected = ARM_JOINTS[arm.name]
    assert plant.num_positions(model) == len(expected)
    names = [
        plant.get_joint(i).name()
        for i in plant.GetJointIndices(model)
        if plant.get_joint(i).num_positions() > 0
    ]
    assert names == expected
    for name in expected:
        joint = plant.GetJointByName(name, model)
        assert isinstance(joint, RevoluteJoint)
        lower = joint.position_lower_limits()[0]
        upper = joint.position_upper_limits()[0]
        assert np.isfinite(lower) and np.isfinite(upper), name
        assert lower < upper, name
        assert np.isfinite(joint.velocity_upper_limits()[0]), name


def test_human_limits_are_as_specified(human):
    expected = {
        "shoulder_flexion": (-1.0, 3.0),
        "shoulder_abduction": (-0.5, 2.5),
        "shoulder_rotation": (-1.5, 1.5),
        "elbow_flexion": (0.0, 2.6),
        "wrist_pronation": (-1.5, 1.5),
        "wrist_flexion": (-1.2, 1.2),
        "wrist_deviation": (-0.5, 0.6),
    }
    for name, (lower, upper) in expected.items():
        joint = human.plant.GetJointByName(name, human.model)
        assert joint.position_lower_limits()[0] == pytest.approx(lower)
        assert joint.position_upper_limits()[0] == pytest.approx(upper)


def test_human_tool_hangs_065_below_shoulder(human):
    shoulder = human.shoulder()
    np.testing.assert_allclose(shoulder, [0, 0, 0], atol=1e-12)
    tool = human.tool_position(np.zeros(7))
    np.testing.assert_allclose(tool - shoulder, [0, 0, -0.65], atol=1e-9)
    # Tool +z (approach direction) points out of the hand: down at q = 0.
    rotation = human.tool.CalcPoseInWorld(human.plant_context).rotation()
    np.testing.assert_allclose(rotation.matrix()[:, 2], [0, 0, -1], atol=1e-9)


def test_schunk_tool_points_up_at_zero(schunk):
    tool = schunk.tool_position(np.zeros(6))
    np.testing.assert_allclose(tool, [0, 0, 0.30 + 0.35 + 0.30 + 0.25])
    np.testing.assert_allclose(schunk.shoulder(), [0, 0, 0.30], atol=1e-12)
    np.testing.assert_allclose(tool - schunk.shoulder(), [0, 0, 0.9])


def _max_reach(arm, num_samples=3000, seed=0):
    plant, model = arm.plant, arm.model
    lower = plant.GetPositionLowerLimits()
    upper = plant.GetPositionUpperLimits()
    rng = np.random.default_rng(seed)
    shoulder = arm.shoulder()
    best = 0.0
    for _ in range(num_samples):
        q = rng.uniform(lower, upper)
        plant.SetPositions(arm.plant_context, model, q)
        best = max(best, np.linalg.norm(arm.tool_position() - shoulder))
    return best


def test_human_reach(human):
    assert 0.6 <= _max_reach(human) <= 0.7


def test_schunk_reach(schunk):
    assert 0.85 <= _max_reach(schunk) <= 0.95


def _human_q(**angles):
    q = np.zeros(7)
    for name, value in angles.items():
        q[HUMAN_JOINTS.index(name)] = value
    return q


def test_human_joint_signs(human):
    shoulder = human.shoulder()
    forward = human.tool_position(_human_q(shoulder_flexion=np.pi / 2))
    np.testing.assert_allclose(forward - shoulder, [0.65, 0, 0], atol=1e-9)
    sideways = human.tool_position(_human_q(shoulder_abduction=0.5))
    assert sideways[1] - shoulder[1] < -0.2
    bent = human.tool_position(_human_q(elbow_flexion=np.pi / 2))
    np.testing.assert_allclose(bent - shoulder, [0.35, 0, -0.30], atol=1e-9)


def test_schunk_has_no_self_collision_at_zero(schunk):
    schunk.set_q(np.zeros(6))
    query = schunk.scene_graph.get_query_output_port().Eval(
        schunk.scene_graph.GetMyContextFromRoot(schunk.context)
    )
    assert query.ComputePointPairPenetration() == []


def _collision_geometries(plant, scene_graph, body_name):
    body = plant.GetBodyByName(body_name)
    inspector = scene_graph.model_inspector()
    return inspector, plant.GetCollisionGeometriesForBody(body)


def test_cup_collision_spheres():
    plant, scene_graph, _, _ = _load("cup")
    body = plant.GetBodyByName("cup")
    assert body.default_mass() == pytest.approx(0.2)
    assert body.is_floating_base_body()
    inspector, geometries = _collision_geometries(plant, scene_graph, "cup")
    assert len(geometries) == 12
    lowest = np.inf
    highest = -np.inf
    for geometry in geometries:
        shape = inspector.GetShape(geometry)
        assert isinstance(shape, Sphere)
        z = inspector.GetPoseInFrame(geometry).translation()[2]
        lowest = min(lowest, z - shape.radius())
        highest = max(highest, z + shape.radius())
    assert lowest == pytest.approx(-0.05)
    assert highest == pytest.approx(0.05)


def test_table_top_is_at_origin():
    plant, scene_graph, _, _ = _load("table", weld="table")
    inspector, geometries = _collision_geometries(plant, scene_graph, "table")
    assert len(geometries) == 1
    box = inspector.GetShape(geometries[0])
    z = inspector.GetPoseInFrame(geometries[0]).translation()[2]
    assert (box.width(), box.depth(), box.height()) == pytest.approx(
        (0.8, 1.4, 0.04)
    )
    assert z + box.height() / 2 == pytest.approx(0.0)


def test_target_pad_is_visual_only():
    plant, scene_graph, _, _ = _load("target_pad", weld="target_pad")
    _, geometries = _collision_geometries(plant, scene_graph, "target_pad")
    assert geometries == []
    assert plant.GetBodyByName("target_pad").default_mass() == pytest.approx(
        0.01
    )


# ------------------------------------------- add_model_file (parsed as text)


def _model_digest(name, parse):
    """Everything a world takes from one model file: bodies (mass,
    inertia), joints (type, limits, damping), frames, and every geometry
    (name, role, shape, pose, its illustration colour and proximity
    properties), parsed with `parse(parser, path)` into a new plant."""
    from drake_imitation.station.models import make_parser

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.001)
    parse(make_parser(plant), str(MODELS_DIR / f"{name}.sdf"))
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    digest = []
    for i in range(1, plant.num_bodies()):  # the world's mass is NaN
        body = plant.get_body(BodyIndex(i))
        inertia = body.default_spatial_inertia()
        digest.append(
            (
                body.name(),
                body.default_mass(),
                tuple(inertia.get_com().tolist()),
                inertia.CalcRotationalInertia().get_moments().tolist(),
            )
        )
        frame = plant.GetBodyFrameIdOrThrow(body.index())
        for role in (Role.kIllustration, Role.kProximity):
            for g in inspector.GetGeometries(frame, role):
                properties = inspector.GetProperties(g, role)
                digest.append(
                    (
                        inspector.GetName(g),
                        str(role),
                        repr(inspector.GetShape(g)),
                        inspector.GetPoseInFrame(g).GetAsMatrix4().tolist(),
                        _properties(properties),
                    )
                )
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        digest.append(
            (
                joint.name(),
                joint.type_name(),
                joint.position_lower_limits().tolist(),
                joint.position_upper_limits().tolist(),
                joint.velocity_upper_limits().tolist(),
                joint.default_damping_vector().tolist(),
            )
        )
    digest += sorted(
        (plant.get_frame(f).name(), plant.get_frame(f).body().name())
        for m in range(plant.num_model_instances())
        for f in plant.GetFrameIndices(ModelInstanceIndex(m))
    )
    return digest


def _properties(properties):
    """A geometry's properties as sorted (group, name, value)."""

    def plain(value):
        if isinstance(value, CoulombFriction):
            return (value.static_friction(), value.dynamic_friction())
        return repr(value)

    return sorted(
        (group, name, plain(value.get_value()))
        for group in properties.GetGroupNames()
        for name, value in properties.GetPropertiesInGroup(group).items()
    )


@pytest.mark.parametrize(
    "name", sorted(p.stem for p in MODELS_DIR.glob("*.sdf"))
)
def test_add_model_file_gives_the_model_of_the_file(name):
    from drake_imitation.station.models import add_model_file

    by_file = _model_digest(name, lambda parser, f: parser.AddModels(f))
    assert _model_digest(name, add_model_file) == by_file


MESH_SDF = """<?xml version="1.0"?>
<sdf version="1.9">
  <model name="meshed">
    <link name="body">
      <visual name="v">
        <geometry><mesh><uri>{uri}</uri></mesh></geometry>
      </visual>
    </link>
  </model>
</sdf>
"""


def test_add_model_file_reads_a_mesh_relative_to_the_file(tmp_path):
    """A reference relative to the file cannot be resolved from a string:
    such a file goes to Drake's file parser, and its mesh is found."""
    from drake_imitation.station.models import add_model_file, make_parser

    (tmp_path / "meshes").mkdir()
    mesh = tmp_path / "meshes" / "tri.obj"
    mesh.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    sdf = tmp_path / "meshed.sdf"
    sdf.write_text(MESH_SDF.format(uri="meshes/tri.obj"))
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    (model,) = add_model_file(make_parser(plant), str(sdf))
    plant.Finalize()
    assert plant.GetModelInstanceName(model) == "meshed"
    inspector = scene_graph.model_inspector()
    body = plant.GetBodyByName("body", model)
    (visual,) = inspector.GetGeometries(
        plant.GetBodyFrameIdOrThrow(body.index()), Role.kIllustration
    )
    assert Path(inspector.GetShape(visual).source().path()) == mesh


@pytest.mark.parametrize(
    "text",
    [
        '<sdf version="1.9"><model name="broken"',  # not XML
        '<sdf version="1.9"><model name="broken"><link name="a"/>'
        '<joint name="j" type="revolute"><parent>a</parent>'
        "<child>nowhere</child></joint></model></sdf>",
    ],
)
def test_a_broken_model_file_is_the_error_of_the_file(tmp_path, text):
    """The error of a file that does not parse is Drake's for the file
    (an XML error names the file), not the text's."""
    from pydrake.multibody.plant import MultibodyPlant

    from drake_imitation.errors import ScenarioError
    from drake_imitation.station.models import add_object_model, make_parser

    sdf = tmp_path / "broken.sdf"
    sdf.write_text(text)
    plant = MultibodyPlant(0.0)  # (a parser does not keep it alive)
    with pytest.raises(RuntimeError) as drake:
        make_parser(plant).AddModels(str(sdf))
    plant = MultibodyPlant(0.0)
    with pytest.raises(ScenarioError) as error:
        add_object_model(make_parser(plant), str(sdf), "objects[0].file")
    assert str(error.value) == (
        f"objects[0].file: cannot load {sdf}: {drake.value}"
    )


def test_a_warning_about_a_model_file_names_the_file(tmp_path, caplog):
    """Drake calls a string `<literal-string>.sdf` in its warnings: those
    of a file parsed from its text name the file."""
    from pydrake.multibody.plant import MultibodyPlant

    from drake_imitation.station.models import add_model_file, make_parser

    sdf = tmp_path / "sensed.sdf"
    sdf.write_text(
        '<?xml version="1.0"?>\n<sdf version="1.9"><model name="sensed">'
        '<link name="a"><sensor name="s" type="camera"/></link>'
        "</model></sdf>\n"
    )
    plant = MultibodyPlant(0.0)  # (a parser does not keep it alive)
    with caplog.at_level("WARNING", logger="drake"):
        add_model_file(make_parser(plant), str(sdf))
    (warning,) = [
        r.getMessage() for r in caplog.records if "sensor" in r.getMessage()
    ]
    assert warning.startswith(f"{sdf}:2: warning: ")
    assert "<literal-string>" not in warning
