"""Sweeps: a grid of simulations over scenario settings and seeds.

    drake-imitation sweep SCENARIO.yaml --set KEY=V1,V2 [--set ...]
        --seeds N --out DIR [--workers N] [--dask ADDRESS]

Every combination of the `--set` values, times `--seeds` seeds, is one
*trial*: the scenario with those settings, run by
`experiment.simulate` into its own folder `DIR/trials/<trial-id>/`. Each
finished trial becomes one row of `DIR/results.csv` (rewritten atomically
after every trial, so a killed sweep loses no finished trial); a trial that
raises is a row with its error text. A re-run with the same `DIR` skips the
trials already in the table (or whose folder holds a `metrics.json`).

Keys are dotted paths into the `Scenario` dataclasses
(`learning.bandwidth`, `demonstration.num_demonstrations`,
`reproduction.placements.cup`, `reproduction.obstacles[0].alpha`); each
value is YAML (`0.2`, `true`, `[0.4, -0.1, 0.77]`). Every key and value is
checked against the field's type, and every combination is validated as a
scenario, before any trial starts.

Trial `k` of `--seeds N` (k = 0 .. N-1) adds k to the scenario's
`demonstration.seed` and `capture.camera.seed`, so `--seeds 1` runs the
scenario's own seed, as `drake-imitation simulate` does.

Trials run on local worker processes (spawned: Drake is not fork-safe once
imported) or on a Dask cluster, whose workers must see the scenario's
model files and `DIR` at the same paths (a shared file system).
"""

import collections
import concurrent.futures
import copy
import csv
import dataclasses
import hashlib
import json
import multiprocessing
import os
import re
import socket
import sys
import time
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_imitation.core.io.atomic_files import (
    atomic_path,
    check_real_folder,
    write_text_atomic,
)
from drake_imitation.errors import ImitationError, ScenarioError
from drake_imitation.station.scenario import (
    Scenario,
    find_schema_problem,
    read_scenario_text,
    validate_scenario,
    yaml_problem,
)

RESULTS_FILE = "results.csv"
MANIFEST_FILE = "sweep.json"
TRIALS_DIR = "trials"
# Columns that differ between two runs of the same trial (timings and where
# it ran); every other column is a deterministic function of the trial.
TIMING_COLUMNS = (
    "wall_s", "worker", "learning_s", "controller_update_us",
    "realtime_factor", "tracker_fps", "planning_s",
)
# DESIGN.md's metric names, shown first among the metric columns.
_METRIC_ORDER = (
    "success", "placement_error_m", "min_clearance_m", "coverage",
    "num_demonstrations", "learning_s", "controller_update_us",
    "realtime_factor", "planning_s", "marker_position_rmse_m",
    "joint_angle_rmse_rad",
)
# A trial whose local worker process dies is run again, alone, until it
# has died this many times; then it is recorded as failed. (On Dask, the
# scheduler's `distributed.scheduler.allowed-failures` decides.)
MAX_WORKER_DEATHS = 2
# Local worker processes are replaced after this many trials: every
# `simulate` keeps a Meshcat server (and its port) open until its process
# ends, and Meshcat has 100 ports to choose from. Python >= 3.11 replaces
# each process on its own (max_tasks_per_child); before, the whole pool is
# replaced after TRIALS_PER_WORKER trials per worker.
TRIALS_PER_WORKER = 10
_PER_CHILD_LIMIT = sys.version_info >= (3, 11)
# Seconds to wait for a Dask scheduler, and for it to have a worker.
DASK_CONNECT_TIMEOUT_S = 5.0
DASK_WORKER_TIMEOUT_S = 30.0
# Fields that are not the user's to set.
_INTERNAL_FIELDS = ("source_path",)


@dataclasses.dataclass(frozen=True)
class Setting:
    """One `--set KEY=V1,V2,...`: a scenario field and its values.

    `values` are checked and converted to the field's type (as plain
    YAML data: numbers, strings, lists, mappings); `texts` are as typed.
    """

    key: str
    values: tuple
    texts: tuple


@dataclasses.dataclass(frozen=True)
class Trial:
    """One point of the grid: the settings, and the seed offset."""

    trial_id: str
    # (key, value) per setting, in the order of the `--set` options.
    overrides: tuple
    # Added to demonstration.seed and capture.camera.seed.
    seed_offset: int
    # The resulting demonstration.seed.
    seed: int


@dataclasses.dataclass
class SweepSummary:
    """What a sweep did."""

    # Trials in the grid, run now, skipped (already done), failed (in the
    # table with an error, including earlier ones that were skipped).
    total: int
    ran: int
    skipped: int
    failed: int
    out_dir: Path
    results: Path


# ------------------------------------------------------------- settings


def parse_set_option(text):
    """Splits `KEY=V1,V2,...` into the key and the value texts.

    Commas inside brackets, braces or quotes belong to the value
    (`demonstration.duration=[3, 3],[4, 4]` is two values).
    """
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(
            f"--set {text!r}: expected KEY=VALUE[,VALUE...], for example "
            f"learning.bandwidth=0.1,0.2")
    texts, depth, quote, start = [], 0, None, 0
    for i, c in enumerate(rest):
        if quote:
            quote = None if c == quote else quote
        elif c in "'\"":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            texts.append(rest[start:i])
            start = i + 1
    texts.append(rest[start:])
    texts = [t.strip() for t in texts]
    if depth != 0 or quote:
        raise ScenarioError(
            f"--set {text}: unbalanced brackets or quotes in the values")
    if any(not t for t in texts):
        raise ScenarioError(f"--set {text}: empty value")
    return key, texts


_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _key_tokens(key):
    """`a.b[0].c` -> ['a', 'b', 0, 'c'] (raises ScenarioError)."""
    tokens, pos = [], 0
    while pos < len(key):
        if tokens and key[pos] == ".":
            pos += 1
        m = _TOKEN.match(key, pos)
        if not m:
            raise ScenarioError(f"--set {key}: not a dotted field name")
        tokens.append(m.group(1) if m.group(1) is not None
                      else int(m.group(2)))
        pos = m.end()
    if not tokens or not isinstance(tokens[0], str):
        raise ScenarioError(f"--set {key}: not a dotted field name")
    return tokens


def _field_type(key, raw):
    """The type of the scenario field `key` names (raises ScenarioError).

    List items must exist in the scenario's own YAML (`raw`); mapping
    entries may be new (the scenario's validation judges them).
    """
    schema, node, where = Scenario, raw, ""
    for token in _key_tokens(key):
        origin, args = typing.get_origin(schema), typing.get_args(schema)
        if isinstance(token, int):
            if origin is not list:
                raise ScenarioError(
                    f"--set {key}: {where} is not a list")
            size = len(node) if isinstance(node, list) else 0
            if token >= size:
                raise ScenarioError(
                    f"--set {key}: {where}[{token}]: no such item (the "
                    f"scenario has {size})")
            schema, node, where = args[0], node[token], f"{where}[{token}]"
            continue
        field = f"{where}.{token}" if where else token
        if dataclasses.is_dataclass(schema):
            hints = typing.get_type_hints(schema)
            if token not in hints or (schema is Scenario
                                      and token in _INTERNAL_FIELDS):
                known = [h for h in hints if h not in _INTERNAL_FIELDS]
                raise ScenarioError(
                    f"--set {key}: unknown field {field!r} (known"
                    f"{' in ' + where if where else ''}: {', '.join(known)})")
            schema = hints[token]
        elif origin is dict:
            schema = args[1]
        else:
            raise ScenarioError(
                f"--set {key}: {where} is a {_type_name(schema)}, it has no "
                f"field {token!r}")
        node = node.get(token) if isinstance(node, dict) else None
        where = field
    return schema


def _type_name(schema):
    return getattr(schema, "__name__", str(schema))


def coerce_value(schema, value, where):
    """`value` (parsed YAML) checked and converted to the type `schema`.

    Returns plain YAML data (a float for a float field, lists, mappings).

    Raises:
        ScenarioError: naming `where`, the expected type and the value.
    """
    def wrong():
        return ScenarioError(
            f"{where}: expected {_type_name(schema)}, got "
            f"{type(value).__name__} {value!r}")

    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if schema is bool:
        if not isinstance(value, bool):
            raise wrong()
        return value
    if schema is float:
        if isinstance(value, bool):
            raise wrong()
        if isinstance(value, (int, float)):
            return float(value)
        try:  # PyYAML reads 1e-3 (no dot) as a string
            return float(value)
        except (TypeError, ValueError):
            raise wrong() from None
    if schema is int:
        if isinstance(value, bool) or not isinstance(value, (int, str)):
            raise wrong()
        try:
            return int(value)
        except ValueError:
            raise wrong() from None
    if schema is str:
        if not isinstance(value, str):
            raise wrong()
        return value
    if origin is list:
        if not isinstance(value, list):
            raise wrong()
        return [coerce_value(args[0], v, f"{where}[{i}]")
                for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise wrong()
        return {str(k): coerce_value(args[1], v, f"{where}.{k}")
                for k, v in value.items()}
    if dataclasses.is_dataclass(schema):
        if not isinstance(value, dict):
            raise wrong()
        hints = typing.get_type_hints(schema)
        out = {}
        for k, v in value.items():
            if k not in hints:
                raise ScenarioError(
                    f"{where}.{k}: unknown field (known: "
                    f"{', '.join(hints)})")
            out[k] = coerce_value(hints[k], v, f"{where}.{k}")
        return out
    return value  # Drake's own config types: Drake's loader checks them


def resolve_setting(key, texts, raw):
    """A `Setting` with every value checked against the field's type.

    Args:
        key: Dotted field name.
        texts: The values as typed (YAML each).
        raw: The scenario's YAML data (for list lengths).

    Raises:
        ScenarioError: naming the key and the offending value.
    """
    try:
        schema = _field_type(key, raw)
    except ScenarioError as e:
        label = f"--set {key}={','.join(texts)}"
        raise ScenarioError(
            str(e).replace(f"--set {key}:", f"{label}:", 1)) from None
    values = []
    for text in texts:
        if schema is str:
            value = text[1:-1] if (len(text) >= 2 and text[0] == text[-1]
                                   and text[0] in "'\"") else text
        else:
            try:
                value = yaml.safe_load(text)
            except yaml.YAMLError as e:
                raise ScenarioError(
                    f"--set {key}={text}: {yaml_problem(e)}") from None
        try:
            values.append(coerce_value(schema, value, key))
        except ScenarioError as e:
            raise ScenarioError(f"--set {key}={text}: {e}") from None
    canonical = [_canonical(v) for v in values]
    for i, c in enumerate(canonical):
        if c in canonical[:i]:
            raise ScenarioError(
                f"--set {key}={texts[i]}: the value is given twice")
    return Setting(key, tuple(values), tuple(texts))


def _canonical(value):
    return json.dumps(value, sort_keys=True, default=str)


def _set_raw(raw, key, value):
    """Writes `value` at the dotted `key` into YAML data (in place)."""
    tokens = _key_tokens(key)
    node = raw
    for token, following in zip(tokens[:-1], tokens[1:], strict=True):
        if isinstance(token, int):
            node = node[token]
            continue
        child = node.get(token)
        if not isinstance(child, (dict, list)):
            child = node[token] = [] if isinstance(following, int) else {}
        node = child
    node[tokens[-1]] = copy.deepcopy(value)


# ---------------------------------------------------------- the scenario


def read_scenario_yaml(path):
    """The YAML data of a scenario file (raises ScenarioError)."""
    raw, text = read_scenario_text(path)
    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path}: expected a mapping of scenario fields")
    return raw, text


class _NoAliases(yaml.SafeDumper):
    def ignore_aliases(self, data):
        return True


def build_scenario(raw, path, overrides=()):
    """The scenario of YAML data `raw` (read from `path`) with overrides.

    What `load_scenario(path)` does, on the data with each (key, value) of
    `overrides` written in: schema check, Drake's typed loading, the
    scenario's validation (relative model paths against the file's
    folder) and the arms' frames and initial positions.

    Raises:
        ScenarioError: naming the file, the overrides and the field.
    """
    from drake_imitation.station.station import check_arms

    data = copy.deepcopy(raw)
    for key, value in overrides:
        _set_raw(data, key, value)
    where = str(path)
    if overrides:
        where += " with " + " ".join(
            f"{k}={_canonical(v)}" for k, v in overrides)
    problem = find_schema_problem(Scenario, data)
    if problem:
        raise ScenarioError(f"{where}: {problem}")
    text = yaml.dump(data, Dumper=_NoAliases)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(f"{where}: {e}") from None
    scenario.source_path = str(path)
    validate_scenario(scenario, where, Path(path).resolve().parent)
    try:
        check_arms(scenario)
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    return scenario


# ---------------------------------------------------------------- grid


def expand_grid(settings, seeds, raw, path):
    """Every trial of the grid `settings` x `seeds`, each one validated.

    Args:
        settings: `Setting`s; the first varies slowest.
        seeds: Number of seeds per combination (>= 1).
        raw, path: The scenario's YAML data and file.

    Returns:
        A list of `Trial`s, seeds varying fastest.

    Raises:
        ScenarioError: if a combination is not a valid scenario.
    """
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ScenarioError(f"--seeds: must be an integer >= 1, got {seeds!r}")
    keys = [s.key for s in settings]
    for i, key in enumerate(keys):
        if key in keys[:i]:
            raise ScenarioError(f"--set {key}: the key is given twice")
    trials = []
    for combination in _product([s.values for s in settings]):
        overrides = tuple(zip(keys, combination, strict=True))
        base_seed = build_scenario(raw, path, overrides).demonstration.seed
        for k in range(seeds):
            trials.append(Trial(
                trial_id=trial_id(overrides, base_seed + k),
                overrides=overrides, seed_offset=k, seed=base_seed + k))
    return trials


def _product(value_lists):
    combos = [()]
    for values in value_lists:
        combos = [c + (v,) for c in combos for v in values]
    return combos


def trial_id(overrides, seed):
    """A short stable name of a trial: a hash of its settings and seed."""
    text = json.dumps({"set": {k: v for k, v in overrides}, "seed": seed},
                      sort_keys=True, default=str)
    return "t" + hashlib.sha1(text.encode()).hexdigest()[:10]


# --------------------------------------------------------------- a trial


def trial_spec(trial, raw, path, out_dir):
    """What a worker needs to run `trial` (plain, picklable data)."""
    return {
        "trial_id": trial.trial_id,
        "raw": raw,
        "scenario_path": str(Path(path).resolve()),
        "overrides": list(trial.overrides),
        "seed_offset": trial.seed_offset,
        "out_dir": str(Path(out_dir).resolve() / TRIALS_DIR
                       / trial.trial_id),
    }


def run_trial(spec):
    """Runs one trial (in a worker): build the scenario, `simulate`.

    Never raises for a failing trial: the error becomes the result.

    Returns:
        dict: `status` ("ok" or "failed"), `error` (type and message),
        the scalar metrics, `wall_s`, `worker` (host:pid).
    """
    from drake_imitation.experiments.experiment import simulate

    start = time.perf_counter()
    out = Path(spec["out_dir"])  # an attempt killed before: see simulate
    result = {"worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        scenario = build_scenario(spec["raw"], spec["scenario_path"],
                                  [tuple(o) for o in spec["overrides"]])
        scenario.demonstration.seed += spec["seed_offset"]
        scenario.capture.camera.seed += spec["seed_offset"]
        metrics = simulate(scenario, out, overwrite=True)
    except Exception as e:  # a failed trial is a row, never a lost sweep
        result.update(status="failed", error=error_text(e))
    else:
        result.update(status="ok", error="", **scalar_metrics(metrics))
    result["wall_s"] = time.perf_counter() - start
    return result


def error_text(error):
    """One line: the exception's type and message."""
    message = " ".join(str(error).split())
    return f"{type(error).__name__}: {message}" if message else (
        type(error).__name__)


def scalar_metrics(metrics):
    """The metrics that fit a table cell (numbers, flags, text)."""
    return {k: v for k, v in metrics.items()
            if isinstance(v, (bool, int, float, str)) and k != "scenario"}


# ------------------------------------------------------------- the table


class ResultsTable:
    """`results.csv`: one row per trial, rewritten atomically on `add`.

    Columns: `trial_id`, one per `--set` key (its dotted name), `seed`,
    `status`, `error`, the scalar metrics, `wall_s`, `worker`. Rows read
    back from the file hold strings.
    """

    def __init__(self, path, params=()):
        self.path = Path(path)
        self.params = list(params)  # the --set keys, columns from the start
        self.rows = {}
        if self.path.exists():
            try:
                with self.path.open(newline="") as f:
                    for row in csv.DictReader(f):
                        self.rows[row["trial_id"]] = row
            except (csv.Error, KeyError, UnicodeDecodeError) as e:
                raise ImitationError(
                    f"{self.path}: not a results table of a sweep "
                    f"({e}); choose another --out") from None

    def status(self, trial_id):
        row = self.rows.get(trial_id)
        return None if row is None else row.get("status")

    def add(self, row, order=()):
        """Adds (or replaces) a row, then rewrites the file atomically.

        Args:
            row: dict with at least `trial_id`.
            order: Trial ids in the order rows are written; others follow.
        """
        self.rows[row["trial_id"]] = row
        self.write(order)

    def write(self, order=()):
        rank = {t: i for i, t in enumerate(order)}
        rows = sorted(self.rows.values(), key=lambda r: rank.get(
            r["trial_id"], len(rank)))
        columns = _columns(rows, self.params)
        with atomic_path(self.path) as tmp:
            with tmp.open("w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=columns,
                                        extrasaction="ignore")
                writer.writeheader()
                for row in rows:
                    writer.writerow({k: _cell(row.get(k)) for k in columns})


def _columns(rows, params=()):
    seen = list(dict.fromkeys(k for r in rows for k in r))
    params = list(dict.fromkeys(
        [*params, *(k for k in seen if "." in k)]))
    metrics = [k for k in seen if k not in params and k not in (
        "trial_id", "seed", "status", "error", "wall_s", "worker")]
    metrics.sort(key=lambda k: (_METRIC_ORDER.index(k) if k in _METRIC_ORDER
                                else len(_METRIC_ORDER), k))
    return ["trial_id", *params, "seed", "status", "error", *metrics,
            "wall_s", "worker"]


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    return json.dumps(value, sort_keys=True)


def _row(trial, result):
    row = {"trial_id": trial.trial_id}
    for key, value in trial.overrides:
        row[key] = value
    row["seed"] = trial.seed
    row.update(result)
    return row


# ------------------------------------------------------------- the sweep


def run_sweep(scenario_path, settings=(), *, seeds=1, out_dir, workers=None,
              dask=None, retry_failed=False, progress=True,
              trial_function=run_trial):
    """Runs (the rest of) a sweep.

    Args:
        scenario_path: The scenario YAML file.
        settings: `--set` texts (`"learning.bandwidth=0.1,0.2"`) or
            `Setting`s.
        seeds: Seeds per combination of settings.
        out_dir: The sweep's folder (results.csv, trials/, sweep.json).
        workers: Local worker processes (default: the machine's cores).
        dask: Address of a Dask scheduler (`tcp://host:8786`) to run the
            trials on instead.
        retry_failed: Run the trials recorded as failed again.
        progress: Show a progress bar on stderr.
        trial_function: Runs one trial spec and returns its result dict
            (`run_trial`; tests substitute their own). Must be importable
            by the workers.

    Returns:
        A `SweepSummary`.

    Raises:
        ScenarioError: a bad key, value or combination, before any trial.
        ImitationError: an unreachable Dask scheduler, or an `out_dir`
            that holds another scenario's sweep, before any trial.
    """
    path = Path(scenario_path)
    raw, text = read_scenario_yaml(path)
    resolved = [s if isinstance(s, Setting) else resolve_setting(
        *parse_set_option(s), raw) for s in settings]
    trials = expand_grid(resolved, seeds, raw, path)
    if workers is not None and (isinstance(workers, bool) or not isinstance(
            workers, int) or workers < 1):
        raise ImitationError(f"--workers: must be an integer >= 1, got "
                             f"{workers!r}")
    out = Path(out_dir)
    _check_manifest(out, path, text)
    table = ResultsTable(out / RESULTS_FILE, [s.key for s in resolved])
    order = [t.trial_id for t in trials]
    pending = []
    for trial in trials:
        status = table.status(trial.trial_id)
        if status == "ok" or (status is not None and not retry_failed):
            continue
        recovered = _recover(out, trial) if status is None else None
        if recovered is not None:
            table.rows[trial.trial_id] = _row(trial, recovered)
            continue
        pending.append(trial)
    client = _connect_dask(dask) if dask is not None else None
    _write_manifest(out, path, text)
    table.write(order)
    specs = {t.trial_id: trial_spec(t, raw, path, out) for t in pending}
    by_id = {t.trial_id: t for t in pending}
    bar = _Progress(len(pending), enabled=progress)

    def record(tid, result):
        table.add(_row(by_id[tid], result), order)
        bar.update(result.get("status") != "ok")

    try:
        if not pending:
            pass
        elif client is not None:
            _run_dask(client, specs, trial_function, record)
        else:
            _run_local(specs, trial_function, workers or _cores(), record)
    finally:
        bar.close()
        if client is not None:
            client.close()
    failed = sum(1 for t in trials if table.status(t.trial_id) != "ok")
    return SweepSummary(
        total=len(trials), ran=len(pending), skipped=len(trials) - len(
            pending), failed=failed, out_dir=out, results=table.path)


def _cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _recover(out, trial):
    """The result of a trial whose folder is complete but has no row."""
    metrics_file = out / TRIALS_DIR / trial.trial_id / "metrics.json"
    try:
        metrics = json.loads(metrics_file.read_text())
    except (OSError, ValueError):
        return None
    return {"status": "ok", "error": "", **scalar_metrics(metrics)}


def _check_manifest(out, path, text):
    check_real_folder(out, "--out")
    manifest = out / MANIFEST_FILE
    if not manifest.exists():
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise ImitationError(
                f"{out}: exists and is not a sweep's folder (no "
                f"{MANIFEST_FILE}); choose another --out")
        return
    try:
        previous = json.loads(manifest.read_text())
        digest = previous["scenario_sha256"]
    except (OSError, ValueError, KeyError, TypeError):
        raise ImitationError(f"{manifest}: unreadable; choose another "
                             f"--out") from None
    if digest != hashlib.sha256(text.encode()).hexdigest():
        raise ImitationError(
            f"{out}: holds a sweep of {previous.get('scenario')!r} as it was "
            f"then; {path} differs, so its trials are not the same; choose "
            f"another --out")


def _write_manifest(out, path, text):
    write_text_atomic(out / MANIFEST_FILE, json.dumps({
        "scenario": str(Path(path).resolve()),
        "scenario_sha256": hashlib.sha256(text.encode()).hexdigest(),
    }, indent=2) + "\n")


class _Progress:
    """A tqdm bar on stderr, or a one-line counter without tqdm."""

    def __init__(self, total, enabled=True):
        self.total, self.done, self.failed = total, 0, 0
        self.enabled = enabled and total > 0
        self.bar = None
        if self.enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                self._print()
            else:
                self.bar = tqdm(total=total, unit="trial", desc="sweep",
                                file=sys.stderr, dynamic_ncols=True)

    def update(self, failed):
        self.done += 1
        self.failed += bool(failed)
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)
        else:
            self._print()

    def _print(self):
        print(f"\rsweep: {self.done}/{self.total} trials, {self.failed} "
              f"failed", end="", file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(file=sys.stderr)


def _run_local(specs, trial_function, workers, record):
    """Runs the specs on `workers` spawned processes.

    At most `workers` trials are in flight, so every submitted trial is
    running. When a worker process dies the pool breaks and every trial
    in flight is lost: those trials are run again one at a time, so the
    one that kills its process is found; it is recorded as failed once it
    has died MAX_WORKER_DEATHS times.
    """
    queue = collections.deque(specs)
    suspects = collections.deque()
    deaths = collections.Counter()
    context = multiprocessing.get_context("spawn")
    while queue or suspects:
        if _PER_CHILD_LIMIT:
            pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=workers, mp_context=context,
                max_tasks_per_child=TRIALS_PER_WORKER)
            budget = len(queue) + len(suspects)
        else:
            pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=workers, mp_context=context)
            budget = TRIALS_PER_WORKER * workers
        running = {}
        try:
            broken, solo = False, False
            while not broken:
                if suspects and not running and budget:  # alone
                    tid = suspects.popleft()
                    running[_submit(pool, trial_function, specs[tid])] = tid
                    solo, budget = True, budget - 1
                elif not running:
                    solo = False
                while (queue and not suspects and not solo and budget
                       and len(running) < workers):
                    tid = queue.popleft()
                    running[_submit(pool, trial_function, specs[tid])] = tid
                    budget -= 1
                if not running:  # all done, or this pool's budget spent
                    break
                done, _ = concurrent.futures.wait(
                    running, return_when=concurrent.futures.FIRST_COMPLETED)
                lost = []
                for future in done:
                    tid = running.pop(future)
                    try:
                        result = future.result()
                    except concurrent.futures.process.BrokenProcessPool:
                        lost.append(tid)
                    except Exception as e:  # e.g. the result did not pickle
                        record(tid, {"status": "failed",
                                     "error": error_text(e)})
                    else:
                        record(tid, result)
                if lost:
                    broken = True
                    # Every trial still in flight is lost with the pool.
                    for future in concurrent.futures.as_completed(running):
                        try:
                            record(running[future], future.result())
                        except concurrent.futures.process.BrokenProcessPool:
                            lost.append(running[future])
                        except Exception as e:
                            record(running[future], {
                                "status": "failed", "error": error_text(e)})
                    running.clear()
                    _requeue_lost(lost, suspects, deaths, record)
        except BaseException:
            # Ctrl+C (or a crash here): stop now. Waiting for the trials in
            # flight could take minutes, and an interrupted pool can hang
            # in its shutdown; they were not recorded, so the next run of
            # the same command runs them again.
            _stop_workers(pool)
            raise
        pool.shutdown(wait=True, cancel_futures=True)


def _stop_workers(pool):
    """Terminates a process pool's workers, then shuts it down (Python 3.11
    has no public call for this; 3.14's is `terminate_workers`)."""
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()
    # With its workers gone the pool's manager thread ends at once.
    pool.shutdown(wait=True, cancel_futures=True)


def _submit(pool, function, spec):
    """`pool.submit`, or a lost future if the pool broke meanwhile."""
    try:
        return pool.submit(function, spec)
    except concurrent.futures.process.BrokenProcessPool as e:
        future = concurrent.futures.Future()
        future.set_exception(e)
        return future


def _requeue_lost(lost, suspects, deaths, record):
    if len(lost) > 1:  # which one killed the process is not known
        suspects.extend(lost)
        return
    (tid,) = lost
    deaths[tid] += 1
    if deaths[tid] >= MAX_WORKER_DEATHS:
        record(tid, {"status": "failed", "error": (
            f"WorkerDied: the worker process running this trial died "
            f"{deaths[tid]} times (killed, or crashed in native code)")})
    else:
        suspects.append(tid)


def _connect_dask(address):
    """A Dask client with a worker, or a clear error (before any trial)."""
    try:
        from distributed import Client
    except ImportError:
        raise ImitationError(
            "--dask needs dask.distributed: pip install "
            "'drake-imitation[sweep]'") from None
    try:
        client = Client(address, timeout=DASK_CONNECT_TIMEOUT_S,
                        set_as_default=False)
    except (OSError, ValueError, TimeoutError) as e:
        raise ImitationError(
            f"--dask {address}: cannot reach a Dask scheduler: "
            f"{error_text(e)}") from None
    try:
        client.wait_for_workers(1, timeout=DASK_WORKER_TIMEOUT_S)
    except (OSError, TimeoutError):
        client.close()
        raise ImitationError(
            f"--dask {address}: the scheduler has no worker (waited "
            f"{DASK_WORKER_TIMEOUT_S:g} s)") from None
    return client


def _run_dask(client, specs, trial_function, record):
    """Runs the specs on the cluster; records each as it finishes.

    A trial whose worker dies is rescheduled by Dask; once it has killed
    `distributed.scheduler.allowed-failures` workers, Dask gives up and it
    is recorded as failed (KilledWorker).
    """
    from distributed import as_completed

    futures = {client.submit(trial_function, spec, key=f"trial-{tid}",
                             pure=False): tid for tid, spec in specs.items()}
    try:
        for future in as_completed(futures, loop=client.loop):
            tid = futures[future]
            try:
                result = future.result()
            except Exception as e:
                result = {"status": "failed", "error": error_text(e)}
            record(tid, result)
            future.release()
    finally:
        for future in futures:
            if not future.done():
                future.cancel()


def read_results(path):
    """The rows of a results table, as dicts of strings."""
    return list(ResultsTable(path).rows.values())


__all__ = [
    "DASK_CONNECT_TIMEOUT_S", "MAX_WORKER_DEATHS", "RESULTS_FILE",
    "TIMING_COLUMNS", "ResultsTable", "Setting", "SweepSummary", "Trial",
    "build_scenario", "coerce_value", "expand_grid", "parse_set_option",
    "read_results", "resolve_setting", "run_sweep", "run_trial", "trial_id",
]
