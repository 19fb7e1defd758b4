"""Where a run came from: the code, Drake, the scenario and the seed, as
`metrics.json`'s `provenance` and the run's page show them.

Nothing here fails a run: what cannot be found (no git checkout, no
installed package metadata, a scenario given as text) is None.
"""

import dataclasses
import hashlib
import os
import re
import subprocess
from importlib import metadata
from pathlib import Path

# The package's folder; its parent is the checkout when run from one.
PACKAGE_DIR = Path(__file__).resolve().parents[1]
# Fields of a scenario's YAML that hold a model file's path.
_PATH_LINE = re.compile(
    r"^(\s*(?:- )?(?:file|srdf|corner_file): )(/.*)$", re.MULTILINE
)


def provenance(scenario, task_model=None):
    """The run's provenance.

    Args:
        scenario: The `Scenario` as it runs (overrides and seeds applied).
        task_model: The task model file a reproduction read, or None.

    Returns:
        dict: `drake_imitation_version`, `git_commit` and `git_dirty` (None
        outside a git checkout of the package), `drake_version`,
        `scenario_file`, `scenario_sha256` (of the file's bytes; None for a
        scenario given as text), `resolved_scenario_sha256` (of the
        scenario as run, see `resolved_scenario_sha256`), `seed`
        (`demonstration.seed`), `capture_seed` (`capture.camera.seed`, for
        marker capture only), and for a reproduction `task_model_file` and
        `task_model_sha256`.
    """
    out = {
        **code_provenance(),
        "scenario_file": scenario.source_path or None,
        "scenario_sha256": file_sha256(scenario.source_path),
        "resolved_scenario_sha256": resolved_scenario_sha256(scenario),
        "seed": scenario.demonstration.seed,
    }
    if scenario.demonstration.capture == "markers":
        out["capture_seed"] = scenario.capture.camera.seed
    if task_model is not None:
        out["task_model_file"] = str(task_model)
        out["task_model_sha256"] = file_sha256(task_model)
    return out


def code_provenance():
    """`drake_imitation_version`, `git_commit`, `git_dirty` and
    `drake_version` (see `provenance`)."""
    commit, dirty = git_state()
    return {
        "drake_imitation_version": _version("drake-imitation"),
        "git_commit": commit,
        "git_dirty": dirty,
        "drake_version": _version("drake"),
    }


def _version(distribution):
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def git_state(folder=PACKAGE_DIR):
    """(commit, dirty) of the git checkout the package was imported from,
    or (None, None) when it is not one (an installed wheel) or git is
    missing. `dirty`: tracked files differ from the commit."""

    def git(*args):
        return subprocess.run(
            ["git", "-C", str(folder), *args],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()

    try:
        top = Path(git("rev-parse", "--show-toplevel")).resolve()
        if top != folder.parent:  # a repository around an installed copy
            return None, None
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return None, None
    return commit, dirty


def file_sha256(path):
    """sha256 (hex) of a file's bytes, or None if it cannot be read."""
    if not path:
        return None
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def resolved_scenario_sha256(scenario):
    """sha256 of the scenario as it runs: Drake's YAML of every field, its
    defaults, sweep overrides and seeds included, with `source_path` left
    out and model paths made portable (so two checkouts agree): a file of
    this package's checkout or install as `<drake_imitation>/models/...`,
    any other relative to the scenario file's folder. Equal hashes: the
    same settings."""
    from pydrake.common.yaml import yaml_dump_typed

    base = (
        Path(scenario.source_path).resolve().parent
        if scenario.source_path and Path(scenario.source_path).is_file()
        else Path.cwd()
    )
    text = yaml_dump_typed(dataclasses.replace(scenario, source_path=""))
    text = _PATH_LINE.sub(
        lambda m: m.group(1) + _portable(m.group(2), base), text
    )
    return hashlib.sha256(text.encode()).hexdigest()


def _portable(path, base):
    root = PACKAGE_DIR.parent
    if Path(path).is_relative_to(root):
        return f"<drake_imitation>/{Path(path).relative_to(root)}"
    return os.path.relpath(path, base)
