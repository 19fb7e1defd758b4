"""The paper's experiments by one command: every shipped paper scenario,
the convergence study (Fig. 6) and the baseline comparison, into one
folder with `report.md`, the figures and the measured tables.

    drake-imitation experiments --out DIR [--quick] [--only NAMES] [--workers N]

Layout of DIR (written in a temporary folder, moved into place at the
end, like `simulate`):

    report.md                  the tables and the figures, all measured
    report.html                report.md as one self-contained page
    results.json               every number the tables show, and more
    convergence_runs.csv       one row per (seed, number of demonstrations)
    baseline_runs.csv          one row per (method, seed, placement set)
    leave_one_out_runs.csv     one row per (method, set, held-out demo)
    alignment_runs.csv         one row per (set, alignment, held-out demo)
    figures/                   the paper's figures, as PNG
    scenarios/NAME/            each scenario's `simulate` output
"""

import csv
import dataclasses
import io
import shutil
import time
from pathlib import Path

from drake_imitation.core.io import strict_json
from drake_imitation.core.io.atomic_files import (
    output_folder,
    write_text_atomic,
)
from drake_imitation.errors import ImitationError
from drake_imitation.experiments.baselines import BASELINES, PACKAGES
from drake_imitation.experiments.pages import write_report_page
from drake_imitation.experiments.provenance import code_provenance
from drake_imitation.experiments.report_markdown import render_report
from drake_imitation.station.models import scenario_inputs

SCENARIOS_DIR = Path(__file__).resolve().parents[2] / "scenarios"

# The shipped scenarios that reproduce the paper: name, the paper's figure
# or section, what it shows.
PAPER_SCENARIOS = (
    (
        "pick_and_place",
        "Fig. 4",
        "human-like arm, joint and task constraints, cup and target moved",
    ),
    (
        "pick_and_place_robot",
        "Fig. 5",
        "6-DoF arm, joint constraints off, source and target swapped",
    ),
    ("pick_and_place_obstacle", "Fig. 7", "an obstacle no demonstration had"),
    ("u_obstacle", "Fig. 10", "a U-shaped obstacle across the carry"),
    (
        "pick_and_place_markers",
        "Sec. IV-A",
        "learned from camera images (marker capture)",
    ),
    ("whiteboard", "Fig. 8", "wiping a board like the demonstrated ones"),
    (
        "whiteboard_resized",
        "Fig. 8",
        "a board 1.5 times the largest demonstrated, moved",
    ),
    ("whiteboard_obstacle", "Fig. 9", "an obstacle marker on the board"),
)
STUDY = "convergence"
# The leave-one-out comparison with DMP, ProMP and GMR, the alignment
# comparison and the boundary test (issue 15; no Drake, seconds).
LEAVE_ONE_OUT = "leave_one_out"
STUDY_SCENARIO = "convergence"
# (counts, seeds) of the convergence study: the full one (the paper's
# question, 8 x 10 reproductions) and the quick one (CI, in a 2-minute
# budget: every part of the study once, on the counts around where the
# full study converges; each further count costs about 7 s, a second seed
# about 55 s, and only repeats what these exercise).
FULL_STUDY = (tuple(range(1, 9)), tuple(range(10)))
QUICK_STUDY = (tuple(range(1, 4)), (0,))


@dataclasses.dataclass
class Plan:
    """What `run_experiments` runs.

    Attributes:
        scenarios: list of (name, figure, what, `Scenario` or None when
            the file is not shipped).
        study: (`Scenario`, counts, seeds, baselines) or None.
        quick: Whether this is the quick variant.
        leave_one_out: `leave_one_out.Settings` of the leave-one-out,
            alignment and boundary studies, or None.
    """

    scenarios: list
    study: tuple = None
    quick: bool = False
    leave_one_out: object = None


def plan_experiments(
    *, quick=False, only=None, scenarios_dir=SCENARIOS_DIR, baselines=None
):
    """Loads everything the experiments need, before anything runs.

    Args:
        quick: The quick variant (`QUICK_STUDY` instead of `FULL_STUDY`).
        only: Names to run (scenario names of `PAPER_SCENARIOS`,
            "convergence" and/or "leave_one_out"); None for all.
        scenarios_dir: Folder of the scenario files.
        baselines: Baselines compared in the study (`baselines.BASELINES`
            by default; those whose package is not installed are left out
            and reported as such).

    Returns:
        A `Plan`.

    Raises:
        ImitationError: an unknown name in `only`, an asked-for scenario
            that is not shipped, or a scenario file that does not load.
    """
    from drake_imitation.station.loading import load_scenario

    names = [n for n, _, _ in PAPER_SCENARIOS]
    studies = {STUDY, LEAVE_ONE_OUT}
    wanted = set(names) | studies if only is None else set(only)
    unknown = sorted(wanted - set(names) - studies)
    if unknown:
        raise ImitationError(
            f"--only: unknown experiment {unknown[0]!r}; choose from "
            f"{[*names, STUDY, LEAVE_ONE_OUT]}"
        )
    scenarios_dir = Path(scenarios_dir)
    entries = []
    for name, figure, what in PAPER_SCENARIOS:
        if name not in wanted:
            continue
        path = scenarios_dir / f"{name}.yaml"
        if not path.exists():
            if only is not None:
                raise ImitationError(f"--only: {path} is not shipped")
            entries.append((name, figure, what, None))
            continue
        entries.append((name, figure, what, load_scenario(path)))
    study = None
    if STUDY in wanted:
        counts, seeds = QUICK_STUDY if quick else FULL_STUDY
        scenario = load_scenario(scenarios_dir / f"{STUDY_SCENARIO}.yaml")
        methods = (
            available_baselines() if baselines is None else tuple(baselines)
        )
        from drake_imitation.experiments.convergence import check_study

        check_study(scenario, counts, seeds, methods)
        study = (scenario, counts, seeds, methods)
    leave_one_out = None
    if LEAVE_ONE_OUT in wanted:
        from drake_imitation.experiments import leave_one_out as loo

        leave_one_out = loo.QUICK if quick else loo.Settings()
    return Plan(
        scenarios=entries,
        study=study,
        quick=quick,
        leave_one_out=leave_one_out,
    )


def available_baselines():
    """The baselines whose packages are installed."""
    import importlib.util

    return tuple(
        b
        for b in BASELINES
        if all(importlib.util.find_spec(p) is not None for p in PACKAGES[b])
    )


def run_experiments(plan, out_dir, *, overwrite=False, log=None, workers=1):
    """Runs a `Plan` and writes the report folder (see the module doc).

    A scenario whose run raises an `ImitationError` (for instance a
    simulation failure) is a row with its message, not a lost report.

    The work is split into jobs: each group of scenarios that share work
    (`shared_work`: the same demonstrations, or one's reproduction the
    other's obstacle-free twin), each seed of the convergence study, and
    the leave-one-out studies. With `workers` > 1 the jobs run on that
    many spawned worker processes (`sweep.local.run_local`), the longest
    expected first; every number is measured inside its own job, as in a
    run on one process.

    Returns:
        The results dict (also written as results.json): `scenarios`,
        `study`, `figures`, `errors` (name -> message of each experiment
        that raised), `workers`, `shared` (the work reused between
        scenarios, one line each), `jobs` (each job's `wall_s` and
        `cpu_s`), `wall_s`.

    Raises:
        ImitationError: if `out_dir` exists and is not empty, unless
            `overwrite` (checked before anything runs), or if a seed's
            demonstrations of the study cannot be recorded.
    """
    log = log or (lambda text: None)
    start = time.perf_counter()
    inputs = [  # the scenarios and models the experiments read
        file
        for _, _, _, scenario in plan.scenarios
        if scenario is not None
        for file in scenario_inputs(scenario)
    ]
    with output_folder(out_dir, overwrite, inputs) as work:
        jobs = _jobs(plan, work)
        if plan.study is not None:
            _, counts, seeds, methods = plan.study
            log(
                f"convergence study: counts {list(counts)}, seeds "
                f"{list(seeds)}, baselines {list(methods)}"
            )
        outcomes = _run_jobs(jobs, workers, log)
        by_name, per_seed, leave_one_out, shared = {}, {}, None, []
        for job, outcome in zip(jobs, outcomes, strict=True):
            if job["kind"] == "scenarios":
                for entry in outcome.get("entries") or _lost_entries(
                    job, outcome
                ):
                    by_name[entry["name"]] = entry
                shared += outcome.get("shared", [])
            elif job["kind"] == "seed":
                if "error" in outcome:
                    raise ImitationError(
                        f"convergence study, seed {job['seed']}: "
                        f"{outcome['error']}"
                    )
                per_seed[job["seed"]] = outcome["result"]
            elif "error" in outcome:
                raise ImitationError(f"leave-one-out: {outcome['error']}")
            else:
                leave_one_out = outcome["result"]
        scenarios = []
        for name, figure, what, scenario in plan.scenarios:
            if scenario is None:
                scenarios.append(
                    {
                        "name": name,
                        "figure": figure,
                        "what": what,
                        "error": "not available (no scenario file shipped)",
                        "available": False,
                    }
                )
                log(f"{name}: not available")
            else:
                scenarios.append(by_name[name])
        study = None
        if plan.study is not None:
            study = _run_study(plan.study, per_seed, work)
        figures = _collect_figures(work, scenarios, study)
        if leave_one_out is not None:
            figures.append(
                (
                    leave_one_out["figure"],
                    "Issue 15",
                    "learned goal relation against the truth at the end "
                    "of a linear and a quadratic trend, per estimator",
                )
            )
        results = {
            "quick": plan.quick,
            "scenarios": scenarios,
            "study": study,
            "leave_one_out": leave_one_out,
            "figures": figures,
            # Experiments that raised (not merely failed their task).
            "errors": {
                s["name"]: s["error"]
                for s in scenarios
                if "error" in s and s.get("available", True)
            },
            "workers": int(workers),
            "shared": shared,
            # Each job's seconds: what the run's time went to.
            "jobs": [
                {
                    "job": _job_name(job),
                    "wall_s": outcome.get("wall_s", float("nan")),
                    "cpu_s": outcome.get("cpu_s", float("nan")),
                }
                for job, outcome in zip(jobs, outcomes, strict=True)
            ],
            "wall_s": time.perf_counter() - start,
            "provenance": code_provenance(),
        }
        write_text_atomic(
            work / "results.json", strict_json.dumps(results, indent=2) + "\n"
        )
        markdown = render_report(results)
        write_text_atomic(work / "report.md", markdown)
        write_report_page(work, markdown)
    return results


# Rough seconds of each kind of work on the 2-core machine (measured
# 2026-12-17): only the order in which the jobs start comes from them
# (the longest first, so that no long job starts last).
_EXPECTED_S = {
    "markers": 60.0,
    "video": 30.0,
    "global": 35.0,
    "whiteboard": 20.0,
    "pick_and_place": 12.0,
    "obstacles": 10.0,
    "demonstration": 2.0,
    "reproduction": 5.0,
    "leave_one_out": 10.0,
}


def _scenario_expected_s(scenario):
    config = scenario.demonstration
    if config.capture in ("markers", "video"):
        return _EXPECTED_S[config.capture]
    if scenario.reproduction.mode == "global":
        return _EXPECTED_S["global"]
    base = _EXPECTED_S[scenario.task]
    return base + _EXPECTED_S["obstacles"] * bool(
        scenario.reproduction.obstacles
    )


def _jobs(plan, work):
    """The plan's jobs (dicts with `kind`), in the plan's order, each
    with its `expected_s`."""
    from drake_imitation.experiments.shared_work import demonstration_key

    groups = {}
    for name, figure, what, scenario in plan.scenarios:
        if scenario is None:
            continue
        key = demonstration_key(scenario)
        group = groups.setdefault(name if key is None else key, [])
        group.append((name, figure, what, scenario))
    jobs = [
        {
            "kind": "scenarios",
            "entries": entries,
            "work": str(work),
            "expected_s": sum(_scenario_expected_s(e[3]) for e in entries),
        }
        for entries in groups.values()
    ]
    if plan.study is not None:
        scenario, counts, seeds, methods = plan.study
        per_seed = _EXPECTED_S["demonstration"] * max(counts) + _EXPECTED_S[
            "reproduction"
        ] * (len(counts) + (1 + 2 * len(methods)) * bool(methods))
        jobs += [
            {
                "kind": "seed",
                "scenario": scenario,
                "counts": counts,
                "seed": seed,
                "methods": methods,
                "expected_s": per_seed,
            }
            for seed in seeds
        ]
    if plan.leave_one_out is not None:
        jobs.append(
            {
                "kind": "leave_one_out",
                "settings": plan.leave_one_out,
                "work": str(work),
                "expected_s": _EXPECTED_S["leave_one_out"],
            }
        )
    return jobs


def _run_jobs(jobs, workers, log):
    """Each job's outcome (`_run_job`), in the order of `jobs`: here one
    after another, or on `workers` worker processes, the longest expected
    first, its log lines shown when it ends."""
    if workers <= 1 or len(jobs) <= 1:
        return [_run_job(job, log) for job in jobs]
    from drake_imitation.experiments.sweep.local import run_local

    order = sorted(range(len(jobs)), key=lambda i: -jobs[i]["expected_s"])
    specs = {i: _portable_job(jobs[i]) for i in order}
    outcomes = {}

    def record(i, outcome):
        if outcome.get("status") == "failed":  # the worker died
            outcome = {"error": outcome["error"]}
        for line in outcome.get("log", []):
            log(line)
        outcomes[i] = outcome

    log(
        f"{len(jobs)} jobs on {min(workers, len(jobs))} worker processes; "
        f"each job's lines come when it ends"
    )
    run_local(specs, _worker_job, min(workers, len(jobs)), record)
    return [outcomes[i] for i in range(len(jobs))]


def _worker_job(spec):
    """A job in a worker process: its scenarios restored from their
    typed YAML, its log lines returned with its outcome."""
    lines = []
    job = dict(spec)
    if job["kind"] == "scenarios":
        job["entries"] = [
            (name, figure, what, _restored(text, path))
            for name, figure, what, (text, path) in job["entries"]
        ]
    elif job["kind"] == "seed":
        job["scenario"] = _restored(*job["scenario"])
    outcome = _run_job(job, lines.append)
    outcome["log"] = lines
    return outcome


def _portable_job(job):
    """`job` with its scenarios as (typed YAML, source path): a Scenario
    holds Drake objects that do not pickle."""
    job = dict(job)
    if job["kind"] == "scenarios":
        job["entries"] = [
            (name, figure, what, _portable(scenario))
            for name, figure, what, scenario in job["entries"]
        ]
    elif job["kind"] == "seed":
        job["scenario"] = _portable(job["scenario"])
    return job


def _portable(scenario):
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(scenario), scenario.source_path


def _restored(text, path):
    from pydrake.common.yaml import yaml_load_typed

    from drake_imitation.station.scenario import Scenario

    scenario = yaml_load_typed(schema=Scenario, data=text)
    scenario.source_path = path
    return scenario


def _run_job(job, log):
    """Runs one job (`_jobs`); returns its outcome: `entries` (scenario
    rows) and `shared`, or `result`; or `error`, the message of an
    ImitationError of a study; with `wall_s` and `cpu_s`, the wall-clock
    and processor seconds of its process it took."""
    wall, cpu = time.perf_counter(), time.process_time()
    outcome = _run_job_here(job, log)
    outcome["wall_s"] = time.perf_counter() - wall
    outcome["cpu_s"] = time.process_time() - cpu
    return outcome


def _job_name(job):
    if job["kind"] == "scenarios":
        return ", ".join(name for name, *_ in job["entries"])
    if job["kind"] == "seed":
        return f"convergence seed {job['seed']}"
    return "leave_one_out"


def _run_job_here(job, log):
    kind = job["kind"]
    if kind == "scenarios":
        return _run_scenarios(job["entries"], Path(job["work"]), log)
    try:
        if kind == "seed":
            from drake_imitation.experiments.convergence import run_seed

            return {
                "result": run_seed(
                    job["scenario"],
                    job["seed"],
                    counts=job["counts"],
                    baselines=job["methods"],
                    log=log,
                )
            }
        return {
            "result": _run_leave_one_out(
                job["settings"], Path(job["work"]), log
            )
        }
    except ImitationError as e:
        return {"error": str(e)}


def _run_scenarios(entries, work, log):
    """`simulate` of each scenario of a group, in order, sharing their
    work (`shared_work.SharedWork`)."""
    from drake_imitation.experiments.experiment import simulate
    from drake_imitation.experiments.shared_work import SharedWork

    shared = SharedWork()
    rows = []
    for name, figure, what, scenario in entries:
        entry = {"name": name, "figure": figure, "what": what}
        log(f"{name} ({figure}): running")
        t0 = time.perf_counter()
        try:
            entry["metrics"] = simulate(
                scenario, work / "scenarios" / name, shared=shared
            )
        except ImitationError as e:
            entry["error"] = str(e)
        entry["wall_s"] = time.perf_counter() - t0
        rows.append(entry)
        log(
            f"{name}: "
            + (
                entry.get("error")
                or ("success" if entry["metrics"]["success"] else "failure")
            )
            + f" ({entry['wall_s']:.0f} s)"
        )
    return {"entries": rows, "shared": shared.reused}


def _lost_entries(job, outcome):
    """The rows of a group of scenarios whose worker died."""
    return [
        {
            "name": name,
            "figure": figure,
            "what": what,
            "error": outcome["error"],
        }
        for name, figure, what, _ in job["entries"]
    ]


def _run_study(study, per_seed, work):
    """The study's `StudyResult` from its seeds' results, its figure and
    CSV files written; returns its part of the results."""
    from drake_imitation.experiments.convergence import (
        PROFILE_PHASES,
        combine,
    )
    from drake_imitation.experiments.plots import plot_convergence

    scenario, counts, seeds, methods = study
    result = combine(
        scenario, counts, seeds, [per_seed[seed] for seed in seeds]
    )
    plot_convergence(
        result.counts,
        result.runs,
        result.profiles,
        PROFILE_PHASES,
        work / "figures" / "fig06_convergence.png",
        name=Path(result.scenario).stem,
    )
    _write_csv(
        work / "convergence_runs.csv",
        [
            {k: _cell(v) for k, v in r.items() if k != "sigma_m"}
            | {f"sigma_{k}_m": v for k, v in r["sigma_m"].items()}
            for r in result.runs
        ],
    )
    _write_csv(work / "baseline_runs.csv", result.baseline_runs)
    return {
        "scenario": result.scenario,
        "counts": list(result.counts),
        "seeds": list(result.seeds),
        "baselines": list(methods),
        "missing_baselines": [b for b in BASELINES if b not in methods],
        "summary": result.summary(),
        "runs": result.runs,
        "baseline_runs": result.baseline_runs,
        "baseline_summary": result.baseline_summary(),
        "converged_count": result.converged_count(),
        "timing_s": result.timing_s,
    }


def _run_leave_one_out(settings, work, log):
    """The leave-one-out, alignment and boundary studies, their CSV files
    and figure written into `work`; returns their part of the results."""
    from drake_imitation.experiments.boundary import boundary_study
    from drake_imitation.experiments.leave_one_out import run_study
    from drake_imitation.experiments.plots import plot_boundary

    log("leave-one-out and alignment comparison (issue 15): running")
    result = run_study(settings, log=log)
    boundary = boundary_study()
    figure = "figures/boundary.png"
    plot_boundary(boundary, work / figure)
    _write_csv(work / "leave_one_out_runs.csv", result["method_runs"])
    _write_csv(work / "alignment_runs.csv", result["alignment_runs"])
    result["boundary"] = [
        {
            "trend": trend,
            "estimator": estimator,
            "end_bias_m": entry[estimator]["end_bias_m"],
            "end_sigma_m": entry[estimator]["end_sigma_m"],
            "truth_sigma_m": entry["truth_sigma"],
        }
        for trend, entry in boundary.items()
        for estimator in entry
        if isinstance(entry[estimator], dict)
    ]
    result["figure"] = figure
    log(f"leave-one-out: done ({result['wall_s']:.0f} s)")
    return result


def _cell(value):
    if isinstance(value, dict):
        return strict_json.dumps(value)
    return value


def _write_csv(path, rows):
    if not rows:
        write_text_atomic(path, "")
        return
    keys = list(rows[0])
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=keys, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(row.get(k, "")) for k in keys})
    write_text_atomic(path, buffer.getvalue())


# Figures of the report: (file in figures/, paper figure, scenario, file
# of its simulate output, caption).
_FIGURES = (
    (
        "fig04_paths.png",
        "Fig. 4",
        "pick_and_place",
        "paths.png",
        "demonstrated and reproduced hand paths, human-like arm",
    ),
    (
        "fig05_paths.png",
        "Fig. 5",
        "pick_and_place_robot",
        "paths.png",
        "the 6-DoF arm, source and target swapped",
    ),
    (
        "fig07_relations.png",
        "Fig. 7",
        "pick_and_place_obstacle",
        "relations.png",
        "the learned relations: each one's sigma (log scale) and mean +- "
        "sigma, shaded where it is tight",
    ),
    (
        "fig07_obstacle_relation.png",
        "Fig. 7",
        "pick_and_place_obstacle",
        "obstacle_relation.png",
        "the goal relation reproduced with and without the obstacle",
    ),
    (
        "fig08_whiteboard.png",
        "Fig. 8",
        "whiteboard",
        "board.png",
        "swept area on a board like the demonstrated ones",
    ),
    (
        "fig08_whiteboard_resized.png",
        "Fig. 8",
        "whiteboard_resized",
        "board.png",
        "swept area on the resized, moved board",
    ),
    (
        "fig09_whiteboard_obstacle.png",
        "Fig. 9",
        "whiteboard_obstacle",
        "board.png",
        "swept area around the obstacle marker",
    ),
)
# Files of a `simulate` output that are not Fig. 10's own figure.
_STANDARD_PNGS = {
    "relations.png",
    "paths.png",
    "board.png",
    "obstacle_relation.png",
    "capture.png",
}


def _collect_figures(work, scenarios, study):
    """Copies the paper's figures into figures/; returns (file, paper
    figure, caption) of each, or a caption saying why it is missing."""
    figures_dir = work / "figures"
    figures_dir.mkdir(parents=True, exist_ok=True)
    ran = {s["name"] for s in scenarios if "metrics" in s}
    out = []
    if study is not None:
        out.append(
            (
                "figures/fig06_convergence.png",
                "Fig. 6",
                "success, placement error and relation sigma against "
                "the number of demonstrations",
            )
        )
    for target, figure, name, source, caption in _FIGURES:
        src = work / "scenarios" / name / source
        if name in ran and src.exists():
            shutil.copyfile(src, figures_dir / target)
            out.append((f"figures/{target}", figure, caption))
        elif any(s["name"] == name for s in scenarios):
            out.append(
                (None, figure, f"{caption}: not available ({name} did not run)")
            )
    if any(s["name"] == "u_obstacle" for s in scenarios):
        folder = work / "scenarios" / "u_obstacle"
        own = (
            sorted(
                p for p in folder.glob("*.png") if p.name not in _STANDARD_PNGS
            )
            if folder.is_dir()
            else []
        )
        for p in own:
            shutil.copyfile(p, figures_dir / f"fig10_{p.name}")
            out.append(
                (
                    f"figures/fig10_{p.name}",
                    "Fig. 10",
                    f"U-shaped obstacle: {p.stem.replace('_', ' ')}",
                )
            )
        if not own:
            out.append(
                (
                    None,
                    "Fig. 10",
                    "U-shaped obstacle end-effector traces: not available",
                )
            )
    return out


# --- report.md --------------------------------------------------------
