"""The numba-compiled functions: compiled once, when their module is
imported, and never against a stale copy of another module."""

import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest
from numba.core.registry import CPUDispatcher

import drake_imitation

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

ROOT = Path(__file__).resolve().parent.parent


def compiled_functions():
    """(module, name, dispatcher) of every compiled function defined in
    the package, wherever it is."""
    out = []
    for info in pkgutil.walk_packages(
        drake_imitation.__path__, "drake_imitation."
    ):
        module = importlib.import_module(info.name)
        for name, value in vars(module).items():
            if (
                isinstance(value, CPUDispatcher)
                and value.py_func.__module__ == module.__name__
            ):
                out.append((module, name, value))
    return out


def test_every_compiled_function_is_a_kernel():
    # numba checks a cached function against its own file only: a compiled
    # function that called another module's would keep running that
    # function's old code after an edit. So they all live in one module.
    found = compiled_functions()
    assert len(found) >= 9, [name for _, name, _ in found]
    assert {module.__name__ for module, _, _ in found} == {
        "drake_imitation.core.kernels"
    }


def test_nothing_is_compiled_or_imported_at_import():
    code = (
        "import sys, drake_imitation, drake_imitation.cli\n"
        "heavy = [m for m in ('numpy', 'scipy', 'numba', 'pydrake', 'cv2')\n"
        "         if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "from drake_imitation.core import kernels\n"
        "assert all(not f.signatures for f in (\n"
        "    kernels.incremental_step, kernels.cholesky_solve))\n"
        "drake_imitation.Demonstration, drake_imitation.load_scenario\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr


def test_a_run_compiles_nothing_more_than_warmup():
    # A short reproduction with the whole-body constraints acting from the
    # start (a ball on the hand), the cup held, and orientation tracks (the
    # world's and the cup's), in a fresh process: the run compiles nothing
    # that `kernels.warmup` did not, so no timed run pays for the
    # compiler; with `warmup_capture` (the marker tracker's) every
    # compiled function has one signature.
    code = """
import numpy as np
from numba.core.registry import CPUDispatcher
import drake_imitation.experiments.experiment
import drake_imitation.station.station
import drake_imitation.systems.obstacle_source
import drake_imitation.systems.plant_kinematics
from drake_imitation.experiments.experiment import run_reproduction
from drake_imitation.core.relations import (
    GaussianTrack, RotationTrack, TaskModel)
from drake_imitation.station.loading import load_scenario
from drake_imitation.station.models import make_arm_kinematics
import sys
mods = [m for n, m in sys.modules.items() if n.startswith("drake_imitation")]
def signatures():
    # (the private ones only compiled code calls: their code is built
    # into their callers', cached with them)
    return {f"{m.__name__}.{k}": len(v.signatures) for m in mods
            for k, v in vars(m).items() if isinstance(v, CPUDispatcher)
            and v.py_func.__module__ == m.__name__
            and not k.startswith("_")}
from drake_imitation.core import kernels
kernels.warmup()
before = signatures()
scenario = load_scenario("scenarios/pick_and_place_obstacle.yaml")
scenario.reproduction.joint_constraints = False
(ball,) = scenario.reproduction.obstacles
kinematics = make_arm_kinematics(scenario.imitator, "imitator")
ball.position = list(kinematics.position(
    np.array(scenario.imitator.initial_positions)))
times = [0.0, 1.0]
track = GaussianTrack(times, np.zeros((2, 3)), np.full((2, 3), 1e-3))
turn = RotationTrack(times, np.stack([np.eye(3)] * 2), np.full((2, 3), 1e-3))
model = TaskModel(duration=1.0, relations={"cup": track, "target": track},
                  orientations={"world": turn, "cup": turn})
run = run_reproduction(scenario, model, duration=0.1)
assert run["controller"].update_seconds(run["context"]), "never ran"
after = signatures()
assert after == before, (before, after)
kernels.warmup_capture()
after = signatures()
assert set(after.values()) == {1}, after
print(len(after), "compiled functions, one signature each")
"""
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "one signature each" in result.stdout
