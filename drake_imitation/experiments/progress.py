"""What a long command is doing, told on stderr.

A command installs one reporter for its run (`reporting`, which the CLI
does unless `--quiet`); the library code it calls names its phases
(`phase`: recording demonstration 2 of 4, learning, reproducing, planning,
writing the outputs) and how far a phase has got (`update`, or the
`simulated_time` callback for a simulation). Without a reporter (the
library used from Python, every sweep worker) all of it is a no-op.

On a terminal the phase is one line redrawn in place, with a bar when the
phase knows its total, and cleared when the command ends. Elsewhere (a
pipe, CI) each phase is one plain line, and a long phase adds a line with
its count every PLAIN_EVERY seconds. Stdout is left alone: what a command
prints there goes through `echo`, which keeps the two streams from
tangling on a terminal.

Drake's own INFO lines (`INFO:drake:Allocating contexts ...`) are noise
to a user; `drake_info` keeps them off stderr unless asked (`--verbose`).
"""

import contextlib
import re
import sys
import threading
import time

# logging and shutil are imported on first use: the CLI imports this
# module, and `drake-imitation --help` starts in well under a second.

#: Seconds between the count lines of a long phase in plain output.
PLAIN_EVERY = 10.0
#: Seconds between redraws of the line on a terminal.
TTY_EVERY = 0.1
#: Characters of a terminal line's bar.
BAR_WIDTH = 24

_current = None


class Reporter:
    """The phase lines of one command on `stream` (see the module doc).

    Args:
        stream: A text stream (stderr).
        tty: Draw one line in place with a bar; by default, whether
            `stream` is a terminal.
    """

    def __init__(self, stream, tty=None):
        self.stream = stream
        self.tty = bool(stream.isatty()) if tty is None else tty
        self._lock = threading.RLock()
        self._stages = []
        self._text, self._total, self._unit = None, None, ""
        self._done = None
        self._shown_at = -float("inf")
        self._drawn = False

    def stage(self, text):
        """Context manager: shows `text`, and the phases inside as
        `text: phase`."""
        return _Stage(self, text)

    def phase(self, text, total=None, unit=""):
        """Starts a phase; `total` (in `unit`) if its progress is counted."""
        with self._lock:
            # The same phase, now counted: no new plain line.
            again = text == self._text and self._total is None
            self._text, self._total, self._unit = text, total, unit
            self._done = None
            if self.tty:
                self._draw()
            elif not again:
                self._line(self._label() + _amount(None, total, unit))

    def update(self, done):
        """How much of the current phase (in its unit) is done."""
        with self._lock:
            if self._text is None:
                return
            self._done = done
            now = time.monotonic()
            if self.tty:
                if now - self._shown_at >= TTY_EVERY:
                    self._draw()
            elif now - self._shown_at >= PLAIN_EVERY:
                self._line(
                    self._label() + ":" + _amount(done, self._total, self._unit)
                )

    def echo(self, text, stream=None):
        """Prints `text` (to stdout) with the terminal line out of its way."""
        with self._lock:
            drawn = self._drawn
            self._clear()
            print(text, file=stream or sys.stdout, flush=True)
            if drawn:
                self._draw()

    def clear(self):
        """Clears the terminal line; the next update draws it again."""
        with self._lock:
            self._clear()

    def close(self):
        """Clears the terminal line and ends the phase."""
        with self._lock:
            self._clear()
            self._text = None

    def _label(self):
        return ": ".join(t for t in [*self._stages, self._text] if t)

    def _line(self, text):
        self.stream.write(text + "\n")
        self.stream.flush()
        self._shown_at = time.monotonic()

    def _draw(self):
        text = self._label()
        if self._total:
            fraction = min(max((self._done or 0) / self._total, 0.0), 1.0)
            filled = int(round(fraction * BAR_WIDTH))
            bar = "#" * filled + "-" * (BAR_WIDTH - filled)
            text += f" [{bar}]" + _amount(
                self._done or 0, self._total, self._unit
            )
        import shutil

        width = shutil.get_terminal_size().columns - 1
        self.stream.write("\r\033[K" + text[:width])
        self.stream.flush()
        self._drawn = True
        self._shown_at = time.monotonic()

    def _clear(self):
        if self._drawn:
            self.stream.write("\r\033[K")
            self.stream.flush()
            self._drawn = False


class _Stage:
    def __init__(self, reporter, text):
        self.reporter, self.text = reporter, text

    def __enter__(self):
        reporter = self.reporter
        with reporter._lock:
            reporter._stages.append(self.text)
            reporter._text, reporter._total = None, None
            if reporter.tty:
                reporter._draw()
            else:
                reporter._line(reporter._label())

    def __exit__(self, *exc):
        with self.reporter._lock:
            self.reporter._stages.pop()
            self.reporter._text = None


def _amount(done, total, unit):
    """` 2.0 / 6.4 s simulated`; `, 6.4 s simulated` before any count."""
    if total is None:
        return ""

    def number(x):
        return f"{x:.1f}" if isinstance(total, float) else f"{int(x):d}"

    if unit.startswith("%"):  # a percentage: ` 50% of the task`
        return "" if done is None else f" {number(done)}{unit}"
    unit = f" {unit}" if unit else ""
    if done is None:
        return f", {number(total)}{unit}"
    return f" {number(done)} / {number(total)}{unit}"


@contextlib.contextmanager
def reporting(*, enabled=True, stream=None, tty=None):
    """Context manager: the phases reported inside go to `stream` (stderr
    by default), unless not `enabled` (`--quiet`). Yields the `Reporter`
    (None when not enabled)."""
    global _current
    previous = _current
    _current = Reporter(stream or sys.stderr, tty) if enabled else None
    try:
        yield _current
    finally:
        if _current is not None:
            _current.close()
        _current = previous


def phase(text, total=None, unit=""):
    """Starts a phase of the current command (no-op without a reporter)."""
    if _current is not None:
        _current.phase(text, total, unit)


def update(done):
    """Reports how far the current phase has got (no-op without one)."""
    if _current is not None:
        _current.update(done)


def stage(text):
    """Context manager: shows `text`, and the phases inside under it."""
    if _current is None:
        return contextlib.nullcontext()
    return _current.stage(text)


def simulated_time(text, total):
    """Starts the phase of a simulation of `total` simulated seconds;
    returns the callback taking the simulated time reached (for
    `Station.advance`), or None without a reporter."""
    if _current is None:
        return None
    _current.phase(text, float(total), "s simulated")
    return _current.update


def clear():
    """Clears the terminal's phase line: a run is done and its result is
    printed next (no-op without a reporter or off a terminal)."""
    if _current is not None:
        _current.clear()


def echo(text):
    """`print(text)` to stdout, the terminal's phase line kept out of the
    way (plain `print` without a reporter)."""
    if _current is None:
        print(text, flush=True)
    else:
        _current.echo(text)


class _BelowWarning:
    """A `logging` filter dropping the records under WARNING (pydrake sets
    the "drake" logger's level to INFO when it is imported, so a level set
    before would not hold; a filter does)."""

    def filter(self, record):
        return record.levelno >= 30  # logging.WARNING


_QUIET_DRAKE = _BelowWarning()


class _OncePerKind:
    """A `logging` filter passing each kind of Drake parser warning once:
    "FILE:LINE: warning: TEXT" is a kind per (FILE, TEXT), so an imported
    URDF's seven joints with friction, parsed again for every plant a run
    builds, say it once (with a note that the rest are not repeated) and
    not 35 times. Other records pass unchanged."""

    _PARSER_WARNING = re.compile(
        r"^(?P<file>.+?):\d+: warning: (?P<text>.*)$", re.DOTALL
    )

    def __init__(self):
        self._seen = set()

    def filter(self, record):
        if record.levelno < 30:  # logging.WARNING
            return True
        match = self._PARSER_WARNING.match(record.getMessage())
        if match is None:
            return True
        kind = (match["file"], match["text"])
        if kind in self._seen:
            return False
        self._seen.add(kind)
        record.msg = (
            f"{record.getMessage()} (said once: the same warning for other "
            "lines of this file is not repeated)"
        )
        record.args = ()
        return True


_ONCE_PER_KIND = _OncePerKind()


@contextlib.contextmanager
def drake_info(shown):
    """Context manager: Drake's INFO lines (its Python logger "drake") are
    shown inside only if `shown`; warnings and errors always are, each
    kind of model parser warning once (`_OncePerKind`)."""
    import logging

    drake = logging.getLogger("drake")
    drake.addFilter(_ONCE_PER_KIND)
    if not shown:
        drake.addFilter(_QUIET_DRAKE)
    try:
        yield
    finally:
        drake.removeFilter(_QUIET_DRAKE)
        drake.removeFilter(_ONCE_PER_KIND)


def drake_info_shown():
    """Whether Drake's INFO lines are shown here (see `drake_info`)."""
    import logging

    return _QUIET_DRAKE not in logging.getLogger("drake").filters


def drake_info_in_worker(shown):
    """For the rest of the process (a sweep's worker, as its parent):
    Drake's INFO lines shown only if `shown`, each kind of model parser
    warning once (see `drake_info`)."""
    import logging

    drake = logging.getLogger("drake")
    drake.addFilter(_ONCE_PER_KIND)
    if not shown:
        drake.addFilter(_QUIET_DRAKE)


@contextlib.contextmanager
def if_slow(text, after=1.0):
    """Context manager: reports the phase `text` only if what it wraps
    runs for more than `after` seconds (loading the numba kernels: some
    20 s when numba compiles them, well under a second once cached, on
    an idle machine)."""
    if _current is None:
        yield
        return
    reporter, fired = _current, threading.Event()

    def announce():
        fired.set()
        reporter.phase(text)

    timer = threading.Timer(after, announce)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        if fired.is_set():
            reporter.clear()


__all__ = [
    "Reporter",
    "clear",
    "drake_info",
    "drake_info_in_worker",
    "drake_info_shown",
    "echo",
    "if_slow",
    "phase",
    "reporting",
    "simulated_time",
    "stage",
    "update",
]
