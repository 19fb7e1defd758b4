"""Leave-one-out comparison of our relations with the DMP, ProMP and GMR
baselines, and of the two alignments, on reaching motions with a known
truth (issue 15).

For every demonstration k of a `reaching.ReachingSet`, each method learns
from the others and plans from demonstration k's start with its objects
(the "start" marker and the "goal"); the plan is compared with k's truth
(the noiseless intended path, for a partial demonstration the whole of
it):

- path error: the mean distance between plan and truth over the
  normalised phase (both resampled at `PHASES` of their own durations);
- end error: the distance between the plan's last point and the truth's
  (the goal);
- time: wall-clock seconds to fit and plan.

Ours is `learn_task` then `reproduce` on a free point (`PointKinematics`,
joint constraints off), with each estimator `learn_task` offers at the
paper's h = 0.2 s, and the local linear one at h = 0.1 s (`OURS`); the
baselines are their `plan` output (`baselines.py`). No arm is simulated:
every method's planned path is compared.

The alignment comparison (issue 15 item 5) learns ours with the default
alignment (DDTW of the shape features, with the progress channel, which
assumes every demonstration covers the whole path: `align(demos)`) and
with plain DDTW of the derivative estimates (`align(demos,
normalize=False)`), on sets with one much slower demonstration and with
one partial one; the odd demonstration is always learned from, and every
other one is held out in turn.
"""

import dataclasses
import time

import numpy as np

from drake_imitation.core.alignment import align
from drake_imitation.core.kernels import warmup
from drake_imitation.core.kinematics import PointKinematics
from drake_imitation.core.learning import DEFAULT_ESTIMATOR, learn_task
from drake_imitation.core.reproduction import reproduce
from drake_imitation.core.tasks.reaching import GOAL, reaching_set
from drake_imitation.errors import ImitationError
from drake_imitation.experiments.baselines import fit_baseline

#: Phases at which plan and truth are compared.
PHASES = np.linspace(0.0, 1.0, 101)

#: The two alignments: name -> `align`'s `normalize`.
ALIGNMENTS = {"progress (default)": True, "plain DDTW": False}

#: Steps per second of our reproduction (and of the baselines' plans).
RATE = 100.0

#: Parzen window h of ours, seconds (the paper's default).
BANDWIDTH = 0.2


def learn_ours(
    demos, *, estimator=DEFAULT_ESTIMATOR, normalize=True, bandwidth=BANDWIDTH
):
    """`learn_task` on demonstrations aligned by `align(demos, normalize=
    normalize)`.

    Args:
        demos: `Demonstration`s.
        estimator: Name passed to `learn_task` (`learning.ESTIMATORS`).
        normalize: `align`'s switch (True: shape features with the
            progress channel, False: plain DDTW).
        bandwidth: Window h, seconds.

    Returns:
        The `TaskModel`.
    """
    aligned = align(demos, normalize=normalize) if len(demos) > 1 else demos
    return learn_task(
        aligned,
        bandwidth=bandwidth,
        align=False,
        estimator=estimator,
    )


def plan_ours(model, start, objects):
    """Our reproduction on a free point from `start` (`reproduce`).

    Returns:
        (time (N,), path (N, 3)).
    """
    run = reproduce(
        model,
        PointKinematics(),
        np.asarray(start, float),
        objects,
        joint_constraints=False,
        rate=RATE,
    )
    return run.time, run.end_effector


def path_error(time_a, path_a, time_b, path_b):
    """Mean distance of two paths over the normalised phase, metres.

    Args:
        time_a, time_b: (N,) and (M,) seconds, increasing.
        path_a, path_b: (N, 3) and (M, 3) positions.

    Returns:
        The mean over `PHASES` of ||a(s) - b(s)||.
    """

    def at_phases(t, path):
        s = (t - t[0]) / (t[-1] - t[0])
        return np.column_stack([np.interp(PHASES, s, c) for c in path.T])

    return float(
        np.mean(
            np.linalg.norm(
                at_phases(time_a, path_a) - at_phases(time_b, path_b), axis=1
            )
        )
    )


#: Our variants: name -> (estimator, bandwidth h in seconds). The
#: narrower window shows how much of the local linear fit's end error is
#: its boundary bias from the curvature of the relations (O(h^2)).
OURS = {
    "ours (local_quadratic)": ("local_quadratic", BANDWIDTH),
    "ours (local_linear)": ("local_linear", BANDWIDTH),
    "ours (local_linear, h = 0.1 s)": ("local_linear", 0.1),
    "ours (parzen)": ("parzen", BANDWIDTH),
}


def method_names():
    """Every method of the study: ours (`OURS`), then "dmp", "promp",
    "gmr"."""
    return [*OURS, "dmp", "promp", "gmr"]


def _plan(method, train, start, objects, normalize):
    """(time, path) of one method fitted to `train`, planned for a start
    and objects."""
    if method in OURS:
        estimator, bandwidth = OURS[method]
        model = learn_ours(
            train,
            estimator=estimator,
            normalize=normalize,
            bandwidth=bandwidth,
        )
        return plan_ours(model, start, objects)
    planned = fit_baseline(method, train).plan(
        start, objects, goal=GOAL, rate=RATE
    )
    return planned.time, planned.end_effector


def evaluate(reaching, methods=None, *, held_out=None, normalize=True):
    """Leave-one-out rows of the methods on a `ReachingSet`.

    Args:
        reaching: A `ReachingSet`.
        methods: Names (of `OURS`, "dmp", "promp", "gmr"); None for
            every one available (`method_names`).
        held_out: Indices held out in turn (None: every demonstration).
        normalize: `align`'s switch for ours.

    Returns:
        One dict per (method, held-out index): `method`, `held_out`,
        `path_error_m`, `end_error_m`, `time_s` (NaN errors and the
        message in `error` if the method raised, else "").
    """
    methods = method_names() if methods is None else list(methods)
    demos = reaching.demos
    indices = range(len(demos)) if held_out is None else held_out
    rows = []
    for k in indices:
        train = [d for i, d in enumerate(demos) if i != k]
        truth_t, truth = reaching.truth_time[k], reaching.truth[k]
        objects = {n: x[0] for n, x in demos[k].objects.items()}
        for method in methods:
            row = {"method": method, "held_out": int(k), "error": ""}
            t0 = time.perf_counter()
            try:
                t, path = _plan(method, train, truth[0], objects, normalize)
            except ImitationError as e:
                row.update(
                    path_error_m=np.nan,
                    end_error_m=np.nan,
                    time_s=time.perf_counter() - t0,
                    error=str(e),
                )
            else:
                row.update(
                    time_s=time.perf_counter() - t0,
                    path_error_m=path_error(t, path, truth_t, truth),
                    end_error_m=float(np.linalg.norm(path[-1] - truth[-1])),
                )
            rows.append(row)
    return rows


def summarise(rows, key="method"):
    """Mean and max of the errors, mean time, per value of `key`.

    Returns:
        One dict per value (in first-seen order): `key`, `runs`,
        `path_error_m`, `max_path_error_m`, `end_error_m`,
        `max_end_error_m`, `time_s`, `failed_runs`.
    """
    out = []
    for value in dict.fromkeys(r[key] for r in rows):
        group = [r for r in rows if r[key] == value]
        ok = [r for r in group if not r["error"]]

        def stat(name, fn, ok=ok):
            return float(fn([r[name] for r in ok])) if ok else np.nan

        out.append(
            {
                key: value,
                "runs": len(group),
                "path_error_m": stat("path_error_m", np.mean),
                "max_path_error_m": stat("path_error_m", np.max),
                "end_error_m": stat("end_error_m", np.mean),
                "max_end_error_m": stat("end_error_m", np.max),
                "time_s": float(np.mean([r["time_s"] for r in group])),
                "failed_runs": len(group) - len(ok),
            }
        )
    return out


@dataclasses.dataclass
class Settings:
    """Sizes of the study.

    Attributes:
        count: Demonstrations per set.
        seeds: Seeds of the moving-end sets (one set each).
        partial: Fraction of its duration the partial demonstration keeps.
    """

    count: int = 8
    seeds: tuple = (0, 1, 2)
    partial: float = 0.7


#: The quick variant (CI): one set of 6.
QUICK = Settings(count=6, seeds=(0,))


def run_study(settings=None, log=None):
    """The leave-one-out comparison and the alignment comparison.

    Args:
        settings: `Settings` (None: the defaults).
        log: callable(str) for progress, or None.

    Returns:
        dict: `methods` (the summary rows of `summarise`, over every set),
        `method_runs` (every row, with its `seed`), `alignments` (summary
        rows keyed by `set` and `alignment`), `alignment_runs`,
        `settings`, `wall_s`.
    """
    settings = Settings() if settings is None else settings
    log = log or (lambda text: None)
    start = time.perf_counter()
    warmup()  # numba's compilation is not the first method's time
    method_runs = []
    for seed in settings.seeds:
        rows = evaluate(reaching_set(settings.count, seed))
        method_runs += [r | {"seed": seed} for r in rows]
        log(f"leave-one-out, moving-end set {seed}: {len(rows)} plans")
    odd_sets = {
        "one slow": reaching_set(settings.count, settings.seeds[0], slow=True),
        "one partial": reaching_set(
            settings.count, settings.seeds[0], partial=settings.partial
        ),
    }
    alignment_runs, alignments = [], []
    method = method_names()[0]
    for set_name, reaching in odd_sets.items():
        regular = [k for k in range(settings.count) if k != reaching.odd]
        for name, normalize in ALIGNMENTS.items():
            rows = evaluate(
                reaching, [method], held_out=regular, normalize=normalize
            )
            rows = [r | {"set": set_name, "alignment": name} for r in rows]
            alignment_runs += rows
            row = summarise(rows)[0]
            alignments.append({"set": set_name, "alignment": name} | row)
            log(
                f"alignment {name}, {set_name}: path error "
                f"{row['path_error_m'] * 1000:.1f} mm, end error "
                f"{row['end_error_m'] * 1000:.1f} mm"
            )
    return {
        "methods": summarise(method_runs),
        "method_runs": method_runs,
        "alignments": alignments,
        "alignment_runs": alignment_runs,
        "settings": dataclasses.asdict(settings),
        "wall_s": time.perf_counter() - start,
    }
