"""Every shipped scenario (scenarios/*.yaml) as a short smoke test.

Each scenario loads and validates, and a shortened run (one demonstration
of 4 s) goes through demonstrate -> learn -> reproduce -> measure and
writes every output named in DESIGN.md. New scenario files are picked up
by the glob. Whether the shortened run *succeeds* is not asserted: one
demonstration gives every relation the same (floor) variance, so the
controller cannot tell which relation matters; success is the business of
tests/test_end_to_end.py with the unchanged scenarios.
"""

import copy
import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.io.atomic_files import MARKER
from drake_imitation.core.relations import TaskModel
from drake_imitation.errors import ScenarioError
from drake_imitation.experiments.experiment import simulate
from drake_imitation.station.loading import complete_scenario, load_scenario
from drake_imitation.station.models import (
    MODELS_DIR,
    make_arm_kinematics,
    resolve_model_file,
)
from drake_imitation.station.scenario import (
    CORNERS,
    DemonstrationConfig,
    Scenario,
)
from drake_imitation.station.validation import validate_scenario

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

SCENARIOS_DIR = Path(__file__).resolve().parent.parent / "scenarios"
SCENARIO_FILES = sorted(SCENARIOS_DIR.glob("*.yaml"))
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# DESIGN.md metric names every run must write.
REQUIRED_METRICS = (
    "success",
    "num_demonstrations",
    "learning_s",
    "controller_update_us",
    "realtime_factor",
)


def test_there_are_shipped_scenarios():
    names = {p.name for p in SCENARIO_FILES}
    assert {"pick_and_place.yaml", "pick_and_place_robot.yaml"} <= names


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_scenario_loads(path, shipped_scenario):
    scenario = shipped_scenario(path)
    assert isinstance(scenario, Scenario)
    assert scenario.source_path == str(path)
    names = [o.name for o in scenario.objects]
    assert names, "a scenario needs objects"
    if scenario.task == "whiteboard":
        # The four corner markers, placed by the boards.
        assert names == list(CORNERS)
        assert not scenario.demonstration.placements
    elif scenario.demonstration.capture == "video":
        # The video shows where the objects were; its files resolved.
        assert not scenario.demonstration.placements
        for key in ("file", "camera", "rig"):
            path = Path(getattr(scenario.video, key))
            assert path.is_absolute() and path.is_file(), key
        assert set(scenario.reproduction.placements) == set(names)
    else:
        assert set(scenario.demonstration.placements) == set(names)
        assert set(scenario.reproduction.placements) == set(names)
    for arm in (scenario.demonstrator, scenario.imitator):
        # Model files resolved to existing absolute paths.
        assert Path(arm.file).is_absolute() and Path(arm.file).is_file()
    for obj in scenario.objects:
        assert Path(obj.file).is_absolute() and Path(obj.file).is_file()


# Defaults. `Scenario()` alone is deliberately invalid: it has no objects,
# and a pick-and-place without a cup and a target means nothing. So the
# check is: the error says so (naming the field), and the dataclass
# defaults become valid as soon as the objects and their placements of a
# shipped scenario are supplied; the default arm's model and frames exist.


def test_default_scenario_without_objects_is_rejected_naming_the_field():
    with pytest.raises(ScenarioError, match=r"defaults: objects: "):
        validate_scenario(complete_scenario(Scenario(), "defaults"), "defaults")


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_defaults_plus_shipped_objects_validate(path, shipped_scenario):
    shipped = shipped_scenario(path)
    if shipped.task == "whiteboard":
        # The task's own defaults (board ranges, corners) are valid.
        scenario = complete_scenario(Scenario(task="whiteboard"), "defaults")
        validate_scenario(scenario, "defaults")
        assert [o.name for o in scenario.objects] == list(CORNERS)
        return
    scenario = Scenario(
        objects=[dataclasses.replace(o) for o in shipped.objects]
    )
    scenario.demonstration.placements = dict(shipped.demonstration.placements)
    scenario.reproduction.placements = dict(shipped.reproduction.placements)
    if shipped.demonstration.capture == "video":  # no placements: its video
        scenario.demonstration.capture = "video"
        scenario.video = dataclasses.replace(shipped.video)
    complete_scenario(scenario, "defaults")
    before = copy.deepcopy(scenario)
    validate_scenario(scenario, "defaults")
    assert scenario == before  # validation reads, never changes
    # Defaults kept (loading resolves files, changes nothing else).
    assert scenario.demonstration.num_demonstrations == (
        DemonstrationConfig().num_demonstrations
    )
    assert Path(scenario.imitator.file) == MODELS_DIR / "human_arm.sdf"


def test_default_arm_frames_exist():
    # The station loads resolved files (validate_scenario resolves the
    # package:// URL); resolve the default the same way.
    scenario = Scenario()
    scenario.imitator.file = resolve_model_file(
        scenario.imitator.file, "defaults", "imitator.file"
    )
    kinematics = make_arm_kinematics(scenario.imitator, "imitator")
    assert kinematics.num_positions == 7  # the human-like arm
    q = np.zeros(kinematics.num_positions)
    assert np.all(np.isfinite(kinematics.position(q)))


def test_minimal_yaml_fills_in_the_dataclass_defaults():
    text = """
objects:
- {name: cup, file: package://drake_imitation/cup.sdf, free: true}
- {name: target, file: package://drake_imitation/target_pad.sdf}
demonstration:
  placements:
    cup: {low: [0.30, -0.20, 0.77], high: [0.36, -0.12, 0.77]}
    target: {low: [0.30, 0.10, 0.72], high: [0.36, 0.18, 0.72]}
reproduction:
  placements: {cup: [0.38, -0.16, 0.77], target: [0.29, 0.21, 0.72]}
"""
    scenario = load_scenario(data=text)
    defaults = Scenario()
    assert scenario.learning == defaults.learning
    assert scenario.grasp == defaults.grasp
    assert scenario.success == defaults.success
    assert scenario.demonstration.duration == (defaults.demonstration.duration)
    assert scenario.reproduction.damping == defaults.reproduction.damping


def test_relative_model_path_is_relative_to_the_scenario_file(tmp_path):
    text = (SCENARIOS_DIR / "pick_and_place.yaml").read_text()
    edited = text.replace("package://drake_imitation/cup.sdf", "cup.sdf")
    assert edited != text
    (tmp_path / "sub").mkdir()
    shutil.copy(MODELS_DIR / "cup.sdf", tmp_path / "sub" / "cup.sdf")
    path = tmp_path / "sub" / "scenario.yaml"
    path.write_text(edited)
    scenario = load_scenario(path)
    (cup,) = [o for o in scenario.objects if o.name == "cup"]
    assert Path(cup.file) == (tmp_path / "sub" / "cup.sdf").resolve()


# ---------------------------------------------------------- shortened runs


def short_run_demonstrations(scenario):
    return 2 if scenario.reproduction.mode == "global" else 1


@pytest.fixture(scope="module", params=SCENARIO_FILES, ids=lambda p: p.stem)
def short_run(request, tmp_path_factory, shipped_scenario):
    scenario = shipped_scenario(request.param)
    config = scenario.demonstration
    assert isinstance(config.num_demonstrations, int)
    assert isinstance(config.duration, list) and len(config.duration) == 2
    # One demonstration, but two for a global plan: the planner samples
    # within the relations' spread, and one demonstration has none (every
    # relation at its variance floor), so no detour around the U is found
    # (measured: "no plan" with one, success with two).
    config.num_demonstrations = short_run_demonstrations(scenario)
    config.duration = [4.0, 4.0]
    if scenario.reproduction.mode == "global":
        # 40 plan steps over the short task (0.1 s each; the scenario's
        # 100 are for its 7 s one): the same stages, a smaller roadmap
        # (measured: 12.6 s of processor time for the run instead of
        # 17.9 s, the plan found either way).
        scenario.reproduction.planner.time_steps = 40
    if config.capture == "video":  # 4.6 s of the video, its first frames
        scenario.video.segments = [[1.0, 5.6]]
    out = tmp_path_factory.mktemp(request.param.stem) / "out"
    metrics = simulate(scenario, out)
    return scenario, out, metrics


def test_short_run_writes_every_output(short_run):
    scenario, out, _ = short_run
    count = short_run_demonstrations(scenario)
    names = [f"demo_{k:03d}.npz" for k in range(count)]
    assert sorted(p.name for p in (out / "demos").iterdir()) == names
    demo = Demonstration.load(out / "demos" / "demo_000.npz")
    # 4 s of motion (+ settling) at the 5 Hz capture rate.
    assert 4.0 <= demo.duration <= 5.0
    model = TaskModel.load(out / "task_model.npz")
    assert model.num_demonstrations == count
    Demonstration.load(out / "reproduction.npz")
    for name in ("relations.png", "paths.png"):
        assert (out / name).read_bytes()[:8] == PNG_SIGNATURE, name
    # Every figure the run wrote carries the scenario's name in its title
    # (the PNG's Title chunk holds the figure's title).
    stem = Path(scenario.source_path).stem
    for png in out.glob("*.png"):
        title = Image.open(png).text.get("Title", "")
        assert title.startswith(f"{stem}: "), (png.name, title)
    html = (out / "replay.html").read_text()
    assert len(html) > 100_000
    assert "meshcat" in html
    from html import escape

    page = (out / "index.html").read_text()  # the run's page embeds it
    assert f'srcdoc="{escape(html)}"' in page
    assert (out / MARKER).is_file()  # what --overwrite may replace
    leftovers = [p.name for p in out.rglob(".*") if p.name != MARKER]
    assert leftovers == [], f"temporary files left: {leftovers}"


def test_short_run_metrics_are_complete_and_finite(short_run):
    scenario, out, metrics = short_run
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk == metrics
    task_metric = (
        "coverage"
        if on_disk.get("coverage") is not None
        else "placement_error_m"
    )
    for name in (*REQUIRED_METRICS, task_metric):
        assert name in on_disk, name
    assert isinstance(on_disk["success"], bool)
    # The rule the page shows is the one the run was judged by.
    criteria = on_disk["success_criteria"]
    assert criteria and all(c["passed"] for c in criteria) == on_disk["success"]
    assert on_disk["provenance"]["seed"] == scenario.demonstration.seed
    assert on_disk["num_demonstrations"] == short_run_demonstrations(scenario)
    assert on_disk["learning_s"] > 0
    assert on_disk["controller_update_us"] > 0
    assert on_disk["realtime_factor"] > 0
    assert on_disk.get("placement_error_m", 0.0) >= 0
    assert 0 <= on_disk.get("coverage", 0.0) <= 1
    for name, value in on_disk.items():
        values = value if isinstance(value, list) else [value]
        for v in values:
            if isinstance(v, (int, float)):
                assert math.isfinite(v), (name, value)


def test_short_run_model_matches_the_demonstration(short_run):
    scenario, out, _ = short_run
    model = TaskModel.load(out / "task_model.npz")
    assert list(model.relation_names) == [o.name for o in scenario.objects]
    demo = Demonstration.load(out / "demos" / "demo_000.npz")
    assert model.duration == pytest.approx(demo.duration)
    assert model.joints is not None
    assert model.joints.dim == demo.num_joints


@pytest.mark.parametrize(
    "name", ["pick_and_place.yaml", "pick_and_place_robot.yaml"]
)
def test_the_reproductions_grasp_latch_decides_at_the_controllers_rate(
    name, shipped_scenario
):
    """The gripper command changes only at the controller's updates: the
    reproduction's latch (and `Station.advance`'s steps) follow its rate,
    200 Hz and 50 Hz here; a demonstration's keeps the latch's default."""
    from drake_imitation.experiments.experiment import reproduction_station
    from drake_imitation.station.station import build_station
    from drake_imitation.systems.grasp import GraspLatch

    scenario = shipped_scenario(SCENARIOS_DIR / name)
    station = reproduction_station(scenario)
    rate = scenario.reproduction.controller_rate
    assert station.grasp.update_period == pytest.approx(1.0 / rate)
    demonstration = build_station(
        scenario,
        scenario.demonstrator,
        scenario.reproduction.placements,
        field="demonstrator",
        record_rate=5.0,
    )
    assert demonstration.grasp.update_period == GraspLatch.DEFAULT_UPDATE_PERIOD
