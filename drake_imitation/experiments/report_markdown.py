"""report.md: the experiments' results as Markdown tables and figures,
every cell measured in the run (`report.run_experiments` writes it)."""

from pathlib import Path

import numpy as np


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
    lines = [
        "| " + " | ".join(header) + " |",
        "| " + " | ".join("---" for _ in header) + " |",
    ]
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
    workers = results.get("workers", 1)
    if workers > 1:
        parts += [
            f"The experiments ran as jobs on {workers} worker processes "
            f"side by side (a group of scenarios, a seed of the study, the "
            f"leave-one-out studies each); every time below was measured "
            f"inside its job.",
            "",
        ]
    if results.get("shared"):
        parts += [
            "Work the scenarios' definitions make the same was done once "
            "and reused (the outputs are those a recomputation gives): "
            + "; ".join(results["shared"])
            + ".",
            "",
        ]
    if results.get("provenance"):
        parts += [_provenance_line(results["provenance"]), ""]
    scenarios = results["scenarios"]
    picks = [s for s in scenarios if not s["name"].startswith("whiteboard")]
    boards = [s for s in scenarios if s["name"].startswith("whiteboard")]
    if picks:
        parts += [
            "## Pick-and-place scenarios (Fig. 4, 5, 7, 10, Sec. IV-A)",
            "",
            _pick_table(picks),
            "",
        ]
        captures = [
            s for s in picks if "marker_position_rmse_m" in s.get("metrics", {})
        ]
        if captures:
            parts += [
                "Marker capture (Sec. IV-A), against the ground truth:",
                "",
                _capture_table(captures),
                "",
            ]
        globals_ = [
            s for s in picks if "incremental_success" in s.get("metrics", {})
        ]
        if globals_:
            parts += [
                "Global reproduction (Sec. V-C) against the "
                "incremental one (Sec. V-A, B), same model and world:",
                "",
                _global_table(globals_),
                "",
            ]
    if boards:
        parts += [
            "## Whiteboard scenarios (Fig. 8, 9)",
            "",
            _board_table(boards),
            "",
        ]
    study = results["study"]
    if study is not None:
        parts += _study_sections(study)
    if results.get("leave_one_out") is not None:
        parts += _leave_one_out_sections(results["leave_one_out"])
    parts += ["## Figures", ""]
    for path, figure, caption in results["figures"]:
        if path is None:
            parts += [f"- {figure}: {caption}", ""]
        else:
            parts += [
                f"### {figure}: {caption}",
                "",
                f"![{figure}]({path})",
                "",
            ]
    return "\n".join(parts).rstrip() + "\n"


def _provenance_line(about):
    commit = about.get("git_commit")
    where = (
        f"commit `{commit}`"
        + (" with local changes" if about["git_dirty"] else "")
        if commit
        else "not from a git checkout"
    )
    return (
        f"Provenance: drake-imitation {about.get('drake_imitation_version')}"
        f" ({where}), Drake {about.get('drake_version')}; each scenario's "
        f"`metrics.json` has its own (scenario hash, seed)."
    )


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
        measured = ["not measured"] * len(columns) if m is None else cells(m)
        rows.append(
            [
                s["name"],
                s["figure"],
                s["what"],
                _outcome(s),
                *measured,
                _fmt(s.get("wall_s", float("nan")), 3),
            ]
        )
    return _table(
        ["scenario", "paper", "what", "result", *columns, "wall [s]"], rows
    )


def _pick_table(entries):
    def cells(m):
        if "planning_failure" in m:  # a global run that found no plan
            return ["no plan: " + m["planning_failure"]] + ["not measured"] * 4
        clearance = m.get("min_clearance_m")
        return [
            _mm(m.get("placement_error_m", float("nan"))),
            _fmt(m.get("tilt_deg", float("nan")), 2),
            f"{m.get('grasps', 0)} / {m.get('drops', 0)}",
            "no obstacle" if clearance is None else _mm(clearance),
            _fmt(m["min_path_distance_to_demos_m"] * 100, 3)
            if "min_path_distance_to_demos_m" in m
            else "not measured",
        ]

    return _scenario_table(
        entries,
        [
            "placement error [mm]",
            "tilt [deg]",
            "grasps / drops",
            "min clearance [mm]",
            "path to nearest demo [cm]",
        ],
        cells,
    )


def _capture_table(entries):
    rows = [
        [
            s["name"],
            _mm(s["metrics"]["marker_position_rmse_m"]),
            _fmt(s["metrics"]["joint_angle_rmse_rad"], 3),
            _mm(s["metrics"].get("end_effector_rmse_m", float("nan"))),
        ]
        for s in entries
    ]
    return _table(
        [
            "scenario",
            "marker position RMSE [mm]",
            "joint angle RMSE [rad]",
            "end-effector RMSE [mm]",
        ],
        rows,
    )


def _global_table(entries):
    rows = []
    for s in entries:
        m = s["metrics"]
        rows.append(
            [
                s["name"],
                "global",
                _outcome(s),
                _mm(m.get("placement_error_m", float("nan"))),
                _mm(m.get("min_clearance_m", float("nan"))),
                _fmt(m.get("planning_s", float("nan")), 3),
            ]
        )
        rows.append(
            [
                s["name"],
                "incremental",
                "success" if m["incremental_success"] else "failure",
                _mm(m.get("incremental_placement_error_m", float("nan"))),
                _mm(m.get("incremental_min_clearance_m", float("nan"))),
                "no planning",
            ]
        )
    return _table(
        [
            "scenario",
            "reproduction",
            "result",
            "placement error [mm]",
            "min clearance [mm]",
            "planning [s]",
        ],
        rows,
    )


def _board_table(entries):
    def cells(m):
        clearance = m.get("min_clearance_m")
        inside = m.get("obstacle_area_contact_fraction")
        return [
            _fmt(m["coverage"], 3),
            _fmt(m["contact_fraction"], 3),
            "no obstacle" if inside is None else _fmt(inside, 3),
            "no obstacle" if clearance is None else _mm(clearance),
        ]

    return _scenario_table(
        entries,
        [
            "coverage",
            "contact fraction",
            "wiped inside obstacle",
            "min clearance [mm]",
        ],
        cells,
    )


def _study_sections(study):
    counts, seeds = study["counts"], study["seeds"]
    summary = study["summary"]
    names = sorted(
        k[len("sigma_") : -len("_m")]
        for k in summary[0]
        if k.startswith("sigma_")
    )
    converged = study["converged_count"]
    finding = (
        f"success in at least 90 % of the seeds from **{converged}** "
        f"demonstrations on (and for every larger count tried)"
        if converged is not None
        else "**no** count reached 90 % success for itself and every larger "
        "count tried"
    )
    timing = study["timing_s"]
    parts = [
        "## Convergence over demonstrations (Fig. 6)",
        "",
        f"The cup is picked up and placed about 1 m away "
        f"(`scenarios/{Path(study['scenario']).name}`). "
        + (
            f"For each of {len(seeds)} seeds the "
            if len(seeds) != 1
            else f"For one seed ({seeds[0]}) the "
        )
        + f"person demonstrates {max(counts)} times; the task is learned from "
        f"the first 1 .. {max(counts)} of them and reproduced on a new "
        f"placement of cup and target drawn inside the demonstrated ranges "
        f"(the same for every count of a seed). Finding: {finding}; the "
        f"paper converged after 4. The study's seeds took "
        f"{timing['total'] / 60:.1f} min in all (demonstrations "
        f"{timing['demonstrations']:.0f} s, reproductions "
        f"{timing['reproductions']:.0f} s, baselines "
        f"{timing['baselines']:.0f} s).",
        "",
    ]
    rows = []
    for row in summary:
        rows.append(
            [
                row["count"],
                row["runs"],
                f"{row['success_rate']:.0%}",
                _mm(row["mean_error_m"]),
                _mm(row["median_error_m"]),
                _mm(row["max_error_m"]),
                row["failed_runs"],
                *[_fmt(row[f"sigma_{n}_m"] * 100, 3) for n in names],
            ]
        )
    parts += [
        _table(
            [
                "demos",
                "runs",
                "success",
                "mean error [mm]",
                "median error [mm]",
                "max error [mm]",
                "runs that raised",
                *[f"mean sigma {n} - x_E [cm]" for n in names],
            ],
            rows,
        ),
        "",
    ]
    parts += ["Every run (placement error in mm; S success, F failure):", ""]
    by_key = {(r["seed"], r["count"]): r for r in study["runs"]}
    grid = []
    for n in counts:
        cells = []
        for seed in seeds:
            r = by_key[(seed, n)]
            cells.append(
                ("S " if r["success"] else "F ")
                + (
                    _mm(r["placement_error_m"])
                    if not r["error"]
                    else "error: " + r["error"]
                )
            )
        grid.append([n, *cells])
    parts += [_table(["demos", *[f"seed {s}" for s in seeds]], grid), ""]
    parts += [
        "## Baselines on the same demonstrations",
        "",
        f"DMP and ProMP (`movement_primitives`) and GMR (`gmr`) fitted "
        f"to the same {max(counts)} demonstrations of every seed "
        f"(end-effector path and gripper command over the phase "
        f"t / duration), "
        f"executed by the same arm (inverse kinematics of the path, "
        f"the hand held at its start rotation where that leaves the "
        f"path in reach, the same PD position control, the same grasp "
        f"rule), on the "
        f"seed's new placement and on the scenario's own placement "
        f"beyond every demonstration. `given` says what each method "
        f"knows of the new situation.",
        "",
    ]
    if study["missing_baselines"]:
        parts += [
            f"Not run (package not installed): "
            f"{', '.join(study['missing_baselines'])}; install "
            f"`.[baselines]`.",
            "",
        ]
    rows = [
        [
            r["method"],
            r["given"] or "not planned (the fit failed)",
            r["placement_set"],
            r["runs"],
            f"{r['success_rate']:.0%}",
            _mm(r["mean_error_m"]),
            _mm(r["median_error_m"]),
            _mm(r["max_error_m"]),
            r["failed_runs"],
            r["positions_only_runs"],
        ]
        for r in study["baseline_summary"]
    ]
    if rows:
        parts += [
            _table(
                [
                    "method",
                    "given",
                    "placements",
                    "runs",
                    "success",
                    "mean error [mm]",
                    "median error [mm]",
                    "max error [mm]",
                    "not executable",
                    "positions only",
                ],
                rows,
            ),
            "",
            "`positions only`: paths the arm could not follow with the "
            "hand held at its start rotation, solved for their positions "
            "alone (the hand then turns as the posture leaves it).",
            "",
        ]
        reasons = sorted(
            {
                f"{r['method']}: {r['error']}"
                for r in study["baseline_runs"]
                if r["error"]
            }
        )
        if reasons:
            parts += [
                "Runs not executable (the arm cannot reach the "
                "planned path, or the run raised), errors not in the "
                "means:",
                "",
                *[f"- {x}" for x in reasons],
                "",
            ]
    return parts


# The error columns of the leave-one-out tables, and their keys.
_ERROR_COLUMNS = (
    "path error [mm]",
    "max path error [mm]",
    "end error [mm]",
    "max end error [mm]",
)
_ERROR_KEYS = (
    "path_error_m",
    "max_path_error_m",
    "end_error_m",
    "max_end_error_m",
)


def _error_cells(row):
    return [_mm(row[k]) for k in _ERROR_KEYS]


def _leave_one_out_sections(loo):
    settings = loo["settings"]
    rows = [
        [
            r["method"],
            r["runs"],
            *_error_cells(r),
            _fmt(r["time_s"], 3),
            r["failed_runs"],
        ]
        for r in loo["methods"]
    ]
    by_method = {r["method"]: r for r in loo["methods"]}
    goals = []
    dmp = by_method.get("dmp")
    for method, r in by_method.items():
        if not method.startswith("ours") or dmp is None:
            continue
        path_met = r["path_error_m"] <= dmp["path_error_m"]
        end_met = r["end_error_m"] < 0.002
        goals.append(
            f"{method}: path error {_mm(r['path_error_m'])} mm against "
            f"the DMP's {_mm(dmp['path_error_m'])} mm "
            f"({'met' if path_met else 'not met'}), end error "
            f"{_mm(r['end_error_m'])} mm (< 2 mm: "
            f"{'met' if end_met else 'not met'})"
        )
    parts = [
        "## Leave-one-out on reaching motions that end moving (issue 15)",
        "",
        f"{len(settings['seeds'])} set(s) of {settings['count']} "
        f"demonstrations of a free hand reaching 0.3-0.5 m from a start "
        f"marker to a goal object, starts spread by +-4 cm, still moving at "
        f"5-15 cm/s over the last 0.2 s (`core/tasks/reaching.py`). Each "
        f"demonstration in turn is held out; every method learns from the "
        f"others and plans from its start with its objects. Path error: "
        f"mean distance to the held-out truth over the normalised phase; "
        f"end error: distance of the plan's end from the truth's (the "
        f"goal); time: fit and plan. Ours is `learn_task` + `reproduce` on "
        f"a free point; the baselines' planned paths are compared as "
        f"they are (no arm).",
        "",
        _table(
            [
                "method",
                "runs",
                *_ERROR_COLUMNS,
                "time [s]",
                "runs that raised",
            ],
            rows,
        ),
        "",
    ]
    if goals:
        parts += [
            "Goals of issue 15 (path error at or below the DMP's, end "
            "error under 2 mm):",
            "",
            *[f"- {g}" for g in goals],
            "",
        ]
    rows = [
        [
            r["set"],
            r["alignment"],
            r["runs"],
            *_error_cells(r),
        ]
        for r in loo["alignments"]
    ]
    method = loo["alignment_runs"][0]["method"] if loo["alignment_runs"] else ""
    parts += [
        "### Alignment with one slow or one partial demonstration",
        "",
        f"{method}, learned from a set whose last demonstration is twice "
        f"as slow, or stops at {settings['partial']:.0%} of its duration "
        f"short of the goal; every other demonstration is held out in "
        f"turn. `progress (default)`: DDTW of the shape features with the "
        f"progress channel (`align(demos)`); `plain DDTW`: of the "
        f"derivative estimates (`align(demos, normalize=False)`).",
        "",
        _table(
            [
                "set",
                "alignment",
                "runs",
                *_ERROR_COLUMNS,
            ],
            rows,
        ),
        "",
    ]
    rows = [
        [
            r["trend"],
            r["estimator"],
            _mm(r["end_bias_m"]),
            _mm(r["end_sigma_m"]),
            _mm(r["truth_sigma_m"]),
        ]
        for r in loo["boundary"]
    ]
    parts += [
        "### The boundary test",
        "",
        "Demonstrations on one time axis whose goal relation is a linear "
        "or quadratic trend to the end (10 cm/s at the end) plus an offset "
        "each (sigma 5 mm): what each estimator learns at the last sample "
        "(figure below).",
        "",
        _table(
            [
                "trend",
                "estimator",
                "mean - truth at the end [mm]",
                "sigma at the end [mm]",
                "true sigma [mm]",
            ],
            rows,
        ),
        "",
    ]
    return parts
