"""The house rules: ruff, the import-linter layers contract, and a core
that works without Drake.

The configuration of both tools is in pyproject.toml: ruff's lint rules
and format style, and import-linter's contracts (each layer imports only
the layers below it, function-level imports included; the core imports no
pydrake).
"""

import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ["drake_imitation", "tests", "tools"]


def tool(name):
    path = shutil.which(name) or str(Path(sys.executable).parent / name)
    if not Path(path).exists():
        pytest.fail(f"{name} is not installed: pip install -e '.[test]'")
    return path


def run(*args):
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True)


def test_ruff_check_passes():
    result = run(tool("ruff"), "check", *SOURCES)
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_format_is_the_one_style():
    result = run(tool("ruff"), "format", "--check", *SOURCES)
    assert result.returncode == 0, result.stdout + result.stderr


def test_import_linter_contracts_are_kept():
    result = run(tool("lint-imports"))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "BROKEN" not in result.stdout and result.stdout.count("KEPT") >= 2


def test_every_core_module_imports_without_pydrake():
    """Imported in a process where pydrake cannot be imported at all."""
    import drake_imitation.core as core

    names = [
        m.name
        for m in pkgutil.walk_packages(core.__path__, "drake_imitation.core.")
    ]
    assert len(names) > 20
    code = (
        "import sys\n"
        "sys.modules['pydrake'] = None  # any import of it fails\n"
        "import importlib, drake_imitation as d\n"
        f"for name in {names!r}:\n"
        "    importlib.import_module(name)\n"
        "d.Demonstration, d.learn_task, d.reproduce, d.detect_markers\n"
    )
    result = run(sys.executable, "-c", code)
    assert result.returncode == 0, result.stderr
