"""Re-record tests/data/yade_pair_tension (the parser tests' input) with YADE:

    python -m tests.data.record_yade_pair
"""
import shutil
import tempfile
from pathlib import Path

from geodem.workflows.execute import run_written
from geodem.engines import yade
from tests.engines.conftest import bonded_pair_case as pair_case

KEEP = ("loadcase.json", "params.json", "history.csv", "breaks.csv", "status.json",
        "result.json", "log.txt")

if __name__ == "__main__":
    dst = Path(__file__).parent / "yade_pair_tension"
    with tempfile.TemporaryDirectory() as tmp:
        sp, lc, params, k, L = pair_case(0.5)
        rd = yade.write(sp, lc, params, Path(tmp) / "run")
        run_written(yade.ENGINE, rd)
        shutil.rmtree(dst, ignore_errors=True)
        dst.mkdir()
        for name in KEEP:
            shutil.copyfile(rd / name, dst / name)
    print(f"recorded {dst}")
