"""The CLI's error contract, as the bad-input and safety tests check it.

A refused input prints one line `drake-imitation COMMAND: error: ...` on
stderr and nothing else (no progress line before it, no Drake INFO line
without --verbose), exits with status 2 and shows no traceback.
"""

from pathlib import Path

from drake_imitation.cli import main


def edit(text, *replacements):
    """`text` with each (old, new) replaced; old must occur exactly once."""
    for old, new in replacements:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


def listing(folder):
    """Every name in `folder`, hidden ones included, recursively."""
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*"))


def error_line(rc, err, command):
    """Checks the CLI's error contract; returns the message line."""
    assert rc == 2, f"exit status {rc}, stderr: {err!r}"
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, lines
    prefix = f"drake-imitation {command}: error: "
    assert lines[0].startswith(prefix), lines[0]
    return lines[0][len(prefix) :]


def run_main(capsys, args):
    rc = main([str(a) for a in args])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err
