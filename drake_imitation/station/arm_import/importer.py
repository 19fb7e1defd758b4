"""`import_arm`: a robot description read, its meshes converted, its
collision pairs copied or derived, and the Drake-ready copy written and
checked."""

import dataclasses
import json
import shutil
import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from drake_imitation.core.io.atomic_files import output_folder
from drake_imitation.errors import ImitationError, ScenarioError
from drake_imitation.station.arm_import.descriptions import (
    _check_rewritten,
    _edit_meshes,
    _plan_meshes,
    _with_header,
    _write_mesh,
)
from drake_imitation.station.arm_import.pairs import _derive_pairs, _srdf_text
from drake_imitation.station.arm_import.report import REPORT_FILE, ImportReport
from drake_imitation.station.models import add_missing_actuators
from drake_imitation.station.srdf import disabled_pairs

#: Random configurations sampled to derive the never-needed pairs, and the
#: seed that makes them (and so the SRDF) the same on every run. On the
#: SO-101, 300 called a pair "Never" that 1000 and 5000 find in contact;
#: 1000 take 0.5 s there.
DEFAULT_SAMPLES = 1000
DEFAULT_SEED = 0


_FORMATS = {".urdf": ("URDF", "robot"), ".sdf": ("SDFormat", "sdf")}


def import_arm(
    model_path,
    out_dir,
    *,
    overwrite: bool = False,
    srdf=None,
    derive_pairs: bool = True,
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
    simplify: bool = True,
) -> ImportReport:
    """Writes a Drake-ready copy of a robot description into `out_dir`.

    Args:
        model_path: A URDF (.urdf) or SDFormat (.sdf) file.
        out_dir: The output folder: the copy (same file name), its meshes
            under `meshes/visual/` and `meshes/collision/`, the SRDF and
            `import_report.json`. Written atomically (see
            `core.io.atomic_files.output_folder`).
        overwrite: Replace an `out_dir` that an earlier run wrote.
        srdf: The model's SRDF; by default the one beside the model or in
            a sibling `srdf/` folder, named after the model file or its
            robot, if any.
        derive_pairs: Without an SRDF, derive the pairs to disable and
            write them as `<model stem>.srdf`.
        samples: Random configurations (within the joint limits) checked
            to derive the pairs.
        seed: The seed of those configurations.
        simplify: Simplify the visual meshes (within VISUAL_TOLERANCE of
            their size); else convert every face.

    Returns:
        What was written and changed.

    Raises:
        ImitationError: a missing or unreadable model, SRDF or mesh, an
            unsupported format, or a model Drake cannot load even after
            conversion; the message names the file (and the link).
    """
    start = time.perf_counter()
    if not isinstance(samples, int | np.integer) or samples < 1:
        raise ImitationError(f"samples: at least 1, got {samples!r}")
    model = _read_model(Path(model_path))
    srdf_source = (
        _find_srdf(model) if srdf is None else _existing(Path(srdf), "SRDF")
    )
    plans = _plan_meshes(model)  # filename -> plan; one plan per file
    unique = list({id(p): p for p in plans.values()}.values())
    inputs = [model.path] + ([srdf_source] if srdf_source else [])
    for plan in unique:
        inputs += [plan.path, *plan.dependencies]
    out_dir = Path(out_dir)
    with output_folder(out_dir, overwrite, inputs=inputs) as work:
        convert_start = time.perf_counter()
        changes = {id(p): _write_mesh(model, p, work, simplify) for p in unique}
        convert_s = time.perf_counter() - convert_start
        text, rewritten = _edit_meshes(
            model, lambda ref: changes[id(plans[ref.key])].output
        )
        copy = work / model.path.name
        copy.write_text(_with_header(text, model))
        _check_rewritten(copy, model, changes.values())
        loaded = _load_copy(copy, model)
        derive_start = time.perf_counter()
        pairs, srdf_written, used = [], None, 0
        if srdf_source is not None:
            _check_srdf(srdf_source, loaded)
            srdf_written = srdf_source.name
            shutil.copyfile(srdf_source, work / srdf_written)
        elif derive_pairs:
            used = samples
            pairs = _derive_pairs(loaded, samples, seed)
            srdf_written = f"{model.path.stem}.srdf"
            (work / srdf_written).write_text(
                _srdf_text(loaded.name, pairs, model, samples, seed)
            )
        derive_s = time.perf_counter() - derive_start
        report = ImportReport(
            source=str(model.path),
            model=str(out_dir / copy.name),
            out_dir=str(out_dir),
            format=model.format,
            meshes=list(changes.values()),
            paths_rewritten=rewritten,
            missing_actuators=loaded.missing_actuators,
            world_weld=loaded.world_weld,
            floating_bases=loaded.floating_bases,
            srdf=None if srdf_written is None else str(out_dir / srdf_written),
            srdf_source=None if srdf_source is None else str(srdf_source),
            derived_pairs=pairs,
            samples=used,
            convert_s=convert_s,
            derive_s=derive_s,
        )
        (work / REPORT_FILE).write_text(
            json.dumps(report.to_dict(), indent=2) + "\n"
        )
    report.total_s = time.perf_counter() - start
    return report


# --------------------------------------------------------------------------
# The model file
# --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Model:
    path: Path
    format: str  # "URDF" or "SDFormat"
    text: str
    name: str  # the robot's (URDF) or the first model's (SDFormat) name


def _existing(path, what):
    if not path.is_file():
        raise ImitationError(
            f"{path}: no such {what} file"
            if not path.exists()
            else f"{path}: not a file"
        )
    return path.absolute()


def _read_model(path):
    path = _existing(path, "model")
    suffix = path.suffix.lower()
    if suffix not in _FORMATS:
        hint = {
            ".xacro": "; run xacro first to make the URDF",
            ".xml": "; Drake loads an MJCF file as it is",
        }.get(suffix, "")
        raise ImitationError(
            f"{path}: import-arm reads a URDF (.urdf) or an SDFormat (.sdf) "
            f"file, not {suffix or 'a file without extension'}{hint}"
        )
    fmt, root_tag = _FORMATS[suffix]
    try:
        text = path.read_text(encoding="utf-8")
        root = ElementTree.fromstring(text.encode("utf-8"))
    except UnicodeDecodeError:
        raise ImitationError(f"{path}: not a UTF-8 text file") from None
    except ElementTree.ParseError as e:
        raise ImitationError(f"{path}: not XML: {e}") from None
    except OSError as e:
        raise ImitationError(f"{path}: {e.strerror or e}") from None
    if root.tag != root_tag:
        raise ImitationError(
            f"{path}: not a {fmt} file: its root element is <{root.tag}>, "
            f"not <{root_tag}>"
        )
    if fmt == "SDFormat":
        if root.find(".//include") is not None:
            raise ImitationError(
                f"{path}: includes other models (<include>), which "
                f"import-arm does not follow; import each model file itself"
            )
        first = root.find("model")
        name = "" if first is None else first.get("name", "")
    else:
        name = root.get("name", "")
    return _Model(path, fmt, text, name or path.stem)


def _find_srdf(model):
    """The SRDF beside the model or in a sibling `srdf/` folder, named
    after the model file or its robot (as MoveIt packages name them)."""
    folder = model.path.parent
    for name in dict.fromkeys((model.path.stem, model.name)):
        for where in (folder, folder.parent / "srdf", folder / "srdf"):
            candidate = where / f"{name}.srdf"
            if candidate.is_file():
                return candidate.absolute()
    return None


# --------------------------------------------------------------------------
# Mesh references, and rewriting them
# --------------------------------------------------------------------------


# --------------------------------------------------------------------------
# Finding the meshes
# --------------------------------------------------------------------------


# --------------------------------------------------------------------------
# Mesh conversion (trimesh)
# --------------------------------------------------------------------------


# --------------------------------------------------------------------------
# The copy in Drake
# --------------------------------------------------------------------------


@dataclasses.dataclass
class _Loaded:
    """The copy parsed into a MultibodyPlant with a SceneGraph (its base
    welded to the world if it floats), and what parsing it showed."""

    name: str
    plant: object
    scene_graph: object
    diagram: object
    arm: object
    links: list[str]
    world_weld: str | None
    floating_bases: list[str]
    missing_actuators: list[str]


def _load_copy(copy, model):
    """Loads the copy with an empty package map (it names only its own
    files) and a SceneGraph, as the station will.

    Raises:
        ImitationError: Drake refuses it, naming the model.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    try:
        models = Parser(plant).AddModels(str(copy))
    except (RuntimeError, ValueError) as e:
        raise ImitationError(
            f"{model.path}: Drake cannot load the converted copy: {e}"
        ) from None
    if len(models) != 1:
        raise ImitationError(
            f"{model.path}: holds {len(models)} models; an arm is one"
        )
    (arm,) = models
    world = plant.world_body().index()
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(arm)]
    welds = [
        j.name()
        for j in joints
        if j.parent_body().index() == world and j.type_name() == "weld"
    ]
    children = {j.child_body().index() for j in joints}
    roots = [
        plant.get_body(b)
        for b in plant.GetBodyIndices(arm)
        if b != world and b not in children
    ]
    for body in roots:  # a floating base: welded where the station will
        plant.WeldFrames(plant.world_frame(), body.body_frame())
    before = {int(i) for i in plant.GetJointActuatorIndices()}
    add_missing_actuators(plant, arm, {}, float("inf"))
    missing = [
        plant.get_joint_actuator(i).joint().name()
        for i in plant.GetJointActuatorIndices()
        if int(i) not in before
    ]
    try:
        plant.Finalize()
    except RuntimeError as e:
        raise ImitationError(
            f"{model.path}: Drake cannot finalize the converted copy: {e}"
        ) from None
    diagram = builder.Build()
    return _Loaded(
        name=plant.GetModelInstanceName(arm),
        plant=plant,
        scene_graph=scene_graph,
        diagram=diagram,
        arm=arm,
        links=[plant.get_body(b).name() for b in plant.GetBodyIndices(arm)],
        world_weld=welds[0] if welds else None,
        floating_bases=[b.name() for b in roots],
        missing_actuators=missing,
    )


def _check_srdf(path, loaded):
    """An SRDF to copy must parse and name only the model's links."""
    try:
        pairs = disabled_pairs(path, "SRDF")
    except ScenarioError as e:
        raise ImitationError(str(e)) from None
    for a, b in pairs:
        for name in (a, b):
            if name not in loaded.links:
                raise ImitationError(
                    f"{path}: disable_collisions pair ({a}, {b}): the model "
                    f"has no link {name!r} (is it this model's SRDF? pass "
                    f"another with --srdf)"
                )


# --------------------------------------------------------------------------
# Pairs that never need checking (MoveIt setup assistant's method)
# --------------------------------------------------------------------------
