"""Trials on a dask.distributed cluster: connecting to its scheduler within
a timeout, and one future per trial, a lost worker's trial rescheduled
until Dask gives up on it."""

from drake_imitation.errors import ImitationError
from drake_imitation.experiments.sweep.grid import error_text

# Seconds to wait for a Dask scheduler, and for it to have a worker.
DASK_CONNECT_TIMEOUT_S = 5.0


DASK_WORKER_TIMEOUT_S = 30.0


def connect_dask(address):
    """A Dask client with a worker, or a clear error (before any trial)."""
    try:
        from distributed import Client
    except ImportError:
        raise ImitationError(
            "--dask needs dask.distributed: pip install "
            "'drake-imitation[sweep]'"
        ) from None
    try:
        client = Client(
            address, timeout=DASK_CONNECT_TIMEOUT_S, set_as_default=False
        )
    except (OSError, ValueError, TimeoutError) as e:
        raise ImitationError(
            f"--dask {address}: cannot reach a Dask scheduler: {error_text(e)}"
        ) from None
    try:
        client.wait_for_workers(1, timeout=DASK_WORKER_TIMEOUT_S)
    except (OSError, TimeoutError):
        client.close()
        raise ImitationError(
            f"--dask {address}: the scheduler has no worker (waited "
            f"{DASK_WORKER_TIMEOUT_S:g} s)"
        ) from None
    return client


def run_dask(client, specs, trial_function, record):
    """Runs the specs on the cluster; records each as it finishes.

    A trial whose worker dies is rescheduled by Dask; once it has killed
    `distributed.scheduler.allowed-failures` workers, Dask gives up and it
    is recorded as failed (KilledWorker).
    """
    from distributed import as_completed

    futures = {
        client.submit(trial_function, spec, key=f"trial-{tid}", pure=False): tid
        for tid, spec in specs.items()
    }
    try:
        for future in as_completed(futures, loop=client.loop):
            tid = futures[future]
            try:
                result = future.result()
            except Exception as e:
                result = {"status": "failed", "error": error_text(e)}
            record(tid, result)
            future.release()
    finally:
        for future in futures:
            if not future.done():
                future.cancel()
