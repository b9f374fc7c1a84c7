"""geodem's reference DEM solver: numba kernels over arrays and one run loop."""
import hashlib
import os
from pathlib import Path

# TBB's scheduler was measured here at ~0.5 ms per parallel launch on 2 cores
# (and growing), OpenMP at ~3 us; the solver launches several per step.
os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")
import numba  # noqa: E402

if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]


def _cache_dir():
    # numba invalidates a cached function only when its own file changes, not
    # when a kernel it calls from another file does; keying the cache folder by
    # the hash of every solver source (and of the laws the kernels inline)
    # makes any kernel change recompile all.
    h = hashlib.sha1()
    here = Path(__file__).parent
    for f in sorted(here.glob("*.py")) + [here.parent / "runtime" / "laws.py"]:
        h.update(f.read_bytes())
    base = os.environ.get("GEODEM_CACHE_DIR") or Path.home() / ".cache" / "geodem"
    return str(Path(base) / f"numba-{h.hexdigest()[:12]}")


if "NUMBA_CACHE_DIR" not in os.environ:
    numba.config.CACHE_DIR = _cache_dir()
