"""Running a sweep: the trials not done yet, locally or on Dask, each
finished one written into the results table at once, and the sweep's
manifest (which scenario text its trials belong to)."""

import dataclasses
import hashlib
import json
import sys
from pathlib import Path

from drake_imitation.core.io.atomic_files import (
    check_real_folder,
    write_text_atomic,
)
from drake_imitation.errors import ImitationError
from drake_imitation.experiments.sweep.dask_cluster import (
    connect_dask,
    run_dask,
)
from drake_imitation.experiments.sweep.grid import (
    TRIALS_DIR,
    expand_grid,
    run_trial,
    scalar_metrics,
    trial_spec,
)
from drake_imitation.experiments.sweep.local import cores, run_local
from drake_imitation.experiments.sweep.results import (
    RESULTS_FILE,
    ResultsTable,
    result_row,
)
from drake_imitation.experiments.sweep.settings import (
    Setting,
    parse_set_option,
    read_scenario_yaml,
    resolve_setting,
)

MANIFEST_FILE = "sweep.json"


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


# ---------------------------------------------------------- the scenario


# ---------------------------------------------------------------- grid


# --------------------------------------------------------------- a trial


# ------------------------------------------------------------- the table


# ------------------------------------------------------------- the sweep


def run_sweep(
    scenario_path,
    settings=(),
    *,
    seeds=1,
    out_dir,
    workers=None,
    dask=None,
    retry_failed=False,
    progress=True,
    trial_function=run_trial,
):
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
        progress: Show the progress on stderr: a bar on a terminal, a
            line per finished trial elsewhere.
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
    resolved = [
        s
        if isinstance(s, Setting)
        else resolve_setting(*parse_set_option(s), raw)
        for s in settings
    ]
    trials = expand_grid(resolved, seeds, raw, path)
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ImitationError(
            f"--workers: must be an integer >= 1, got {workers!r}"
        )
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
            table.rows[trial.trial_id] = result_row(trial, recovered)
            continue
        pending.append(trial)
    client = connect_dask(dask) if dask is not None else None
    _write_manifest(out, path, text)
    table.write(order)
    specs = {t.trial_id: trial_spec(t, raw, path, out) for t in pending}
    by_id = {t.trial_id: t for t in pending}
    bar = _Progress(len(pending), enabled=progress)

    def record(tid, result):
        table.add(result_row(by_id[tid], result), order)
        bar.update(result.get("status") != "ok")

    try:
        if not pending:
            pass
        elif client is not None:
            run_dask(client, specs, trial_function, record)
        else:
            run_local(specs, trial_function, workers or cores(), record)
    finally:
        bar.close()
        if client is not None:
            client.close()
    failed = sum(1 for t in trials if table.status(t.trial_id) != "ok")
    return SweepSummary(
        total=len(trials),
        ran=len(pending),
        skipped=len(trials) - len(pending),
        failed=failed,
        out_dir=out,
        results=table.path,
    )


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
                f"{MANIFEST_FILE}); choose another --out"
            )
        return
    try:
        previous = json.loads(manifest.read_text())
        digest = previous["scenario_sha256"]
    except (OSError, ValueError, KeyError, TypeError):
        raise ImitationError(
            f"{manifest}: unreadable; choose another --out"
        ) from None
    if digest != hashlib.sha256(text.encode()).hexdigest():
        raise ImitationError(
            f"{out}: holds a sweep of {previous.get('scenario')!r} as it was "
            f"then; {path} differs, so its trials are not the same; choose "
            f"another --out"
        )


def _write_manifest(out, path, text):
    write_text_atomic(
        out / MANIFEST_FILE,
        json.dumps(
            {
                "scenario": str(Path(path).resolve()),
                "scenario_sha256": hashlib.sha256(text.encode()).hexdigest(),
            },
            indent=2,
        )
        + "\n",
    )


class _Progress:
    """On a terminal, a tqdm bar on stderr (a one-line counter without
    tqdm); elsewhere (a pipe, CI) a plain line per finished trial."""

    def __init__(self, total, enabled=True, tty=None):
        self.total, self.done, self.failed = total, 0, 0
        self.enabled = enabled and total > 0
        self.tty = sys.stderr.isatty() if tty is None else tty
        self.bar = None
        if self.enabled and not self.tty:
            self._print()
        elif self.enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                self._print()
            else:
                self.bar = tqdm(
                    total=total,
                    unit="trial",
                    desc="sweep",
                    file=sys.stderr,
                    dynamic_ncols=True,
                )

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
        print(
            ("\r" if self.tty else "")
            + f"sweep: {self.done}/{self.total} trials, {self.failed} failed",
            end="" if self.tty else "\n",
            file=sys.stderr,
            flush=True,
        )

    def close(self):
        if self.bar is not None:
            self.bar.close()
        elif self.enabled and self.tty:
            print(file=sys.stderr)
