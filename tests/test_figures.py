"""The figures of a run, read through matplotlib's artists (not pixels).

Built from real data: two short demonstrations of `u_obstacle` recorded by
the simulated person, the model learned from them and a real incremental
reproduction among the U's three plates; and a model learned from two
short whiteboard demonstrations (a task without a grasp). The plant's
step is 5 ms here, for speed: the figures do not depend on it.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.patches import Circle, Rectangle
from PIL import Image

from drake_imitation.core.tightness import TIGHT_SIGMA_DEG, TIGHT_SIGMA_M
from drake_imitation.experiments import plots
from drake_imitation.experiments.experiment import (
    learn_from_scenario,
    run_reproduction,
    scenario_name,
)
from drake_imitation.experiments.recording import record_demonstrations
from drake_imitation.station.loading import load_scenario
from drake_imitation.station.scenario import ObstacleConfig

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def short(name):
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    scenario.demonstration.num_demonstrations = 2
    scenario.demonstration.duration = [4.0, 4.0]
    scenario.time_step = 0.005
    return scenario


@pytest.fixture(scope="module")
def u_data():
    scenario = short("u_obstacle")
    scenario.reproduction.mode = "incremental"  # no planning: faster
    demos = [d for d, _ in record_demonstrations(scenario)]
    model = learn_from_scenario(demos, scenario)
    log = run_reproduction(scenario, model)["log"]
    return scenario, demos, model, log


@pytest.fixture(scope="module")
def whiteboard_model():
    scenario = short("whiteboard")
    demos = [d for d, _ in record_demonstrations(scenario)]
    return learn_from_scenario(demos, scenario)


@pytest.fixture
def relations(u_data):
    _, _, model, _ = u_data
    fig = plots.relations_figure(model, "u_obstacle")
    yield model, fig
    plots.plt.close(fig)


@pytest.fixture
def paths(u_data):
    scenario, demos, _, log = u_data
    fig = plots.paths_figure(
        demos, log, "u_obstacle", scenario.reproduction.obstacles
    )
    yield scenario, log, fig
    plots.plt.close(fig)


def panel(fig, title):
    (ax,) = [ax for ax in fig.axes if ax.get_title().startswith(title)]
    return ax


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def largest_sigma(track, times):
    return np.sqrt(track.variance(times)).max(axis=1)


def covered(t, spans):
    """Which of the times `t` lie in one of the (start, end) spans; a span
    ends at the first time outside it."""
    inside = np.zeros(t.size, bool)
    for a, b in spans:
        inside |= (t >= a) & (t < b)
    return inside


def tight_spans(ax):
    """(start, end) of each axvspan marked tight on a panel."""
    spans = []
    for patch in ax.patches:
        if patch.get_gid() == "tight":
            x0 = patch.get_x()
            spans.append((x0, x0 + patch.get_width()))
    return sorted(spans)


# ------------------------------------------------------------ relations.png


def test_scenario_name_is_the_file_stem(u_data):
    assert scenario_name(u_data[0]) == "u_obstacle"
    text = (SCENARIOS / "u_obstacle.yaml").read_text()
    assert scenario_name(load_scenario(data=text)) == "scenario"


def test_relations_figure_titles_every_panel_and_names_the_scenario(
    relations,
):
    _, fig = relations
    assert fig.get_suptitle().startswith("u_obstacle: ")
    assert "1 cm" in fig.get_suptitle() and "10 deg" in fig.get_suptitle()
    assert all(ax.get_title() for ax in fig.axes)
    assert plots.figure_title(fig) == fig.get_suptitle()


def test_sigma_panels_are_log_scale_with_one_line_per_relation(relations):
    model, fig = relations
    position = panel(fig, "sigma of the position relations")
    angle = panel(fig, "sigma of the orientation tracks and the joints")
    lines = {}
    for ax, scale in ((position, 100.0), (angle, math.degrees(1.0))):
        assert ax.get_yscale() == "log"
        for line in ax.get_lines():
            if line.get_label().startswith("tight below"):
                continue
            assert line.get_label() not in lines
            lines[line.get_label()] = (line, scale)
    orientations = [
        "orientation in world" if f == "world" else f"orientation to {f}"
        for f in model.orientations
    ]
    assert sorted(model.orientations) == ["cup", "target", "world"]
    assert model.joints is not None
    assert sorted(lines) == sorted(
        [*model.relation_names, *orientations, "joints"]
    )
    tracks = {
        **model.relations,
        "joints": model.joints,
        **{
            label: model.orientations[f]
            for label, f in zip(orientations, model.orientations, strict=True)
        },
    }
    for label, (line, scale) in lines.items():
        track = tracks[label]
        np.testing.assert_allclose(line.get_xdata(), track.times)
        np.testing.assert_allclose(
            line.get_ydata(), largest_sigma(track, track.times) * scale
        )
    # The thresholds are drawn: 1 cm and 10 deg.
    for ax, value in ((position, 1.0), (angle, TIGHT_SIGMA_DEG)):
        (threshold,) = [
            ln for ln in ax.get_lines() if ln.get_label().startswith("tight")
        ]
        assert np.all(np.asarray(threshold.get_ydata()) == value)


def test_tight_spans_are_shaded_where_every_axis_is_below_the_threshold(
    relations,
):
    model, fig = relations
    position = panel(fig, "sigma of the position relations")
    contrast = 0
    for name in model.relation_names:
        track = model.relations[name]
        t, sigma = track.times, largest_sigma(track, track.times)
        spans = tight_spans(panel(fig, f"{name} - x_E: mean"))
        inside = covered(t, spans)
        # The spans are exactly the samples with every axis below 1 cm
        # (the last sample ends a span either way).
        np.testing.assert_array_equal(inside[:-1], (sigma < TIGHT_SIGMA_M)[:-1])
        # The same spans are shaded on the sigma panel, between the line
        # and the threshold.
        (shade,) = [
            c for c in position.collections if c.get_gid() == f"tight {name}"
        ]
        assert isinstance(shade, PolyCollection)
        polygons = shade.get_paths()
        assert len(polygons) == len(spans)
        for path, (a, b) in zip(
            sorted(polygons, key=lambda p: p.vertices[:, 0].min()),
            spans,
            strict=True,
        ):
            x, y = path.vertices[:, 0], path.vertices[:, 1]
            assert a - 0.2 <= x.min() and x.max() <= b + 0.01
            assert y.max() <= TIGHT_SIGMA_M * 100 + 1e-9
        contrast += bool(spans) and not inside.all()
    # The key idea: a relation tight in parts of the task and not in others.
    assert contrast >= 1
    # The joint relation's spans are marked on its mean +- sigma panel.
    t = model.joints.times
    joints = tight_spans(panel(fig, "joints: mean"))
    tight = largest_sigma(model.joints, t) < math.radians(TIGHT_SIGMA_DEG)
    assert joints
    np.testing.assert_array_equal(covered(t, joints)[:-1], tight[:-1])


def test_gripper_panel_only_where_the_gripper_opens_or_closes(
    relations, whiteboard_model
):
    model, fig = relations
    assert plots.gripper_changes(model)
    assert panel(fig, "gripper command")
    assert not plots.gripper_changes(whiteboard_model)
    board = plots.relations_figure(whiteboard_model, "whiteboard")
    try:
        titles = [ax.get_title() for ax in board.axes]
        assert not any("gripper" in t for t in titles)
        assert board.get_suptitle().startswith("whiteboard: ")
        position = panel(board, "sigma of the position relations")
        assert sorted(
            ln.get_label()
            for ln in position.get_lines()
            if not ln.get_label().startswith("tight")
        ) == sorted(whiteboard_model.relation_names)
        assert "joints" in [
            ln.get_label()
            for ln in panel(board, "sigma of the orientation").get_lines()
        ]
    finally:
        plots.plt.close(board)


# ---------------------------------------------------------------- paths.png


def test_paths_figure_titles_every_panel_and_marks_the_start(paths):
    _, log, fig = paths
    assert fig.get_suptitle().startswith("u_obstacle: ")
    top = panel(fig, "top view")
    side = panel(fig, "side view")
    height = panel(fig, "hand height")
    assert len(fig.axes) == 3
    for ax, (a, b) in ((top, (0, 1)), (side, (1, 2))):
        (start,) = [
            ln for ln in ax.get_lines() if ln.get_label() == "hand start"
        ]
        np.testing.assert_allclose(
            np.ravel(start.get_xydata()), log.end_effector[0, [a, b]]
        )
    (start,) = [
        ln for ln in height.get_lines() if ln.get_label() == "hand start"
    ]
    np.testing.assert_allclose(
        np.ravel(start.get_xydata()), [log.time[0], log.end_effector[0, 2]]
    )


def test_paths_legend_has_one_entry_per_static_object(paths):
    _, log, fig = paths
    cup, target = log.objects["cup"], log.objects["target"]
    # The cup was carried, the target pad is welded.
    assert np.linalg.norm(cup - cup[0], axis=1).max() > 0.05
    assert np.linalg.norm(target - target[0], axis=1).max() < 1e-6
    texts = legend_texts(panel(fig, "top view"))
    assert [t for t in texts if "target" in t] == ["target"]
    assert [t for t in texts if "cup" in t] == ["cup start", "cup end"]
    assert texts.count("hand start") == 1
    assert texts.count("obstacles (to scale)") == 1
    assert len(texts) == len(set(texts))


def test_every_obstacle_of_the_u_is_drawn_to_scale(paths):
    scenario, _, fig = paths
    obstacles = scenario.reproduction.obstacles
    assert [o.name for o in obstacles] == ["u_back", "u_top", "u_bottom"]
    for title, plane in (("top view", [0, 1]), ("side view", [1, 2])):
        ax = panel(fig, title)
        drawn = {
            p.get_gid(): p
            for p in ax.patches
            if (p.get_gid() or "").startswith("obstacle ")
        }
        assert sorted(drawn) == sorted(f"obstacle {o.name}" for o in obstacles)
        for config in obstacles:
            patch = drawn[f"obstacle {config.name}"]
            assert isinstance(patch, Rectangle)
            size = np.asarray(config.size)[plane]
            corner = np.asarray(config.position)[plane] - size / 2
            np.testing.assert_allclose(patch.get_xy(), corner, atol=1e-12)
            np.testing.assert_allclose(
                [patch.get_width(), patch.get_height()], size, atol=1e-12
            )
        # The view holds them: nothing is clipped away.
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        for patch in drawn.values():
            assert (
                x0 <= patch.get_x() and patch.get_x() + patch.get_width() <= x1
            )
            assert (
                y0 <= patch.get_y() and patch.get_y() + patch.get_height() <= y1
            )


def test_a_sphere_obstacle_is_a_circle_of_its_radius(u_data):
    _, demos, _, log = u_data
    ball = ObstacleConfig(
        name="ball", shape="sphere", size=[0.06], position=[0.33, 0.02, 0.815]
    )
    fig = plots.paths_figure(demos, log, "u_obstacle", [ball])
    try:
        for title, plane in (("top view", [0, 1]), ("side view", [1, 2])):
            (circle,) = [
                p
                for p in panel(fig, title).patches
                if p.get_gid() == "obstacle ball"
            ]
            assert isinstance(circle, Circle)
            assert circle.get_radius() == pytest.approx(0.06)
            np.testing.assert_allclose(
                circle.get_center(), np.asarray(ball.position)[plane]
            )
    finally:
        plots.plt.close(fig)


# --------------------------------------------------------- written PNGs


def test_written_pngs_carry_their_title(u_data, tmp_path):
    scenario, demos, model, log = u_data
    name = scenario_name(scenario)
    plots.plot_relations(model, tmp_path / "relations.png", name=name)
    plots.plot_reproduction(
        demos,
        log,
        tmp_path / "paths.png",
        name=name,
        obstacles=scenario.reproduction.obstacles,
    )
    for png in ("relations.png", "paths.png"):
        title = Image.open(tmp_path / png).text["Title"]
        assert title.startswith("u_obstacle: "), (png, title)


def test_inspect_plot_names_the_model_file(u_data, tmp_path):
    from drake_imitation.cli import main

    model_file = tmp_path / "my_model.npz"
    u_data[2].save(model_file)
    png = tmp_path / "relations.png"
    assert main(["inspect", str(model_file), "--plot", str(png)]) == 0
    assert Image.open(png).text["Title"].startswith("my_model.npz: ")


def test_inspect_prints_the_joint_relations_tight_spans(u_data):
    from drake_imitation.cli import describe

    model = u_data[2]
    (line,) = [
        ln for ln in describe(model).splitlines() if ln.startswith("joints")
    ]
    assert f"tight (every joint < {TIGHT_SIGMA_DEG:.0f} deg): " in line
    t = model.joints.times
    tight = largest_sigma(model.joints, t) < math.radians(TIGHT_SIGMA_DEG)
    assert line.endswith("never") == (not tight.any())
