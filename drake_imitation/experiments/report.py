"""The paper's experiments by one command: every shipped paper scenario,
the convergence study (Fig. 6) and the baseline comparison, into one
folder with `report.md`, the figures and the measured tables.

    drake-imitation experiments --out DIR [--quick] [--only NAMES]

Layout of DIR (written in a temporary folder, moved into place at the
end, like `simulate`):

    report.md                  the tables and the figures, all measured
    results.json               every number the tables show, and more
    convergence_runs.csv       one row per (seed, number of demonstrations)
    baseline_runs.csv          one row per (method, seed, placement set)
    figures/                   the paper's figures, as PNG
    scenarios/NAME/            each scenario's `simulate` output
"""

import csv
import dataclasses
import io
import shutil
import time
from pathlib import Path

import numpy as np

from drake_imitation.core.io import strict_json
from drake_imitation.core.io.atomic_files import (
    output_folder,
    write_text_atomic,
)
from drake_imitation.errors import ImitationError

SCENARIOS_DIR = Path(__file__).resolve().parents[2] / "scenarios"

# The shipped scenarios that reproduce the paper: name, the paper's figure
# or section, what it shows.
PAPER_SCENARIOS = (
    ("pick_and_place", "Fig. 4", "human-like arm, joint and task "
     "constraints, cup and target moved"),
    ("pick_and_place_robot", "Fig. 5", "6-DoF arm, joint constraints off, "
     "source and target swapped"),
    ("pick_and_place_obstacle", "Fig. 7", "an obstacle no demonstration had"),
    ("u_obstacle", "Fig. 10", "a U-shaped obstacle across the carry"),
    ("pick_and_place_markers", "Sec. IV-A", "learned from camera images "
     "(marker capture)"),
    ("whiteboard", "Fig. 8", "wiping a board like the demonstrated ones"),
    ("whiteboard_resized", "Fig. 8", "a board 1.5 times the largest "
     "demonstrated, moved"),
    ("whiteboard_obstacle", "Fig. 9", "an obstacle marker on the board"),
)
STUDY = "convergence"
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
    """

    scenarios: list
    study: tuple = None
    quick: bool = False


def plan_experiments(*, quick=False, only=None, scenarios_dir=SCENARIOS_DIR,
                     baselines=None):
    """Loads everything the experiments need, before anything runs.

    Args:
        quick: The quick variant (`QUICK_STUDY` instead of `FULL_STUDY`).
        only: Names to run (scenario names of `PAPER_SCENARIOS` and/or
            "convergence"); None for all.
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
    wanted = set(names) | {STUDY} if only is None else set(only)
    unknown = sorted(wanted - set(names) - {STUDY})
    if unknown:
        raise ImitationError(
            f"--only: unknown experiment {unknown[0]!r}; choose from "
            f"{[*names, STUDY]}")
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
        methods = available_baselines() if baselines is None else tuple(
            baselines)
        from drake_imitation.experiments.convergence import check_study

        check_study(scenario, counts, seeds, methods)
        study = (scenario, counts, seeds, methods)
    return Plan(scenarios=entries, study=study, quick=quick)


def available_baselines():
    """The baselines whose packages are installed."""
    import importlib.util

    from drake_imitation.experiments.baselines import BASELINES

    package = {"promp": "movement_primitives", "gmr": "gmr"}
    return tuple(b for b in BASELINES
                 if importlib.util.find_spec(package[b]) is not None)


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
    with output_folder(out_dir, overwrite) as work:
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
                entry["metrics"] = simulate(
                    scenario, work / "scenarios" / name)
            except ImitationError as e:
                entry["error"] = str(e)
            entry["wall_s"] = time.perf_counter() - t0
            scenarios.append(entry)
            log(f"{name}: " + (entry.get("error") or (
                "success" if entry["metrics"]["success"] else "failure"))
                + f" ({entry['wall_s']:.0f} s)")
        study = None
        if plan.study is not None:
            study = _run_study(plan.study, work, log)
        results = {
            "quick": plan.quick,
            "scenarios": scenarios,
            "study": study,
            "figures": _collect_figures(work, scenarios, study),
            # Experiments that raised (not merely failed their task).
            "errors": {s["name"]: s["error"] for s in scenarios
                       if "error" in s and s.get("available", True)},
            "wall_s": time.perf_counter() - start,
        }
        write_text_atomic(work / "results.json", strict_json.dumps(
            results, indent=2) + "\n")
        write_text_atomic(work / "report.md", render_report(results))
    return results


def _run_study(study, work, log):
    from drake_imitation.experiments.convergence import (
        PROFILE_PHASES,
        run_study,
    )
    from drake_imitation.experiments.plots import plot_convergence

    scenario, counts, seeds, methods = study
    log(f"convergence study: counts {list(counts)}, seeds {list(seeds)}, "
        f"baselines {list(methods)}")
    result = run_study(scenario, counts=counts, seeds=seeds,
                       baselines=methods, log=log)
    plot_convergence(result.counts, result.runs, result.profiles,
                     PROFILE_PHASES, work / "figures" / "fig06_convergence.png")
    _write_csv(work / "convergence_runs.csv", [
        {k: _cell(v) for k, v in r.items() if k != "sigma_m"}
        | {f"sigma_{k}_m": v for k, v in r["sigma_m"].items()}
        for r in result.runs])
    _write_csv(work / "baseline_runs.csv", result.baseline_runs)
    return {
        "scenario": result.scenario,
        "counts": list(result.counts),
        "seeds": list(result.seeds),
        "baselines": list(methods),
        "missing_baselines": [b for b in ("promp", "gmr")
                              if b not in methods],
        "summary": result.summary(),
        "runs": result.runs,
        "baseline_runs": result.baseline_runs,
        "baseline_summary": result.baseline_summary(),
        "converged_count": result.converged_count(),
        "timing_s": result.timing_s,
    }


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
    ("fig04_paths.png", "Fig. 4", "pick_and_place", "paths.png",
     "demonstrated and reproduced hand paths, human-like arm"),
    ("fig05_paths.png", "Fig. 5", "pick_and_place_robot", "paths.png",
     "the 6-DoF arm, source and target swapped"),
    ("fig07_relations.png", "Fig. 7", "pick_and_place_obstacle",
     "relations.png", "the learned relations, mean +- sigma"),
    ("fig07_obstacle_relation.png", "Fig. 7", "pick_and_place_obstacle",
     "obstacle_relation.png",
     "the goal relation reproduced with and without the obstacle"),
    ("fig08_whiteboard.png", "Fig. 8", "whiteboard", "board.png",
     "swept area on a board like the demonstrated ones"),
    ("fig08_whiteboard_resized.png", "Fig. 8", "whiteboard_resized",
     "board.png", "swept area on the resized, moved board"),
    ("fig09_whiteboard_obstacle.png", "Fig. 9", "whiteboard_obstacle",
     "board.png", "swept area around the obstacle marker"),
)
# Files of a `simulate` output that are not Fig. 10's own figure.
_STANDARD_PNGS = {"relations.png", "paths.png", "board.png",
                  "obstacle_relation.png", "capture.png"}


def _collect_figures(work, scenarios, study):
    """Copies the paper's figures into figures/; returns (file, paper
    figure, caption) of each, or a caption saying why it is missing."""
    figures_dir = work / "figures"
    figures_dir.mkdir(parents=True, exist_ok=True)
    ran = {s["name"] for s in scenarios if "metrics" in s}
    out = []
    if study is not None:
        out.append(("figures/fig06_convergence.png", "Fig. 6",
                    "success, placement error and relation sigma against "
                    "the number of demonstrations"))
    for target, figure, name, source, caption in _FIGURES:
        src = work / "scenarios" / name / source
        if name in ran and src.exists():
            shutil.copyfile(src, figures_dir / target)
            out.append((f"figures/{target}", figure, caption))
        elif any(s["name"] == name for s in scenarios):
            out.append((None, figure, f"{caption}: not available "
                        f"({name} did not run)"))
    if any(s["name"] == "u_obstacle" for s in scenarios):
        folder = work / "scenarios" / "u_obstacle"
        own = sorted(p for p in folder.glob("*.png")
                     if p.name not in _STANDARD_PNGS) if folder.is_dir() else []
        for p in own:
            shutil.copyfile(p, figures_dir / f"fig10_{p.name}")
            out.append((f"figures/fig10_{p.name}", "Fig. 10",
                        f"U-shaped obstacle: {p.stem.replace('_', ' ')}"))
        if not own:
            out.append((None, "Fig. 10", "U-shaped obstacle end-effector "
                        "traces: not available"))
    return out


# --- report.md --------------------------------------------------------

def _mm(value):
    if value is None or not np.isfinite(value):
        return "not measured (run failed)"
    return f"{value * 1000:.1f}"


def _fmt(value, digits=3):
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(value)
    if value is None or not np.isfinite(value):
        return "not measured"
    return f"{value:.{digits}g}"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |",
             "| " + " | ".join("---" for _ in header) + " |"]
    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"table row {row} does not fit {header}")
        cells = [str(c).replace("|", "/").replace("\n", " ") for c in row]
        if any(c == "" for c in cells):
            raise ValueError(f"table row {row} has an empty cell")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def render_report(results):
    """report.md from the results of `run_experiments`.

    Every cell comes from a measured run; a run that could not be done says
    so in its row. Raises ValueError if a table would have an empty cell.
    """
    mode = "quick (CI)" if results["quick"] else "full"
    parts = [
        "# The paper's experiments, measured",
        "",
        f"Eppner et al., ICRA 2009, reproduced with drake-imitation "
        f"(`drake-imitation experiments`, {mode} variant); every number "
        f"below was measured in this run, which took "
        f"{results['wall_s'] / 60:.1f} min.",
        "",
    ]
    scenarios = results["scenarios"]
    picks = [s for s in scenarios if not s["name"].startswith("whiteboard")]
    boards = [s for s in scenarios if s["name"].startswith("whiteboard")]
    if picks:
        parts += ["## Pick-and-place scenarios (Fig. 4, 5, 7, 10, Sec. IV-A)",
                  "", _pick_table(picks), ""]
        captures = [s for s in picks
                    if "marker_position_rmse_m" in s.get("metrics", {})]
        if captures:
            parts += ["Marker capture (Sec. IV-A), against the ground truth:",
                      "", _capture_table(captures), ""]
        globals_ = [s for s in picks
                    if "incremental_success" in s.get("metrics", {})]
        if globals_:
            parts += ["Global reproduction (Sec. V-C) against the "
                      "incremental one (Sec. V-A, B), same model and world:",
                      "", _global_table(globals_), ""]
    if boards:
        parts += ["## Whiteboard scenarios (Fig. 8, 9)", "",
                  _board_table(boards), ""]
    study = results["study"]
    if study is not None:
        parts += _study_sections(study)
    parts += ["## Figures", ""]
    for path, figure, caption in results["figures"]:
        if path is None:
            parts += [f"- {figure}: {caption}", ""]
        else:
            parts += [f"### {figure}: {caption}", "", f"![{figure}]({path})",
                      ""]
    return "\n".join(parts).rstrip() + "\n"


def _outcome(entry):
    if "metrics" not in entry:
        return entry["error"]
    return "success" if entry["metrics"]["success"] else "failure"


def _scenario_table(entries, columns, cells):
    """One row per scenario run: its name, paper figure, what it shows and
    outcome, then `cells(metrics)` under `columns` ("not measured" for a
    run that wrote no metrics), then its wall time."""
    rows = []
    for s in entries:
        m = s.get("metrics")
        measured = (["not measured"] * len(columns) if m is None
                    else cells(m))
        rows.append([s["name"], s["figure"], s["what"], _outcome(s),
                     *measured, _fmt(s.get("wall_s", float("nan")), 3)])
    return _table(["scenario", "paper", "what", "result", *columns,
                   "wall [s]"], rows)


def _pick_table(entries):
    def cells(m):
        if "planning_failure" in m:  # a global run that found no plan
            return ["no plan: " + m["planning_failure"]] + [
                "not measured"] * 4
        clearance = m.get("min_clearance_m")
        return [
            _mm(m.get("placement_error_m", float("nan"))),
            _fmt(m.get("tilt_deg", float("nan")), 2),
            f"{m.get('grasps', 0)} / {m.get('drops', 0)}",
            "no obstacle" if clearance is None else _mm(clearance),
            _fmt(m["min_path_distance_to_demos_m"] * 100, 3)
            if "min_path_distance_to_demos_m" in m else "not measured",
        ]
    return _scenario_table(
        entries, ["placement error [mm]", "tilt [deg]", "grasps / drops",
                  "min clearance [mm]", "path to nearest demo [cm]"], cells)


def _capture_table(entries):
    rows = [[s["name"], _mm(s["metrics"]["marker_position_rmse_m"]),
             _fmt(s["metrics"]["joint_angle_rmse_rad"], 3),
             _mm(s["metrics"].get("end_effector_rmse_m", float("nan")))]
            for s in entries]
    return _table(["scenario", "marker position RMSE [mm]",
                   "joint angle RMSE [rad]", "end-effector RMSE [mm]"], rows)


def _global_table(entries):
    rows = []
    for s in entries:
        m = s["metrics"]
        rows.append([s["name"], "global", _outcome(s),
                     _mm(m.get("placement_error_m", float("nan"))),
                     _mm(m.get("min_clearance_m", float("nan"))),
                     _fmt(m.get("planning_s", float("nan")), 3)])
        rows.append([s["name"], "incremental",
                     "success" if m["incremental_success"] else "failure",
                     _mm(m.get("incremental_placement_error_m",
                               float("nan"))),
                     _mm(m.get("incremental_min_clearance_m", float("nan"))),
                     "no planning"])
    return _table(["scenario", "reproduction", "result",
                   "placement error [mm]", "min clearance [mm]",
                   "planning [s]"], rows)


def _board_table(entries):
    def cells(m):
        clearance = m.get("min_clearance_m")
        inside = m.get("obstacle_area_contact_fraction")
        return [
            _fmt(m["coverage"], 3), _fmt(m["contact_fraction"], 3),
            "no obstacle" if inside is None else _fmt(inside, 3),
            "no obstacle" if clearance is None else _mm(clearance),
        ]
    return _scenario_table(
        entries, ["coverage", "contact fraction", "wiped inside obstacle",
                  "min clearance [mm]"], cells)


def _study_sections(study):
    counts, seeds = study["counts"], study["seeds"]
    summary = study["summary"]
    names = sorted(k[len("sigma_"):-len("_m")] for k in summary[0]
                   if k.startswith("sigma_"))
    converged = study["converged_count"]
    finding = (
        f"success in at least 90 % of the seeds from **{converged}** "
        f"demonstrations on (and for every larger count tried)"
        if converged is not None else
        "**no** count reached 90 % success for itself and every larger "
        "count tried")
    timing = study["timing_s"]
    parts = [
        "## Convergence over demonstrations (Fig. 6)", "",
        f"The cup is picked up and placed about 1 m away "
        f"(`scenarios/{Path(study['scenario']).name}`). For each of "
        f"{len(seeds)} seeds the "
        f"person demonstrates {max(counts)} times; the task is learned from "
        f"the first 1 .. {max(counts)} of them and reproduced on a new "
        f"placement of cup and target drawn inside the demonstrated ranges "
        f"(the same for every count of a seed). Finding: {finding}; the "
        f"paper converged after 4. The study took "
        f"{timing['total'] / 60:.1f} min (demonstrations "
        f"{timing['demonstrations']:.0f} s, reproductions "
        f"{timing['reproductions']:.0f} s, baselines "
        f"{timing['baselines']:.0f} s).", "",
    ]
    rows = []
    for row in summary:
        rows.append([
            row["count"], row["runs"], f"{row['success_rate']:.0%}",
            _mm(row["mean_error_m"]), _mm(row["median_error_m"]),
            _mm(row["max_error_m"]), row["failed_runs"],
            *[_fmt(row[f"sigma_{n}_m"] * 100, 3) for n in names],
        ])
    parts += [_table(
        ["demos", "runs", "success", "mean error [mm]", "median error [mm]",
         "max error [mm]", "runs that raised",
         *[f"mean sigma {n} - x_E [cm]" for n in names]], rows), ""]
    parts += ["Every run (placement error in mm; S success, F failure):", ""]
    by_key = {(r["seed"], r["count"]): r for r in study["runs"]}
    grid = []
    for n in counts:
        cells = []
        for seed in seeds:
            r = by_key[(seed, n)]
            cells.append(("S " if r["success"] else "F ")
                         + (_mm(r["placement_error_m"]) if not r["error"]
                            else "error: " + r["error"]))
        grid.append([n, *cells])
    parts += [_table(["demos", *[f"seed {s}" for s in seeds]], grid), ""]
    parts += ["## Baselines on the same demonstrations", "",
              f"ProMP (`movement_primitives`) and GMR (`gmr`) fitted to the "
              f"same {max(counts)} demonstrations of every seed (end-effector "
              f"path and gripper command over the phase t / duration), "
              f"executed by the same arm (inverse kinematics of the path, "
              f"the same PD position control, the same grasp rule), on the "
              f"seed's new placement and on the scenario's own placement "
              f"beyond every demonstration. `given` says what each method "
              f"knows of the new situation.", ""]
    if study["missing_baselines"]:
        parts += [f"Not run (package not installed): "
                  f"{', '.join(study['missing_baselines'])}; install "
                  f"`.[baselines]`.", ""]
    rows = [[r["method"], r["given"] or "not planned (the fit failed)",
             r["placement_set"], r["runs"],
             f"{r['success_rate']:.0%}", _mm(r["mean_error_m"]),
             _mm(r["median_error_m"]), _mm(r["max_error_m"]),
             r["failed_runs"]]
            for r in study["baseline_summary"]]
    if rows:
        parts += [_table(["method", "given", "placements", "runs", "success",
                          "mean error [mm]", "median error [mm]",
                          "max error [mm]", "not executable"], rows), ""]
        reasons = sorted({f"{r['method']}: {r['error']}"
                          for r in study["baseline_runs"] if r["error"]})
        if reasons:
            parts += ["Runs not executable (the arm cannot reach the "
                      "planned path, or the run raised), errors not in the "
                      "means:", "", *[f"- {x}" for x in reasons], ""]
    return parts
