"""Sweeps: --set parsing and checking, the grid, a tiny real sweep run
locally and on a Dask LocalCluster (same table), re-runs, failed trials
and killed workers.

The real trials are the pick-and-place scenario cut short (one
demonstration of 2 s, 0.1 s after the model's end): about 2-7 s each.
The killed-worker tests use a stand-in trial function (below) that kills
its own process, to exercise the executor loops without simulation.
"""

import collections
import contextlib
import csv
import io
import json
import multiprocessing
import os
import re
import signal
import socket
import sys
import threading
import time
from pathlib import Path

import pytest
from pydrake.common.yaml import yaml_dump_typed

from drake_imitation.cli import main
from drake_imitation.errors import ImitationError, ScenarioError
from drake_imitation.experiments import sweep
from drake_imitation.station.loading import scenario_from_data

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "pick_and_place.yaml"
SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml"))
# The shortest pick-and-place that still runs every stage.
SHORT = (
    "demonstration.num_demonstrations=1",
    "demonstration.duration=[2, 2]",
    "reproduction.extra_time=0.1",
)
# 0.12 m is the scenario's lift; a 0.5 m lift (inside its range) is out of
# the person's reach with the cup held upright, so the demonstration fails
# (ImitationError from the person's inverse kinematics) before it starts.
GRID = (*SHORT, "demonstration.lift_height=0.12,0.5")
SEEDS = 2


@pytest.fixture(scope="module")
def raw():
    return sweep.read_scenario_yaml(SCENARIO)[0]


# ------------------------------------------------------------ --set texts


@pytest.mark.parametrize(
    "text, key, values",
    [
        ("learning.bandwidth=0.1,0.2", "learning.bandwidth", ["0.1", "0.2"]),
        (
            "demonstration.duration=[3, 3],[4, 4]",
            "demonstration.duration",
            ["[3, 3]", "[4, 4]"],
        ),
        (
            "reproduction.placements.cup=[0.4, -0.1, 0.77]",
            "reproduction.placements.cup",
            ["[0.4, -0.1, 0.77]"],
        ),
        ("demonstration.goal='a,b',c", "demonstration.goal", ["'a,b'", "c"]),
    ],
)
def test_set_option_splits_at_top_level_commas(text, key, values):
    assert sweep.parse_set_option(text) == (key, values)


@pytest.mark.parametrize(
    "text, match",
    [
        ("learning.bandwidth", "expected KEY=VALUE"),
        ("=0.1", "expected KEY=VALUE"),
        ("learning.bandwidth=0.1,,0.2", "empty value"),
        ("learning.bandwidth=", "empty value"),
        ("demonstration.duration=[3, 3", "unbalanced"),
    ],
)
def test_malformed_set_option_is_an_error(text, match):
    with pytest.raises(ScenarioError, match=match):
        sweep.parse_set_option(text)


@pytest.mark.parametrize(
    "text, match",
    [
        (
            "learning.bogus=1",
            r"unknown field 'learning.bogus' \(known in "
            r"learning: bandwidth, align",
        ),
        ("bogus=1,2", r"unknown field 'bogus' \(known: task, directives"),
        ("source_path=x", "unknown field 'source_path'"),
        (
            "demonstration.placements.cup.middle=[0, 0, 0]",
            "unknown field 'demonstration.placements.cup.middle'",
        ),
        (
            "learning.bandwidth.x=1",
            "learning.bandwidth is a float, it has no field 'x'",
        ),
        (
            "reproduction.obstacles[0].alpha=0.1",
            r"reproduction.obstacles\[0\]: no such item \(the scenario has 0\)",
        ),
        ("learning[0]=1", "learning is not a list"),
    ],
)
def test_unknown_key_is_an_error_naming_key_and_value(raw, text, match):
    key, texts = sweep.parse_set_option(text)
    with pytest.raises(ScenarioError, match=match) as info:
        sweep.resolve_setting(key, texts, raw)
    assert str(info.value).startswith(f"--set {text}:")


@pytest.mark.parametrize(
    "text, bad, match",
    [
        ("learning.bandwidth=0.2,abc", "abc", "expected float, got str 'abc'"),
        ("learning.bandwidth=true", "true", "expected float, got bool True"),
        (
            "demonstration.num_demonstrations=2,2.5",
            "2.5",
            "expected int, got float 2.5",
        ),
        ("learning.align=maybe", "maybe", "expected bool, got str 'maybe'"),
        ("demonstration.duration=3", "3", "expected a list, got int 3"),
        (
            "reproduction.placements.cup=[0.4, x, 0.7]",
            "[0.4, x, 0.7]",
            r"reproduction.placements.cup\[1\]: expected float, got str 'x'",
        ),
        (
            "learning={bandwidth: 0.1, bogus: 1}",
            "{bandwidth: 0.1, bogus: 1}",
            "learning.bogus: unknown field",
        ),
        ("learning.bandwidth=[0.1", "[0.1", "unbalanced"),
    ],
)
def test_value_of_the_wrong_type_is_an_error_naming_key_and_value(
    raw, text, bad, match
):
    with pytest.raises(ScenarioError, match=match) as info:
        sweep.resolve_setting(*sweep.parse_set_option(text), raw)
    if "unbalanced" not in match:
        key = text.partition("=")[0]
        assert str(info.value).startswith(f"--set {key}={bad}:")


def test_values_are_converted_to_the_field_types(raw):
    s = sweep.resolve_setting(
        *sweep.parse_set_option("learning.bandwidth=1e-3,0.2,1"), raw
    )
    assert s.values == (0.001, 0.2, 1.0)
    assert all(type(v) is float for v in s.values)
    assert s.texts == ("1e-3", "0.2", "1")
    s = sweep.resolve_setting(
        *sweep.parse_set_option("demonstration.num_demonstrations=3"), raw
    )
    assert s.values == (3,) and type(s.values[0]) is int
    s = sweep.resolve_setting(
        *sweep.parse_set_option("learning.align=false,true"), raw
    )
    assert s.values == (False, True)
    s = sweep.resolve_setting(
        *sweep.parse_set_option("demonstration.capture=markers"), raw
    )
    assert s.values == ("markers",)
    s = sweep.resolve_setting(
        *sweep.parse_set_option(
            "demonstration.placements.cup={low: [0.3, -0.2, 0.77], "
            "high: [0.36, -0.12, 0.77]}"
        ),
        raw,
    )
    assert s.values == (
        {"low": [0.3, -0.2, 0.77], "high": [0.36, -0.12, 0.77]},
    )


def test_a_value_given_twice_is_an_error(raw):
    with pytest.raises(ScenarioError, match="given twice"):
        sweep.resolve_setting(
            *sweep.parse_set_option("learning.bandwidth=0.2,0.20"), raw
        )


# ------------------------------------------------------------ scenarios


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_build_scenario_without_overrides_is_load_scenario(
    path, shipped_scenario
):
    data, _ = sweep.read_scenario_yaml(path)
    built = scenario_from_data(data, path)
    assert yaml_dump_typed(built) == yaml_dump_typed(shipped_scenario(path))


def test_build_scenario_applies_overrides(raw):
    scenario = scenario_from_data(
        raw,
        SCENARIO,
        [
            ("learning.bandwidth", 0.1),
            ("reproduction.placements.cup", [0.37, -0.15, 0.77]),
            ("demonstration.duration", [3.0, 3.0]),
        ],
    )
    assert scenario.learning.bandwidth == 0.1
    assert scenario.reproduction.placements["cup"] == [0.37, -0.15, 0.77]
    assert scenario.demonstration.duration == [3.0, 3.0]
    # The rest is the file's.
    assert scenario.reproduction.placements["target"] == [0.29, 0.21, 0.72]
    assert raw["learning"]["bandwidth"] == 0.2  # the data is not changed


def test_invalid_combination_is_an_error_naming_it(raw):
    with pytest.raises(
        ScenarioError,
        match=r"with learning.bandwidth=-1.0: "
        r"learning.bandwidth: -1.0 is outside its range",
    ):
        scenario_from_data(raw, SCENARIO, [("learning.bandwidth", -1.0)])


def test_combination_wrong_for_the_arm_model_is_an_error(raw):
    # Checked on the arm's model before any trial (it was a failed row
    # after the trial's demonstrations).
    with pytest.raises(
        ScenarioError,
        match=r"imitator.initial_positions: "
        r"the arm has 7 joints, got 3 values",
    ):
        scenario_from_data(
            raw, SCENARIO, [("imitator.initial_positions", [0.0, 0.0, 0.0])]
        )


# ---------------------------------------------------------------- grid


def _settings(raw, *texts):
    return [
        sweep.resolve_setting(*sweep.parse_set_option(t), raw) for t in texts
    ]


def test_grid_is_the_product_of_the_settings_times_the_seeds(raw):
    settings = _settings(
        raw, "learning.bandwidth=0.1,0.2,0.3", "reproduction.damping=0.05,0.1"
    )
    trials = sweep.expand_grid(settings, 2, raw, SCENARIO)
    assert len(trials) == 3 * 2 * 2
    assert [dict(t.overrides) for t in trials[:4]] == [
        {"learning.bandwidth": 0.1, "reproduction.damping": 0.05}
    ] * 2 + [{"learning.bandwidth": 0.1, "reproduction.damping": 0.1}] * 2
    assert [t.seed_offset for t in trials] == [0, 1] * 6
    # Seeds count from the scenario's own (1 in pick_and_place.yaml).
    assert [t.seed for t in trials[:2]] == [1, 2]
    combos = {(t.overrides, t.seed) for t in trials}
    assert len(combos) == 12
    ids = [t.trial_id for t in trials]
    assert len(set(ids)) == 12
    # Stable: the same trial has the same id whatever the option order.
    swapped = sweep.expand_grid(settings[::-1], 2, raw, SCENARIO)
    assert sorted(t.trial_id for t in swapped) == sorted(ids)


def test_grid_seeds_start_at_a_swept_seed(raw):
    trials = sweep.expand_grid(
        _settings(raw, "demonstration.seed=10,20"), 2, raw, SCENARIO
    )
    assert [t.seed for t in trials] == [10, 11, 20, 21]


def test_grid_without_settings_is_the_seeds(raw):
    trials = sweep.expand_grid([], 3, raw, SCENARIO)
    assert [(t.overrides, t.seed) for t in trials] == [
        ((), 1),
        ((), 2),
        ((), 3),
    ]


@pytest.mark.parametrize("seeds", [0, -1, 1.5, True])
def test_bad_seed_count_is_an_error(raw, seeds):
    with pytest.raises(ScenarioError, match="--seeds"):
        sweep.expand_grid([], seeds, raw, SCENARIO)


def test_a_key_given_twice_is_an_error(raw):
    settings = _settings(
        raw, "learning.bandwidth=0.1", "learning.bandwidth=0.2"
    )
    with pytest.raises(ScenarioError, match="key is given twice"):
        sweep.expand_grid(settings, 1, raw, SCENARIO)


# -------------------------------------- stand-in trials (module level, so
# spawned workers and Dask workers can import them)


def must_not_run(spec):
    Path(spec["out_dir"]).parent.joinpath("RAN").write_text("ran")
    return {"status": "ok", "error": ""}


def quick_ok(spec):
    return {
        "status": "ok",
        "error": "",
        "placement_error_m": 0.5,
        "success": True,
    }


def killing_trial(spec):
    """Offset 1 kills its process always, offset 2 on its first attempt."""
    marker = Path(spec["out_dir"]).parent / f"{spec['trial_id']}.attempts"
    attempts = int(marker.read_text()) + 1 if marker.exists() else 1
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text(str(attempts))
    k = spec["seed_offset"]
    if k == 1 or (k == 2 and attempts == 1):
        time.sleep(0.5)  # let offset 0 finish first
        os._exit(3)
    return {
        "status": "ok",
        "error": "",
        "attempts": attempts,
        "worker": f"pid {os.getpid()}",
    }


def sleeping_trial(spec):
    """Offset 0 finishes at once; the others would take two minutes."""
    if spec["seed_offset"]:
        time.sleep(120.0)
    return quick_ok(spec)


@pytest.mark.slow
def test_interrupted_local_sweep_stops_at_once(tmp_path):
    # Ctrl+C: the workers are stopped, the finished trial is kept, and no
    # one waits for the trials in flight (an interrupted pool used to hang
    # in its shutdown).
    out = tmp_path / "sweep"
    # Ctrl+C as a terminal delivers it: Python's own handler, the signal
    # not blocked (in a full suite run the process was once seen to
    # ignore it; the test that leaves it so is not found).
    mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    # (shown if the test fails: what the suite left this process with)
    print(f"inherited: SIGINT handler {handler}, blocked {sorted(mask)}")
    timer = threading.Timer(8.0, os.kill, (os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sweep.run_sweep(
                SCENARIO,
                seeds=3,
                out_dir=out,
                workers=2,
                progress=False,
                trial_function=sleeping_trial,
            )
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    assert time.monotonic() - start < 40
    assert [r["status"] for r in read(out)] == ["ok"]
    assert multiprocessing.active_children() == []


def sleep_for(seconds):
    time.sleep(seconds)
    return {"status": "ok"}


def test_stopped_local_workers_print_no_traceback(capfd):
    """Ctrl+C while one worker runs a trial and the other waits for one:
    both end, and neither prints a traceback (the waiting one printed the
    pool's, from its queue's read)."""
    from drake_imitation.experiments.sweep.local import run_local

    mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(8.0, os.kill, (os.getpid(), signal.SIGINT))
    recorded = {}
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_local({0: 0.1, 1: 60.0}, sleep_for, 2, recorded.__setitem__)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    assert recorded == {0: {"status": "ok"}}
    assert multiprocessing.active_children() == []
    assert "Traceback" not in capfd.readouterr().err


def test_invalid_combination_stops_the_sweep_before_any_trial(tmp_path):
    out = tmp_path / "sweep"
    with pytest.raises(
        ScenarioError, match="learning.bandwidth: -1.0 is outside its range"
    ):
        sweep.run_sweep(
            SCENARIO,
            ["learning.bandwidth=0.2,-1"],
            out_dir=out,
            workers=1,
            progress=False,
            trial_function=must_not_run,
        )
    assert not out.exists()


def test_unreachable_dask_scheduler_is_an_error_before_any_trial(
    tmp_path, monkeypatch
):
    from drake_imitation.experiments.sweep import dask_cluster

    # The refusal is the same after 1 s as after the 5 s a user waits.
    monkeypatch.setattr(dask_cluster, "DASK_CONNECT_TIMEOUT_S", 1.0)
    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "sweep"
    address = f"tcp://127.0.0.1:{port}"
    with pytest.raises(
        ImitationError, match=f"--dask {address}: cannot reach a Dask scheduler"
    ):
        sweep.run_sweep(
            SCENARIO,
            out_dir=out,
            dask=address,
            progress=False,
            trial_function=must_not_run,
        )
    assert not (out / sweep.RESULTS_FILE).exists()


def test_malformed_dask_address_is_an_error(tmp_path):
    with pytest.raises(ImitationError, match="--dask nonsense::"):
        sweep.run_sweep(
            SCENARIO,
            out_dir=tmp_path / "s",
            dask="nonsense::",
            progress=False,
            trial_function=must_not_run,
        )


def test_out_folder_of_something_else_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ImitationError, match="not a sweep's folder"):
        sweep.run_sweep(
            SCENARIO,
            out_dir=tmp_path,
            progress=False,
            trial_function=must_not_run,
        )


# ---------------------------------------------------------- real sweeps


@pytest.fixture(scope="module")
def dask_cluster():
    dask = pytest.importorskip("dask")
    distributed = pytest.importorskip("distributed")
    # A trial that kills its worker twice is given up (KilledWorker); one
    # task per worker thread, so a dying worker takes no queued task along.
    with dask.config.set(
        {
            "distributed.scheduler.allowed-failures": 1,
            "distributed.scheduler.worker-saturation": 1.0,
        }
    ):
        cluster = distributed.LocalCluster(
            n_workers=2,
            processes=True,
            threads_per_worker=1,
            dashboard_address=None,
        )
    yield cluster
    cluster.close()


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "sweep"
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        summary = sweep.run_sweep(
            SCENARIO, GRID, seeds=SEEDS, out_dir=out, workers=2
        )
    return summary, stderr.getvalue()


@pytest.fixture(scope="module")
def dask_sweep(tmp_path_factory, dask_cluster):
    out = tmp_path_factory.mktemp("dask") / "sweep"
    return sweep.run_sweep(
        SCENARIO,
        GRID,
        seeds=SEEDS,
        out_dir=out,
        dask=dask_cluster.scheduler_address,
        progress=False,
    )


def _table(summary):
    with summary.results.open(newline="") as f:
        return {r["trial_id"]: r for r in csv.DictReader(f)}


def test_local_sweep_runs_every_trial_into_its_folder(local_sweep):
    summary, _ = local_sweep
    assert (summary.total, summary.ran, summary.skipped) == (4, 4, 0)
    rows = _table(summary)
    assert len(rows) == 4
    ok = [r for r in rows.values() if r["status"] == "ok"]
    assert [r["demonstration.lift_height"] for r in ok] == ["0.12", "0.12"]
    assert sorted(r["seed"] for r in ok) == ["1", "2"]
    for row in ok:
        folder = summary.out_dir / sweep.TRIALS_DIR / row["trial_id"]
        metrics = json.loads((folder / "metrics.json").read_text())
        assert row["error"] == ""
        assert float(row["placement_error_m"]) == metrics["placement_error_m"]
        assert row["success"] == ("true" if metrics["success"] else "false")
        assert int(row["num_demonstrations"]) == 1
        assert (folder / "task_model.npz").is_file()
        assert row["demonstration.duration"] == "[2.0, 2.0]"
    # The seed reaches the demonstrations: the two seeds' paths differ.
    assert (
        ok[0]["min_path_distance_to_demos_m"]
        != ok[1]["min_path_distance_to_demos_m"]
    )


def test_failed_trial_is_a_row_with_its_error(local_sweep):
    summary, _ = local_sweep
    assert summary.failed == 2
    failed = [r for r in _table(summary).values() if r["status"] != "ok"]
    assert len(failed) == 2
    for row in failed:
        assert row["status"] == "failed"
        assert row["demonstration.lift_height"] == "0.5"
        assert row["error"].startswith(
            "ImitationError: demonstrator cannot reach path sample"
        )
        assert row["placement_error_m"] == ""
        assert not (
            summary.out_dir / sweep.TRIALS_DIR / row["trial_id"]
        ).exists()
    leftovers = list((summary.out_dir / sweep.TRIALS_DIR).glob(".*"))
    assert leftovers == []


def test_progress_bar_counts_the_trials(local_sweep):
    _, stderr = local_sweep
    assert "sweep" in stderr
    assert "4/4" in stderr


@pytest.mark.slow
def test_dask_sweep_gives_the_local_table(local_sweep, dask_sweep):
    local, dask = _table(local_sweep[0]), _table(dask_sweep)
    assert dask_sweep.failed == 2
    assert sorted(local) == sorted(dask)
    columns = set(next(iter(local.values())))
    assert set(next(iter(dask.values()))) == columns
    compared = sorted(columns - set(sweep.TIMING_COLUMNS))
    assert {
        "placement_error_m",
        "min_path_distance_to_demos_m",
        "status",
        "error",
        "seed",
    } <= set(compared)

    def same_run(row):
        # Drake names the plant's geometry source by a number that differs
        # from process to process; the rest of an error is the run's.
        out = {c: row[c] for c in compared}
        out["error"] = re.sub(r"source id \d+", "source id N", out["error"])
        return out

    for trial_id, row in local.items():
        assert same_run(row) == same_run(dask[trial_id]), trial_id
    # Dask ran them on its own worker processes.
    assert {r["worker"] for r in dask.values()}.isdisjoint(
        {r["worker"] for r in local.values()}
    )


def test_rerun_skips_the_trials_done(local_sweep):
    summary, _ = local_sweep
    before = summary.results.read_text()
    again = sweep.run_sweep(
        SCENARIO,
        GRID,
        seeds=SEEDS,
        out_dir=summary.out_dir,
        workers=1,
        progress=False,
        trial_function=must_not_run,
    )
    assert (again.total, again.ran, again.skipped, again.failed) == (4, 0, 4, 2)
    assert not (summary.out_dir / sweep.TRIALS_DIR / "RAN").exists()
    assert summary.results.read_text() == before


def test_cli_sweep_exit_codes(local_sweep, capsys):
    summary, _ = local_sweep
    args = [
        "sweep",
        str(SCENARIO),
        "--seeds",
        str(SEEDS),
        "--out",
        str(summary.out_dir),
    ]
    for text in GRID:
        args += ["--set", text]
    assert main(args) == 1  # all done before; two of them failed
    out = capsys.readouterr().out
    assert "4 trials: 0 run, 4 done before, 2 failed" in out
    assert (
        main(
            [
                "sweep",
                str(SCENARIO),
                "--set",
                "learning.bogus=1",
                "--out",
                str(summary.out_dir),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "drake-imitation sweep: error: --set learning.bogus=1: "
        "unknown field 'learning.bogus' (known in learning: "
        "bandwidth, align, estimator, relation_variance_floor, "
        "joint_variance_floor, orientation, orientation_variance_floor)"
    ]
    assert (
        main(
            [
                "sweep",
                str(SCENARIO),
                "--workers",
                "2",
                "--dask",
                "tcp://127.0.0.1:1",
                "--out",
                str(summary.out_dir),
            ]
        )
        == 2
    )


def test_rerun_with_another_scenario_file_is_refused(local_sweep, tmp_path):
    summary, _ = local_sweep
    edited = tmp_path / "edited.yaml"
    edited.write_text(SCENARIO.read_text().replace("seed: 1", "seed: 5"))
    with pytest.raises(ImitationError, match="differs"):
        sweep.run_sweep(
            edited,
            out_dir=summary.out_dir,
            progress=False,
            trial_function=must_not_run,
        )


def test_trial_with_a_folder_but_no_row_is_recovered(local_sweep, tmp_path):
    # A copy of the finished sweep whose table lost a finished trial's row
    # (as if the sweep was killed between the two).
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(local_sweep[0].out_dir, out)
    rows = _table(local_sweep[0])
    ok_id = next(t for t, r in rows.items() if r["status"] == "ok")
    table = sweep.ResultsTable(out / sweep.RESULTS_FILE)
    del table.rows[ok_id]
    table.write()
    again = sweep.run_sweep(
        SCENARIO,
        GRID,
        seeds=SEEDS,
        out_dir=out,
        workers=1,
        progress=False,
        trial_function=must_not_run,
    )
    assert again.ran == 0
    recovered = sweep.ResultsTable(out / sweep.RESULTS_FILE).rows[ok_id]
    assert recovered["placement_error_m"] == rows[ok_id]["placement_error_m"]
    assert recovered["status"] == "ok"
    # Failed trials run again when asked to.
    retried = sweep.run_sweep(
        SCENARIO,
        GRID,
        seeds=SEEDS,
        out_dir=out,
        workers=1,
        progress=False,
        retry_failed=True,
        trial_function=quick_ok,
    )
    assert (retried.ran, retried.failed) == (2, 0)
    statuses = [r["status"] for r in read(out)]
    assert statuses == ["ok"] * 4


def read(out):
    return sweep.read_results(out / sweep.RESULTS_FILE)


# ------------------------------------------------------- killed workers


def _check_killed_sweep(summary, out, lost_error):
    rows = {int(r["seed"]) - 1: r for r in read(out)}  # by seed offset
    assert sorted(rows) == [0, 1, 2, 3]
    assert summary.failed == 1
    # Finished before the kills, and after them: none lost.
    for k in (0, 2, 3):
        assert rows[k]["status"] == "ok", rows[k]
    assert rows[2]["attempts"] == "2"  # its first process was killed
    assert rows[1]["status"] == "failed"
    assert lost_error in rows[1]["error"]


@pytest.mark.slow
def test_killed_local_worker_loses_no_finished_trial(tmp_path):
    out = tmp_path / "sweep"
    summary = sweep.run_sweep(
        SCENARIO,
        seeds=4,
        out_dir=out,
        workers=2,
        progress=False,
        trial_function=killing_trial,
    )
    _check_killed_sweep(
        summary,
        out,
        "WorkerDied: the worker process running this trial died 2 times",
    )
    # Offset 1 ran alone twice (and maybe once beside offset 2, when the
    # pool broke and it was not yet known which trial killed it).
    rows = {int(r["seed"]) - 1: r for r in read(out)}
    marker = out / sweep.TRIALS_DIR / f"{rows[1]['trial_id']}.attempts"
    assert marker.read_text() in ("2", "3")


@pytest.mark.slow
def test_killed_dask_worker_loses_no_finished_trial(tmp_path, dask_cluster):
    out = tmp_path / "sweep"
    summary = sweep.run_sweep(
        SCENARIO,
        seeds=4,
        out_dir=out,
        dask=dask_cluster.scheduler_address,
        progress=False,
        trial_function=killing_trial,
    )
    _check_killed_sweep(summary, out, "KilledWorker")


# ---------------------------------------------------------- table, bar


def test_results_table_rows_survive_a_reload(tmp_path):
    path = tmp_path / "results.csv"
    table = sweep.ResultsTable(path)
    table.add(
        {
            "trial_id": "b",
            "learning.bandwidth": 0.1,
            "seed": 1,
            "status": "ok",
            "error": "",
            "success": True,
            "placement_error_m": 0.004,
            "wall_s": 3.5,
            "worker": "h:1",
        }
    )
    table.add(
        {
            "trial_id": "a",
            "learning.bandwidth": 0.2,
            "seed": 1,
            "status": "failed",
            "error": "SimulationError: at t = 1 s",
        },
        order=["a", "b"],
    )
    rows = sweep.read_results(path)
    assert [r["trial_id"] for r in rows] == ["a", "b"]  # grid order
    assert list(rows[0]) == [
        "trial_id",
        "learning.bandwidth",
        "seed",
        "status",
        "error",
        "success",
        "placement_error_m",
        "wall_s",
        "worker",
    ]
    assert rows[1]["success"] == "true"
    assert rows[1]["placement_error_m"] == "0.004"
    assert rows[0]["placement_error_m"] == ""
    assert rows[0]["error"] == "SimulationError: at t = 1 s"
    assert [p.name for p in tmp_path.iterdir()] == ["results.csv"]


def test_results_table_without_rows_has_the_set_columns(tmp_path):
    path = tmp_path / "results.csv"
    sweep.ResultsTable(
        path, ["learning.bandwidth", "demonstration.seed"]
    ).write()
    assert path.read_text().splitlines() == [
        "trial_id,learning.bandwidth,demonstration.seed,seed,status,error,"
        "wall_s,worker"
    ]


def test_progress_without_tqdm_is_a_one_line_counter(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "tqdm", None)
    bar = sweep.run._Progress(3, tty=True)
    for failed in (False, True, False):
        bar.update(failed)
    bar.close()
    err = capsys.readouterr().err
    assert err.endswith("\rsweep: 3/3 trials, 1 failed\n")
    assert "\n" not in err[:-1]


def test_progress_off_a_terminal_is_a_line_per_trial(capsys):
    bar = sweep.run._Progress(2, tty=False)
    for failed in (True, False):
        bar.update(failed)
    bar.close()
    assert capsys.readouterr().err.splitlines() == [
        "sweep: 0/2 trials, 0 failed",
        "sweep: 1/2 trials, 1 failed",
        "sweep: 2/2 trials, 1 failed",
    ]


def pid_trial(spec):
    # Long enough that the pool starts its second worker: it starts
    # workers as trials wait, and an instant trial leaves one idle worker
    # to run them all.
    time.sleep(0.3)
    return {"status": "ok", "error": "", "worker": str(os.getpid())}


@pytest.mark.parametrize(
    "per_child", [True, False], ids=["max_tasks_per_child", "pool_budget"]
)
@pytest.mark.slow
def test_local_workers_are_replaced_every_few_trials(
    tmp_path, monkeypatch, per_child
):
    if per_child and sys.version_info < (3, 11):
        pytest.skip("max_tasks_per_child needs Python >= 3.11")
    monkeypatch.setattr(sweep.local, "_PER_CHILD_LIMIT", per_child)
    monkeypatch.setattr(sweep.local, "TRIALS_PER_WORKER", 2)
    out = tmp_path / "sweep"
    summary = sweep.run_sweep(
        SCENARIO,
        seeds=5,
        out_dir=out,
        workers=2,
        progress=False,
        trial_function=pid_trial,
    )
    assert (summary.ran, summary.failed) == (5, 0)
    per_pid = collections.Counter(r["worker"] for r in read(out))
    assert sum(per_pid.values()) == 5
    # Each process ran at most its share (the pool's, without the limit).
    assert max(per_pid.values()) <= (2 if per_child else 4)
    assert len(per_pid) >= 3
