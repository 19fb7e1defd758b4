"""What a command says on stderr while it works (issue 17, item 1).

The reporter is checked alone (plain lines, a terminal's redrawn line,
stages, `echo`, `if_slow`); the CLI in real runs of a one-demonstration
scenario through a pipe: the phases on stderr, nothing there with
--quiet, no Drake INFO line without --verbose, and stdout the metrics.
"""

import io
import logging
import os
import re
import subprocess
import sys
import time

import pytest
from cli_contract import edit

from drake_imitation.experiments import progress

pytestmark = pytest.mark.drake

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = open(os.path.join(ROOT, "scenarios", "pick_and_place.yaml")).read()
U_OBSTACLE = os.path.join(ROOT, "scenarios", "u_obstacle.yaml")


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_plain_lines_name_each_phase_once_and_count_a_long_one(
    monkeypatch,
):
    stream = io.StringIO()
    with progress.reporting(stream=stream):
        progress.phase("recording demonstration 1 of 2")
        tick = progress.simulated_time("recording demonstration 1 of 2", 4.0)
        monkeypatch.setattr(progress, "PLAIN_EVERY", 0.0)
        tick(2.0)
        monkeypatch.setattr(progress, "PLAIN_EVERY", 3600.0)
        tick(3.0)  # within PLAIN_EVERY of the last line: not shown
        with progress.stage("bench trial (5 of 10)"):
            progress.phase("learning")
    assert stream.getvalue().splitlines() == [
        "recording demonstration 1 of 2",
        "recording demonstration 1 of 2: 2.0 / 4.0 s simulated",
        "bench trial (5 of 10)",
        "bench trial (5 of 10): learning",
    ]


def test_the_planners_share_of_the_task_is_a_percentage(monkeypatch):
    stream = io.StringIO()
    monkeypatch.setattr(progress, "PLAIN_EVERY", 0.0)
    with progress.reporting(stream=stream):
        progress.phase("planning the reproduction")
        progress.phase("planning the reproduction", 100, "% of the task")
        progress.update(50)
    assert stream.getvalue().splitlines() == [
        "planning the reproduction",
        "planning the reproduction: 50% of the task",
    ]


def test_a_terminal_gets_one_line_redrawn_with_a_bar_then_cleared(capsys):
    stream = _Terminal()
    with progress.reporting(stream=stream):
        tick = progress.simulated_time("reproducing", 8.0)
        time.sleep(progress.TTY_EVERY)
        tick(4.0)
        progress.echo("success: True")
    text = stream.getvalue()
    assert "\n" not in text  # one line, redrawn in place
    frames = text.split("\r\033[K")
    assert "reproducing [" + "#" * 12 + "-" * 12 + "] 4.0 / 8.0 s" in text
    assert frames[-1] == ""  # cleared at the end
    assert capsys.readouterr().out == "success: True\n"


def test_nothing_without_a_reporter(capsys):
    progress.phase("learning")
    assert progress.simulated_time("reproducing", 1.0) is None
    with progress.stage("bench"), progress.if_slow("compiling", after=0.0):
        time.sleep(0.05)
    progress.echo("outputs: x")
    assert capsys.readouterr() == ("outputs: x\n", "")


def test_if_slow_reports_only_what_takes_long():
    stream = io.StringIO()
    with progress.reporting(stream=stream):
        with progress.if_slow("quick", after=5.0):
            pass
        with progress.if_slow("compiling the numba kernels", after=0.05):
            time.sleep(0.5)
    assert stream.getvalue() == "compiling the numba kernels\n"


def test_drakes_info_lines_are_dropped_but_not_its_warnings():
    """Drake's own C++ INFO line (a collision checker's "Allocating
    contexts"), as `drake_info` sees it in a fresh process."""
    code = (
        "import sys\n"
        "from drake_imitation.experiments import progress\n"
        "from drake_imitation.station.loading import load_scenario\n"
        "from drake_imitation.station.models import arm_collision_checker\n"
        f"s = load_scenario({U_OBSTACLE!r})\n"
        "with progress.drake_info(sys.argv[1] == 'shown'):\n"
        "    arm_collision_checker(\n"
        "        s.imitator, s.reproduction.obstacles,\n"
        "        carried_radius=0.03, padding=0.01,\n"
        "    )\n"
        "    import logging\n"
        "    logging.getLogger('drake').warning('a warning')\n"
    )
    for shown in ("shown", "hidden"):
        result = subprocess.run(
            [sys.executable, "-c", code, shown],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert result.returncode == 0, result.stderr
        info = [
            line
            for line in result.stderr.splitlines()
            if line.startswith("INFO:drake:")
        ]
        if shown == "shown":
            assert any("Allocating contexts" in line for line in info)
        else:
            assert info == [], info
        assert "WARNING:drake:a warning" in result.stderr
    assert progress.drake_info_shown()
    with progress.drake_info(False):
        assert not progress.drake_info_shown()
        assert not logging.getLogger("drake").filter(
            logging.LogRecord("drake", logging.INFO, "", 0, "x", (), None)
        )
    assert progress.drake_info_shown()


def _simulate(tmp_path, name, *flags):
    scenario = tmp_path / "short.yaml"
    scenario.write_text(
        edit(
            BASE,
            ("num_demonstrations: 4", "num_demonstrations: 1"),
            ("duration: [5.5, 7.5]", "duration: [4.0, 4.0]"),
        )
    )
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "drake_imitation.cli",
            "simulate",
            str(scenario),
            "--out",
            str(tmp_path / name),
            *flags,
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )


TIMINGS = ("learning_s", "controller_update_us", "realtime_factor")


def _without_timings(stdout, out):
    lines = stdout.splitlines()
    assert lines[-1] == f"outputs: {out}"
    assert all(re.fullmatch(r"[a-z_]+: \S.*", line) for line in lines)
    return [line for line in lines[:-1] if line.split(":")[0] not in TIMINGS]


@pytest.mark.slow
def test_simulate_through_a_pipe_says_its_phases_on_stderr(tmp_path):
    loud = _simulate(tmp_path, "loud")
    quiet = _simulate(tmp_path, "quiet", "--quiet")
    # One short demonstration: the task may fail (1), the run may not.
    assert loud.returncode in (0, 1), loud.stderr
    assert quiet.returncode == loud.returncode, quiet.stderr
    assert quiet.stderr == ""
    lines = loud.stderr.splitlines()
    assert not any(line.startswith("INFO:drake") for line in lines), lines
    assert "\r" not in loud.stderr  # plain lines, no bar, off a terminal
    phases = [
        "recording demonstration 1 of 1",
        "learning the task from 1 demonstration",
        "reproducing",
        "writing the outputs",
    ]
    assert [line for line in lines if line in phases] == phases, lines
    # Every other line counts a long phase's simulated time, or is the
    # numba kernels' loading (when it takes over a second).
    for line in lines:
        if line not in phases:
            assert line.startswith("loading the numba kernels") or (
                re.fullmatch(
                    r"(recording demonstration 1 of 1|reproducing): "
                    r"\d+\.\d / \d+\.\d s simulated",
                    line,
                )
            ), line
    # Stdout is the metrics alone, the same with and without progress.
    assert _without_timings(loud.stdout, tmp_path / "loud") == (
        _without_timings(quiet.stdout, tmp_path / "quiet")
    )
    assert "placement_error_m: " in loud.stdout


def test_a_refused_out_is_its_error_line_alone_through_a_pipe(tmp_path):
    """No progress line (nor Drake INFO line) comes before the refusal."""
    taken = tmp_path / "taken"
    taken.write_text("mine")
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "drake_imitation.cli",
            "simulate",
            os.path.join(ROOT, "scenarios", "pick_and_place.yaml"),
            "--out",
            str(taken),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2, result.stderr
    assert result.stdout == ""
    (line,) = result.stderr.splitlines()
    assert line.startswith("drake-imitation simulate: error: ")
    assert str(taken) in line
    assert taken.read_text() == "mine"


def test_each_kind_of_parser_warning_is_said_once():
    """A URDF parsed for every plant of a run warns for each joint each
    time: one line per (file, text) is left, and other warnings pass."""

    def record(message):
        return logging.LogRecord(
            "drake", logging.WARNING, "", 0, message, (), None
        )

    friction = "warning: A joint has specified a non-zero value for friction."
    reduction = "warning: A 'actuator' element contains a mechanicalReduction."
    messages = [
        f"/m/arm.urdf:180: {friction}",
        f"/m/arm.urdf:208: {friction}",
        f"/m/arm.urdf:363: {reduction}",
        f"/m/other.urdf:12: {friction}",
        f"/m/arm.urdf:180: {friction}",
        "a warning",
        "a warning",
    ]
    drake = logging.getLogger("drake")
    with progress.drake_info(False):
        records = [record(m) for m in messages]
        passed = [r.getMessage() for r in records if drake.filter(r)]
    assert [m.split(": warning")[0] for m in passed] == [
        "/m/arm.urdf:180",
        "/m/arm.urdf:363",
        "/m/other.urdf:12",
        "a warning",
        "a warning",
    ]
    assert all("not repeated" in m for m in passed[:3])
