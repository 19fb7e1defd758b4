"""The paper's experiments by one command: every shipped paper scenario,
the convergence study (Fig. 6) and the baseline comparison, into one
folder with `report.md`, the figures and the measured tables.

    drake-imitation experiments --out DIR [--quick] [--only NAMES]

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
# question, 8 x 10 reproductions) and the quick one (CI).
FULL_STUDY = (tuple(range(1, 9)), tuple(range(10)))
QUICK_STUDY = (tuple(range(1, 5)), (0, 1))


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


def run_experiments(plan, out_dir, *, overwrite=False, log=None):
    """Runs a `Plan` and writes the report folder (see the module doc).

    A scenario whose run raises an `ImitationError` (for instance a
    simulation failure) is a row with its message, not a lost report.

    Returns:
        The results dict (also written as results.json): `scenarios`,
        `study`, `figures`, `errors` (name -> message of each experiment
        that raised), `wall_s`.

    Raises:
        ImitationError: if `out_dir` exists and is not empty, unless
            `overwrite` (checked before anything runs).
    """
    from drake_imitation.experiments.experiment import simulate

    log = log or (lambda text: None)
    start = time.perf_counter()
    inputs = [  # the scenarios and models the experiments read
        file
        for _, _, _, scenario in plan.scenarios
        if scenario is not None
        for file in scenario_inputs(scenario)
    ]
    with output_folder(out_dir, overwrite, inputs) as work:
        scenarios = []
        for name, figure, what, scenario in plan.scenarios:
            entry = {"name": name, "figure": figure, "what": what}
            if scenario is None:
                entry["error"] = "not available (no scenario file shipped)"
                entry["available"] = False
                scenarios.append(entry)
                log(f"{name}: not available")
                continue
            log(f"{name} ({figure}): running")
            t0 = time.perf_counter()
            try:
                entry["metrics"] = simulate(scenario, work / "scenarios" / name)
            except ImitationError as e:
                entry["error"] = str(e)
            entry["wall_s"] = time.perf_counter() - t0
            scenarios.append(entry)
            log(
                f"{name}: "
                + (
                    entry.get("error")
                    or ("success" if entry["metrics"]["success"] else "failure")
                )
                + f" ({entry['wall_s']:.0f} s)"
            )
        study = None
        if plan.study is not None:
            study = _run_study(plan.study, work, log)
        leave_one_out = None
        if plan.leave_one_out is not None:
            leave_one_out = _run_leave_one_out(plan.leave_one_out, work, log)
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


def _run_study(study, work, log):
    from drake_imitation.experiments.convergence import (
        PROFILE_PHASES,
        run_study,
    )
    from drake_imitation.experiments.plots import plot_convergence

    scenario, counts, seeds, methods = study
    log(
        f"convergence study: counts {list(counts)}, seeds {list(seeds)}, "
        f"baselines {list(methods)}"
    )
    result = run_study(
        scenario, counts=counts, seeds=seeds, baselines=methods, log=log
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
