"""How many demonstrations a task needs (the paper's Fig. 6), and where the
ProMP and GMR baselines stand on the same demonstrations.

For every seed the simulated person demonstrates the scenario's
pick-and-place `max(counts)` times (once: `recording.record_demonstrations`
with the seed added to `demonstration.seed`), and the task is learned from
the first 1, 2, ... of them (prefixes, so adding demonstrations only adds
information) and reproduced by the relation controller on a new placement
of the cup and the target: drawn uniformly from the demonstrated ranges
with the seed's own generator, so no demonstration had it. Each run is
measured on the simulated plant (`metrics.placement_metrics`), and each
model's relation variance profile (RMS sigma over the axes, over model
time) is kept, to show how the relations tighten or loosen as
demonstrations are added.

The baselines (`baselines.py`) are fitted to the same `max(counts)`
demonstrations of every seed and executed by the same arm on the same new
placement, and on the scenario's own `reproduction.placements` (moved
beyond every demonstration), where our model at `max(counts)` is run too.
"""

import copy
import dataclasses
import time

import numpy as np

from drake_imitation.errors import ImitationError
from drake_imitation.experiments.baselines import (
    BASELINES,
    execute_path,
    fit_baseline,
    imitator_start,
)
from drake_imitation.experiments.experiment import (
    learn_from_scenario,
    run_reproduction,
)
from drake_imitation.experiments.metrics import placement_metrics
from drake_imitation.experiments.recording import record_demonstrations

COUNTS = tuple(range(1, 9))
SEEDS = tuple(range(10))
# Phase grid of the variance profiles (model time / model duration).
PROFILE_PHASES = np.linspace(0.0, 1.0, 101)
# A count is "converged" when it and every larger count succeed at least
# this often.
CONVERGED_SUCCESS_RATE = 0.9
INSIDE, BEYOND = (
    "new, inside the demonstrated ranges",
    ("scenario's, beyond every demonstration"),
)


@dataclasses.dataclass
class StudyResult:
    """Everything the convergence study measured.

    Attributes:
        scenario: Where the scenario was read from.
        counts, seeds: The study's grid.
        runs: One dict per (seed, count): `seed`, `count`, `placements`,
            `success`, `placement_error_m`, `grasps`, `drops`, `tilt_deg`,
            `sigma_m` (relation -> mean sigma over model time), `error`
            (message of a failed run, else "").
        profiles: count -> relation -> (len(PROFILE_PHASES),) RMS sigma,
            m, averaged over the seeds.
        baseline_runs: One dict per (method, seed, placement set):
            `method` ("ours", "promp", "gmr"), `seed`, `placement_set`,
            `success`, `placement_error_m`, `grasps`, `drops`, `given`,
            `error`.
        timing_s: Wall-clock seconds, summed over the seeds:
            `demonstrations`, `learning`, `reproductions`, `baselines`,
            `total`.
    """

    scenario: str
    counts: tuple
    seeds: tuple
    runs: list
    profiles: dict
    baseline_runs: list
    timing_s: dict

    def summary(self):
        """One row per count: `count`, `runs`, `success_rate`,
        `mean_error_m`, `median_error_m`, `max_error_m`, `failed_runs`,
        and `sigma_<relation>_m` (mean over seeds)."""
        rows = []
        for n in self.counts:
            runs = [r for r in self.runs if r["count"] == n]
            rows.append(_summarise(runs, count=n, sigma=True))
        return rows

    def baseline_summary(self):
        """One row per (method, placement set), `ours` first, with
        `positions_only_runs`: the runs whose path was solved for its
        positions alone (`baselines.execute_path`)."""
        rows = []
        for placement_set in (INSIDE, BEYOND):
            for method in ("ours", *BASELINES):
                runs = [
                    r
                    for r in self.baseline_runs
                    if r["method"] == method
                    and r["placement_set"] == placement_set
                ]
                if runs:
                    row = _summarise(
                        runs, method=method, placement_set=placement_set
                    )
                    row["given"] = next(
                        (r["given"] for r in runs if r["given"]), ""
                    )
                    row["positions_only_runs"] = sum(
                        r["positions_only"] for r in runs
                    )
                    rows.append(row)
        return rows

    def converged_count(self):
        """The smallest count from which every larger count succeeds at
        least `CONVERGED_SUCCESS_RATE` of the time, or None."""
        found = None
        for row in reversed(self.summary()):
            if row["success_rate"] < CONVERGED_SUCCESS_RATE:
                break
            found = row["count"]
        return found


def _summarise(runs, sigma=False, **keys):
    errors = np.array([r["placement_error_m"] for r in runs], float)
    finite = errors[np.isfinite(errors)]
    row = dict(keys)
    row.update(
        {
            "runs": len(runs),
            "success_rate": float(np.mean([r["success"] for r in runs])),
            "mean_error_m": float(finite.mean()) if finite.size else np.nan,
            "median_error_m": float(np.median(finite))
            if finite.size
            else np.nan,
            "max_error_m": float(finite.max()) if finite.size else np.nan,
            "failed_runs": sum(bool(r["error"]) for r in runs),
        }
    )
    if sigma:
        names = sorted({k for r in runs for k in r["sigma_m"]})
        for name in names:
            row[f"sigma_{name}_m"] = float(
                np.mean(
                    [r["sigma_m"][name] for r in runs if name in r["sigma_m"]]
                )
            )
    return row


def check_study(scenario, counts, seeds, methods):
    """Checks the study's settings before anything runs.

    Raises:
        ImitationError: naming the bad setting.
    """
    where = scenario.source_path or "the scenario"
    if scenario.task != "pick_and_place":
        raise ImitationError(
            f"{where}: the convergence study needs a pick_and_place "
            f"scenario, not {scenario.task!r}"
        )
    counts = tuple(int(c) for c in counts)
    if not counts or min(counts) < 1 or sorted(set(counts)) != list(counts):
        raise ImitationError(
            f"counts: increasing positive numbers of demonstrations, got "
            f"{list(counts)}"
        )
    seeds = tuple(int(s) for s in seeds)
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ImitationError(
            f"seeds: distinct non-negative integers, got {list(seeds)}"
        )
    for m in methods:
        if m not in BASELINES:
            raise ImitationError(
                f"baselines: unknown {m!r}; choose from {list(BASELINES)}"
            )
    demo = scenario.demonstration
    for name in (demo.carried, demo.goal):
        if name not in demo.placements:
            raise ImitationError(
                f"{where}: demonstration.placements has no {name!r}"
            )
        if name not in scenario.reproduction.placements:
            raise ImitationError(
                f"{where}: reproduction.placements has no {name!r}"
            )
    return counts, seeds


def new_placements(scenario, seed):
    """The seed's new placement: uniform in the demonstrated ranges, from a
    generator of its own (so no demonstration had it)."""
    rng = np.random.default_rng([scenario.demonstration.seed, seed, 6])
    return {
        name: rng.uniform(box.low, box.high).tolist()
        for name, box in sorted(scenario.demonstration.placements.items())
    }


def with_placements(scenario, placements):
    """A copy of the scenario reproducing at other object placements."""
    out = copy.deepcopy(scenario)
    out.reproduction.placements = {
        k: list(map(float, v)) for k, v in placements.items()
    }
    return out


def sigma_profile(model):
    """RMS sigma over the axes of every relation, on PROFILE_PHASES, m."""
    out = {}
    for name in model.relation_names:
        track = model.relations[name]
        t = PROFILE_PHASES * model.duration
        out[name] = np.sqrt(np.mean(track.variance(t), axis=1))
    return out


def _measure(scenario, run_fn, *args):
    """Runs `run_fn(*args)` and measures the placement in `scenario`; a
    failure (an `ImitationError`) becomes a row with its message."""
    try:
        run = run_fn(*args)
    except ImitationError as e:
        return {
            "success": False,
            "placement_error_m": np.nan,
            "grasps": 0,
            "drops": 0,
            "tilt_deg": np.nan,
            "error": str(e),
        }
    metrics = placement_metrics(scenario, run)
    measured = {
        k: metrics[k]
        for k in ("success", "placement_error_m", "grasps", "drops", "tilt_deg")
    } | {"error": ""}
    if "rotation_held" in run:  # a baseline's path (`execute_path`)
        measured["positions_only"] = not run["rotation_held"]
    return measured


def run_study(
    scenario, *, counts=COUNTS, seeds=SEEDS, baselines=BASELINES, log=None
):
    """Runs the convergence study and the baseline comparison.

    Args:
        scenario: A pick-and-place `Scenario` (its `num_demonstrations` is
            replaced by max(counts)).
        counts: Numbers of demonstrations to learn from, increasing.
        seeds: Seeds (added to `demonstration.seed`).
        baselines: Baselines to compare (a subset of `BASELINES`; empty:
            none).
        log: callable(str) for progress, or None.

    Returns:
        A `StudyResult`.

    Raises:
        ImitationError: on bad settings (before anything runs), or if a
            seed's demonstrations cannot be recorded.
    """
    counts, seeds = check_study(scenario, counts, seeds, baselines)
    per_seed = [
        run_seed(scenario, seed, counts=counts, baselines=baselines, log=log)
        for seed in seeds
    ]
    return combine(scenario, counts, seeds, per_seed)


def run_seed(scenario, seed, *, counts, baselines, log=None):
    """One seed of the study: its demonstrations recorded once, the task
    learned from the first 1, 2, ... of them and reproduced on the seed's
    new placement, and the baselines fitted and executed (`run_study`;
    the seeds are independent, so `experiments` runs them side by side).

    Args:
        scenario: A pick-and-place `Scenario` checked by `check_study`.
        seed: The seed (added to `demonstration.seed`).
        counts: Numbers of demonstrations to learn from, increasing.
        baselines: Baselines to compare.
        log: callable(str) for progress, or None.

    Returns:
        dict: `runs` and `baseline_runs` (the seed's rows of
        `StudyResult`), `profiles` (count -> relation -> RMS sigma on
        PROFILE_PHASES), `timing_s` (as `StudyResult.timing_s`, this
        seed's).
    """
    log = log or (lambda text: None)
    demo_config = scenario.demonstration
    timing = dict.fromkeys(
        ("demonstrations", "learning", "reproductions", "baselines"), 0.0
    )
    start_all = time.perf_counter()
    runs, baseline_runs, profiles = [], [], {}
    start_position = imitator_start(scenario) if baselines else None
    recorded = copy.deepcopy(scenario)
    recorded.demonstration.seed = demo_config.seed + seed
    recorded.demonstration.num_demonstrations = max(counts)
    t0 = time.perf_counter()
    demos = [d for d, _ in record_demonstrations(recorded)]
    timing["demonstrations"] += time.perf_counter() - t0
    placements = new_placements(scenario, seed)
    inside = with_placements(scenario, placements)
    model = None
    for n in counts:
        t0 = time.perf_counter()
        model = learn_from_scenario(demos[:n], scenario)
        timing["learning"] += time.perf_counter() - t0
        profile = sigma_profile(model)
        profiles[n] = profile
        t0 = time.perf_counter()
        row = _measure(inside, run_reproduction, inside, model)
        timing["reproductions"] += time.perf_counter() - t0
        row.update(
            {
                "seed": seed,
                "count": n,
                "placements": placements,
                "sigma_m": {k: float(v.mean()) for k, v in profile.items()},
            }
        )
        runs.append(row)
        log(
            f"seed {seed}, {n} demonstrations: "
            f"{'success' if row['success'] else 'failure'}, "
            f"placement error {row['placement_error_m']:.4f} m"
            + (f" ({row['error']})" if row["error"] else "")
        )
    if baselines:
        n = max(counts)
        ours_inside = runs[-1]
        baseline_runs.append(
            _baseline_row(
                "ours",
                seed,
                INSIDE,
                ours_inside,
                f"the new object positions, seen all along ({n} demos)",
            )
        )
        beyond = scenario
        t0 = time.perf_counter()
        row = _measure(beyond, run_reproduction, beyond, model)
        timing["reproductions"] += time.perf_counter() - t0
        baseline_runs.append(
            _baseline_row(
                "ours",
                seed,
                BEYOND,
                row,
                f"the new object positions, seen all along ({n} demos)",
            )
        )
    for method in baselines:
        t0 = time.perf_counter()
        try:
            fitted, fit_error = fit_baseline(method, demos, seed=seed), ""
        except ImitationError as e:
            fitted, fit_error = None, f"fit: {e}"
        timing["baselines"] += time.perf_counter() - t0
        for placement_set, world in ((INSIDE, inside), (BEYOND, beyond)):
            t0 = time.perf_counter()
            planned = []
            row = _measure(
                world,
                _plan_and_execute,
                fitted,
                start_position,
                world,
                planned,
                fit_error,
            )
            given = planned[0].given if planned else ""
            timing["baselines"] += time.perf_counter() - t0
            baseline_runs.append(
                _baseline_row(method, seed, placement_set, row, given)
            )
            log(
                f"seed {seed}, {method}, {placement_set}: "
                f"{'success' if row['success'] else 'failure'}, "
                f"placement error {row['placement_error_m']:.4f} m"
                + (f" ({row['error']})" if row["error"] else "")
            )
    timing["total"] = time.perf_counter() - start_all
    return {
        "runs": runs,
        "baseline_runs": baseline_runs,
        "profiles": profiles,
        "timing_s": timing,
    }


def combine(scenario, counts, seeds, per_seed):
    """The `StudyResult` of `run_seed`'s results, one per seed in `seeds`
    order; its `timing_s` sums the seeds' (the seconds each seed's work
    took, whether the seeds ran one after another or side by side)."""
    runs = [r for s in per_seed for r in s["runs"]]
    baseline_runs = [r for s in per_seed for r in s["baseline_runs"]]
    timing = {
        k: float(sum(s["timing_s"][k] for s in per_seed))
        for k in per_seed[0]["timing_s"]
    }
    mean_profiles = {
        n: {
            name: np.mean([s["profiles"][n][name] for s in per_seed], axis=0)
            for name in per_seed[0]["profiles"][n]
        }
        for n in counts
    }
    return StudyResult(
        scenario=scenario.source_path,
        counts=tuple(counts),
        seeds=tuple(seeds),
        runs=runs,
        profiles=mean_profiles,
        baseline_runs=baseline_runs,
        timing_s=timing,
    )


def _plan_and_execute(fitted, start, world, planned, fit_error=""):
    """Plans a fitted baseline for `world`, then runs it on the arm; the
    plan is appended to `planned`."""
    if fitted is None:
        raise ImitationError(fit_error)
    demo = world.demonstration
    path = fitted.plan(
        start,
        world.reproduction.placements,
        carried=demo.carried,
        goal=demo.goal,
    )
    planned.append(path)
    return execute_path(world, path)


def _baseline_row(method, seed, placement_set, measured, given):
    row = {
        k: measured[k]
        for k in ("success", "placement_error_m", "grasps", "drops", "error")
    }
    row.update(
        {
            "method": method,
            "seed": seed,
            "placement_set": placement_set,
            "given": given,
            # Solved for its positions alone: the hand's start rotation
            # put the path out of reach (`baselines.execute_path`).
            "positions_only": bool(measured.get("positions_only", False)),
        }
    )
    return row
