"""The code passes ruff (the configuration is in pyproject.toml)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_ruff_passes():
    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    if not Path(ruff).exists():
        pytest.fail("ruff is not installed: pip install -e '.[test]'")
    result = subprocess.run(
        [ruff, "check", "drake_imitation", "tests", "tools"],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_core_imports_no_pydrake():
    """The core math is usable without Drake (the house rule)."""
    code = (
        "import sys, drake_imitation as d\n"
        "import drake_imitation.fusion, drake_imitation.reproduction\n"
        "import drake_imitation.relations, drake_imitation.alignment\n"
        "import drake_imitation.inverse_kinematics\n"
        "import drake_imitation.human_motion, drake_imitation.obstacles\n"
        "import drake_imitation.markers, drake_imitation.marker_compounds\n"
        "import drake_imitation.kalman, drake_imitation.arm_model\n"
        "import drake_imitation.astar, drake_imitation.global_reproduction\n"
        "import drake_imitation.baselines\n"
        "from drake_imitation import detect_markers, MarkerDetection\n"
        "assert 'pydrake' not in sys.modules, 'pydrake was imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
