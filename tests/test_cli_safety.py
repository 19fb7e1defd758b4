"""The CLI never destroys a user's files and never ends in a traceback.

Each test runs in its own temporary folder, with the special files a
careless `--out` or `-o` could name made there (a FIFO, a socket, a
character device made with mknod, a symbolic link), and checks the exit
status, the one-line message, and that nothing outside the output was
touched. The tests run as root, so a device is only ever made inside the
temporary folder, and a full disk is simulated by patching, not mounting.
"""

import errno
import json
import os
import signal
import socket
import stat
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from cli_contract import edit, error_line, listing, run_main
from synthetic_demos import synthetic_demo as demo

from drake_imitation.core.io import strict_json
from drake_imitation.core.io.atomic_files import (
    MARKER,
    TEMPORARY,
    output_folder,
)
from drake_imitation.core.io.npz_files import MAX_ARRAY_BYTES, write_npz
from drake_imitation.core.learning import learn_task
from drake_imitation.errors import ImitationError, ScenarioError
from drake_imitation.experiments.experiment import _write_metrics
from drake_imitation.station.loading import load_scenario

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
BASE = (SCENARIOS / "pick_and_place.yaml").read_text()
CONSOLE_SCRIPT = Path(sys.executable).parent / "drake-imitation"
IMITATOR_Q0 = (
    "  initial_positions: [0.2, 0.15, 0.0, 1.9, 0.0, 0.0, 0.0]\n"
    "\ndemonstration:"
)


def kind_of(path):
    """What is at `path`, without following a link: 'dir', 'file', ... ."""
    mode = os.lstat(path).st_mode
    for test, name in (
        (stat.S_ISLNK, "link"),
        (stat.S_ISDIR, "dir"),
        (stat.S_ISREG, "file"),
        (stat.S_ISFIFO, "fifo"),
        (stat.S_ISSOCK, "socket"),
        (stat.S_ISCHR, "chardev"),
    ):
        if test(mode):
            return name
    return "other"


@pytest.fixture
def specials(tmp_path):
    """A FIFO, a socket, a character device (1, 3: what /dev/null is) and a
    link to a folder holding a file, all inside tmp_path."""
    made = {
        "fifo": tmp_path / "fifo",
        "socket": tmp_path / "socket",
        "chardev": tmp_path / "null",
        "link": tmp_path / "link",
    }
    os.mkfifo(made["fifo"])
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(made["socket"]))
    if os.geteuid() == 0:
        os.mknod(made["chardev"], stat.S_IFCHR | 0o600, os.makedev(1, 3))
    else:
        del made["chardev"]
    (tmp_path / "real").mkdir()
    (tmp_path / "real" / "precious.txt").write_text("keep me\n")
    os.symlink(tmp_path / "real", made["link"])
    yield made
    server.close()


def snapshot(folder):
    """Every entry under `folder` with its kind and, for files, content."""
    out = {}
    for name in listing(folder):
        path = Path(folder) / name
        kind = kind_of(path)
        out[name] = (kind, path.read_bytes() if kind == "file" else None)
    return out


# ------------------------------------------------ outputs that are not ours


@pytest.mark.parametrize("which", ["fifo", "socket", "chardev", "link"])
@pytest.mark.parametrize("overwrite", [False, True])
def test_out_that_is_not_a_real_folder_is_refused(
    which, overwrite, specials, tmp_path, capsys
):
    if which not in specials:
        pytest.skip("mknod needs root")
    before = snapshot(tmp_path)
    args = [
        "simulate",
        SCENARIOS / "pick_and_place.yaml",
        "--out",
        specials[which],
    ]
    rc, _, err = run_main(capsys, args + ["--overwrite"] * overwrite)
    message = error_line(rc, err, "simulate")
    assert str(specials[which]) in message and "exists and is a" in message
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("which", ["fifo", "chardev", "link"])
def test_sweep_out_that_is_not_a_real_folder_is_refused(
    which, specials, tmp_path, capsys
):
    if which not in specials:
        pytest.skip("mknod needs root")
    before = snapshot(tmp_path)
    rc, _, err = run_main(
        capsys,
        [
            "sweep",
            SCENARIOS / "pick_and_place.yaml",
            "--out",
            specials[which],
            "--set",
            "learning.bandwidth=0.2",
        ],
    )
    assert "exists and is a" in error_line(rc, err, "sweep")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("which", ["fifo", "socket", "chardev", "link"])
def test_output_file_that_is_not_a_regular_file_is_refused(
    which, specials, tmp_path, capsys
):
    if which not in specials:
        pytest.skip("mknod needs root")
    demo().save(tmp_path / "a.npz")
    before = snapshot(tmp_path)
    rc, _, err = run_main(
        capsys,
        ["learn", tmp_path / "a.npz", "-o", specials[which], "--overwrite"],
    )
    message = error_line(rc, err, "learn")
    assert str(specials[which]) in message and "not a regular file" in message
    assert snapshot(tmp_path) == before


def test_overwrite_refuses_a_folder_this_project_did_not_write(
    tmp_path, capsys
):
    home = tmp_path / "home"
    (home / ".git").mkdir(parents=True)
    (home / "thesis.tex").write_text("years of work\n")
    before = snapshot(tmp_path)
    rc, _, err = run_main(
        capsys,
        [
            "simulate",
            SCENARIOS / "pick_and_place.yaml",
            "--out",
            home,
            "--overwrite",
        ],
    )
    message = error_line(rc, err, "simulate")
    assert "was not written by drake-imitation" in message
    assert MARKER in message
    assert snapshot(tmp_path) == before


def test_overwrite_refuses_an_earlier_output_holding_a_special_file(
    tmp_path, capsys
):
    out = tmp_path / "out"
    out.mkdir()
    (out / MARKER).write_text("{}\n")
    os.mkfifo(out / "pipe")
    before = snapshot(tmp_path)
    rc, _, err = run_main(
        capsys,
        [
            "simulate",
            SCENARIOS / "pick_and_place.yaml",
            "--out",
            out,
            "--overwrite",
        ],
    )
    message = error_line(rc, err, "simulate")
    assert "pipe" in message and "a FIFO" in message
    assert snapshot(tmp_path) == before


def test_out_under_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "file").write_text("x\n")
    rc, _, err = run_main(
        capsys,
        [
            "simulate",
            SCENARIOS / "pick_and_place.yaml",
            "--out",
            tmp_path / "file" / "out",
        ],
    )
    assert "is not a folder" in error_line(rc, err, "simulate")
    assert listing(tmp_path) == ["file"]


def test_reproduce_refuses_an_out_holding_a_model_the_directives_use(
    tmp_path, capsys
):
    """An earlier output folder (marked) into which the user copied the
    table model that the scenario's directives now name by file://."""
    out = tmp_path / "out"
    out.mkdir()
    (out / MARKER).write_text("{}\n")
    table = out / "table.sdf"
    table.write_bytes((ROOT / "models" / "table.sdf").read_bytes())
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(
        edit(
            BASE,
            (
                "file: package://drake_imitation/table.sdf",
                f"file: file://{table}",
            ),
        )
    )
    model = tmp_path / "model.npz"
    learn_task([demo(i) for i in range(3)]).save(model)
    before = snapshot(tmp_path)
    rc, _, err = run_main(
        capsys,
        ["reproduce", scenario, "--model", model, "--out", out, "--overwrite"],
    )
    message = error_line(rc, err, "reproduce")
    assert "holds the input" in message and str(table) in message
    assert snapshot(tmp_path) == before


def test_learn_refuses_to_write_the_model_over_a_demonstration(
    tmp_path, capsys
):
    for name, seed in (("a.npz", 0), ("b.npz", 1)):
        demo(seed).save(tmp_path / name)
    before = snapshot(tmp_path)
    rc, _, err = run_main(
        capsys,
        [
            "learn",
            tmp_path / "a.npz",
            tmp_path / "b.npz",
            "-o",
            tmp_path / "a.npz",
            "--overwrite",
        ],
    )
    message = error_line(rc, err, "learn")
    assert "is the input" in message
    assert snapshot(tmp_path) == before


def test_inspect_refuses_to_plot_over_its_model(tmp_path, capsys):
    model = tmp_path / "model.png"  # a model file named like a plot
    learn_task([demo(i) for i in range(3)]).save(model)
    before = snapshot(tmp_path)
    rc, _, err = run_main(
        capsys, ["inspect", model, "--plot", model, "--overwrite"]
    )
    assert "is the input" in error_line(rc, err, "inspect")
    assert snapshot(tmp_path) == before


def test_every_output_folder_is_marked_and_an_empty_one_is_replaced(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with output_folder(out, overwrite=True) as work:
        (work / "result.txt").write_text("new\n")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "result.txt"]
    owner = json.loads((out / MARKER).read_text())
    assert owner["written_by"] == "drake-imitation"
    # ... and an earlier output is replaced only with overwrite.
    with pytest.raises(ImitationError, match="not empty"):
        with output_folder(out) as work:
            pass
    with output_folder(out, overwrite=True) as work:
        (work / "other.txt").write_text("newer\n")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "other.txt"]
    assert listing(tmp_path) == ["out", f"out/{MARKER}", "out/other.txt"]


# ------------------------------------------------------------ OS errors


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS])
def test_a_failed_write_names_the_file_and_leaves_nothing(
    code, tmp_path, capsys, monkeypatch
):
    for i in range(3):
        demo(i).save(tmp_path / f"d{i}.npz")
    before = snapshot(tmp_path)

    def fail(*args, **kwargs):  # as a write to an open file fails
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(np, "savez", fail)
    model = tmp_path / "model.npz"
    rc, _, err = run_main(
        capsys, ["learn", *sorted(tmp_path.glob("d*")), "-o", model]
    )
    message = error_line(rc, err, "learn")
    assert message == f"{model}: {os.strerror(code)}"
    assert snapshot(tmp_path) == before


def test_metrics_are_strict_json(tmp_path):
    written = _write_metrics(
        tmp_path,
        {
            "success": False,
            "placement_error_m": float("inf"),
            "per_demo": [1.0, float("nan")],
        },
    )
    text = (tmp_path / "metrics.json").read_text()
    assert "Infinity" not in text and "NaN" not in text
    on_disk = json.loads(text)
    assert on_disk == written
    assert on_disk["placement_error_m"] is None
    assert on_disk["per_demo"] == [1.0, None]
    assert on_disk["non_finite"] == ["placement_error_m", "per_demo[1]"]

    def refuse(name):  # json calls it for NaN, Infinity, -Infinity only
        raise AssertionError(f"metrics.json holds {name}")

    json.loads(text, parse_constant=refuse)
    assert strict_json.dumps({"a": float("nan")}) == '{"a": null}'


# ------------------------------------------------------- bad scenarios


def refused(tmp_path, capsys, text, *needles, name="bad.yaml"):
    """`simulate` of scenario `text` (str or bytes) exits 2 with one line
    naming the file and every needle, and writes nothing."""
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    before = snapshot(tmp_path)
    rc, _, err = run_main(capsys, ["simulate", path, "--out", tmp_path / "out"])
    message = error_line(rc, err, "simulate")
    assert message.startswith(f"{path}: "), message
    for needle in needles:
        assert needle in message, (needle, message)
    assert snapshot(tmp_path) == before
    return message


REPRODUCTION = "  controller_rate: 200.0\n"
SCENARIO_CASES = {
    "duration_tiny": (
        [("duration: [5.5, 7.5]", "duration: [1e-9, 1e-9]")],
        ["demonstration.duration[0]", "1e-09", "outside its range [1, 120]"],
    ),
    "duration_huge": (
        [("duration: [5.5, 7.5]", "duration: [1.0e+300, 1.0e+300]")],
        ["demonstration.duration[0]", "outside its range"],
    ),
    "a_thousand_demonstrations": (
        [("num_demonstrations: 4", "num_demonstrations: 1000")],
        [
            "demonstration.num_demonstrations",
            "1000",
            "[1, 50]",
            "station/limits.py",
        ],
    ),
    "sample_rate_huge": (
        [("sample_rate: 5.0", "sample_rate: 1.0e+300")],
        ["demonstration.sample_rate", "outside its range"],
    ),
    "controller_rate_huge": (
        [(REPRODUCTION, "  controller_rate: 1.0e+300\n")],
        ["reproduction.controller_rate", "outside its range"],
    ),
    "time_step_tiny": (
        [("time_step: 0.005\n", "time_step: 1e-300\n")],
        ["time_step", "1e-300", "outside its range"],
    ),
    "placement_tolerance_nan": (
        [("learning:\n", "success:\n  placement_tolerance: .nan\nlearning:\n")],
        ["success.placement_tolerance", "must be a finite number", "nan"],
    ),
    "speed_variation_huge": (
        [
            (
                "  duration: [5.5, 7.5]\n",
                "  duration: [5.5, 7.5]\n  speed_variation: 1.0e+300\n",
            )
        ],
        ["demonstration.speed_variation", "outside its range"],
    ),
    "placement_huge": (
        [("cup: [0.38, -0.16, 0.77]", "cup: [1.0e+300, -0.16, 0.77]")],
        ["reproduction.placements.cup[0]", "outside its range"],
    ),
    "duplicate_top_level_key": (
        [
            (
                "learning:\n  bandwidth: 0.2\n",
                "learning:\n  bandwidth: 0.2\nlearning:\n  bandwidth: 0.4\n",
            )
        ],
        ["duplicate key 'learning'", "first on line"],
    ),
    "duplicate_nested_key": (
        [("  bandwidth: 0.2\n", "  bandwidth: 0.2\n  bandwidth: 0.4\n")],
        ["duplicate key 'bandwidth'"],
    ),
    "carried_is_the_goal": (
        [("goal: target", "goal: cup")],
        ["demonstration.goal", "carried"],
    ),
    "obstacle_on_the_cup": (
        [
            (
                REPRODUCTION,
                REPRODUCTION + "  obstacles:\n  - {name: box, "
                "shape: box, size: [0.05, 0.05, 0.05], position: [0.38, -0.16, "
                "0.85]}\n",
            )
        ],
        ["reproduction.obstacles[0]", "overlaps the object 'cup'"],
    ),
    "initial_position_nan": (
        [(IMITATOR_Q0, IMITATOR_Q0.replace("[0.2,", "[.nan,"))],
        ["imitator.initial_positions[0]", "finite"],
    ),
    "initial_position_beyond_the_joint_limit": (
        [(IMITATOR_Q0, IMITATOR_Q0.replace("1.9,", "9.0,"))],
        ["imitator.initial_positions[3]", "outside the joint's limits"],
    ),
    "kp_nan": (
        [(IMITATOR_Q0, "  kp: .nan\n" + IMITATOR_Q0)],
        ["imitator.kp", "finite"],
    ),
    "extra_time_negative": (
        [(REPRODUCTION, REPRODUCTION + "  extra_time: -100\n")],
        ["reproduction.extra_time", "-100", "outside its range [0, 60]"],
    ),
    "damping_nan": (
        [(REPRODUCTION, REPRODUCTION + "  damping: .nan\n")],
        ["reproduction.damping", "finite"],
    ),
    "rest_variance_negative": (
        [(REPRODUCTION, REPRODUCTION + "  rest_variance: -1\n")],
        ["reproduction.rest_variance", "outside its range"],
    ),
    "grasp_break_distance_nan": (
        [("learning:\n", "grasp:\n  break_distance: .nan\nlearning:\n")],
        ["grasp.break_distance", "finite"],
    ),
    "object_that_is_not_a_model": (
        [("package://drake_imitation/cup.sdf", "/etc/passwd")],
        ["objects[0].file", "cannot load /etc/passwd"],
    ),
}


@pytest.mark.parametrize("case", sorted(SCENARIO_CASES))
def test_bad_scenario_is_one_line_before_anything_runs(case, tmp_path, capsys):
    replacements, needles = SCENARIO_CASES[case]
    refused(tmp_path, capsys, edit(BASE, *replacements), *needles)


@pytest.mark.parametrize(
    "file, old, new, field",
    [
        (
            "whiteboard.yaml",
            "strokes: 4",
            "strokes: 1000000000",
            "whiteboard.strokes",
        ),
        (
            "u_obstacle.yaml",
            "time_steps: 100",
            "time_steps: 1000000000",
            "reproduction.planner.time_steps",
        ),
    ],
)
def test_sizes_that_would_run_for_hours_are_refused(
    file, old, new, field, tmp_path, capsys
):
    text = edit((SCENARIOS / file).read_text(), (old, new))
    refused(tmp_path, capsys, text, field, "1000000000", "outside its range")


def test_a_malformed_model_file_is_named(tmp_path, capsys):
    bad = tmp_path / "broken.sdf"
    bad.write_text("<sdf version='1.9'><model name='cup'><link name=")
    text = edit(BASE, ("package://drake_imitation/cup.sdf", str(bad)))
    refused(tmp_path, capsys, text, "objects[0].file", "cannot load")


def test_directives_that_include_themselves_are_refused(tmp_path, capsys):
    loop = tmp_path / "loop.dmd.yaml"
    loop.write_text(
        f"directives:\n- add_directives:\n    file: file://{loop}\n"
    )
    text = edit(
        BASE,
        (
            "directives:\n",
            f"directives:\n- add_directives:\n    file: file://{loop}\n",
        ),
    )
    refused(tmp_path, capsys, text, "add_directives", "includes itself")


def test_a_binary_scenario_is_refused(tmp_path, capsys):
    refused(tmp_path, capsys, b"\x89PNG\r\n\x1a\n\x00\xff\xfe", "not UTF-8")
    rc, _, err = run_main(
        capsys, ["sweep", tmp_path / "bad.yaml", "--out", tmp_path / "sweep"]
    )
    assert "not UTF-8" in error_line(rc, err, "sweep")


def test_floats_are_read_as_yaml_1_2_like_drake_does():
    scenario = load_scenario(
        data=edit(
            BASE,
            (
                "  bandwidth: 0.2\n",
                "  bandwidth: 0.2\n  relation_variance_floor: 1e-5\n",
            ),
        )
    )
    assert scenario.learning.relation_variance_floor == 1e-5
    with pytest.raises(ScenarioError, match="expected int, got float"):
        load_scenario(
            data=edit(
                BASE, ("num_demonstrations: 4", "num_demonstrations: 4e0")
            )
        )


def test_the_limits_are_documented_for_every_number(shipped_scenario):
    from drake_imitation.station.limits import LIMITS, numbers
    from drake_imitation.station.scenario import Scenario

    patterns = {p for _, p, _ in numbers(Scenario())}
    assert patterns - set(LIMITS) == set()
    for path in sorted(SCENARIOS.glob("*.yaml")):
        # Every shipped scenario is inside them (loading checks them).
        shipped_scenario(path)


# ------------------------------------------------ bad demonstrations, npz


def learn_refused(tmp_path, capsys, demos, *needles, extra=()):
    before = snapshot(tmp_path)
    rc, _, err = run_main(
        capsys, ["learn", *demos, "-o", tmp_path / "model.npz", *extra]
    )
    message = error_line(rc, err, "learn")
    for needle in needles:
        assert needle in message, (needle, message)
    assert snapshot(tmp_path) == before
    return message


@pytest.mark.parametrize(
    "bandwidth, needle",
    [
        ("1e-300", "under a twentieth of the largest sample spacing"),
        ("1e300", "more than half the reference demonstration"),
    ],
)
def test_learn_refuses_a_bandwidth_that_cannot_work(
    bandwidth, needle, tmp_path, capsys
):
    paths = []
    for i in range(3):
        paths.append(tmp_path / f"d{i}.npz")
        demo(i).save(paths[-1])
    learn_refused(
        tmp_path, capsys, paths, needle, extra=["--bandwidth", bandwidth]
    )


def npz_with(path, **arrays):
    write_npz(path, "drake_imitation.Demonstration", 1, arrays)
    return path


def test_a_demonstration_of_1e300_seconds_is_refused(tmp_path, capsys):
    path = npz_with(
        tmp_path / "long.npz",
        time=np.array([0.0, 1e300]),
        end_effector=np.zeros((2, 3)),
    )
    learn_refused(
        tmp_path, capsys, [path], "time spans 1e+300 s", "at most 3600 s"
    )


def test_a_kind_of_raw_bytes_is_refused(tmp_path, capsys):
    path = tmp_path / "bytes.npz"
    with open(path, "wb") as f:
        np.savez(
            f,
            kind=np.array(b"drake_imitation.Demonstration"),
            format_version=np.array(1),
            time=np.arange(3.0),
            end_effector=np.zeros((3, 3)),
        )
    learn_refused(tmp_path, capsys, [path], "'kind' is not a string")


def test_a_header_declaring_a_trillion_rows_is_refused(tmp_path, capsys):
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w") as archive:
        with archive.open("time.npy", "w") as member:
            np.lib.format.write_array_header_1_0(
                member,
                {"descr": "<f8", "fortran_order": False, "shape": (10**12,)},
            )
            member.write(b"\0" * 64)
    learn_refused(tmp_path, capsys, [path], "'time.npy' declares", "at most")


def test_a_deflate_bomb_is_refused_before_it_is_unpacked(tmp_path, capsys):
    path = tmp_path / "bomb.npz"
    chunk = b"\0" * 2**20
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        with archive.open("time.npy", "w", force_zip64=True) as member:
            for _ in range(MAX_ARRAY_BYTES // len(chunk) + 2):
                member.write(chunk)
    assert path.stat().st_size < 2 * 2**20
    learn_refused(tmp_path, capsys, [path], "'time.npy' unpacks to")


def test_a_member_that_is_not_an_array_is_refused(tmp_path, capsys):
    path = tmp_path / "odd.npz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("notes.txt", "hello")
    learn_refused(tmp_path, capsys, [path], "'notes.txt' is not a .npy")


# ------------------------------------------------------------- signals


def short_scenario(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text(
        edit(
            BASE,
            ("num_demonstrations: 4", "num_demonstrations: 1"),
            ("duration: [5.5, 7.5]", "duration: [4.0, 4.0]"),
        )
    )
    return path


def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


def start_and_wait_for_work(tmp_path, out):
    """Starts `simulate` on a short scenario; returns the process once its
    temporary output folder exists and it is simulating."""
    process = subprocess.Popen(
        [
            str(CONSOLE_SCRIPT),
            "simulate",
            str(short_scenario(tmp_path)),
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # As from a terminal: Ctrl+C's default disposition and the signals
        # unblocked, whatever this process has (a child keeps an ignored
        # SIGINT, and Python then installs no KeyboardInterrupt, and a
        # blocked signal mask; in the full suite the child was seen to
        # ignore Ctrl+C and finish its run).
        preexec_fn=_default_sigint,
    )
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(f".out{TEMPORARY}.*")):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "no temporary folder appeared"
        time.sleep(0.1)
    time.sleep(1.0)
    return process


@pytest.mark.parametrize(
    "signum, status, word",
    [
        (signal.SIGINT, 130, "interrupted"),
        (signal.SIGTERM, 143, "terminated"),
    ],
)
def test_a_signal_ends_the_run_cleanly(signum, status, word, tmp_path):
    process = start_and_wait_for_work(tmp_path, tmp_path / "out")
    process.send_signal(signum)
    _, err = process.communicate(timeout=120)
    assert process.returncode == status, err
    assert "Traceback" not in err
    # The run's progress lines (a pipe: plain lines), then the one line
    # saying how it ended; no Drake INFO line.
    *said, last = err.splitlines()
    assert last.startswith(f"drake-imitation simulate: {word}"), last
    assert said and not any(
        line.startswith(("drake-imitation", "INFO:drake")) for line in said
    ), said
    assert listing(tmp_path) == ["short.yaml"]


def test_a_signal_during_an_import_is_still_the_signal():
    """A Ctrl+C while an extension module initialises reaches the CLI as
    the module's ImportError raised from the KeyboardInterrupt (pybind11's
    'initialization failed'): it still ends as an interruption."""
    from drake_imitation.cli import _exit_status
    from drake_imitation.errors import Terminated

    for signal_error, status in (
        (KeyboardInterrupt(), 130),
        (Terminated(), 143),
    ):
        try:
            try:
                raise signal_error
            except BaseException as e:
                raise ImportError("initialization failed") from e
        except ImportError as error:
            assert _exit_status(error)[0] == status
    assert _exit_status(ImportError("no module named x"))[0] == 1


def test_after_sigkill_the_next_run_into_the_same_place_cleans_up(tmp_path):
    out = tmp_path / "out"
    process = start_and_wait_for_work(tmp_path, out)
    process.kill()
    process.communicate(timeout=60)
    (left,) = tmp_path.glob(f".out{TEMPORARY}.*")
    assert (left / MARKER).is_file()
    # Another folder's temporary folder, and one whose owner lives (this
    # process), stay.
    other = tmp_path / f".other{TEMPORARY}.x"
    other.mkdir()
    (other / MARKER).write_text(
        json.dumps({"pid": 2**22 + 1, "host": socket.gethostname()})
    )
    alive = tmp_path / f".out{TEMPORARY}.alive"
    alive.mkdir()
    (alive / MARKER).write_text(
        json.dumps({"pid": os.getpid(), "host": socket.gethostname()})
    )
    with output_folder(out):
        pass
    assert not left.exists()
    assert other.is_dir() and alive.is_dir()


# ---------------------------------------------- every command's contract


def test_experiments_with_an_unknown_name_is_one_line(tmp_path, capsys):
    rc, _, err = run_main(
        capsys,
        [
            "experiments",
            "--out",
            tmp_path / "r",
            "--only",
            "no_such_experiment",
        ],
    )
    assert "no_such_experiment" in error_line(rc, err, "experiments")
    assert listing(tmp_path) == []


def test_a_bug_is_one_line_and_debug_shows_the_traceback(
    tmp_path, capsys, monkeypatch
):
    import drake_imitation.core.learning as learning

    def bug(*args, **kwargs):
        raise TypeError("an unexpected\nproblem")

    monkeypatch.setattr(learning, "learn_task", bug)
    demo().save(tmp_path / "a.npz")
    args = ["learn", tmp_path / "a.npz", "-o", tmp_path / "m.npz"]
    rc, _, err = run_main(capsys, args)
    assert rc == 1
    assert err == (
        "drake-imitation learn: internal error: TypeError: an "
        "unexpected problem (a bug; --debug shows the "
        "traceback)\n"
    )
    rc, _, err = run_main(capsys, [*args, "--debug"])
    assert rc == 1 and "Traceback" in err and "TypeError" in err
    assert listing(tmp_path) == ["a.npz"]


def test_usage_errors_are_one_line(capsys):
    with pytest.raises(SystemExit) as info:
        run_main(capsys, ["bench", "--repeats", "0"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err == (
        "drake-imitation bench: error: argument --repeats: must "
        "be in [1, 10000], got 0 (--help for usage)\n"
    )


# ------------------------------------------- found in review (issue 11)


def test_a_removal_cut_short_leaves_a_folder_the_next_run_removes(
    tmp_path, monkeypatch
):
    from drake_imitation.core.io import atomic_files

    out = tmp_path / "out"
    left = tmp_path / f".out{TEMPORARY}.cut"
    (left / "demos").mkdir(parents=True)
    (left / "demos" / "demo_000.npz").write_text("x")
    (left / "metrics.json").write_text("{}")
    (left / MARKER).write_text(
        json.dumps({"pid": 2**22 + 1, "host": socket.gethostname()})
    )

    def interrupted(path, *args, **kwargs):
        raise KeyboardInterrupt  # as a second Ctrl+C would

    monkeypatch.setattr(atomic_files.shutil, "rmtree", interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_files._remove_tree(left)
    assert (left / MARKER).is_file()  # the marker goes last
    monkeypatch.undo()
    with output_folder(out):
        pass
    assert not left.exists()


def test_an_out_with_dot_dot_is_the_folder_it_names(tmp_path, capsys):
    (tmp_path / "thesis.tex").write_text("years of work\n")
    before = snapshot(tmp_path)
    rc, _, err = run_main(
        capsys,
        [
            "simulate",
            SCENARIOS / "pick_and_place.yaml",
            "--out",
            f"{tmp_path}/sub/..",
            "--overwrite",
        ],
    )
    message = error_line(rc, err, "simulate")
    assert f"output folder {tmp_path} is not empty" in message
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize(
    "text, needle",
    [
        ("? [a, b]\n: 1\n", "a key must be a plain value"),
        ("[" * 5000 + "]" * 5000, "nested too deeply"),
    ],
)
def test_odd_yaml_is_one_line(text, needle, tmp_path, capsys):
    refused(tmp_path, capsys, text, needle)


def test_a_fifo_given_as_the_scenario_is_not_read(tmp_path, capsys):
    fifo = tmp_path / "scenario.yaml"
    os.mkfifo(fifo)
    rc, _, err = run_main(capsys, ["simulate", fifo, "--out", tmp_path / "o"])
    assert "not a regular file" in error_line(rc, err, "simulate")


def test_yaml_merge_keys_still_load():
    text = edit(
        BASE,
        ("learning:\n  bandwidth: 0.2\n", "learning: &l\n  bandwidth: 0.2\n"),
    )
    text += "success:\n  <<: {placement_tolerance: 0.03}\n"
    scenario = load_scenario(data=text)
    assert scenario.success.placement_tolerance == 0.03


def test_an_encrypted_npz_member_is_refused(tmp_path, capsys):
    path = tmp_path / "locked.npz"
    npz_with(path, time=np.arange(3.0), end_effector=np.zeros((3, 3)))
    data = bytearray(path.read_bytes())
    # Set the "encrypted" flag bit in every local and central header.
    for signature, offset in ((b"PK\x03\x04", 6), (b"PK\x01\x02", 8)):
        start = 0
        while (start := data.find(signature, start)) != -1:
            data[start + offset] |= 0x1
            start += 4
    path.write_bytes(bytes(data))
    learn_refused(tmp_path, capsys, [path], "is encrypted")


def test_ragged_board_corners_are_a_scenario_error(tmp_path, capsys):
    text = (SCENARIOS / "whiteboard.yaml").read_text()
    text = edit(
        text,
        (
            "  reproduced:\n",
            "  reproduced:\n    corners: [[0.48, 0.1, 1.0], [0.48, -0.2], "
            "[0.48, -0.2, 1.2], [0.48, 0.1, 1.2]]\n",
        ),
    )
    refused(tmp_path, capsys, text, "whiteboard.reproduced", "3-vectors")


def test_library_overrides_name_a_bad_key_or_index():
    path = SCENARIOS / "pick_and_place_obstacle.yaml"
    with pytest.raises(ScenarioError, match=r"obstacles\[5\]: no such item"):
        load_scenario(path, overrides=[("reproduction.obstacles[5].alpha", 1)])
    with pytest.raises(ScenarioError, match="unknown field 'learning.nope'"):
        load_scenario(path, overrides=[("learning.nope", 1)])


def test_directives_may_use_drakes_own_package():
    from pydrake.multibody.parsing import AddModel, ModelDirective

    from drake_imitation.station.models import directive_files

    directive = ModelDirective(
        add_model=AddModel(
            name="acrobot", file="package://drake/examples/acrobot/Acrobot.sdf"
        )
    )
    (path,) = directive_files([directive], "scenario")
    assert path.endswith("Acrobot.sdf")
    downloads = ModelDirective(
        add_model=AddModel(name="x", file="package://drake_models/x.sdf")
    )
    with pytest.raises(ScenarioError, match="does not work offline"):
        directive_files([downloads], "scenario")
