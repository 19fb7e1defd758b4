"""PNG figures of a learned task and of a reproduction (matplotlib, Agg)."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402
from matplotlib.ticker import FuncFormatter, LogLocator  # noqa: E402

from drake_imitation.core.io.atomic_files import atomic_path  # noqa: E402
from drake_imitation.core.tightness import (  # noqa: E402
    TIGHT_SIGMA_DEG,
    TIGHT_SIGMA_M,
    sigma_profiles,
)

_AXES = "xyz"
# Shading of the tight spans (`core.tightness`) on every panel.
_TIGHT = {"color": "tab:green", "alpha": 0.15, "lw": 0}
_OBSTACLE = {"facecolor": "tab:orange", "edgecolor": "saddlebrown"}
# An object whose position in the reproduction moves less than this is
# static in `paths.png` (one legend entry), metres.
_STATIC_M = 0.005


def _tight_rule():
    return (
        f"tight: every axis's sigma < {TIGHT_SIGMA_M * 100:.0f} cm "
        f"(positions), < {TIGHT_SIGMA_DEG:.0f} deg (orientations, joints)"
    )


def _shade_spans(ax, spans, label="tight"):
    """An axvspan per (start, end) span; the first carries `label`."""
    for k, (a, b) in enumerate(spans):
        ax.axvspan(a, b, label=label if k == 0 else None, gid="tight", **_TIGHT)


def gripper_changes(model):
    """True where the model has a gripper track whose mean crosses 0.5
    (the gripper closes or opens during the task)."""
    if model.gripper is None:
        return False
    closed = model.gripper.mean(model.gripper.times)[:, 0] >= 0.5
    return bool(closed.any() and not closed.all())


def _outside_legend(ax):
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)


def _sigma_panel(ax, profiles, unit, scale, threshold):
    """One log-scale panel: each profile's sigma over time (scaled into
    `unit`, a line in its colour), the threshold dashed, and where it is
    tight the area between its line and the threshold shaded in its
    colour (one PolyCollection per profile, gid "tight <name>"; fainter
    the more profiles share the panel, so that overlaps stay readable)."""
    for k, profile in enumerate(profiles):
        sigma = profile.sigma * scale
        colour = f"C{k % 10}"
        ax.plot(profile.times, sigma, color=colour, lw=1.5, label=profile.name)
        shade = ax.fill_between(
            profile.times,
            sigma,
            threshold,
            where=profile.tight,
            interpolate=True,
            color=colour,
            alpha=0.5 / len(profiles),
            lw=0,
        )
        shade.set_gid(f"tight {profile.name}")
    ax.axhline(
        threshold,
        color="k",
        ls="--",
        lw=0.8,
        label=f"tight below {threshold:g} {unit}",
    )
    ax.set_yscale("log")
    ax.yaxis.set_minor_locator(LogLocator(subs=(2.0, 3.0, 5.0)))
    plain = FuncFormatter(lambda value, _: f"{value:g}")
    ax.yaxis.set_major_formatter(plain)
    ax.yaxis.set_minor_formatter(plain)
    ax.set_ylabel(f"largest sigma [{unit}]")
    _outside_legend(ax)
    ax.grid(alpha=0.3, which="both")


def relations_figure(model, name):
    """The learned task's relations (Eq. 7-9), the paper's key idea.

    Panels, over model time: the largest per-axis sigma of every position
    relation (cm), and of every orientation track and the joint relation
    (deg), on log scales with each relation's tight spans shaded
    (`core.tightness`); then mean +- sigma of each position relation and
    of the joints with the same spans shaded; then the gripper command
    where it changes.

    Args:
        model: A `TaskModel`.
        name: What the figure is of (the scenario's or the model file's
            name), in its title.

    Returns:
        The matplotlib `Figure`.
    """
    profiles = sigma_profiles(model)
    positions = [p for p in profiles if p.kind == "position"]
    angles = [p for p in profiles if p.kind != "position"]
    names = list(model.relation_names)
    gripper = gripper_changes(model)
    rows = max(
        1,
        bool(positions)
        + bool(angles)
        + len(names)
        + (model.joints is not None)
        + gripper,
    )
    height = 2.5 * rows + 0.7
    fig, axes = plt.subplots(
        rows, 1, figsize=(10.5, height), sharex=True, squeeze=False
    )
    panels = iter(axes[:, 0])
    if positions:
        ax = next(panels)
        _sigma_panel(ax, positions, "cm", 100.0, TIGHT_SIGMA_M * 100)
        ax.set_title("sigma of the position relations (object - x_E)")
    if angles:
        ax = next(panels)
        _sigma_panel(ax, angles, "deg", np.degrees(1.0), TIGHT_SIGMA_DEG)
        shown = [
            what
            for what, kind in (
                ("the orientation tracks", "orientation"),
                ("the joints", "joints"),
            )
            if any(p.kind == kind for p in angles)
        ]
        ax.set_title("sigma of " + " and ".join(shown))
    for relation, profile in zip(names, positions, strict=True):
        ax = next(panels)
        track = model.relations[relation]
        t = track.times
        mean, sigma = track.mean(t), np.sqrt(track.variance(t))
        _shade_spans(ax, profile.spans)
        for k in range(mean.shape[1]):
            ax.plot(t, mean[:, k], color=f"C{k}", label=_AXES[k])
            ax.fill_between(
                t,
                mean[:, k] - sigma[:, k],
                mean[:, k] + sigma[:, k],
                color=f"C{k}",
                alpha=0.25,
            )
        ax.set_title(f"{relation} - x_E: mean ± sigma")
        ax.set_ylabel("[m]")
        _outside_legend(ax)
        ax.grid(alpha=0.3)
    if model.joints is not None:
        ax = next(panels)
        t = model.joints.times
        mean = model.joints.mean(t)
        sigma = np.sqrt(model.joints.variance(t))
        _shade_spans(ax, angles[-1].spans)
        for k in range(mean.shape[1]):
            ax.plot(t, mean[:, k], color=f"C{k % 10}", lw=1, label=f"q{k}")
            ax.fill_between(
                t,
                mean[:, k] - sigma[:, k],
                mean[:, k] + sigma[:, k],
                color=f"C{k % 10}",
                alpha=0.25,
            )
        ax.set_title("joints: mean ± sigma")
        ax.set_ylabel("[rad]")
        _outside_legend(ax)
        ax.grid(alpha=0.3)
    if gripper:
        ax = next(panels)
        t = model.gripper.times
        mean = model.gripper.mean(t)[:, 0]
        sigma = np.sqrt(model.gripper.variance(t)[:, 0])
        ax.plot(t, mean, color="k")
        ax.fill_between(t, mean - sigma, mean + sigma, color="k", alpha=0.2)
        ax.axhline(0.5, color="r", lw=0.8, ls="--", label="closes above 0.5")
        ax.set_title("gripper command: mean ± sigma")
        ax.set_ylabel("command")
        _outside_legend(ax)
        ax.grid(alpha=0.3)
    for ax in panels:  # a model with no relation at all
        ax.set_title("no relation learned")
        ax.set_axis_off()
    axes[-1, 0].set_xlabel("model time [s]")
    fig.suptitle(
        f"{name}: learned relations (Eq. 7-9)\nshaded where {_tight_rule()}",
        y=1.0 - 0.05 / height,
        va="top",
    )
    fig.tight_layout()
    # The two-line title's room, 0.5 in, and the first panel's title's
    # (constrained layout would do it but takes twice as long to draw).
    fig.subplots_adjust(top=1.0 - 0.8 / height)
    return fig


def plot_relations(model, path, *, name):
    """Writes `relations_figure(model, name)` to the PNG `path`."""
    _save(relations_figure(model, name), path)


def _obstacle_patches(config, plane):
    """The obstacle's outline in a plane of two world axes (0 x, 1 y,
    2 z), to scale: a rectangle for a box, a circle for a sphere."""
    centre = np.asarray(config.position, dtype=float)[list(plane)]
    size = np.asarray(config.size, dtype=float)
    if config.shape == "sphere":
        return Circle(tuple(centre), float(size[0]), **_OBSTACLE)
    edges = size[list(plane)]
    return Rectangle(tuple(centre - edges / 2), *map(float, edges), **_OBSTACLE)


def paths_figure(demos, log, name, obstacles=()):
    """The demonstrated and reproduced hand paths: top view (x-y), side
    view (y-z) and height over time.

    The hand's start is starred; an object that stays put in the
    reproduction is one square (one legend entry), one that moves has its
    start (circle) and end (cross); every obstacle is drawn to scale in
    both views.

    Args:
        demos: The demonstrations (`Demonstration`s).
        log: The reproduction (a `Demonstration`).
        name: The scenario's name, in the title.
        obstacles: The reproduction's obstacles (`ObstacleConfig`s: name,
            shape "box" or "sphere", size, position).

    Returns:
        The matplotlib `Figure`.
    """
    fig, (top, side, height) = plt.subplots(1, 3, figsize=(15, 5))
    views = ((top, (0, 1)), (side, (1, 2)))
    for i, demo in enumerate(demos):
        ee = demo.end_effector
        kw = {
            "color": "0.6",
            "lw": 1,
            "label": "demonstrations" if i == 0 else None,
        }
        for ax, (a, b) in views:
            ax.plot(ee[:, a], ee[:, b], **kw)
        height.plot(demo.time, ee[:, 2], **kw)
    ee = log.end_effector
    for ax, (a, b) in views:
        ax.plot(ee[:, a], ee[:, b], color="C3", lw=2, label="reproduction")
        ax.plot(ee[0, a], ee[0, b], "*", color="k", ms=13, label="hand start")
    height.plot(log.time, ee[:, 2], color="C3", lw=2, label="reproduction")
    height.plot(
        log.time[0], ee[0, 2], "*", color="k", ms=13, label="hand start"
    )
    for k, (obj, positions) in enumerate(log.objects.items()):
        colour = f"C{k % 10}"
        moved = np.linalg.norm(positions - positions[0], axis=1).max()
        for ax, (a, b) in views:
            if moved < _STATIC_M:
                ax.plot(*positions[0, [a, b]], "s", color=colour, label=obj)
                continue
            ax.plot(
                *positions[0, [a, b]], "o", color=colour, label=f"{obj} start"
            )
            ax.plot(
                *positions[-1, [a, b]],
                "x",
                color=colour,
                mew=2,
                label=f"{obj} end",
            )
    for k, config in enumerate(obstacles):
        for ax, plane in views:
            patch = _obstacle_patches(config, plane)
            patch.set_alpha(0.45)
            patch.set_gid(f"obstacle {config.name}")
            patch.set_label("obstacles (to scale)" if k == 0 else None)
            ax.add_patch(patch)
    for ax, title, (a, b) in (
        (top, "top view", (0, 1)),
        (side, "side view", (1, 2)),
    ):
        ax.set_title(f"{title} ({_AXES[a]}-{_AXES[b]})")
        ax.set_xlabel(f"{_AXES[a]} [m]")
        ax.set_ylabel(f"{_AXES[b]} [m]")
        ax.set_aspect("equal", adjustable="datalim")
    height.set_title("hand height over time")
    height.set_xlabel("time [s]")
    height.set_ylabel("end-effector z [m]")
    top.legend(fontsize=7, loc="best")
    for ax in (top, side, height):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{name}: demonstrated and reproduced hand paths")
    fig.tight_layout()
    return fig


def plot_reproduction(demos, log, path, *, name, obstacles=()):
    """Writes `paths_figure(demos, log, name, obstacles)` to the PNG
    `path`."""
    _save(paths_figure(demos, log, name, obstacles), path)


def plot_relation_with_obstacle(model, name, logs, path, *, scenario):
    """The paper's Fig. 7: one relation's mean +- sigma over time, with the
    relation as reproduced with and without the obstacle, and the
    relation's tight spans shaded (`core.tightness`).

    Args:
        model: The `TaskModel`.
        name: The relation (object name) to show.
        logs: mapping label -> reproduction log (a `Demonstration`).
        path: PNG file.
        scenario: The scenario's name, in the title.
    """
    track = model.relations[name]
    t = track.times
    mean, sigma = track.mean(t), np.sqrt(track.variance(t))
    (profile,) = [
        p
        for p in sigma_profiles(model)
        if p.kind == "position" and p.name == name
    ]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for k, ax in enumerate(axes):
        _shade_spans(ax, profile.spans)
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
        ax.set_title(f"{_AXES[k]} axis")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(
        f"{scenario}: relation '{name}', learned and reproduced (Fig. 7)\n"
        f"shaded where tight (every axis's sigma < {TIGHT_SIGMA_M * 100:.0f}"
        " cm)"
    )
    fig.tight_layout()
    _save(fig, path)


def plot_board(board, mask, u, v, contact, blocked, path_3d, path, *, name):
    """The board seen from the front: swept area, obstacle outline, and the
    sponge path (solid where in contact). Fig. 8 and 9. `name`, the
    scenario's, is in the title."""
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
        f"{name}: swept in contact: {mask[~blocked].mean():.0%} of the "
        f"board" + (" (obstacle in red)" if blocked.any() else "")
    )
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    _save(fig, path)


def plot_capture(estimated, truth, path, *, name):
    """Marker capture vs ground truth for one demonstration: the
    end-effector path (top view and height over time) and every joint
    angle over time, estimated (solid) and true (dashed). `name`, the
    scenario's, is in the title."""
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
    side.set_title("end-effector height over time")
    fig.suptitle(f"{name}: marker capture, estimated vs true")
    fig.tight_layout()
    _save(fig, path)


def figure_title(fig):
    """The figure's title: its suptitle, else its first panel's title."""
    return fig.get_suptitle() or (fig.axes[0].get_title() if fig.axes else "")


def _save(fig, path):
    """Writes the PNG atomically, its title also in the file's `Title`
    text chunk, and closes the figure."""
    metadata = {"Title": " ".join(figure_title(fig).split())}
    # `tight_layout` leaves a placeholder layout engine on the figure, for
    # which `savefig` draws the whole figure once more before drawing it:
    # the layout is done, so no engine (None: "none" keeps the placeholder).
    fig.set_layout_engine(None)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png", metadata=metadata)
    plt.close(fig)


def plot_convergence(counts, runs, profiles, phases, path, *, name):
    """The paper's Fig. 6: the task as demonstrations are added.

    Args:
        counts: Numbers of demonstrations, increasing.
        runs: Dicts with `count`, `success`, `placement_error_m` (one per
            measured reproduction).
        profiles: count -> relation name -> (len(phases),) RMS sigma, m.
        phases: (P,) model time / model duration.
        path: PNG file.
        name: The scenario's name, in the title.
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
    fig.suptitle(f"{name}: convergence over demonstrations (Fig. 6)")
    fig.tight_layout()
    _save(fig, path)


def plot_end_effector_traces(logs, path, *, name):
    """The paper's Fig. 10: end-effector position over time, one line per
    method (x, y, z in three panels). `name`, the scenario's, is in the
    title."""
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
    fig.suptitle(f"{name}: incremental and global reproduction (Fig. 10)")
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
    fig.suptitle(
        "synthetic trends: learned mean +- sigma against the truth "
        "(demonstrations still moving)"
    )
    fig.tight_layout()
    _save(fig, path)
