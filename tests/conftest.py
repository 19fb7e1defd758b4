"""Test-session set-up.

One BLAS thread per process: the tests run on 2 shared cores, and a
multithreaded BLAS oversubscribed there made a ProMP fit (baselines) take
minutes instead of half a second. Set before numpy is first imported.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
