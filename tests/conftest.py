"""Test-session set-up.

One BLAS thread per process: the tests run on 2 shared cores, and a
multithreaded BLAS oversubscribed there made a ProMP fit (baselines) take
minutes instead of half a second. Set before numpy is first imported.

Tiers (markers registered in pyproject.toml):

- `drake`: a test file that needs pydrake declares
  `pytestmark = pytest.mark.drake`. `pytest --without-pydrake -m "not
  drake and not slow"` makes pydrake unimportable and runs the rest: the
  core, which must work without Drake (`.ci/run` runs this tier first).
- `slow`: minutes of simulation each (full scenario runs against the
  metrics baseline, end-to-end tasks, the browser). `pytest` alone leaves
  them out (pyproject's addopts); `pytest -m slow` runs them.
"""

import copy
import os
import re
import sys
from pathlib import Path

import pytest

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# A file marked drake: `pytestmark = pytest.mark.drake` or a list of marks
# that starts with it.
DRAKE_MARK = re.compile(r"^pytestmark = \[?\s*pytest\.mark\.drake\b", re.M)


def pytest_addoption(parser):
    parser.addoption(
        "--without-pydrake",
        action="store_true",
        help="make pydrake unimportable and skip the files marked drake "
        "(the core tier)",
    )


def pytest_configure(config):
    if config.getoption("--without-pydrake"):
        sys.modules["pydrake"] = None  # every `import pydrake...` fails


def pytest_ignore_collect(collection_path, config):
    """Without pydrake, a drake file is not even imported."""
    path = Path(collection_path)
    if not config.getoption("--without-pydrake") or path.suffix != ".py":
        return None
    return True if DRAKE_MARK.search(path.read_text()) else None


@pytest.fixture(scope="session")
def shipped_scenario():
    """`load_scenario` of a scenario file, done once per session and
    copied to each caller: a load takes about a second (its arm checks
    parse the models), and the fast tier loads each shipped scenario in
    several files. Only for files nobody changes during the session."""
    from drake_imitation.station.loading import load_scenario

    loaded = {}

    def load(path):
        key = str(path)  # the source_path a fresh load would give
        if key not in loaded:
            loaded[key] = load_scenario(path)
        return copy.deepcopy(loaded[key])

    return load
