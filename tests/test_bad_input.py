"""Bad input: one clear line, a non-zero exit, nothing left behind.

Every user error must reach the CLI as an `ImitationError`: the CLI prints
one line `drake-imitation COMMAND: error: ...` naming the file, field or
index, exits with status 2 and never shows a traceback; no output folder
and no temporary file remains. A task that cannot be done (a target out of
reach) is not an input error: the run completes and exits with status 1.
"""

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_contract import edit, error_line, listing, run_main
from synthetic_demos import synthetic_demo

import drake_imitation.experiments.experiment as experiment
import drake_imitation.experiments.plots as plots
from drake_imitation.cli import main
from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.io.atomic_files import MARKER
from drake_imitation.core.learning import learn_task
from drake_imitation.core.relations import TaskModel
from drake_imitation.experiments.experiment import simulate
from drake_imitation.station.loading import load_scenario
from drake_imitation.station.models import make_arm_kinematics

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

SCENARIOS_DIR = Path(__file__).resolve().parent.parent / "scenarios"
BASE_PATH = SCENARIOS_DIR / "pick_and_place.yaml"
BASE = BASE_PATH.read_text()
CONSOLE_SCRIPT = Path(sys.executable).parent / "drake-imitation"


# ----------------------------------------------------------- bad scenarios

FRAME = "  base_frame: base\n  end_effector_frame: tool\n  base_position"
IMITATOR = "imitator:\n  file: package://drake_imitation/human_arm.sdf\n"

SCENARIO_CASES = {
    "unknown_top_level_field": (
        [("learning:\n", "bogus_field: 1\nlearning:\n")],
        ["bogus_field"],
    ),
    "unknown_nested_field": (
        [("  controller_rate: 200.0", "  controller_rate: 200.0\n  bogus: 1")],
        ["bogus"],
    ),
    "wrong_type": (
        [("num_demonstrations: 4", 'num_demonstrations: "four"')],
        ["four"],
    ),
    "missing_package_model": (
        [
            (
                "package://drake_imitation/cup.sdf",
                "package://drake_imitation/no_such_cup.sdf",
            )
        ],
        ["objects[0].file", "no_such_cup.sdf", "not found"],
    ),
    "missing_relative_model": (
        [("package://drake_imitation/target_pad.sdf", "models/pad.sdf")],
        ["objects[1].file", "models/pad.sdf", "not found"],
    ),
    "unknown_package": (
        [("package://drake_imitation/cup.sdf", "package://no_such_pkg/c.sdf")],
        ["objects[0].file", "unknown package", "no_such_pkg"],
    ),
    "unknown_capture_mode": (
        [("capture: ground_truth", "capture: kinect")],
        ["demonstration.capture", "kinect", "markers"],
    ),
    "reproduction_placement_missing": (
        [("    target: [0.29, 0.21, 0.72]\n", "")],
        ["reproduction.placements", "'target'"],
    ),
    "demonstration_placement_missing": (
        [
            (
                "    cup: {low: [0.30, -0.20, 0.77], "
                "high: [0.36, -0.12, 0.77]}\n",
                "",
            )
        ],
        ["demonstration.placements", "'cup'"],
    ),
    "placement_of_unknown_object": (
        [
            (
                "    target: [0.29, 0.21, 0.72]\n",
                "    target: [0.29, 0.21, 0.72]\n    plate: [0.3, 0.0, 0.72]\n",
            )
        ],
        ["reproduction.placements.plate"],
    ),
    "carried_object_unknown": (
        [("carried: cup", "carried: mug")],
        ["demonstration.carried", "mug"],
    ),
    "unknown_person": (
        [("carried: cup", "person: puppet\n  carried: cup")],
        ["demonstration.person", "puppet", "kinematic", "dynamic"],
    ),
    "unknown_estimator": (
        [("  bandwidth: 0.2\n", "  bandwidth: 0.2\n  estimator: gaussian\n")],
        ["learning.estimator", "gaussian", "local_linear", "parzen"],
    ),
}


@pytest.mark.parametrize("case", sorted(SCENARIO_CASES))
def test_bad_scenario(case, tmp_path, capsys):
    simulate_refuses(
        edit(BASE, *SCENARIO_CASES[case][0]),
        SCENARIO_CASES[case][1],
        tmp_path,
        capsys,
    )


def simulate_refuses(text, needles, tmp_path, capsys):
    """`simulate` of scenario `text` exits 2 with one line naming the file
    and holding every needle, and writes nothing."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    rc, _, err = run_main(capsys, ["simulate", path, "--out", tmp_path / "out"])
    message = error_line(rc, err, "simulate")
    assert message.startswith(f"{path}: "), message
    for needle in needles:
        assert needle in message, (needle, message)
    assert listing(tmp_path) == ["bad.yaml"]


MARKERS_PATH = SCENARIOS_DIR / "pick_and_place_markers.yaml"
CAMERA_CASES = {
    "demonstration_seed_negative": (
        [("  seed: 1\n", "  seed: -3\n")],
        ["demonstration.seed", "-3", "outside its range [0, "],
    ),
    "camera_seed_negative": (
        [("    seed: 0\n", "    seed: -5\n")],
        ["capture.camera.seed", "-5", "outside its range [0, "],
    ),
    "camera_target_at_its_position": (
        [("target: [0.29, -0.05, 0.87]", "target: [1.3, -1.0, 1.5]")],
        ["capture.camera.target", "position"],
    ),
    "camera_up_along_the_axis": (
        [
            (
                "    fov_y_deg: 22.0\n",
                "    fov_y_deg: 22.0\n    up: [1.01, -0.95, 0.63]\n",
            )
        ],
        ["capture.camera.up", "parallel"],
    ),
    "camera_up_zero": (
        [("    fov_y_deg: 22.0\n", "    fov_y_deg: 22.0\n    up: [0, 0, 0]\n")],
        ["capture.camera.up"],
    ),
    "resolution_zero": (
        [("    width: 640\n", "    width: 0\n")],
        ["capture.camera"],
    ),
    "fov_180": (
        [("fov_y_deg: 22.0", "fov_y_deg: 180.0")],
        ["capture.camera.fov_y_deg"],
    ),
    "drop_everything": (
        [("drop_probability: 0.0", "drop_probability: 1.0")],
        ["capture.camera.drop_probability"],
    ),
    "unknown_dictionary": (
        [("dictionary: DICT_4X4_50", "dictionary: DICT_4X4_5O")],
        ["capture.dictionary", "DICT_4X4_5O"],
    ),
}


@pytest.mark.parametrize("case", sorted(CAMERA_CASES))
def test_bad_capture_settings_name_the_field(case, tmp_path, capsys):
    # Checked when the scenario loads (so a sweep refuses them before any
    # trial), not when the camera is built.
    replacements, needles = CAMERA_CASES[case]
    simulate_refuses(
        edit(MARKERS_PATH.read_text(), *replacements), needles, tmp_path, capsys
    )


def test_nonexistent_scenario_path(tmp_path, capsys):
    path = tmp_path / "nowhere" / "scenario.yaml"
    rc, _, err = run_main(capsys, ["simulate", path, "--out", tmp_path / "out"])
    message = error_line(rc, err, "simulate")
    assert str(path) in message and "cannot read" in message
    assert listing(tmp_path) == []


def test_reproduce_with_missing_model_file(tmp_path, capsys):
    model = tmp_path / "no_model.npz"
    rc, _, err = run_main(
        capsys,
        ["reproduce", BASE_PATH, "--model", model, "--out", tmp_path / "out"],
    )
    message = error_line(rc, err, "reproduce")
    assert str(model) in message
    assert listing(tmp_path) == []


def test_drake_models_package_is_a_scenario_error(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "none")  # never download
    path = tmp_path / "bad.yaml"
    path.write_text(
        edit(
            BASE,
            (
                "package://drake_imitation/cup.sdf",
                "package://drake_models/cup.sdf",
            ),
        )
    )
    rc, _, err = run_main(capsys, ["simulate", path, "--out", tmp_path / "out"])
    message = error_line(rc, err, "simulate")
    assert "objects[0].file" in message and "drake_models" in message


def test_wrong_type_names_the_field(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        edit(BASE, ("num_demonstrations: 4", 'num_demonstrations: "four"'))
    )
    with pytest.raises(ValueError, match="num_demonstrations"):
        load_scenario(path)


def test_unknown_nested_field_names_its_section(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        edit(
            BASE,
            (
                "  controller_rate: 200.0",
                "  controller_rate: 200.0\n  bogus: 1",
            ),
        )
    )
    with pytest.raises(ValueError, match="reproduction"):
        load_scenario(path)


# The unknown end-effector frame is only found when the imitator's world is
# built, after the demonstrations: one short demonstration keeps it cheap.


@pytest.fixture(scope="module")
def bad_frame(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bad_frame")
    path = folder / "bad.yaml"
    path.write_text(
        edit(
            BASE,
            (IMITATOR + FRAME, IMITATOR + FRAME.replace("tool", "gripper_tip")),
            ("num_demonstrations: 4", "num_demonstrations: 1"),
            ("duration: [5.5, 7.5]", "duration: [4.0, 4.0]"),
        )
    )
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["simulate", str(path), "--out", str(folder / "out")])
    return path, rc, err.getvalue(), listing(folder)


def test_unknown_end_effector_frame(bad_frame):
    path, rc, err, names = bad_frame
    message = error_line(rc, err, "simulate")
    assert "imitator.end_effector_frame" in message
    assert "gripper_tip" in message
    assert names == ["bad.yaml"]


def test_unknown_end_effector_frame_names_the_file(bad_frame):
    path, rc, err, _ = bad_frame
    assert str(path) in error_line(rc, err, "simulate")


def test_bad_scenario_through_the_console_script(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(edit(BASE, ("capture: ground_truth", "capture: kinect")))
    result = subprocess.run(
        [
            str(CONSOLE_SCRIPT),
            "simulate",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    message = error_line(result.returncode, result.stderr, "simulate")
    assert "demonstration.capture" in message and "kinect" in message
    assert result.stdout == ""
    assert listing(tmp_path) == ["bad.yaml"]


# ------------------------------------------------------ bad demonstrations


def edited_npz(source, path, **changes):
    """Copies the `.npz` archive `source` to `path` with keys replaced
    (None deletes); '__' in a keyword stands for '/'."""
    with np.load(source) as archive:
        arrays = {key: archive[key] for key in archive.files}
    for key, value in changes.items():
        key = key.replace("__", "/")
        assert key in arrays, key
        if value is None:
            del arrays[key]
        else:
            arrays[key] = value
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    return path


@pytest.fixture
def demo_files(tmp_path):
    folder = tmp_path / "demos"
    paths = []
    for i in range(3):
        paths.append(folder / f"demo_{i:03d}.npz")
        synthetic_demo(i).save(paths[-1])
    return paths


def learn_fails(capsys, tmp_path, demos):
    model = tmp_path / "model.npz"
    before = listing(tmp_path)
    rc, _, err = run_main(capsys, ["learn", *demos, "-o", model])
    message = error_line(rc, err, "learn")
    assert not model.exists()
    assert listing(tmp_path) == before  # no temporary files either
    return message


def test_learn_good_demos_works(capsys, tmp_path, demo_files):
    # The baseline for the cases below: the same files learn fine.
    rc, out, _ = run_main(
        capsys, ["learn", *demo_files, "-o", tmp_path / "model.npz"]
    )
    assert rc == 0, out
    assert (tmp_path / "model.npz").is_file()


def test_learn_nan(capsys, tmp_path, demo_files):
    demo = Demonstration.load(demo_files[1])
    ee = np.array(demo.end_effector)
    ee[5, 1] = np.nan
    edited_npz(demo_files[1], demo_files[1], end_effector=ee)
    message = learn_fails(capsys, tmp_path, demo_files)
    assert message.startswith(f"{demo_files[1]}: ")
    assert "end_effector[5, 1]" in message and "NaN" in message


def test_learn_nan_in_an_object(capsys, tmp_path, demo_files):
    demo = Demonstration.load(demo_files[2])
    cup = np.array(demo.objects["cup"])
    cup[7, 2] = np.nan
    edited_npz(demo_files[2], demo_files[2], object__cup=cup)
    message = learn_fails(capsys, tmp_path, demo_files)
    assert str(demo_files[2]) in message
    assert "cup" in message and "[7, 2]" in message and "NaN" in message


def test_learn_mismatched_lengths(capsys, tmp_path, demo_files):
    demo = Demonstration.load(demo_files[0])
    edited_npz(
        demo_files[0], demo_files[0], end_effector=demo.end_effector[:-3]
    )
    message = learn_fails(capsys, tmp_path, demo_files)
    assert str(demo_files[0]) in message
    assert "end_effector" in message and "27" in message and "30" in message


def test_learn_one_sample(capsys, tmp_path, demo_files):
    demo = Demonstration.load(demo_files[0])
    edited_npz(
        demo_files[0],
        demo_files[0],
        time=demo.time[:1],
        end_effector=demo.end_effector[:1],
        object__cup=demo.objects["cup"][:1],
        object__target=demo.objects["target"][:1],
        joints=demo.joints[:1],
        gripper=demo.gripper[:1],
    )
    message = learn_fails(capsys, tmp_path, demo_files)
    assert str(demo_files[0]) in message
    assert "time" in message and "at least 2" in message


def test_learn_object_missing_in_one_demo(capsys, tmp_path, demo_files):
    edited_npz(demo_files[2], demo_files[2], object__target=None)
    message = learn_fails(capsys, tmp_path, demo_files)
    assert "demonstration 2" in message and "target" in message


def test_learn_corrupt_npz(capsys, tmp_path, demo_files):
    data = demo_files[1].read_bytes()
    demo_files[1].write_bytes(data[: len(data) // 2])
    message = learn_fails(capsys, tmp_path, demo_files)
    assert message.startswith(f"{demo_files[1]}: ")
    assert "npz" in message


def test_learn_missing_file(capsys, tmp_path, demo_files):
    missing = tmp_path / "demos" / "demo_009.npz"
    message = learn_fails(capsys, tmp_path, [*demo_files, missing])
    assert str(missing) in message


def test_inspect_other_format_version(capsys, tmp_path):
    model = tmp_path / "model.npz"
    learn_task([synthetic_demo(i) for i in range(3)]).save(model)
    edited_npz(model, model, format_version=np.array(3, dtype=np.int64))
    rc, out, err = run_main(capsys, ["inspect", model])
    message = error_line(rc, err, "inspect")
    assert message.startswith(f"{model}: ")
    assert "format_version 3" in message
    assert out == ""


def test_inspect_a_demonstration_instead_of_a_model(
    capsys, tmp_path, demo_files
):
    rc, _, err = run_main(capsys, ["inspect", demo_files[0]])
    message = error_line(rc, err, "inspect")
    assert str(demo_files[0]) in message and "TaskModel" in message


# ----------------------------------------------------- existing --out folder


@pytest.fixture
def occupied(tmp_path):
    """An earlier run's output folder (it has the project's marker), which
    only --overwrite may replace."""
    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    (out / MARKER).write_text("{}\n")
    (out / "keep.txt").write_text("precious results\n")
    (out / "sub" / "more.txt").write_text("more\n")
    return out


def assert_untouched(out):
    assert listing(out) == [MARKER, "keep.txt", "sub", "sub/more.txt"]
    assert (out / "keep.txt").read_text() == "precious results\n"
    assert (out / "sub" / "more.txt").read_text() == "more\n"
    assert listing(out.parent) == [
        "out",
        f"out/{MARKER}",
        "out/keep.txt",
        "out/sub",
        "out/sub/more.txt",
    ]


def test_simulate_refuses_non_empty_out(capsys, occupied):
    rc, _, err = run_main(capsys, ["simulate", BASE_PATH, "--out", occupied])
    message = error_line(rc, err, "simulate")
    assert str(occupied) in message and "--overwrite" in message
    assert_untouched(occupied)


def test_reproduce_refuses_non_empty_out(capsys, occupied, tmp_path_factory):
    model = tmp_path_factory.mktemp("model") / "model.npz"
    learn_task([synthetic_demo(i) for i in range(3)]).save(model)
    rc, _, err = run_main(
        capsys, ["reproduce", BASE_PATH, "--model", model, "--out", occupied]
    )
    message = error_line(rc, err, "reproduce")
    assert str(occupied) in message and "--overwrite" in message
    assert_untouched(occupied)


@pytest.mark.parametrize("overwrite", [False, True])
def test_out_of_the_current_folder_is_refused(
    capsys, tmp_path, monkeypatch, overwrite
):
    # --out . (or a folder holding the current one) would be replaced
    # wholesale: refused before anything runs, with or without --overwrite.
    work = tmp_path / "work"
    work.mkdir()
    (work / "keep.txt").write_text("precious\n")
    model = work / "model.npz"
    learn_task([synthetic_demo(i) for i in range(3)]).save(model)
    monkeypatch.chdir(work)
    flag = ["--overwrite"] if overwrite else []
    for out in (".", "..", work):
        rc, _, err = run_main(
            capsys,
            ["reproduce", BASE_PATH, "--model", model, "--out", out, *flag],
        )
        message = error_line(rc, err, "reproduce")
        assert "current folder" in message or "not empty" in message
    assert listing(work) == ["keep.txt", "model.npz"]


def test_reproduce_refuses_an_out_that_holds_its_model(capsys, occupied):
    model = occupied / "model.npz"
    learn_task([synthetic_demo(i) for i in range(3)]).save(model)
    rc, _, err = run_main(
        capsys,
        [
            "reproduce",
            BASE_PATH,
            "--model",
            model,
            "--out",
            occupied,
            "--overwrite",
        ],
    )
    message = error_line(rc, err, "reproduce")
    assert "holds the input" in message and str(model) in message
    assert model.is_file() and (occupied / "keep.txt").is_file()


def test_out_that_is_a_file(capsys, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("")
    rc, _, err = run_main(capsys, ["simulate", BASE_PATH, "--out", afile])
    message = error_line(rc, err, "simulate")
    assert f"{afile} exists and is a file" in message
    assert afile.read_text() == ""


def test_out_that_cannot_be_created_names_it(capsys, tmp_path):
    # /proc refuses new folders: the message names --out, not a temporary.
    out = Path("/proc/drake_imitation_out")
    rc, _, err = run_main(capsys, ["simulate", BASE_PATH, "--out", out])
    message = error_line(rc, err, "simulate")
    assert message.startswith(f"cannot create output folder {out}: ")
    assert "/proc/." not in message


def test_learn_refuses_to_replace_a_model(capsys, tmp_path, demo_files):
    model = tmp_path / "model.npz"
    model.write_bytes(b"an older model")
    rc, _, err = run_main(capsys, ["learn", *demo_files, "-o", model])
    message = error_line(rc, err, "learn")
    assert f"{model} exists" in message and "--overwrite" in message
    assert model.read_bytes() == b"an older model"
    rc, _, _ = run_main(
        capsys, ["learn", *demo_files, "-o", model, "--overwrite"]
    )
    assert rc == 0
    assert TaskModel.load(model).num_demonstrations == 3


def test_inspect_plot_must_be_a_new_png(capsys, tmp_path):
    model = tmp_path / "model.npz"
    learn_task([synthetic_demo(i) for i in range(3)]).save(model)
    text = tmp_path / "rel.txt"
    rc, _, err = run_main(capsys, ["inspect", model, "--plot", text])
    assert ".png" in error_line(rc, err, "inspect")
    assert not text.exists()
    png = tmp_path / "rel.png"
    png.write_bytes(b"old plot")
    rc, _, err = run_main(capsys, ["inspect", model, "--plot", png])
    assert "--overwrite" in error_line(rc, err, "inspect")
    assert png.read_bytes() == b"old plot"
    rc, _, _ = run_main(
        capsys, ["inspect", model, "--plot", png, "--overwrite"]
    )
    assert rc == 0 and png.read_bytes()[:4] == b"\x89PNG"


def test_reproduce_a_model_of_other_objects_names_both_files(capsys, tmp_path):
    model = tmp_path / "model.npz"
    learn_task([synthetic_demo(i) for i in range(3)]).save(model)
    whiteboard = BASE_PATH.parent / "whiteboard.yaml"
    rc, _, err = run_main(
        capsys,
        ["reproduce", whiteboard, "--model", model, "--out", tmp_path / "out"],
    )
    message = error_line(rc, err, "reproduce")
    assert f"--model {model}" in message and str(whiteboard) in message
    assert "corner_0" in message
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------ target out of reach


@pytest.fixture(scope="module")
def out_of_reach(tmp_path_factory):
    folder = tmp_path_factory.mktemp("far")
    path = folder / "far.yaml"
    path.write_text(
        edit(
            BASE,
            ("target: [0.29, 0.21, 0.72]", "target: [0.29, 3.21, 0.72]"),
            ("num_demonstrations: 4", "num_demonstrations: 2"),
        )
    )
    # The library runs it (the CLI refuses it first, below): a task that
    # cannot be done completes, fails, and stays finite.
    simulate(load_scenario(path), folder / "out")
    return path, folder / "out", None, None, None


def test_out_of_reach_is_refused_by_the_cli_before_it_runs(
    out_of_reach, tmp_path, capsys
):
    path = out_of_reach[0]
    rc, _, err = run_main(capsys, ["simulate", path, "--out", tmp_path / "o"])
    message = error_line(rc, err, "simulate")
    assert "imitator cannot reach reproduction.placements.target" in message
    assert "cm" in message and "within the joint limits" in message
    assert listing(tmp_path) == []
    rc, out, err = run_main(capsys, ["check-arm", path])
    assert rc == 2 and "NOT reached" in out
    assert "cm short" in error_line(rc, err, "check-arm")


def test_out_of_reach_run_writes_every_output(out_of_reach):
    out = out_of_reach[1]
    assert (out / "metrics.json").is_file()
    assert (out / "replay.html").is_file()


def test_out_of_reach_run_says_why_it_failed(out_of_reach):
    metrics = json.loads((out_of_reach[1] / "metrics.json").read_text())
    reason = metrics["failure_reason"]
    assert "cm from the target" in reason or "cup" in reason, reason
    assert isinstance(metrics["failure_details"], list)


def test_out_of_reach_metrics(out_of_reach):
    _, out, _, _, _ = out_of_reach
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] is False
    assert metrics["placement_error_m"] > 2.5  # the cup is nowhere near
    assert metrics["num_demonstrations"] == 2
    for name in (
        "placement_error_m",
        "tilt_deg",
        "controller_update_us",
        "realtime_factor",
    ):
        assert np.isfinite(metrics[name]), name


def test_out_of_reach_controller_stays_finite(out_of_reach):
    path, out, _, _, _ = out_of_reach
    log = Demonstration.load(out / "reproduction.npz")  # validates finite
    assert np.all(np.isfinite(log.joints))
    assert np.all(np.isfinite(log.end_effector))
    kinematics = make_arm_kinematics(load_scenario(path).imitator, "imitator")
    tolerance = 0.05  # PD tracking may overshoot a limit slightly
    assert np.all(log.joints >= kinematics.position_lower_limits - tolerance)
    assert np.all(log.joints <= kinematics.position_upper_limits + tolerance)
    # The hand stays near the arm (1 m reach), not wandering off to 3 m.
    base = np.array([0.0, 0.0, 1.12])
    assert np.linalg.norm(log.end_effector - base, axis=1).max() < 1.2


# -------------------------------------------------------- crash in a run


def short_scenario():
    scenario = load_scenario(BASE_PATH)
    scenario.demonstration.num_demonstrations = 1
    scenario.demonstration.duration = [4.0, 4.0]
    return scenario


def test_crash_while_learning_leaves_nothing(monkeypatch, tmp_path):
    calls = []

    def crash(demos, scenario):
        calls.append(len(demos))
        # The demonstrations were already written into the work folder.
        assert [p.name for p in tmp_path.iterdir()][0].startswith(".out.")
        raise RuntimeError("simulated crash while learning")

    monkeypatch.setattr(experiment, "learn_from_scenario", crash)
    with pytest.raises(RuntimeError, match="simulated crash"):
        simulate(short_scenario(), tmp_path / "out")
    assert calls == [1]
    assert listing(tmp_path) == []


def test_crash_late_keeps_old_results_with_overwrite(monkeypatch, occupied):
    """A crash after most outputs are written, with --overwrite: the old
    folder is replaced only by a complete new one, so it survives."""

    def crash(model, path, **titles):
        raise RuntimeError("simulated crash while plotting")

    monkeypatch.setattr(plots, "plot_relations", crash)
    with pytest.raises(RuntimeError, match="simulated crash"):
        simulate(short_scenario(), occupied, overwrite=True)
    assert_untouched(occupied)
