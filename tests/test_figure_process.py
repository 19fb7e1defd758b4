"""The figure process (`experiments.figure_process`): figures drawn in a
real child interpreter are the figures drawn here, byte for byte; its
errors reach the parent as theirs; a dead child or an argument that cannot
be pickled falls back to drawing here; and a failing run waits for its
figures before it leaves its folder."""

import os
import pickle
import signal

import pytest
from matplotlib.figure import Figure

from drake_imitation.core.learning import learn_task
from drake_imitation.experiments import figure_process, plots
from drake_imitation.experiments.figure_process import INLINE, run_figures
from tests.synthetic_demos import synthetic_demo


@pytest.fixture(scope="module")
def model():
    return learn_task([synthetic_demo(seed) for seed in range(3)])


def test_a_task_model_pickles_and_loads_equal(model):
    loaded = pickle.loads(pickle.dumps(model))
    assert loaded.relation_names == model.relation_names
    assert loaded.duration == model.duration
    for name, track in model.relations.items():
        assert (loaded.relations[name].means == track.means).all()
        assert (loaded.relations[name].variances == track.variances).all()
    assert (loaded.gripper.means == model.gripper.means).all()


def test_the_child_draws_the_figure_this_process_draws(
    model, tmp_path, monkeypatch
):
    INLINE.draw(plots.plot_relations, model, tmp_path / "here.png", name="x")

    def refused(*args, **kwargs):
        raise AssertionError("drawn in the parent")

    monkeypatch.setattr(Figure, "savefig", refused)  # here, not the child's
    with run_figures() as figures:
        assert figures._child is not None  # a real child (2 cores here)
        figures.draw(
            plots.plot_relations, model, tmp_path / "child.png", name="x"
        )
    assert figure_process._CHILD[0].alive()  # kept for the next run
    here = (tmp_path / "here.png").read_bytes()
    assert (tmp_path / "child.png").read_bytes() == here


def test_a_figure_that_fails_in_the_child_raises_its_error_here(
    model, tmp_path
):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(OSError, match="file") as caught:
        with run_figures() as figures:
            figures.draw(
                plots.plot_relations, model, blocker / "r.png", name="x"
            )
    assert "drawn in the figure process" in "\n".join(
        getattr(caught.value, "__notes__", [])
    )
    # The child survives a figure's error.
    with run_figures() as figures:
        figures.draw(plots.plot_relations, model, tmp_path / "r.png", name="x")
    assert (tmp_path / "r.png").stat().st_size > 0


def test_a_dead_childs_figures_are_drawn_here(model, tmp_path):
    with run_figures() as figures:
        child = figures._child
        child.process.send_signal(signal.SIGKILL)
        child.process.wait()
        figures.draw(plots.plot_relations, model, tmp_path / "r.png", name="x")
    assert (tmp_path / "r.png").stat().st_size > 0
    with run_figures() as figures:  # the next run has a new child
        assert figures._child is not child and figures._child.alive()


def _write_pid(path):
    path.write_text(str(os.getpid()))


def test_a_function_the_child_cannot_have_is_drawn_here(tmp_path):
    def local(path):  # functions pickle by name: a local one cannot
        _write_pid(path)

    with run_figures() as figures:
        figures.draw(local, tmp_path / "local.txt")
        # This test module is not importable in the child (pytest put
        # its folder on this process's path only): it replies so.
        figures.draw(_write_pid, tmp_path / "module.txt")
    assert (tmp_path / "local.txt").read_text() == str(os.getpid())
    assert (tmp_path / "module.txt").read_text() == str(os.getpid())


def test_a_failing_run_waits_for_its_figures(model, tmp_path):
    path = tmp_path / "r.png"
    with pytest.raises(RuntimeError, match="the run failed"):
        with run_figures() as figures:
            figures.draw(plots.plot_relations, model, path, name="x")
            raise RuntimeError("the run failed")
    # Written before the block's error left it: nothing writes after.
    assert path.stat().st_size > 0
    assert not list(tmp_path.glob(".r.*"))  # no temporary file left
