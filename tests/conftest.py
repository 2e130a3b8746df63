import os

# Under pytest-xdist (README's `python -m pytest -n auto`) each worker is one process per core: XLA's
# intra-op thread pool of one thread per worker, so that the workers' pools do not compete for the
# same cores (the measurements are in docs/performance.md). ROTJAX_TEST_KEEP_XLA_FLAGS=1 keeps the
# caller's XLA_FLAGS as they are.
if "PYTEST_XDIST_WORKER" in os.environ and not os.environ.get("ROTJAX_TEST_KEEP_XLA_FLAGS"):
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    ).strip()

import jax  # noqa: E402,F401  (rotjax itself turns on float64: tests/test_strength_setup.py checks it)
