"""The experiments: convergence study, DMP/ProMP/GMR baselines, the
report.

One small measured run (`experiments` fixture: a 2-demonstration
pick-and-place and whiteboard, the convergence study on 1..2
demonstrations x 1 seed with both baselines) feeds the tests of the study's
rows and of the report; the baselines are also checked on synthetic
demonstrations without Drake.
"""

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.tasks.human_motion import pick_and_place_motion
from drake_imitation.errors import ImitationError

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


def synthetic_demos(count=4, seed=0):
    """Pick-and-place hand paths at 5 Hz, cup and target jittered."""
    rng = np.random.default_rng(seed)
    home = np.array([0.3, 0.0, 1.0])
    demos = []
    for _ in range(count):
        cup = np.array([0.35, -0.5, 0.77]) + rng.uniform(-0.04, 0.04, 3) * [
            1,
            1,
            0,
        ]
        target = np.array([0.35, 0.5, 0.72]) + rng.uniform(-0.04, 0.04, 3) * [
            1,
            1,
            0,
        ]
        motion = pick_and_place_motion(
            rng,
            home=home,
            grasp=cup,
            place=target + [0, 0, 0.05],
            duration=rng.uniform(7.0, 9.0),
        )
        step = 20  # 100 Hz -> 5 Hz
        t = motion.time[::step]
        demos.append(
            Demonstration(
                t,
                motion.hand[::step],
                {
                    "cup": np.tile(cup, (len(t), 1)),
                    "target": np.tile(target, (len(t), 1)),
                },
                gripper=motion.gripper[::step],
            )
        )
    return demos


# --- baselines on synthetic demonstrations (no Drake) -------------------


def test_promp_starts_at_the_demo_start_and_passes_the_new_via_points():
    pytest.importorskip("movement_primitives")
    from drake_imitation.experiments.baselines import (
        ProMPBaseline,
        grasp_phases,
    )

    demos = synthetic_demos()
    # Every demonstration starts at home (the same arm starts the
    # reproduction there): the ProMP's prior has no variance to move its
    # start, so it is conditioned on the demonstrations' own start.
    start = demos[0].end_effector[0]
    objects = {"cup": [0.45, -0.4, 0.77], "target": [0.25, 0.6, 0.72]}
    path = ProMPBaseline(demos).plan(start, objects)
    assert path.end_effector.shape == (len(path.time), 3)
    assert path.gripper.shape == path.time.shape
    assert np.all(np.isfinite(path.end_effector))
    assert np.all(np.isfinite(path.gripper))
    assert np.all(np.diff(path.time) > 0) and path.time[0] == 0.0
    np.testing.assert_allclose(path.end_effector[0], start, atol=0.003)
    s_close, s_open = grasp_phases(demos)
    s = path.time / path.time[-1]
    at_close = [
        np.interp(s_close, s, path.end_effector[:, k]) for k in range(3)
    ]
    # The demonstrations grasp 0-1 mm from the cup: the hand is at the new
    # cup where the demonstrations closed, though it is 14 cm from theirs.
    assert np.linalg.norm(np.subtract(at_close, objects["cup"])) < 0.006
    at_open = [np.interp(s_open, s, path.end_effector[:, k]) for k in range(3)]
    np.testing.assert_allclose(
        at_open, np.add(objects["target"], [0, 0, 0.05]), atol=0.006
    )
    closed = s[path.gripper >= 0.5]
    assert closed.min() < s_close + 0.05 and closed.max() > s_open - 0.05
    assert "start" in path.given and "cup" in path.given


def test_gmr_reproduces_the_demonstrated_mean_from_the_demo_start():
    pytest.importorskip("gmr")
    from drake_imitation.experiments.baselines import GMRBaseline

    demos = synthetic_demos()
    path = GMRBaseline(demos, seed=0).plan()
    assert np.all(np.isfinite(path.end_effector))
    # Mixture regression blends the components near s = 0 (the rest at
    # home with the start of the reach): 1.4 cm off, measured.
    np.testing.assert_allclose(
        path.end_effector[0], demos[0].end_effector[0], atol=0.02
    )
    assert abs(path.time[-1] - np.mean([d.duration for d in demos])) < 1e-9
    assert path.gripper.max() >= 0.5 > path.gripper[0]
    assert "nothing" in path.given


def test_dmp_goes_from_the_start_to_the_new_target_and_grasps():
    pytest.importorskip("movement_primitives")
    pytest.importorskip("pytransform3d")
    from drake_imitation.experiments.baselines import DMPBaseline, mean_offset

    demos = synthetic_demos()
    start = demos[0].end_effector[0]
    objects = {"cup": [0.45, -0.4, 0.77], "target": [0.25, 0.6, 0.72]}
    path = DMPBaseline(demos).plan(start, objects)
    assert np.all(np.isfinite(path.end_effector))
    np.testing.assert_allclose(path.end_effector[0], start, atol=1e-9)
    # The demonstrations return home at rest: the DMP ends within 5 mm of
    # its goal, the new target plus the mean end offset from it.
    wanted = np.add(objects["target"], mean_offset(demos, "target", 1.0))
    assert np.linalg.norm(path.end_effector[-1] - wanted) < 0.005
    assert path.gripper.max() >= 0.5 > path.gripper[0]
    assert "target" in path.given


def test_baseline_bad_input():
    from drake_imitation.experiments.baselines import (
        grasp_phases,
        plan_baseline,
    )

    demos = synthetic_demos(2)
    with pytest.raises(ImitationError, match="unknown baseline 'cnmp'"):
        plan_baseline("cnmp", demos, np.zeros(3), {})
    never = Demonstration(
        demos[0].time,
        demos[0].end_effector,
        demos[0].objects,
        gripper=np.zeros(demos[0].num_samples),
    )
    with pytest.raises(
        ImitationError, match="demonstration 1: the gripper never closes"
    ):
        grasp_phases([demos[0], never])
    with pytest.raises(ImitationError, match="at least one"):
        grasp_phases([])


def test_a_baselines_path_is_played_with_the_hand_held_at_its_start_rotation():
    """The baselines plan hand positions only; `execute_path` keeps the
    hand's initial rotation, so a carried cup stays upright (left to the
    posture term, this path turns the hand by about 58 degrees)."""
    from drake_imitation.core.kernels import quaternion_matrix
    from drake_imitation.experiments.baselines import (
        PlannedPath,
        execute_path,
        imitator_start,
    )
    from drake_imitation.station.loading import load_scenario

    scenario = load_scenario(SCENARIOS / "convergence.yaml")
    placements = scenario.reproduction.placements
    # From the start over the cup, then over the target, hand open.
    via = np.array(
        [
            imitator_start(scenario),
            np.add(placements["cup"], [0.0, 0.0, 0.12]),
            np.add(placements["target"], [0.0, 0.0, 0.12]),
        ]
    )
    t = np.linspace(0.0, 4.0, 81)
    phase = np.interp(t, [0.0, 2.0, 4.0], [0.0, 1.0, 2.0])
    hand = np.column_stack(
        [np.interp(phase, [0.0, 1.0, 2.0], via[:, d]) for d in range(3)]
    )
    run = execute_path(
        scenario, PlannedPath(t, hand, np.zeros(len(t))), extra_time=0.0
    )
    assert run["rotation_held"]
    log = run["log"]
    R0 = quaternion_matrix(np.asarray(log.orientation[0], dtype=float))
    turns = [
        np.degrees(
            np.arccos(
                np.clip(
                    (
                        np.trace(R0.T @ quaternion_matrix(np.asarray(q, float)))
                        - 1.0
                    )
                    / 2.0,
                    -1.0,
                    1.0,
                )
            )
        )
        for q in log.orientation
    ]
    assert max(turns) < 2.0
    assert np.linalg.norm(log.end_effector[-1] - hand[-1]) < 0.005


def test_a_path_out_of_reach_at_the_start_rotation_is_solved_for_positions():
    """Far out to the side the start rotation cannot be kept: the path is
    still played, for its positions alone."""
    from drake_imitation.experiments.baselines import (
        PlannedPath,
        execute_path,
        imitator_start,
    )
    from drake_imitation.station.loading import load_scenario

    scenario = load_scenario(SCENARIOS / "convergence.yaml")
    start, far = imitator_start(scenario), np.array([0.45, -0.65, 0.85])
    t = np.linspace(0.0, 2.0, 41)
    hand = start + np.outer(t / t[-1], far - start)
    run = execute_path(
        scenario, PlannedPath(t, hand, np.zeros(len(t))), extra_time=0.0
    )
    assert not run["rotation_held"]
    assert np.linalg.norm(run["log"].end_effector[-1] - far) < 0.005


def test_baselines_module_imports_no_pydrake():
    code = (
        "import sys, drake_imitation.experiments.baselines\n"
        "assert 'pydrake' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


# --- the measured run -------------------------------------------------------


def small_scenario(name):
    """A shipped scenario with 2 demonstrations."""
    from drake_imitation.station.loading import load_scenario

    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    scenario.demonstration.num_demonstrations = 2
    return scenario


@pytest.fixture(scope="module")
def experiments(tmp_path_factory):
    from drake_imitation.experiments.report import (
        Plan,
        available_baselines,
        run_experiments,
    )
    from drake_imitation.station.loading import load_scenario

    plan = Plan(
        scenarios=[
            (
                "pick_and_place",
                "Fig. 4",
                "the pick-and-place, 2 demos",
                small_scenario("pick_and_place"),
            ),
            (
                "pick_and_place_obstacle",
                "Fig. 7",
                "the ball, 2 demos",
                small_scenario("pick_and_place_obstacle"),
            ),
            ("not_shipped", "Fig. 99", "a scenario that is not there", None),
            (
                "whiteboard",
                "Fig. 8",
                "wiping, 2 demos",
                small_scenario("whiteboard"),
            ),
        ],
        study=(
            load_scenario(SCENARIOS / "convergence.yaml"),
            (1, 2),
            (0,),
            available_baselines(),
        ),
        quick=True,
    )
    out = tmp_path_factory.mktemp("experiments") / "report"
    log = []
    # On two worker processes, as the CLI runs it on this machine.
    results = run_experiments(plan, out, log=log.append, workers=2)
    return results, out, log


@pytest.mark.slow
def test_work_the_definitions_make_the_same_is_shared(experiments):
    """pick_and_place_obstacle demonstrates as pick_and_place does, and its
    obstacle-free twin is pick_and_place: both are taken from it, and are
    what recomputing them gives."""
    from drake_imitation.core.demonstration import Demonstration
    from drake_imitation.core.relations import TaskModel
    from drake_imitation.experiments.experiment import run_reproduction

    results, out, _ = experiments
    assert results["workers"] == 2
    assert results["shared"] == [
        "pick_and_place_obstacle: demonstrations of pick_and_place",
        "pick_and_place_obstacle: reproduction of pick_and_place",
    ]
    jobs = [j["job"] for j in results["jobs"]]
    assert "pick_and_place, pick_and_place_obstacle" in jobs
    assert "convergence seed 0" in jobs and "whiteboard" in jobs
    assert all(j["cpu_s"] > 0 and j["wall_s"] > 0 for j in results["jobs"])
    a = out / "scenarios" / "pick_and_place"
    b = out / "scenarios" / "pick_and_place_obstacle"

    def same(x, y):
        x, y = np.load(x), np.load(y)
        assert sorted(x.files) == sorted(y.files)
        for key in x.files:
            np.testing.assert_array_equal(x[key], y[key], err_msg=key)

    for k in range(2):
        same(
            a / "demos" / f"demo_{k:03d}.npz", b / "demos" / f"demo_{k:03d}.npz"
        )
    same(a / "task_model.npz", b / "task_model.npz")
    same(a / "reproduction.npz", b / "reproduction_without_obstacles.npz")
    scenario = small_scenario("pick_and_place_obstacle")
    scenario.reproduction.obstacles = []
    model = TaskModel.load(b / "task_model.npz")
    again = run_reproduction(scenario, model)["log"]
    shared = Demonstration.load(b / "reproduction_without_obstacles.npz")
    np.testing.assert_array_equal(again.joints, shared.joints)
    np.testing.assert_array_equal(again.end_effector, shared.end_effector)
    assert (b / "replay_demos.html").stat().st_size == (
        a / "replay_demos.html"
    ).stat().st_size


@pytest.mark.slow
def test_convergence_rows_are_measured(experiments):
    results, _, _ = experiments
    study = results["study"]
    assert [r["count"] for r in study["summary"]] == [1, 2]
    assert len(study["runs"]) == 2
    for run in study["runs"]:
        assert run["error"] == ""
        assert isinstance(run["success"], bool)
        assert np.isfinite(run["placement_error_m"])
        assert run["placement_error_m"] >= 0
        assert set(run["sigma_m"]) == {"cup", "target"}
        assert all(0 < v < 0.5 for v in run["sigma_m"].values())
    # The seed's new placement is the same for every count, and no
    # demonstration's: it differs from the scenario's fixed one.
    a, b = (r["placements"] for r in study["runs"])
    assert a == b
    for row in study["summary"]:
        assert 0.0 <= row["success_rate"] <= 1.0
        assert row["runs"] == 1
        assert np.isfinite(row["median_error_m"])
    timing = study["timing_s"]
    assert timing["total"] >= timing["demonstrations"] > 0


@pytest.mark.slow
def test_baselines_and_ours_on_the_same_placements(experiments):
    pytest.importorskip("movement_primitives")
    pytest.importorskip("gmr")
    from drake_imitation.experiments.report import available_baselines

    study = experiments[0]["study"]
    rows = study["baseline_summary"]
    methods = {(r["method"], r["placement_set"]) for r in rows}
    from drake_imitation.experiments.convergence import BEYOND, INSIDE

    assert methods == {
        (m, p)
        for m in ("ours", *available_baselines())
        for p in (INSIDE, BEYOND)
    }
    for row in rows:
        assert row["runs"] == 1 and row["given"]
        assert 0 <= row["positions_only_runs"] <= row["runs"]
        if row["method"] == "ours":
            assert row["positions_only_runs"] == 0
    assert all(
        isinstance(r["positions_only"], bool) for r in study["baseline_runs"]
    )
    for run in study["runs"] + experiments[0]["study"]["runs"]:
        assert np.isfinite(run["placement_error_m"]) or run["error"]
    for row in rows:
        if row["method"] == "ours":
            assert row["failed_runs"] == 0 and np.isfinite(row["mean_error_m"])
    ours = study["runs"][-1]
    inside = [
        r
        for r in rows
        if r["method"] == "ours" and r["placement_set"] == INSIDE
    ][0]
    assert inside["mean_error_m"] == ours["placement_error_m"]


@pytest.mark.slow
def test_report_fills_every_table(experiments):
    results, out, log = experiments
    text = (out / "report.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("|")]
    assert len(rows) > 10
    for line in rows:
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert all(cells), line
        for bad in ("nan", "None", "inf"):
            assert bad not in cells, line
    # Every table's rows have its header's columns ("not measured" rows
    # too).
    tables, previous = [], False
    for line in text.splitlines():
        is_row = line.startswith("|")
        if is_row and not previous:
            tables.append([])
        if is_row:
            tables[-1].append(line.strip("|").count("|"))
        previous = is_row
    for widths in tables:
        assert len(set(widths)) == 1, widths
    for section in (
        "Pick-and-place scenarios",
        "Whiteboard scenarios",
        "Convergence over demonstrations (Fig. 6)",
        "Baselines on the same demonstrations",
        "## Figures",
    ):
        assert section in text
    assert "not available (no scenario file shipped)" in text
    assert results["errors"] == {}
    for name in (
        "convergence_runs.csv",
        "baseline_runs.csv",
        "results.json",
        "figures/fig06_convergence.png",
        "figures/fig04_paths.png",
        "figures/fig08_whiteboard.png",
        "scenarios/pick_and_place/metrics.json",
        "scenarios/whiteboard/metrics.json",
    ):
        assert (out / name).stat().st_size > 0, name
    csv_rows = (out / "convergence_runs.csv").read_text().splitlines()
    assert len(csv_rows) == 1 + 2
    for path, _, _ in results["figures"]:
        if path is not None:
            assert f"]({path})" in text and (out / path).exists()
    assert any("seed 0, 2 demonstrations" in line for line in log)
    assert not list(out.parent.glob(".report.*")), "temporary folder left"
    # report.html: the same report on one page, every figure embedded.
    page = (out / "report.html").read_text()
    shown = [p for p, _, _ in results["figures"] if p is not None]
    assert page.count('<img src="data:image/png;base64,') == len(shown) > 0
    assert 'src="figures/' not in page
    separators = [ln for ln in text.splitlines() if ln.startswith("| --- |")]
    assert page.count("<table>") == len(separators)
    assert results["provenance"]["drake_version"] in page


@pytest.mark.slow
def test_report_refuses_to_overwrite(experiments, tmp_path):
    from drake_imitation.experiments.report import Plan, run_experiments

    _, out, _ = experiments
    before = (out / "report.md").read_text()
    with pytest.raises(ImitationError, match="exists and is not empty"):
        run_experiments(Plan(scenarios=[]), out)
    assert (out / "report.md").read_text() == before


# --- bad input --------------------------------------------------------------


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "drake_imitation.cli", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )


def test_cli_unknown_experiment(tmp_path):
    result = run_cli(
        "experiments",
        "--out",
        str(tmp_path / "r"),
        "--only",
        "pick_and_place,bogus",
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert "unknown experiment 'bogus'" in result.stderr
    assert not (tmp_path / "r").exists()


def test_cli_quick_bad_out_dir(tmp_path):
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("mine")
    result = run_cli("experiments", "--quick", "--out", str(full))
    assert result.returncode == 2, result.stderr
    assert "exists and is not empty" in result.stderr
    assert "Traceback" not in result.stderr
    assert (full / "keep.txt").read_text() == "mine"
    assert [p.name for p in full.iterdir()] == ["keep.txt"]
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    result = run_cli("experiments", "--quick", "--out", str(a_file / "r"))
    assert result.returncode == 2, result.stderr
    assert f"{a_file} is not a folder" in result.stderr
    assert "Traceback" not in result.stderr


def test_study_bad_settings():
    from drake_imitation.experiments.convergence import check_study
    from drake_imitation.station.loading import load_scenario

    scenario = load_scenario(SCENARIOS / "convergence.yaml")
    with pytest.raises(ImitationError, match="counts"):
        check_study(scenario, (2, 1), (0,), ())
    with pytest.raises(ImitationError, match="counts"):
        check_study(scenario, (0, 1), (0,), ())
    with pytest.raises(ImitationError, match="seeds"):
        check_study(scenario, (1,), (0, 0), ())
    with pytest.raises(ImitationError, match="unknown 'cnmp'"):
        check_study(scenario, (1,), (0,), ("cnmp",))
    board = load_scenario(SCENARIOS / "whiteboard.yaml")
    with pytest.raises(ImitationError, match="pick_and_place scenario"):
        check_study(board, (1,), (0,), ())
    missing = copy.deepcopy(scenario)
    del missing.reproduction.placements["target"]
    with pytest.raises(
        ImitationError, match="reproduction.placements has no 'target'"
    ):
        check_study(missing, (1,), (0,), ())


def test_convergence_scenario_is_a_1_m_carry_within_reach():
    from drake_imitation.station.loading import load_scenario

    scenario = load_scenario(SCENARIOS / "convergence.yaml")
    boxes = scenario.demonstration.placements
    centre = {k: (np.add(b.low, b.high) / 2) for k, b in boxes.items()}
    assert (
        0.9 <= np.linalg.norm(centre["cup"][:2] - centre["target"][:2]) <= 1.1
    )
    new = scenario.reproduction.placements
    assert (
        0.9 <= np.linalg.norm(np.subtract(new["cup"], new["target"])[:2]) <= 1.2
    )


def test_report_row_of_a_global_run_without_a_plan():
    from drake_imitation.experiments.report_markdown import render_report

    failure = "no plan within reproduction.planner.budget_s = 0.5 s"
    results = {
        "quick": True,
        "wall_s": 60.0,
        "study": None,
        "figures": [],
        "scenarios": [
            {
                "name": "u_obstacle",
                "figure": "Fig. 10",
                "what": "a U-shaped obstacle",
                "wall_s": 12.0,
                "metrics": {"success": False, "planning_failure": failure},
            }
        ],
    }
    text = render_report(results)
    header, _, row = [
        line for line in text.splitlines() if line.startswith("|")
    ]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[:4] == [
        "u_obstacle",
        "Fig. 10",
        "a U-shaped obstacle",
        "failure",
    ]
    assert cells[4] == "no plan: " + failure
    assert cells[5:9] == ["not measured"] * 4
    assert row.count("|") == header.count("|")
