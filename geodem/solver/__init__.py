"""geodem's reference DEM solver: numba kernels over arrays and one run loop."""
import os

# TBB's scheduler was measured here at ~0.5 ms per parallel launch on 2 cores
# (and growing), OpenMP at ~3 us; the solver launches several per step.
os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")
import numba  # noqa: E402

if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]
