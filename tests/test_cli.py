"""The `drake-imitation` command line on a real run.

One `simulate` of the shipped human-arm scenario (module fixture) feeds
`learn`, `inspect` and `reproduce`.
"""

import contextlib
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drake_imitation.cli import main
from drake_imitation.core.io.atomic_files import MARKER
from drake_imitation.core.relations import TaskModel

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

SCENARIOS_DIR = Path(__file__).resolve().parent.parent / "scenarios"
HUMAN = SCENARIOS_DIR / "pick_and_place.yaml"
ROBOT = SCENARIOS_DIR / "pick_and_place_robot.yaml"
CONSOLE_SCRIPT = Path(sys.executable).parent / "drake-imitation"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SUBCOMMANDS = (
    "simulate",
    "reproduce",
    "learn",
    "inspect",
    "bench",
    "check-arm",
    "import-arm",
    "calibrate",
    "report",
    "capture",
    "markers",
)


def call(args):
    """main(args) in-process; returns (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in args])
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("simulate") / "out"
    rc, stdout, stderr = call(["simulate", HUMAN, "--out", out])
    return out, rc, stdout, stderr


@pytest.fixture(scope="module")
def learned(simulated, tmp_path_factory):
    out = simulated[0]
    model = tmp_path_factory.mktemp("learn") / "model.npz"
    demos = sorted((out / "demos").glob("demo_*.npz"))
    rc, stdout, stderr = call(["learn", *demos, "-o", model])
    return model, rc, stdout, stderr


def printed(stdout, key):
    match = re.search(rf"^{key}: (\S+)$", stdout, re.MULTILINE)
    assert match, f"{key} not printed in {stdout!r}"
    return match.group(1)


def test_simulate_exits_0_and_prints_the_metrics(simulated):
    out, rc, stdout, stderr = simulated
    assert rc == 0, stderr
    assert "Traceback" not in stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] is True
    assert printed(stdout, "success") == "True"
    assert float(printed(stdout, "placement_error_m")) == pytest.approx(
        metrics["placement_error_m"], rel=1e-3
    )
    assert int(printed(stdout, "num_demonstrations")) == 4
    assert printed(stdout, "outputs") == str(out)


def test_learn_writes_the_model_simulate_learned(simulated, learned):
    model_path, rc, stdout, stderr = learned
    assert rc == 0, stderr
    assert stdout.startswith(f"learned from 4 demonstrations -> {model_path}\n")
    model = TaskModel.load(model_path)
    # Same demonstrations and the scenario's learning settings are the
    # defaults: the CLI's model is the one `simulate` saved.
    reference = TaskModel.load(simulated[0] / "task_model.npz")
    assert model.num_demonstrations == 4
    assert model.relation_names == reference.relation_names
    assert model.duration == pytest.approx(reference.duration)
    for name in model.relation_names:
        np.testing.assert_allclose(
            model.relations[name].means,
            reference.relations[name].means,
            atol=1e-12,
        )
        np.testing.assert_allclose(
            model.relations[name].variances,
            reference.relations[name].variances,
            atol=1e-12,
        )
    np.testing.assert_allclose(
        model.gripper.means, reference.gripper.means, atol=1e-12
    )


def closed_spans(text):
    (line,) = [
        ln for ln in text.splitlines() if ln.startswith("gripper closed: ")
    ]
    return [
        (float(a), float(b))
        for a, b in re.findall(r"(\d+\.\d+)-(\d+\.\d+) s", line)
    ]


def test_inspect_summarises_the_model(learned):
    model_path = learned[0]
    rc, stdout, stderr = call(["inspect", model_path])
    assert rc == 0, stderr
    model = TaskModel.load(model_path)
    assert stdout.startswith(
        f"duration {model.duration:.2f} s, 4 demonstrations, bandwidth 0.200 s"
    )
    for name in model.relation_names:
        assert re.search(
            rf"^relation {name} - x_E: sigma ", stdout, re.MULTILINE
        ), name
    assert f"joints ({model.joints.dim})" in stdout
    # The closed span(s) agree with the learned gripper mean.
    spans = closed_spans(stdout)
    assert len(spans) == 1, spans  # one pick, one place
    ((start, end),) = spans
    assert 0.0 < start < end < model.duration
    t = model.gripper.times
    mean = model.gripper.mean(t)[:, 0]
    inside = (t > start + 0.05) & (t < end - 0.05)
    outside = (t < start - 0.05) | (t > end + 0.05)
    assert np.all(mean[inside] >= 0.5)
    assert np.all(mean[outside] < 0.5)
    # The learn command printed the same summary.
    assert learned[2].split("\n", 1)[1].strip() == stdout.strip()


def test_inspect_plot_writes_a_png(learned, tmp_path):
    png = tmp_path / "relations.png"
    rc, stdout, stderr = call(["inspect", learned[0], "--plot", png])
    assert rc == 0, stderr
    assert png.read_bytes()[:8] == PNG_SIGNATURE
    assert png.stat().st_size > 10_000
    assert f"plot: {png}" in stdout


def test_reproduce_saved_model_same_situation_with_overwrite(
    simulated, tmp_path
):
    """Reproducing the saved model in the scenario it was learned in gives
    the run `simulate` measured; --overwrite replaces an old folder."""
    out = tmp_path / "again"
    out.mkdir()
    (out / MARKER).write_text("{}\n")  # an earlier run's output
    (out / "stale.txt").write_text("old run\n")
    model = simulated[0] / "task_model.npz"
    rc, stdout, stderr = call(
        ["reproduce", HUMAN, "--model", model, "--out", out, "--overwrite"]
    )
    assert rc == 0, stderr
    assert not (out / "stale.txt").exists()
    metrics = json.loads((out / "metrics.json").read_text())
    first = json.loads((simulated[0] / "metrics.json").read_text())
    assert metrics["success"] is True
    assert metrics["num_demonstrations"] == 4
    assert metrics["placement_error_m"] == pytest.approx(
        first["placement_error_m"], abs=1e-6
    )
    assert "meshcat" in (out / "replay.html").read_text()
    assert (out / "reproduction.npz").is_file()
    assert printed(stdout, "success") == "True"


def test_reproduce_saved_model_on_the_robot(simulated, tmp_path):
    """The model learned from the person, reproduced by the 6-DoF arm in
    the swapped situation (the robot scenario demonstrates the same way)."""
    out = tmp_path / "robot"
    model = simulated[0] / "task_model.npz"
    rc, stdout, stderr = call(
        ["reproduce", ROBOT, "--model", model, "--out", out]
    )
    assert rc == 0, stdout + stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] is True
    assert metrics["placement_error_m"] < 0.02
    assert (out / "replay.html").stat().st_size > 100_000
    assert sorted(p.name for p in out.iterdir()) == [
        MARKER,
        "index.html",
        "metrics.json",
        "relations.png",
        "replay.html",
        "reproduction.npz",
    ]


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_subcommand_help(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: drake-imitation {command}")


def test_help_lists_every_subcommand(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    for command in SUBCOMMANDS:
        assert command in out


def test_console_script_help():
    result = subprocess.run(
        [str(CONSOLE_SCRIPT), "simulate", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert "--overwrite" in result.stdout


def test_missing_subcommand_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("drake-imitation: error: ") and "command" in err
    assert len(err.splitlines()) == 1
