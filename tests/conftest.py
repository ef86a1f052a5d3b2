"""Test-suite-wide settings.

Hypothesis runs derandomised and without its example database, so every run (a developer's and
CI's on a clean clone) draws the same examples: a property test can fail only because the code
changed, never because a new random draw happened to be unlucky on submission day. Set
``HYPOTHESIS_PROFILE=explore`` to search with fresh random examples.

BLAS runs on one thread, whatever the caller's environment says (issue 25, class 0): a
multi-threaded BLAS sums in an order that depends on the thread count, so the pinned values of
``tests/regression`` are bit-stable on one machine only at a fixed count. The variables are set
before numpy is imported here and are inherited by every subprocess a test starts (the quick
reports run ``python -m fodesign.cli`` in one). A value that amplifies rounding beyond what a
fixed thread count can hold across machines (the finite-time exponent ``leaders_chaotic``) is
pinned at a tolerance derived from its sensitivity instead (``tests/regression/test_pinned.py``).
"""

from __future__ import annotations

import os
import sys

#: Thread-count variables of the BLAS builds numpy and scipy may load (OpenBLAS, MKL, OpenMP).
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
for _var in BLAS_THREADS:
    os.environ[_var] = "1"
if "numpy" in sys.modules:  # a plugin loaded numpy first: its pool exists already
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - then only subprocesses are pinned
        pass
    else:
        threadpool_limits(limits=1)

from hypothesis import settings  # noqa: E402 - after the thread count is fixed

settings.register_profile("repeatable", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))
