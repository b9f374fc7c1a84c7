"""The README states what today's code gives: its main-job table is the example's output."""
import json
import re

from geodem.cli.main import main
from geodem.report.paper import format_table


def _readme_block(repo_root):
    """The fenced block after "What `make run` prints" in README.md."""
    text = (repo_root / "README.md").read_text()
    after = text.split("What `make run` prints", 1)[1]
    return re.search(r"```\n(.*?)```", after, re.S).group(1)


def test_the_readmes_main_table_is_what_the_main_job_prints(repo_root, examples_dir, tmp_path):
    """The README said 77.2 GPa / 197 MPa long after the example printed 89.1 / 245: every
    row of the table the main job prints (but its wall time) stands in the README as
    printed."""
    out = tmp_path / "granite_ucs"
    assert main(["run", str(examples_dir / "granite_ucs.toml"), "-o", str(out),
                 "--quiet"]) == 0
    metrics = json.loads((out / "result.json").read_text())
    block = _readme_block(repo_root)
    rows = [ln for ln in format_table(metrics).splitlines()
            if ln.strip() and not ln.startswith("wall time")]
    missing = [ln for ln in rows if ln.rstrip() not in block]
    assert not missing, "README.md's main-job table differs from the run:\n" + "\n".join(missing)
