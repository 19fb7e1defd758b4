"""Self-contained HTML pages: one per run (`index.html`) and the
experiments' `report.html` beside their `report.md`.

A run's page holds its metrics with each part of the success rule
(pass/fail against its threshold), the provenance, the relations summary
`inspect` prints, every figure of the folder and the replay. Figures are
embedded as `data:` URIs and the replay as an `<iframe srcdoc>`: the page
needs no other file and nothing from the network.

    drake-imitation report OUT     (re)writes OUT/index.html or report.html
"""

import base64
import html
import json
import re
from pathlib import Path

from drake_imitation.core.io.atomic_files import (
    MARKER,
    check_output_file,
    write_text_atomic,
)
from drake_imitation.errors import ImitationError

RUN_PAGE = "index.html"
REPORT_PAGE = "report.html"
# What each figure of a run shows, for its caption (others: the name).
CAPTIONS = {
    "relations.png": "the learned relations, mean +- sigma over time",
    "paths.png": "the demonstrated and the reproduced hand paths",
    "board.png": "the board's cells wiped, and the sponge's path",
    "obstacle_relation.png": "one relation with and without the "
    "obstacles, against its learned mean +- sigma (Fig. 7)",
    "global_vs_incremental.png": "the global and the incremental "
    "reproduction's hand paths (Fig. 10)",
    "capture.png": "the marker capture against the ground truth",
}
# Shown in their own sections, not in the metrics table.
_OWN_SECTIONS = (
    "provenance",
    "success_criteria",
    "failure_reason",
    "failure_details",
)
_STYLE = """
body { font-family: sans-serif; margin: 2em auto; max-width: 70em;
       color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left;
         vertical-align: top; }
th { background: #f0f0f0; }
td.pass { background: #d8f5d8; } td.fail { background: #f9d6d6; }
.verdict-pass { color: #161; } .verdict-fail { color: #a11; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; }
img { max-width: 100%; border: 1px solid #ddd; }
figure { margin: 1em 0 2em; }
iframe { width: 100%; height: 40em; border: 1px solid #ccc; }
code { font-size: 90%; }
"""


def page(title, body):
    """An HTML document: `title` (text) and `body` (HTML)."""
    return (
        "<!DOCTYPE html>\n<html lang='en'>\n<head>\n<meta charset='utf-8'>\n"
        f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n"
        f"</head>\n<body>\n{body}\n</body>\n</html>\n"
    )


def data_uri(path):
    """A PNG file as a `data:` URI."""
    encoded = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f"data:image/png;base64,{encoded}"


def _value(value):
    if isinstance(value, bool) or value is None:
        return "null" if value is None else str(value).lower()
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict | list):
        return f"<code>{html.escape(json.dumps(value))}</code>"
    return html.escape(str(value))


def _table(name, header, rows, classes=None):
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    lines = [f"<table id='{name}'>\n<tr>{head}</tr>"]
    for i, row in enumerate(rows):
        css = classes[i] if classes else [""] * len(row)
        cells = "".join(
            f"<td class='{c}'>{v}</td>" if c else f"<td>{v}</td>"
            for v, c in zip(row, css, strict=True)
        )
        lines.append(f"<tr>{cells}</tr>")
    return "\n".join(lines) + "\n</table>"


def _success_section(metrics):
    success = bool(metrics.get("success"))
    word = "success" if success else "failure"
    parts = [f"<h2 class='verdict-{'pass' if success else 'fail'}'>{word}</h2>"]
    if metrics.get("failure_reason"):
        parts.append(f"<p>{html.escape(metrics['failure_reason'])}</p>")
    if metrics.get("failure_details"):
        items = "".join(
            f"<li>{html.escape(str(d))}</li>"
            for d in metrics["failure_details"]
        )
        parts.append(f"<ul>{items}</ul>")
    criteria = metrics.get("success_criteria")
    if criteria is None:
        parts.append("<p>The success rule is not recorded (an older run).</p>")
        return "\n".join(parts)
    rows, classes = [], []
    for c in criteria:
        threshold = "" if c["threshold"] is None else _value(c["threshold"])
        verdict = "pass" if c["passed"] else "fail"
        rows.append(
            [
                html.escape(c["metric"]),
                _value(c["value"]),
                html.escape(f"{c['rule']} ") + threshold,
                verdict,
            ]
        )
        classes.append(["", "", "", verdict])
    parts.append(
        "<p>Success needs every criterion (the scenario's "
        "<code>success</code> settings):</p>"
    )
    parts.append(
        _table(
            "success-criteria",
            ["criterion", "measured", "rule", "result"],
            rows,
            classes,
        )
    )
    return "\n".join(parts)


def _provenance_section(provenance):
    if provenance is None:
        return "<h2>Provenance</h2>\n<p>Not recorded (an older run).</p>"
    rows = [[html.escape(k), _value(v)] for k, v in provenance.items()]
    return "<h2>Provenance</h2>\n" + _table(
        "provenance", ["field", "value"], rows
    )


def run_page(folder, metrics, summary):
    """The HTML of a run's page.

    Args:
        folder: The run's output folder (its PNGs and `replay.html` are
            embedded).
        metrics: The metrics as `metrics.json` holds them.
        summary: The task model's summary (`model_summary.describe`), or
            None when the model is not at hand.
    """
    folder = Path(folder)
    scenario = metrics.get("scenario") or "a run"
    name = Path(scenario).stem
    verdict = "success" if metrics.get("success") else "failure"
    parts = [
        f"<h1>{html.escape(name)}: {verdict}</h1>",
        f"<p>drake-imitation run of <code>{html.escape(scenario)}</code> "
        f"({html.escape(str(metrics.get('reproduction_mode', '')))} "
        f"reproduction).</p>",
        _success_section(metrics),
        "<h2>Metrics</h2>",
        _table(
            "metrics",
            ["metric", "value"],
            [
                [html.escape(k), _value(v)]
                for k, v in metrics.items()
                if k not in _OWN_SECTIONS
            ],
        ),
        _provenance_section(metrics.get("provenance")),
        "<h2>Relations</h2>",
        (
            f"<pre>{html.escape(summary)}</pre>"
            if summary is not None
            else "<p>The task model is not in this folder.</p>"
        ),
        "<h2>Figures</h2>",
    ]
    figures = sorted(folder.glob("*.png"))
    for png in figures:
        caption = CAPTIONS.get(png.name, png.stem.replace("_", " "))
        parts.append(
            f"<figure><img src='{data_uri(png)}' alt='{png.name}'>"
            f"<figcaption><code>{png.name}</code>: "
            f"{html.escape(caption)}</figcaption></figure>"
        )
    if not figures:
        parts.append("<p>No figures.</p>")
    parts.append("<h2>Replay</h2>")
    replay = folder / "replay.html"
    if replay.is_file():
        parts.append(
            "<p>The reproduction in Meshcat (drag to turn, scroll to zoom; "
            "the animation's controls are in the panel).</p>\n"
            f"<iframe title='replay' srcdoc=\"{html.escape(replay.read_text())}"
            '"></iframe>'
        )
    else:
        parts.append("<p>No replay in this folder.</p>")
    return page(f"{name}: {verdict}", "\n".join(parts))


def write_run_page(folder, metrics, summary):
    """Writes `folder/index.html` atomically; returns its path."""
    path = Path(folder) / RUN_PAGE
    check_output_file(path, overwrite=True)  # a link or a folder: refused
    write_text_atomic(path, run_page(folder, metrics, summary))
    return path


def report_page(markdown, folder, title="drake-imitation experiments"):
    """`report.md`'s text as one HTML page, its figures (paths relative to
    `folder`) embedded."""
    from markdown_it import MarkdownIt

    body = MarkdownIt("commonmark").enable("table").render(markdown)

    def embed(match):
        path = Path(folder) / html.unescape(match.group(2))
        if not path.is_file():
            return match.group(0)
        return f'{match.group(1)}{data_uri(path)}"'

    body = re.sub(r'(<img src=")([^"]+)"', embed, body)
    return page(title, body)


def write_report_page(folder, markdown):
    """Writes `folder/report.html` from `report.md`'s text; returns its
    path."""
    path = Path(folder) / REPORT_PAGE
    check_output_file(path, overwrite=True)
    write_text_atomic(path, report_page(markdown, folder))
    return path


def regenerate(folder):
    """`drake-imitation report OUT`: (re)writes the page of an output
    folder drake-imitation wrote: `index.html` for a run (`simulate`,
    `reproduce`: it has `metrics.json`), `report.html` for `experiments`
    (it has `report.md`). Returns the page's path.

    Raises:
        ImitationError: a folder that does not exist, is not a real folder,
            has no marker file (drake-imitation did not write it) or holds
            neither output.
    """
    folder = Path(folder)
    if not folder.exists() and not folder.is_symlink():
        raise ImitationError(f"{folder}: does not exist")
    if folder.is_symlink() or not folder.is_dir():
        what = "a symbolic link" if folder.is_symlink() else "not a folder"
        raise ImitationError(f"{folder} is {what}; name an output folder")
    if not (folder / MARKER).is_file():
        raise ImitationError(
            f"{folder} was not written by drake-imitation (it has no "
            f"{MARKER}); report reads only an output folder of simulate, "
            f"reproduce or experiments"
        )
    metrics_file = folder / "metrics.json"
    if metrics_file.is_file():
        try:
            metrics = json.loads(metrics_file.read_text())
        except ValueError as e:
            raise ImitationError(
                f"{metrics_file}: not valid JSON: {e}"
            ) from None
        if not isinstance(metrics, dict):
            raise ImitationError(f"{metrics_file}: expected a JSON object")
        return write_run_page(folder, metrics, _summary(folder, metrics))
    markdown = folder / "report.md"
    if markdown.is_file():
        return write_report_page(folder, markdown.read_text())
    raise ImitationError(
        f"{folder} holds neither metrics.json (a simulate or reproduce "
        f"output) nor report.md (an experiments output)"
    )


def _summary(folder, metrics):
    """The relations summary of the run's task model: the folder's own, or
    for a reproduction the model file it read if unchanged; else None."""
    from drake_imitation.core.relations import TaskModel
    from drake_imitation.experiments.model_summary import describe
    from drake_imitation.experiments.provenance import file_sha256

    path = folder / "task_model.npz"
    if not path.is_file():
        recorded = metrics.get("provenance") or {}
        path = recorded.get("task_model_file")
        if not path or file_sha256(path) != recorded.get("task_model_sha256"):
            return None
    return describe(TaskModel.load(path))
