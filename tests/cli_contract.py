"""The CLI's error contract, as the bad-input and safety tests check it.

A refused input prints one line `drake-imitation COMMAND: error: ...` on
stderr (Drake's own INFO lines aside), exits with status 2 and shows no
traceback.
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
    lines = [line for line in err.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("drake-imitation")]
    assert len(errors) == 1, lines
    # Nothing else but Drake's own log lines (Meshcat's "listening").
    others = [
        line
        for line in lines
        if line not in errors and not line.startswith("INFO:drake:")
    ]
    assert others == [], others
    prefix = f"drake-imitation {command}: error: "
    assert errors[0].startswith(prefix), errors[0]
    return errors[0][len(prefix) :]


def run_main(capsys, args):
    rc = main([str(a) for a in args])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err
