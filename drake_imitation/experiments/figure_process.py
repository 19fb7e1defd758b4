"""A run's figures, drawn in a second Python process while the run goes on.

matplotlib draws in Python, one figure at a time: a pick-and-place run's
`relations.png` and `paths.png` take about a second, a quarter of the whole
run, during which nothing else would happen. `run_figures()` gives a run a
`Figures`: `draw(function, *args, **kwargs)` sends one figure (a function
of `plots` and its arguments, pickled) to a child interpreter, `python -m
drake_imitation.experiments.figure_process`, which draws the figures in
the order they come while the parent simulates on the other core; the
block's end waits until every figure is written, and raises the first
failed one's error (its type and message, the child's traceback in a
note).

One child serves every run of a process: it is started at the first run
and kept, so its imports (matplotlib's 0.7 s) are paid once. The figures
are drawn in the parent instead, as before, where the child cannot help
or cannot be had: on one core, for arguments that cannot be pickled or
that the child cannot import (a test's own function), and for every
figure still undrawn if the child cannot start or dies. Each
figure is written atomically by its function (`plots._save`), so a figure
the child did not finish leaves no file, and the block's end has waited
for the child before the run's output folder is committed or removed.
"""

import atexit
import contextlib
import itertools
import os
import pickle
import queue
import signal
import subprocess
import sys
import threading
import traceback
from pathlib import Path

import drake_imitation

#: The package's folder's parent: put first on the child's path, so it
#: imports the parent's package wherever that came from.
_PACKAGE_ROOT = str(Path(drake_imitation.__file__).resolve().parents[1])


class _Child:
    """The child interpreter, its job feeder (a thread: a large job would
    otherwise block the parent until the child has read it) and its
    replies, read in `reply()`."""

    def __init__(self):
        env = dict(os.environ, MPLBACKEND="Agg")
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (_PACKAGE_ROOT, env.get("PYTHONPATH")) if p
        )
        self.owner = os.getpid()  # a forked process has none of its own
        self.process = subprocess.Popen(
            [sys.executable, "-m", __name__],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
        )
        self._jobs = queue.Queue()
        self._feeder = threading.Thread(target=self._feed, daemon=True)
        self._feeder.start()

    def _feed(self):
        while (job := self._jobs.get()) is not None:
            try:
                self.process.stdin.write(job)
                self.process.stdin.flush()
            except OSError:  # the child is gone: `reply` finds out
                return

    def send(self, job_id, payload):
        self._jobs.put(pickle.dumps((job_id, payload)))

    def reply(self):
        """The next (job id, error or None), or None if the child died."""
        try:
            return pickle.load(self.process.stdout)
        except (EOFError, OSError, pickle.UnpicklingError):
            return None

    def alive(self):
        return self.process.poll() is None

    def close(self):
        self._jobs.put(None)
        self._feeder.join(timeout=5)
        with contextlib.suppress(OSError):
            self.process.stdin.close()
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


#: The child's reply for a job it cannot unpickle (a function of a module
#: it cannot import): drawn in the parent.
_UNLOADABLE = "unloadable"

_CHILD = []  # the process's one child, once started
_JOB_IDS = itertools.count(1)  # unique in the process, across runs


def _child():
    """The process's child, started (again) if it is not running; None
    where it cannot be had."""
    if _CHILD and _CHILD[0].owner != os.getpid():
        _CHILD.clear()  # inherited by a fork: the parent's, not touched
    if _CHILD and not _CHILD[0].alive():
        _CHILD.pop().close()
    if not _CHILD:
        if (os.cpu_count() or 1) < 2:
            return None
        try:
            _CHILD.append(_Child())
        except OSError:
            return None
    return _CHILD[0]


@atexit.register
def _close_child():
    if _CHILD and _CHILD[0].owner == os.getpid():
        _CHILD.pop().close()


class Figures:
    """The figures of one run (see the module's docstring)."""

    def __init__(self, child):
        self._child = child
        self._pending = {}  # job id -> (function, args, kwargs)

    def draw(self, function, *args, **kwargs):
        """Draws `function(*args, **kwargs)` (a function of `plots` that
        writes one figure), in the child where there is one."""
        if self._child is None:
            function(*args, **kwargs)
            return
        try:
            payload = pickle.dumps((function, args, kwargs))
        except (pickle.PicklingError, TypeError, AttributeError):
            function(*args, **kwargs)
            return
        job_id = next(_JOB_IDS)
        self._pending[job_id] = (function, args, kwargs)
        self._child.send(job_id, payload)

    def wait(self):
        """Returns when every figure is written; raises the first failed
        figure's error (after waiting for the others)."""
        first = None
        while self._pending:
            reply = self._child.reply()
            if reply is None:  # the child died: the rest drawn here
                self._child = None
                for function, args, kwargs in self._pending.values():
                    function(*args, **kwargs)
                self._pending.clear()
                break
            job_id, error = reply
            job = self._pending.pop(job_id, None)
            if job is not None and error == _UNLOADABLE:
                function, args, kwargs = job
                function(*args, **kwargs)
            elif job is not None and first is None:
                first = error
        if first is not None:
            raise _error(first)


#: Figures drawn in this process, as they are asked for.
INLINE = Figures(None)


@contextlib.contextmanager
def run_figures():
    """A run's `Figures`; the block's end waits for them (see the module's
    docstring)."""
    figures = Figures(_child())
    try:
        yield figures
    except BaseException:
        # The run failed: its figures are waited for (nothing may write
        # into its folder after it is removed), their errors dropped.
        with contextlib.suppress(Exception):
            figures.wait()
        raise
    figures.wait()


def _error(reply):
    """The exception a child's error reply stands for."""
    pickled, text = reply
    try:
        error = pickle.loads(pickled)
    except Exception:
        error = RuntimeError(text.strip().splitlines()[-1])
    if hasattr(error, "add_note"):
        error.add_note("drawn in the figure process:\n" + text)
    return error


def _serve(jobs, replies):
    """The child's loop: each (job id, payload) from `jobs` drawn, its
    (job id, error) reply written to `replies`, until `jobs` ends."""
    while True:
        try:
            job_id, payload = pickle.load(jobs)
        except EOFError:
            return
        error = None
        try:
            job = pickle.loads(payload)
        except Exception:  # not importable here: the parent draws it
            error = _UNLOADABLE
        try:
            if error is None:
                function, args, kwargs = job
                function(*args, **kwargs)
        except Exception as e:
            text = traceback.format_exc()
            try:
                pickled = pickle.dumps(e.with_traceback(None))
            except Exception:
                pickled = b""
            error = (pickled, text)
        pickle.dump((job_id, error), replies)
        replies.flush()


if __name__ == "__main__":
    # Ctrl+C is the parent's to handle; the child ends when its input does.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # The replies have stdout to themselves: anything printed goes to
    # stderr.
    replies = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    _serve(sys.stdin.buffer, replies)
