"""`import_arm` (issue 13, item 1): a robot description as packages ship it
(STL and COLLADA meshes named by package:// URIs, no SRDF) made into a
copy Drake loads with a SceneGraph, with the collision pairs it never
needs derived as MoveIt's setup assistant does.

The arm built here, in a ROS package `my_arm`:

    base_link -joint1 (z)- link1 -fixed- mount -joint2 (z)- link2
        -joint3 (y)- link3 -fixed- tool0

link2 is a cylinder on the axis of joint1 and joint2 that reaches down
into base_link's box: the two overlap at every configuration without
being neighbours in the chain (as a housing does). mount and tool0 have
no geometry, so link1 and link2 are adjacent through mount. link3 is too
high to reach base_link or link1.
"""

import json
import re
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from drake_imitation.core.io.atomic_files import MARKER
from drake_imitation.errors import ImitationError
from drake_imitation.station.arm_import import import_arm
from drake_imitation.station.srdf import (
    disabled_pairs,
    filter_pairs,
    self_contacts,
)

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

trimesh = pytest.importorskip("trimesh")  # the `arms` extra

INERTIA = (
    '<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
    'ixy="0" ixz="0" iyz="0"/></inertial>'
)


def link(name, visual=None, *collisions):
    parts = [f'<link name="{name}">']
    if visual:
        parts.append(
            f'<visual><geometry><mesh filename="{visual}"/></geometry></visual>'
        )
    for collision in collisions:
        parts.append(
            f'<collision><geometry><mesh filename="{collision}"/>'
            "</geometry></collision>"
        )
    return "".join(parts) + INERTIA + "</link>"


def joint(name, kind, parent, child, xyz="0 0 0", axis="0 0 1", limit=2.0):
    limits = (
        f'<axis xyz="{axis}"/><limit lower="{-limit}" upper="{limit}" '
        f'effort="10" velocity="1"/>'
        if kind != "fixed"
        else ""
    )
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
        f'<child link="{child}"/><origin xyz="{xyz}"/>{limits}</joint>'
    )


def box(extents, center):
    return trimesh.creation.box(
        extents, trimesh.transformations.translation_matrix(center)
    )


def cylinder(radius, height, center):
    return trimesh.creation.cylinder(
        radius,
        height,
        sections=24,
        transform=trimesh.transformations.translation_matrix(center),
    )


def make_package(root):
    """The arm of the module docstring in `root/my_arm`; returns its URDF.

    Its meshes are named every way a URDF names them: package://, a path
    relative to the URDF and file:// (link3's collision STL is named both
    by package:// and by a relative path). They are STL, COLLADA (base_link's
    visual, two colours) and one .obj with normals and a .mtl (link3's
    visual, which Drake loads as it is)."""
    package = root / "my_arm"
    meshes = package / "meshes"
    (package / "urdf").mkdir(parents=True)
    meshes.mkdir()
    (package / "package.xml").write_text(
        '<?xml version="1.0"?><package format="3"><name>my_arm</name>'
        "<version>1.0.0</version></package>\n"
    )
    base = box([0.2, 0.2, 0.1], [0, 0, 0.05])
    base.export(meshes / "base.stl")
    top = box([0.1, 0.1, 0.02], [0, 0, 0.11])
    base.visual.face_colors = [200, 200, 200, 255]
    top.visual.face_colors = [30, 80, 200, 255]
    (meshes / "base.dae").write_bytes(
        trimesh.exchange.dae.export_collada([base, top])
    )
    cylinder(0.04, 0.2, [0, 0, 0.1]).export(meshes / "link1.stl")
    cylinder(0.03, 0.1, [0, 0, 0]).export(meshes / "link2.stl")
    # A visual with many faces, to be simplified.
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.03)
    sphere.export(meshes / "link2_visual.stl")
    link3 = box([0.04, 0.04, 0.2], [0, 0, 0.1])
    link3.export(meshes / "link3.stl")
    (meshes / "link3.mtl").write_text("newmtl grey\nKd 0.5 0.5 0.5\n")
    obj = link3.export(file_type="obj", include_normals=True)
    (meshes / "link3.obj").write_text("mtllib link3.mtl\n" + obj)
    urdf = package / "urdf" / "my_arm.urdf"
    pkg = "package://my_arm/meshes"
    urdf.write_text(
        '<?xml version="1.0"?>\n<!-- a test arm -->\n<robot name="my_arm">\n'
        + "\n".join(
            [
                link("base_link", f"{pkg}/base.dae", f"{pkg}/base.stl"),
                joint("joint1", "revolute", "base_link", "link1", "0 0 0.1"),
                link("link1", f"{pkg}/link1.stl", f"{pkg}/link1.stl"),
                joint("mount_joint", "fixed", "link1", "mount"),
                link("mount"),
                joint("joint2", "revolute", "mount", "link2"),
                link(
                    "link2",
                    f"file://{meshes / 'link2_visual.stl'}",
                    "../meshes/link2.stl",
                ),
                joint(
                    "joint3",
                    "revolute",
                    "link2",
                    "link3",
                    "0 0 0.3",
                    "0 1 0",
                    1.5,
                ),
                link(  # one STL named two ways
                    "link3",
                    "../meshes/link3.obj",
                    f"{pkg}/link3.stl",
                    "../meshes/link3.stl",
                ),
                joint("tool_joint", "fixed", "link3", "tool0", "0 0 0.2"),
                link("tool0"),
                "<!-- <link name='old'><visual><geometry>"
                "<mesh filename='gone.stl'/></geometry></visual></link> -->",
                '<transmission name="t1"><type>transmission_interface/'
                'SimpleTransmission</type><joint name="joint1">'
                "<hardwareInterface>EffortJointInterface</hardwareInterface>"
                '</joint><actuator name="motor1"/></transmission>',
            ]
        )
        + "\n</robot>\n"
    )
    return urdf


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """The test arm, imported once: (its URDF, the report)."""
    root = tmp_path_factory.mktemp("arm")
    urdf = make_package(root / "src")
    return urdf, import_arm(urdf, root / "out", samples=200)


def load(path, package=None):
    """The model in a plant with a SceneGraph, its base welded, finalized:
    (diagram, plant, scene_graph, model instance)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    if package is not None:
        parser.package_map().Add("my_arm", str(package))
    (arm,) = parser.AddModels(str(path))
    plant.WeldFrames(
        plant.world_frame(), plant.GetFrameByName("base_link", arm)
    )
    plant.Finalize()
    return builder.Build(), plant, scene_graph, arm


def test_the_copy_loads_in_drake_where_the_original_does_not(imported):
    urdf, report = imported
    with pytest.raises(RuntimeError, match="unsupported extension '.stl'"):
        load(urdf, package=urdf.parent.parent)
    # The copy needs no package map: it names only its own files.
    diagram, plant, _, arm = load(report.model)
    assert plant.num_positions(arm) == 3
    assert plant.num_actuators() == 1  # joint1's transmission
    diagram.CreateDefaultContext()


def test_the_report_says_what_changed(imported):
    urdf, report = imported
    meshes = {(m.role, Path(m.source).name): m for m in report.meshes}
    assert len(meshes) == 8  # link1.stl converted once per role
    converted = report.by_action("converted")
    assert len(converted) == 7
    (copied,) = report.by_action("copied")
    assert copied.source == "../meshes/link3.obj"
    assert copied.output == "meshes/visual/link3/link3.obj"
    assert (Path(report.out_dir) / "meshes/visual/link3/link3.mtl").is_file()
    assert meshes["collision", "link2.stl"].output == (
        "meshes/collision/link2_hull.obj"
    )
    base = meshes["visual", "base.dae"]
    assert base.action == "converted" and "2 colours" in base.note
    assert (Path(report.out_dir) / "meshes/visual/base.mtl").is_file()
    sphere = meshes["visual", "link2_visual.stl"]
    assert sphere.faces_in == 5120 and sphere.faces_out < sphere.faces_in
    assert meshes["visual", "link1.stl"].uses == 1
    assert meshes["collision", "link3.stl"].uses == 2
    assert all(m.bytes_out > 0 for m in report.meshes)
    assert report.paths_rewritten == 9
    assert report.missing_actuators == ["joint2", "joint3"]
    assert report.world_weld is None and report.floating_bases == ["base_link"]
    assert report.srdf_source is None
    assert report.srdf == str(Path(report.out_dir) / "my_arm.srdf")
    line = report.summary()
    assert "\n" not in line
    for text in (
        "7 meshes converted to OBJ",
        "1 copied",
        "9 mesh paths rewritten",
        "2 joints without an actuator",
        "joint2, joint3",
        "base floats (base_link",
        "SRDF derived: 6 pairs (3 Adjacent, 1 Always, 2 Never; 200",
    ):
        assert text in line, line
    written = json.loads(
        (Path(report.out_dir) / "import_report.json").read_text()
    )
    assert written["missing_actuators"] == ["joint2", "joint3"]
    assert len(written["meshes"]) == 8
    assert (Path(report.out_dir) / MARKER).is_file()


def test_only_the_mesh_filenames_change(imported):
    urdf, report = imported
    original, copy = urdf.read_text(), Path(report.model).read_text()
    assert "package://" not in copy and "file://" not in copy
    names = re.findall(r'<mesh filename="([^"]*)"', copy)
    assert len(names) == 9
    for name in names:
        assert (Path(report.out_dir) / name).is_file(), name
    # The comment's mesh is left alone, and so is everything else.
    assert "<mesh filename='gone.stl'/>" in copy

    def without_meshes(text):
        text = re.sub(r'<mesh filename="[^"]*"', "<mesh", text)
        return re.sub(r"<!-- Drake-ready copy .*?-->\n", "", text, flags=re.S)

    assert without_meshes(copy) == without_meshes(original)


def test_the_derived_srdf_has_the_pairs_moveit_would_disable(imported):
    _, report = imported
    root = ElementTree.parse(report.srdf).getroot()
    assert root.get("name") == "my_arm"
    found = {
        (e.get("link1"), e.get("link2")): e.get("reason")
        for e in root.iter("disable_collisions")
    }
    assert found == {
        ("base_link", "link1"): "Adjacent",
        ("link1", "link2"): "Adjacent",  # through mount, which has no geometry
        ("link2", "link3"): "Adjacent",
        ("base_link", "link2"): "Always",  # they overlap at every pose
        ("base_link", "link3"): "Never",
        ("link1", "link3"): "Never",
    }
    assert [(p.link1, p.link2, p.reason) for p in report.derived_pairs] == [
        (a, b, reason) for (a, b), reason in found.items()
    ]


def test_the_derived_pairs_free_the_arm_of_self_contact(imported):
    _, report = imported
    diagram, plant, scene_graph, arm = load(report.model)
    context = diagram.CreateDefaultContext()
    touching = {
        frozenset((a, b))
        for a, b, _ in self_contacts(plant, scene_graph, arm, context)
    }
    # Drake filters only the pairs a joint joins: not the overlap, nor
    # link1 and link2 (joined through mount).
    assert touching == {
        frozenset(("base_link", "link2")),
        frozenset(("link1", "link2")),
    }
    pairs = disabled_pairs(report.srdf, "srdf")
    filter_pairs(plant, scene_graph, arm, pairs, "srdf")
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    rng = np.random.default_rng(7)
    for q in [np.zeros(3), *rng.uniform(-1.5, 1.5, (20, 3))]:
        plant.SetPositions(plant_context, arm, q)
        assert self_contacts(plant, scene_graph, arm, context) == [], q


def test_importing_again_writes_the_same_files(imported, tmp_path):
    urdf, report = imported
    again = import_arm(urdf, tmp_path / "again", samples=200)
    first, second = Path(report.out_dir), Path(again.out_dir)
    files = sorted(
        p.relative_to(first)
        for p in first.rglob("*")
        if p.is_file() and p.name != MARKER
    )
    assert len(files) == 13
    for name in files:
        if name.name == "import_report.json":
            continue  # it names the output folder
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    assert again.derived_pairs == report.derived_pairs


def test_an_srdf_shipped_beside_the_model_is_copied(tmp_path):
    urdf = make_package(tmp_path / "src")
    srdf = urdf.parent.parent / "srdf" / "my_arm.srdf"
    srdf.parent.mkdir()
    srdf.write_text(
        '<robot name="my_arm"><disable_collisions link1="base_link" '
        'link2="link2" reason="Never"/></robot>\n'
    )
    report = import_arm(urdf, tmp_path / "out", simplify=False)
    assert report.srdf_source == str(srdf)
    assert report.derived_pairs == [] and report.samples == 0
    assert Path(report.srdf).read_bytes() == srdf.read_bytes()
    assert "SRDF copied from" in report.summary()
    assert "not simplified" in {
        m.note.split("; ")[-1] for m in report.by_action("converted")
    }
    srdf.write_text(
        '<robot><disable_collisions link1="base_link" link2="elbow"/></robot>'
    )
    with pytest.raises(ImitationError, match="my_arm.srdf.*no link 'elbow'"):
        import_arm(urdf, tmp_path / "out2", simplify=False)
    assert not (tmp_path / "out2").exists()


def test_an_sdformat_model_is_imported(tmp_path):
    cylinder(0.05, 0.2, [0, 0, 0.1]).export(tmp_path / "post.stl")
    sdf = tmp_path / "post.sdf"
    sdf.write_text(
        '<?xml version="1.0"?><sdf version="1.9"><model name="post">'
        '<link name="base"><collision name="c"><geometry><mesh>'
        "<uri>post.stl</uri></mesh></geometry></collision>"
        '<visual name="v"><geometry><mesh><uri>post.stl</uri>'
        "<scale>1 1 1</scale></mesh></geometry></visual></link>"
        "</model></sdf>\n"
    )
    report = import_arm(tmp_path / "post.sdf", tmp_path / "out")
    assert report.format == "SDFormat" and report.paths_rewritten == 2
    assert report.floating_bases == ["base"] and report.derived_pairs == []
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    Parser(plant).AddModels(report.model)
    plant.Finalize()


def test_obj_meshes_are_converted_copied_or_referenced(tmp_path):
    """A visual .obj without normals is converted (Drake's renderers need
    them); one whose .mtl lies outside its folder is named where it is.
    A mesh's scale (here millimetres) stays in the model and counts in the
    collision hull's tolerance."""
    cube = box([100, 100, 100], [0, 0, 0])
    (tmp_path / "sub").mkdir()
    (tmp_path / "shared.mtl").write_text("newmtl red\nKd 1 0 0\n")
    obj = cube.export(file_type="obj", include_normals=True)
    (tmp_path / "sub" / "shaded.obj").write_text("mtllib ../shared.mtl\n" + obj)
    (tmp_path / "bare.obj").write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in cube.vertices)
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in cube.faces)
    )
    cube.export(tmp_path / "cube.stl")
    mm = 'scale="0.001 0.001 0.001"'
    (tmp_path / "cube.urdf").write_text(
        '<robot name="cube"><link name="cube">'
        f'<visual><geometry><mesh filename="sub/shaded.obj" {mm}/>'
        "</geometry></visual>"
        f'<visual><geometry><mesh filename="bare.obj" {mm}/></geometry>'
        "</visual>"
        f"<collision><geometry><mesh filename='cube.stl' {mm}/></geometry>"
        "</collision></link></robot>"
    )
    report = import_arm(tmp_path / "cube.urdf", tmp_path / "out")
    shaded, bare, hull = report.meshes
    assert shaded.action == "referenced"
    assert shaded.output == str(tmp_path / "sub" / "shaded.obj")
    assert bare.action == "converted" and "needs vertex normals" in bare.note
    assert hull.output == "meshes/collision/cube_hull.obj"
    copy = Path(report.model).read_text()
    assert copy.count(mm) == 3
    assert "<mesh filename='meshes/collision/cube_hull.obj'" in copy
    written = (Path(report.out_dir) / bare.output).read_text()
    assert "\nvn " in written
    # With a renderer, Drake refuses a visual .obj without normals.
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    with pytest.raises(RuntimeError, match="OBJ has no normals"):
        Parser(plant).AddModels(str(tmp_path / "cube.urdf"))
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    Parser(plant).AddModels(report.model)


def broken(tmp_path, case):
    """A package whose URDF has one fault; returns (the file to import,
    the message's pattern)."""
    urdf = make_package(tmp_path / "src")
    meshes = urdf.parent.parent / "meshes"
    text = urdf.read_text()
    if case == "missing file":
        return tmp_path / "nothing.urdf", "nothing.urdf: no such model file"
    if case == "not XML":
        urdf.write_text(text[:200])
        return urdf, "my_arm.urdf: not XML"
    if case == "not a URDF":
        urdf.write_text("<mujoco/>")
        return urdf, r"my_arm.urdf: not a URDF file: its root element is"
    if case == "xacro":
        xacro = urdf.with_suffix(".urdf.xacro")
        xacro.write_text(text)
        return xacro, "my_arm.urdf.xacro: .*run xacro first"
    if case == "missing mesh":
        (meshes / "link1.stl").unlink()
        return urdf, (
            r"my_arm.urdf: visual mesh 'package://my_arm/meshes/link1.stl' "
            r"of link 'link1': not found"
        )
    if case == "unknown package":
        urdf.write_text(text.replace("package://my_arm/", "package://other/"))
        return urdf, "link 'base_link': no package 'other' above"
    if case == "unreadable mesh":
        (meshes / "link1.stl").write_bytes(b"\0" * 300)
        return urdf, r"link 'link1': .*link1.stl: holds no triangles"
    if case == "unreadable collada":
        (meshes / "base.dae").write_text("<COLLADA>")
        return urdf, "base.dae: trimesh cannot read it"
    raise AssertionError(case)


@pytest.mark.parametrize(
    "case",
    [
        "missing file",
        "not XML",
        "not a URDF",
        "xacro",
        "missing mesh",
        "unknown package",
        "unreadable mesh",
        "unreadable collada",
    ],
)
def test_bad_input_names_the_file(tmp_path, case):
    path, pattern = broken(tmp_path, case)
    out = tmp_path / "out"
    with pytest.raises(ImitationError, match=pattern):
        import_arm(path, out, derive_pairs=False, simplify=False)
    assert not out.exists()  # nothing half-written is left
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_an_existing_output_folder_is_not_replaced_unasked(tmp_path):
    urdf = make_package(tmp_path / "src")
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    with pytest.raises(ImitationError, match="exists and is not empty"):
        import_arm(urdf, out, simplify=False)
    with pytest.raises(ImitationError, match="not written by drake-imitat"):
        import_arm(urdf, out, overwrite=True, simplify=False)
    assert (out / "mine.txt").read_text() == "keep me"
    (out / "mine.txt").unlink()
    import_arm(urdf, out, simplify=False, derive_pairs=False)
    with pytest.raises(ImitationError, match="pass --overwrite"):
        import_arm(urdf, out, simplify=False, derive_pairs=False)
    import_arm(urdf, out, overwrite=True, simplify=False, derive_pairs=False)


def ur5_urdf():
    import importlib.metadata

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (the arms extra)")
    path = Path(
        dist.locate_file(
            "cmeel.prefix/share/example-robot-data/robots/ur_description/"
            "urdf/ur5_robot.urdf"
        )
    )
    if not path.is_file():
        pytest.skip(f"example-robot-data {dist.version} has no {path.name}")
    return path


def test_the_ur5_of_example_robot_data_is_imported(tmp_path):
    """The real source: package://example-robot-data/... paths, COLLADA
    visuals and STL collisions, a world link, transmissions, and its SRDF
    (named after the robot, in the sibling srdf/ folder)."""
    urdf = ur5_urdf()
    report = import_arm(urdf, tmp_path / "ur5", simplify=False)
    assert len(report.by_action("converted")) == 14
    assert report.paths_rewritten == 14
    assert report.world_weld == "world_joint" and report.missing_actuators == []
    assert report.srdf_source == str(urdf.parent.parent / "srdf" / "ur5.srdf")
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    (arm,) = Parser(plant).AddModels(report.model)
    plant.Finalize()
    assert plant.num_positions(arm) == 6


def test_a_scenario_may_name_the_raw_model(tmp_path, monkeypatch):
    """Loading a scenario whose imitator is the raw URDF (STL and COLLADA
    meshes under package:// names) imports it once into the cache and
    uses the copy: the station builds, and a second load finds the copy."""
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.station import build_station

    monkeypatch.setenv("DRAKE_IMITATION_CACHE", str(tmp_path / "cache"))
    urdf = make_package(tmp_path)
    root = Path(__file__).resolve().parent.parent
    text = (root / "scenarios" / "pick_and_place_robot.yaml").read_text()
    old = text[
        text.index("imitator:\n") : text.index(
            "\n\n", text.index("imitator:\n")
        )
    ]
    text = text.replace(
        old,
        f"imitator:\n  file: {urdf}\n  base_frame: base_link\n"
        f"  end_effector_frame: tool0\n  base_position: [-0.05, 0.0, 0.72]\n"
        f"  initial_positions: [0.0, 0.3, 0.5]",
    )
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    scenario = load_scenario(path)
    copy = Path(scenario.imitator.file)
    assert copy.parent.parent == tmp_path / "cache" and copy.name == urdf.name
    assert Path(scenario.imitator.srdf).suffix == ".srdf"  # derived
    station = build_station(
        scenario,
        scenario.imitator,
        scenario.reproduction.placements,
        field="imitator",
        record_rate=5.0,
    )
    assert station.plant.num_actuated_dofs(station.arm) == 3
    stamp = copy.stat().st_mtime_ns
    assert load_scenario(path).imitator.file == str(copy)
    assert copy.stat().st_mtime_ns == stamp  # imported once
