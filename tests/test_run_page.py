"""One page per run: `index.html` of `simulate` and `reproduce`, the
`report` command that rewrites it, the provenance in `metrics.json`, and
the experiments' `report.html`.

One short real `simulate` (one 4 s demonstration; its reproduction misses
the grasp, so the page shows failed and passed criteria) and one
`reproduce` of its model feed the checks.
"""

import argparse
import base64
import hashlib
import json
import re
import shutil
import subprocess
import time
from html.parser import HTMLParser
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from chromium import chromium, page_errors
from cli_contract import edit, error_line, listing, run_main

from drake_imitation.cli import make_parser
from drake_imitation.core.io.atomic_files import MARKER
from drake_imitation.core.relations import TaskModel
from drake_imitation.experiments.model_summary import describe

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
PROVENANCE_KEYS = {
    "drake_imitation_version",
    "git_commit",
    "git_dirty",
    "drake_version",
    "scenario_file",
    "scenario_sha256",
    "resolved_scenario_sha256",
    "seed",
}


class Page(HTMLParser):
    """What a page holds: its tags, each table's rows (by its id: lists of
    (class, text) cells), images, iframes' srcdoc and <pre> texts."""

    def __init__(self, text):
        super().__init__()
        self.tags, self.tables, self.images, self.frames = [], {}, [], []
        self.pres, self._cell, self._pre = [], None, None
        self.text = ""  # every text node, joined
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs))
        if tag == "table":
            self.rows = self.tables.setdefault(attrs.get("id"), [])
        elif tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = [attrs.get("class") or "", ""]
        elif tag == "img":
            self.images.append(attrs)
        elif tag == "iframe":
            self.frames.append(attrs.get("srcdoc"))
        elif tag == "pre":
            self._pre = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append(tuple(self._cell))
            self._cell = None
        elif tag == "pre":
            self.pres.append(self._pre)
            self._pre = None

    def handle_data(self, data):
        self.text += data
        if self._cell is not None:
            self._cell[1] += data
        if self._pre is not None:
            self._pre += data

    def row(self, table, first):
        """The cells of the row of `table` whose first cell is `first`."""
        (found,) = [r for r in self.tables[table] if r[0][1] == first]
        return found


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("page")
    scenario = folder / "short.yaml"
    scenario.write_text(
        edit(
            (SCENARIOS / "pick_and_place.yaml").read_text(),
            ("num_demonstrations: 4", "num_demonstrations: 1"),
            ("duration: [5.5, 7.5]", "duration: [4.0, 4.0]"),
        )
    )
    out = folder / "out"
    from drake_imitation.cli import main

    rc = main(["simulate", str(scenario), "--out", str(out)])
    return scenario, out, rc


@pytest.fixture(scope="module")
def reproduced(short_run, tmp_path_factory):
    scenario, out, _ = short_run
    again = tmp_path_factory.mktemp("reproduce") / "out"
    from drake_imitation.cli import main

    model = out / "task_model.npz"
    rc = main(
        [
            "reproduce",
            str(scenario),
            "--model",
            str(model),
            "--out",
            str(again),
            "--no-page",
        ]
    )
    return again, rc


def metrics_of(out):
    return json.loads((out / "metrics.json").read_text())


@pytest.mark.slow
def test_simulate_writes_a_page_with_the_success_rule(short_run):
    _, out, rc = short_run
    metrics = metrics_of(out)
    assert rc == (0 if metrics["success"] else 1)
    page = Page((out / "index.html").read_text())
    criteria = metrics["success_criteria"]
    assert [c["metric"] for c in criteria] == [
        "grasps",
        "drops",
        "released",
        "placement_error_m",
        "placement_height_error_m",
        "tilt_deg",
    ]
    # The rule is the one `success` was judged by.
    assert all(c["passed"] for c in criteria) == metrics["success"]
    assert not metrics["success"], "the short run was expected to fail"
    for c in criteria:
        cells = page.row("success-criteria", c["metric"])
        verdict = "pass" if c["passed"] else "fail"
        assert cells[3] == (verdict, verdict), cells
        assert c["rule"] in cells[2][1]
    placement = page.row("success-criteria", "placement_error_m")
    assert placement[2][1] == "<= 0.02"  # the scenario's tolerance
    assert {c["passed"] for c in criteria} == {True, False}
    # The metrics table: every metric but those of their own sections.
    shown = [r[0][1] for r in page.tables["metrics"][1:]]
    assert shown == [
        k
        for k in metrics
        if k
        not in (
            "provenance",
            "success_criteria",
            "failure_reason",
            "failure_details",
        )
    ]
    value = f"{metrics['placement_error_m']:.4g}"
    assert page.row("metrics", "placement_error_m")[1][1] == value
    assert page.row("metrics", "num_demonstrations")[1][1] == "1"
    assert metrics["failure_reason"] in page.text
    for detail in metrics["failure_details"]:
        assert detail in page.text


@pytest.mark.slow
def test_page_embeds_every_figure_the_replay_and_the_relations(short_run):
    _, out, _ = short_run
    page = Page((out / "index.html").read_text())
    pngs = sorted(out.glob("*.png"))
    assert {p.name for p in pngs} >= {"relations.png", "paths.png"}
    assert [i["alt"] for i in page.images] == [p.name for p in pngs]
    for image, png in zip(page.images, pngs, strict=True):
        prefix = "data:image/png;base64,"
        assert image["src"].startswith(prefix)
        assert base64.b64decode(image["src"][len(prefix) :]) == png.read_bytes()
    (replay,) = page.frames
    assert replay == (out / "replay.html").read_text()
    summary = describe(TaskModel.load(out / "task_model.npz"))
    assert summary in page.pres
    assert "relation cup - x_E: sigma" in summary


@pytest.mark.slow
def test_page_needs_no_other_file_and_no_network(short_run):
    _, out, _ = short_run
    text = (out / "index.html").read_text()
    page = Page(text)
    # The outer page: no script, stylesheet link or fetched resource (the
    # replay's own scripts are inline, in the srcdoc).
    names = {tag for tag, _ in page.tags}
    assert not names & {"script", "link", "object", "embed"}, names
    for tag, attrs in page.tags:
        for key in ("src", "href"):
            if key in attrs:
                assert attrs[key].startswith("data:"), (tag, attrs[key][:80])
    # Moved alone, it is the same page.
    alone = out.parent / "alone.html"
    shutil.copyfile(out / "index.html", alone)
    assert Page(alone.read_text()).frames == page.frames


@pytest.mark.slow
def test_page_opens_in_a_browser_with_the_replay_drawn(short_run):
    """Headless Chromium shows the page; the replay, embedded in it, draws
    Meshcat's scene (its grey background and the coloured arm, table and
    cup) and no script raises."""
    import io

    from PIL import Image
    from selenium.webdriver.common.by import By

    _, out, _ = short_run
    with chromium(1280, 900) as driver:
        driver.get((out / "index.html").as_uri())
        frame = driver.find_element(By.TAG_NAME, "iframe")
        driver.execute_script("arguments[0].scrollIntoView()", frame)
        driver.switch_to.frame(frame)
        deadline = time.monotonic() + 120
        while not driver.execute_script(
            "return typeof viewer !== 'undefined' && "
            "viewer.animator.actions.length > 0"
        ):
            assert time.monotonic() < deadline, "the replay never loaded"
            time.sleep(0.2)
        driver.execute_async_script(
            "const done = arguments[0]; viewer.set_dirty();"
            "requestAnimationFrame(() => requestAnimationFrame(done));"
        )
        errors = page_errors(driver)
        driver.switch_to.default_content()
        errors += page_errors(driver)
        png = frame.screenshot_as_png
    assert not errors, errors
    replay = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")) / 255.0
    assert (replay < 0.96).any(axis=2).mean() > 0.5  # the scene's background
    spread = replay.max(axis=2) - replay.min(axis=2)
    assert (spread > 0.25).mean() > 0.002  # coloured bodies drawn


@pytest.mark.slow
def test_metrics_json_and_page_carry_the_provenance(short_run):
    scenario, out, _ = short_run
    provenance = metrics_of(out)["provenance"]
    assert set(provenance) == PROVENANCE_KEYS
    assert provenance["drake_version"] == metadata.version("drake")
    assert provenance["drake_imitation_version"] == metadata.version(
        "drake-imitation"
    )
    expected = hashlib.sha256(scenario.read_bytes()).hexdigest()
    assert provenance["scenario_sha256"] == expected
    assert re.fullmatch(r"[0-9a-f]{64}", provenance["resolved_scenario_sha256"])
    assert provenance["seed"] == 1  # pick_and_place's demonstration.seed
    head = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "HEAD"],
        capture_output=True,
        text=True,
    )
    from drake_imitation.experiments.provenance import PACKAGE_DIR

    if head.returncode == 0 and PACKAGE_DIR.parent == ROOT:  # this checkout
        assert provenance["git_commit"] == head.stdout.strip()
        assert isinstance(provenance["git_dirty"], bool)
    else:
        assert provenance["git_commit"] is None
    page = Page((out / "index.html").read_text())
    for key, value in provenance.items():
        if value is None or isinstance(value, bool):
            value = json.dumps(value)  # null, true, false
        assert page.row("provenance", key)[1][1] == str(value), key


def test_resolved_hash_follows_the_settings_not_the_checkout():
    from drake_imitation.experiments.provenance import resolved_scenario_sha256
    from drake_imitation.station.loading import load_scenario

    path = SCENARIOS / "pick_and_place.yaml"
    a, b = load_scenario(path), load_scenario(path)
    assert resolved_scenario_sha256(a) == resolved_scenario_sha256(b)
    b.source_path = "elsewhere/pick_and_place.yaml"
    assert resolved_scenario_sha256(a) == resolved_scenario_sha256(b)
    b.demonstration.seed += 1
    assert resolved_scenario_sha256(a) != resolved_scenario_sha256(b)
    c = load_scenario(path, overrides=[("learning.bandwidth", 0.3)])
    assert resolved_scenario_sha256(a) != resolved_scenario_sha256(c)


@pytest.mark.slow
def test_report_rewrites_the_same_page(short_run, tmp_path, capsys):
    _, out, _ = short_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    (copy / "index.html").unlink()
    rc, stdout, err = run_main(capsys, ["report", copy])
    assert rc == 0, err
    assert stdout == f"page: {copy / 'index.html'}\n"
    assert (copy / "index.html").read_text() == (out / "index.html").read_text()
    assert not [p for p in copy.iterdir() if p.name.startswith(".index")]


@pytest.mark.slow
def test_reproduce_no_page_then_report_finds_its_model(
    short_run, reproduced, capsys
):
    """`reproduce --no-page` writes no index.html (`test_cli` checks the
    default); `report` writes it, the relations summary from the model
    file the provenance names."""
    _, out, _ = short_run
    again, rc = reproduced
    metrics = metrics_of(again)
    assert rc == (0 if metrics["success"] else 1)
    assert not (again / "index.html").exists()
    provenance = metrics["provenance"]
    assert set(provenance) == PROVENANCE_KEYS | {
        "task_model_file",
        "task_model_sha256",
    }
    model = out / "task_model.npz"
    assert (
        provenance["task_model_sha256"]
        == hashlib.sha256(model.read_bytes()).hexdigest()
    )
    rc, _, err = run_main(capsys, ["report", again])
    assert rc == 0, err
    page = Page((again / "index.html").read_text())
    assert describe(TaskModel.load(model)) in page.pres
    assert page.row("provenance", "task_model_file")[1][1] == str(model)


@pytest.mark.parametrize(
    "kind", ["not ours", "no outputs", "missing", "file", "link"]
)
def test_report_refuses_a_folder_it_did_not_write(kind, tmp_path, capsys):
    folder = tmp_path / "out"
    if kind == "not ours":
        folder.mkdir()
        (folder / "metrics.json").write_text("{}\n")
    elif kind == "no outputs":
        folder.mkdir()
        (folder / MARKER).write_text("{}\n")
    elif kind == "file":
        folder.write_text("a file\n")
    elif kind == "link":  # to a folder of ours: a link is never followed
        (tmp_path / "real").mkdir()
        (tmp_path / "real" / MARKER).write_text("{}\n")
        (tmp_path / "real" / "metrics.json").write_text("{}\n")
        folder.symlink_to(tmp_path / "real")
    before = listing(tmp_path)
    rc, stdout, err = run_main(capsys, ["report", folder])
    message = error_line(rc, err, "report")
    assert str(folder) in message
    assert stdout == ""
    assert listing(tmp_path) == before
    expected = {
        "not ours": f"not written by drake-imitation (it has no {MARKER})",
        "no outputs": "holds neither metrics.json",
        "missing": "does not exist",
        "file": "is not a folder",
        "link": "is a symbolic link",
    }[kind]
    assert expected in message


def test_success_criteria_name_the_failed_part():
    from drake_imitation.experiments.metrics import success_criteria
    from drake_imitation.station.loading import load_scenario

    def failed(scenario, metrics):
        return [
            c["metric"]
            for c in success_criteria(scenario, metrics)
            if not c["passed"]
        ]

    pick = load_scenario(SCENARIOS / "pick_and_place_obstacle.yaml")
    good = {
        "grasps": 1,
        "drops": 0,
        "released": True,
        "placement_error_m": 0.005,
        "placement_height_error_m": 0.002,
        "tilt_deg": 3.0,
        "min_clearance_m": 0.01,
    }
    assert failed(pick, good) == []
    for key, bad in (
        ("grasps", 0),
        ("drops", 1),
        ("released", False),
        ("placement_error_m", pick.success.placement_tolerance + 1e-6),
        ("placement_height_error_m", 0.011),
        ("tilt_deg", float("nan")),
        ("min_clearance_m", 0.0),
    ):
        assert failed(pick, {**good, key: bad}) == [key]
    # A global run without a plan: that is its one failed criterion.
    no_plan = {"success": False, "planning_failure": "no plan in 0.5 s"}
    assert failed(pick, no_plan) == ["planning_failure"]
    board = load_scenario(SCENARIOS / "whiteboard_obstacle.yaml")
    wiped = {
        "coverage": 0.95,
        "obstacle_area_contact_fraction": 0.0,
        "min_clearance_m": 0.02,
    }
    assert failed(board, wiped) == []
    assert failed(board, {**wiped, "coverage": 0.5}) == ["coverage"]
    assert failed(board, {**wiped, "obstacle_area_contact_fraction": 0.01}) == [
        "obstacle_area_contact_fraction"
    ]


def test_every_flag_of_every_command_has_help():
    missing = []

    def walk(parser, name):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                helps = {a.dest: a.help for a in action._choices_actions}
                for command, sub in action.choices.items():
                    if not helps.get(command):
                        missing.append(command)
                    walk(sub, command)
            elif not action.help or action.help == argparse.SUPPRESS:
                missing.append(f"{name} {action.option_strings or action.dest}")

    walk(make_parser(), "drake-imitation")
    assert missing == []


def test_experiments_report_html_embeds_its_figures(tmp_path):
    from drake_imitation.experiments.pages import regenerate, report_page
    from drake_imitation.experiments.provenance import code_provenance
    from drake_imitation.experiments.report_markdown import render_report

    (tmp_path / "figures").mkdir()
    figure = tmp_path / "figures" / "fig.png"
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(figure)
    plt.close(fig)
    results = {
        "quick": True,
        "wall_s": 60.0,
        "study": None,
        "figures": [("figures/fig.png", "Fig. 4", "hand paths")],
        "scenarios": [
            {
                "name": "pick_and_place",
                "figure": "Fig. 4",
                "what": "the pick-and-place",
                "wall_s": 12.0,
                "metrics": {"success": True, "placement_error_m": 0.002},
            }
        ],
        "provenance": code_provenance(),
    }
    markdown = render_report(results)
    assert "Provenance: drake-imitation" in markdown
    page = Page(report_page(markdown, tmp_path))
    (image,) = page.images
    assert (
        base64.b64decode(image["src"].split(",", 1)[1]) == figure.read_bytes()
    )
    (table,) = page.tables.values()
    (row,) = [r for r in table if r[0][1] == "pick_and_place"]
    assert row[3][1] == "success"
    # `report` on an experiments folder writes report.html from report.md.
    (tmp_path / MARKER).write_text("{}\n")
    (tmp_path / "report.md").write_text(markdown)
    assert regenerate(tmp_path) == tmp_path / "report.html"
    assert Page((tmp_path / "report.html").read_text()).images == page.images


def test_git_state_is_none_outside_a_checkout_or_without_git(
    tmp_path, monkeypatch
):
    from drake_imitation.experiments.provenance import PACKAGE_DIR, git_state

    (tmp_path / "drake_imitation").mkdir()
    assert git_state(tmp_path / "drake_imitation") == (None, None)
    monkeypatch.setenv("PATH", str(tmp_path))  # no git on it
    assert git_state(PACKAGE_DIR) == (None, None)
