"""PNG figures of a learned task and of a reproduction (matplotlib, Agg)."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_imitation.core.io.atomic_files import atomic_path  # noqa: E402

_AXES = "xyz"


def plot_relations(model, path):
    """Mean +- sigma over time of every relation (and the gripper).

    Where the band is narrow the demonstrator enforced the relation: the
    paper's key idea, shown per object and axis.
    """
    names = list(model.relation_names)
    rows = len(names) + (model.gripper is not None)
    fig, axes = plt.subplots(
        rows, 1, figsize=(8, 2.4 * rows), sharex=True, squeeze=False
    )
    t = (
        model.relations[names[0]].times
        if names
        else np.linspace(0, model.duration, 100)
    )
    for ax, name in zip(axes[:, 0], names, strict=False):
        track = model.relations[name]
        mean, sigma = track.mean(t), np.sqrt(track.variance(t))
        for k in range(mean.shape[1]):
            ax.plot(t, mean[:, k], label=_AXES[k])
            ax.fill_between(
                t,
                mean[:, k] - sigma[:, k],
                mean[:, k] + sigma[:, k],
                alpha=0.25,
            )
        ax.set_ylabel(f"{name} - x_E [m]")
        ax.legend(loc="upper right", ncol=3, fontsize=8)
        ax.grid(alpha=0.3)
    if model.gripper is not None:
        ax = axes[-1, 0]
        mean = model.gripper.mean(t)[:, 0]
        sigma = np.sqrt(model.gripper.variance(t)[:, 0])
        ax.plot(t, mean, color="k")
        ax.fill_between(t, mean - sigma, mean + sigma, color="k", alpha=0.2)
        ax.axhline(0.5, color="r", lw=0.8, ls="--")
        ax.set_ylabel("gripper")
    axes[-1, 0].set_xlabel("model time [s]")
    fig.suptitle("Learned relations: mean +- sigma (Eq. 7-9)")
    fig.tight_layout()
    _save(fig, path)


def plot_reproduction(demos, log, path):
    """Top and side views of the demonstrated and reproduced hand paths."""
    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.5))
    for i, demo in enumerate(demos):
        ee = demo.end_effector
        kw = {
            "color": "0.6",
            "lw": 1,
            "label": "demonstrations" if i == 0 else None,
        }
        top.plot(ee[:, 0], ee[:, 1], **kw)
        side.plot(demo.time, ee[:, 2], **kw)
    ee = log.end_effector
    top.plot(ee[:, 0], ee[:, 1], color="C3", lw=2, label="reproduction")
    side.plot(log.time, ee[:, 2], color="C3", lw=2)
    for name, positions in log.objects.items():
        top.plot(positions[0, 0], positions[0, 1], "o", label=f"{name} start")
        top.plot(positions[-1, 0], positions[-1, 1], "x", label=f"{name} end")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.axis("equal")
    top.legend(fontsize=8)
    side.set_xlabel("time [s]")
    side.set_ylabel("end-effector z [m]")
    for ax in (top, side):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, path)


def plot_relation_with_obstacle(model, name, logs, path):
    """The paper's Fig. 7: one relation's mean +- sigma over time, with the
    relation as reproduced with and without the obstacle.

    Args:
        model: The `TaskModel`.
        name: The relation (object name) to show.
        logs: mapping label -> reproduction log (a `Demonstration`).
        path: PNG file.
    """
    track = model.relations[name]
    t = track.times
    mean, sigma = track.mean(t), np.sqrt(track.variance(t))
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(t, mean[:, k], color="k", label="learned mean")
        ax.fill_between(
            t,
            mean[:, k] - sigma[:, k],
            mean[:, k] + sigma[:, k],
            color="k",
            alpha=0.2,
            label="+- sigma",
        )
        for i, (label, log) in enumerate(logs.items()):
            relation = log.objects[name] - log.end_effector
            ax.plot(log.time, relation[:, k], color=f"C{i}", label=label)
        ax.set_ylabel(f"{name} - x_E, {_AXES[k]} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Relation '{name}': learned and reproduced (Fig. 7)")
    fig.tight_layout()
    _save(fig, path)


def plot_board(board, mask, u, v, contact, blocked, path_3d, path):
    """The board seen from the front: swept area, obstacle outline, and the
    sponge path (solid where in contact). Fig. 8 and 9."""
    fig, ax = plt.subplots(figsize=(7, 7 * board.height / board.width + 1))
    extent = [0, board.width, 0, board.height]
    ax.imshow(
        mask.T,
        origin="lower",
        extent=extent,
        cmap="Blues",
        vmin=0,
        vmax=1.6,
        alpha=0.9,
    )
    if blocked.any():
        ax.contour(
            u,
            v,
            blocked.T.astype(float),
            levels=[0.5],
            colors="r",
            linewidths=2,
        )
    pu, pv, _ = board.coordinates(path_3d)
    ax.plot(pu, pv, color="0.6", lw=0.8, label="sponge path")
    wiping = np.where(contact, pv, np.nan)
    ax.plot(pu, wiping, color="k", lw=1.2, label="in contact")
    ax.set_xlim(-0.05, board.width + 0.05)
    ax.set_ylim(-0.05, board.height + 0.05)
    ax.add_patch(
        plt.Rectangle((0, 0), board.width, board.height, fill=False, lw=1.5)
    )
    ax.set_aspect("equal")
    ax.set_xlabel("along the board [m]")
    ax.set_ylabel("up the board [m]")
    ax.set_title(
        f"swept in contact: {mask[~blocked].mean():.0%} of the "
        f"board" + (" (obstacle in red)" if blocked.any() else "")
    )
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    _save(fig, path)


def plot_capture(estimated, truth, path):
    """Marker capture vs ground truth for one demonstration: the
    end-effector path (top view and height over time) and every joint
    angle over time, estimated (solid) and true (dashed)."""
    joints = 0 if estimated.joints is None else estimated.joints.shape[1]
    rows = 1 + (joints + 1) // 2
    fig = plt.figure(figsize=(11, 3.2 * rows))
    grid = fig.add_gridspec(rows, 2)
    top, side = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
    for demo, style, label in (
        (truth, "--", "true"),
        (estimated, "-", "estimated"),
    ):
        ee = demo.end_effector
        top.plot(ee[:, 0], ee[:, 1], style, label=label)
        side.plot(demo.time, ee[:, 2], style, label=label)
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.axis("equal")
    top.set_title("end-effector path (top view)")
    side.set_xlabel("time [s]")
    side.set_ylabel("end-effector z [m]")
    top.legend(fontsize=8)
    axes = [top, side]
    for k in range(joints):
        ax = fig.add_subplot(grid[1 + k // 2, k % 2])
        if truth.joints is not None:
            ax.plot(
                truth.time, truth.joints[:, k], "--", color="0.4", label="true"
            )
        ax.plot(
            estimated.time,
            estimated.joints[:, k],
            color="C3",
            label="estimated",
        )
        ax.set_ylabel(f"q{k} [rad]")
        ax.set_xlabel("time [s]")
        axes.append(ax)
    if joints:
        axes[2].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Marker capture: estimated vs true")
    fig.tight_layout()
    _save(fig, path)


def _save(fig, path):
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def plot_convergence(counts, runs, profiles, phases, path):
    """The paper's Fig. 6: the task as demonstrations are added.

    Args:
        counts: Numbers of demonstrations, increasing.
        runs: Dicts with `count`, `success`, `placement_error_m` (one per
            measured reproduction).
        profiles: count -> relation name -> (len(phases),) RMS sigma, m.
        phases: (P,) model time / model duration.
        path: PNG file.
    """
    names = sorted({n for p in profiles.values() for n in p})
    fig, axes = plt.subplots(
        1, 2 + len(names), figsize=(4.2 * (2 + len(names)), 3.8)
    )
    rate = [
        np.mean([r["success"] for r in runs if r["count"] == n]) for n in counts
    ]
    axes[0].plot(counts, np.multiply(rate, 100), "o-", color="C0")
    axes[0].set_ylim(-5, 105)
    axes[0].set_ylabel("success [%]")
    ax = axes[1]
    for n in counts:
        errors = np.array(
            [r["placement_error_m"] for r in runs if r["count"] == n], float
        )
        errors = errors[np.isfinite(errors)]
        ax.plot(np.full(errors.size, n), errors * 1000, ".", color="0.5")
        if errors.size:
            ax.plot(n, np.median(errors) * 1000, "s", color="C3")
    ax.set_yscale("log")
    ax.set_ylabel("placement error [mm] (median: square)")
    for ax in axes[:2]:
        ax.set_xlabel("demonstrations")
        ax.set_xticks(list(counts))
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(counts)))
    for ax, name in zip(axes[2:], names, strict=True):
        for n, colour in zip(counts, colours, strict=True):
            if name in profiles[n]:
                ax.plot(
                    phases, profiles[n][name] * 100, color=colour, label=f"{n}"
                )
        ax.set_yscale("log")
        ax.set_xlabel("model time / duration")
        ax.set_ylabel(f"sigma of {name} - x_E [cm]")
        ax.legend(title="demos", fontsize=7, ncol=2)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Convergence over demonstrations (Fig. 6)")
    fig.tight_layout()
    _save(fig, path)


def plot_end_effector_traces(logs, path):
    """The paper's Fig. 10: end-effector position over time, one line per
    method (x, y, z in three panels)."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, (label, log) in enumerate(logs.items()):
        for k, ax in enumerate(axes):
            ax.plot(
                log.time,
                log.end_effector[:, k],
                color=f"C{i}",
                lw=2,
                label=label if k == 0 else None,
            )
    for k, ax in enumerate(axes):
        ax.set_ylabel(f"end effector {'xyz'[k]} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Incremental and global reproduction (Fig. 10)")
    fig.tight_layout()
    _save(fig, path)


def plot_boundary(study, path):
    """The learned goal relation against the truth near the end of the
    time axis, per trend and estimator (`boundary.boundary_study`).

    One panel per trend: the truth's mean (black) and +- sigma (dashed),
    each estimator's mean and +- sigma band, over the last seconds.
    """
    names = list(study)
    fig, axes = plt.subplots(
        1, len(names), figsize=(5.5 * len(names), 4), squeeze=False
    )
    for ax, name in zip(axes[0], names, strict=True):
        entry = study[name]
        t, truth = entry["time"], entry["truth_mean"] * 1000
        sigma = entry["truth_sigma"] * 1000
        ax.plot(t, truth, color="k", lw=2, label="truth")
        for offset in (-sigma, sigma):
            ax.plot(t, truth + offset, color="k", lw=0.8, ls="--")
        estimators = [k for k in entry if isinstance(entry[k], dict)]
        for k, estimator in enumerate(estimators):
            mean = entry[estimator]["mean"] * 1000
            band = entry[estimator]["sigma"] * 1000
            ax.plot(t, mean, color=f"C{k}", lw=1.5, label=estimator)
            ax.fill_between(
                t, mean - band, mean + band, color=f"C{k}", alpha=0.2
            )
        ax.set_title(f"{name} trend at the end")
        ax.set_xlabel("model time [s]")
        ax.set_ylabel("goal - x_E, x [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Learned mean +- sigma against the truth (demos still moving)")
    fig.tight_layout()
    _save(fig, path)
