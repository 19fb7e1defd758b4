"""Trials on local worker processes: spawned (Drake is not fork-safe),
replaced every few trials (each `simulate` keeps a Meshcat port open), a
trial whose process died run again alone."""

import collections
import concurrent.futures
import multiprocessing
import os
import signal
import sys

from drake_imitation.errors import Terminated
from drake_imitation.experiments import progress
from drake_imitation.experiments.sweep.grid import error_text

# A trial whose local worker process dies is run again, alone, until it
# has died this many times; then it is recorded as failed. (On Dask, the
# scheduler's `distributed.scheduler.allowed-failures` decides.)
MAX_WORKER_DEATHS = 2


# Local worker processes are replaced after this many trials: every
# `simulate` keeps a Meshcat server (and its port) open until its process
# ends, and Meshcat has 100 ports to choose from. Python >= 3.11 replaces
# each process on its own (max_tasks_per_child); before, the whole pool is
# replaced after TRIALS_PER_WORKER trials per worker.
TRIALS_PER_WORKER = 10


_PER_CHILD_LIMIT = sys.version_info >= (3, 11)


def cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_local(specs, trial_function, workers, record):
    """Runs the specs on `workers` spawned processes.

    At most `workers` trials are in flight, so every submitted trial is
    running. When a worker process dies the pool breaks and every trial
    in flight is lost: those trials are run again one at a time, so the
    one that kills its process is found; it is recorded as failed once it
    has died MAX_WORKER_DEATHS times.
    """
    queue = collections.deque(specs)
    suspects = collections.deque()
    deaths = collections.Counter()
    context = multiprocessing.get_context("spawn")
    while queue or suspects:
        if _PER_CHILD_LIMIT:
            pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=workers,
                mp_context=context,
                max_tasks_per_child=TRIALS_PER_WORKER,
                initializer=_worker_signals,
                initargs=(progress.drake_info_shown(),),
            )
            budget = len(queue) + len(suspects)
        else:
            pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=workers,
                mp_context=context,
                initializer=_worker_signals,
                initargs=(progress.drake_info_shown(),),
            )
            budget = TRIALS_PER_WORKER * workers
        running = {}
        try:
            broken, solo = False, False
            while not broken:
                if suspects and not running and budget:  # alone
                    tid = suspects.popleft()
                    running[_submit(pool, trial_function, specs[tid])] = tid
                    solo, budget = True, budget - 1
                elif not running:
                    solo = False
                while (
                    queue
                    and not suspects
                    and not solo
                    and budget
                    and len(running) < workers
                ):
                    tid = queue.popleft()
                    running[_submit(pool, trial_function, specs[tid])] = tid
                    budget -= 1
                if not running:  # all done, or this pool's budget spent
                    break
                done, _ = concurrent.futures.wait(
                    running, return_when=concurrent.futures.FIRST_COMPLETED
                )
                lost = []
                for future in done:
                    tid = running.pop(future)
                    try:
                        result = future.result()
                    except concurrent.futures.process.BrokenProcessPool:
                        lost.append(tid)
                    except Exception as e:  # e.g. the result did not pickle
                        record(
                            tid, {"status": "failed", "error": error_text(e)}
                        )
                    else:
                        record(tid, result)
                if lost:
                    broken = True
                    # Every trial still in flight is lost with the pool.
                    for future in concurrent.futures.as_completed(running):
                        try:
                            record(running[future], future.result())
                        except concurrent.futures.process.BrokenProcessPool:
                            lost.append(running[future])
                        except Exception as e:
                            record(
                                running[future],
                                {"status": "failed", "error": error_text(e)},
                            )
                    running.clear()
                    _requeue_lost(lost, suspects, deaths, record)
        except BaseException:
            # Ctrl+C (or a crash here): stop now. Waiting for the trials in
            # flight could take minutes, and an interrupted pool can hang
            # in its shutdown; they were not recorded, so the next run of
            # the same command runs them again.
            _stop_workers(pool)
            raise
        pool.shutdown(wait=True, cancel_futures=True)


# Whether this worker process is running a trial now (`_in_trial`).
_running_trial = False


def _in_trial(function, spec):
    """`function(spec)` in a worker, marked as running a trial."""
    global _running_trial
    _running_trial = True
    try:
        return function(spec)
    finally:
        _running_trial = False


def _raise_terminated(signum, frame):
    """SIGTERM in a worker: a trial running raises `Terminated` (its
    folder is cleaned up, and the pool hands the exception back); an idle
    worker, waiting for its next trial, has nothing to clean up and ends
    at once with 143 (raising there would print the pool's traceback)."""
    if not _running_trial:
        os._exit(128 + signal.SIGTERM)
    raise Terminated()


def _worker_signals(drake_info=True):
    """In each worker: Ctrl+C is the parent's to handle (it stops the
    workers), and SIGTERM raises `Terminated`, so that a trial's output
    folder is cleaned up as for Ctrl+C in the CLI; Drake's INFO lines are
    shown as in the parent (`progress.drake_info`)."""
    progress.drake_info_in_worker(drake_info)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _raise_terminated)


def _stop_workers(pool, grace_s=10.0):
    """Terminates a process pool's workers (SIGTERM: each cleans up its
    trial's temporary folder), kills those still there after `grace_s`,
    then shuts the pool down (Python 3.11 has no public call for this;
    3.14's is `terminate_workers`)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(grace_s)
        if process.is_alive():
            process.kill()
    # With its workers gone the pool's manager thread ends at once.
    pool.shutdown(wait=True, cancel_futures=True)


def _submit(pool, function, spec):
    """`pool.submit`, or a lost future if the pool broke meanwhile."""
    try:
        return pool.submit(_in_trial, function, spec)
    except concurrent.futures.process.BrokenProcessPool as e:
        future = concurrent.futures.Future()
        future.set_exception(e)
        return future


def _requeue_lost(lost, suspects, deaths, record):
    if len(lost) > 1:  # which one killed the process is not known
        suspects.extend(lost)
        return
    (tid,) = lost
    deaths[tid] += 1
    if deaths[tid] >= MAX_WORKER_DEATHS:
        record(
            tid,
            {
                "status": "failed",
                "error": (
                    f"WorkerDied: the worker process running this trial died "
                    f"{deaths[tid]} times (killed, or crashed in native code)"
                ),
            },
        )
    else:
        suspects.append(tid)
