"""The README states what today's code gives: its main-job table is the main job's output."""
import re
import subprocess
import sys

import pytest


def _readme_block(repo_root):
    """The fenced block after "What `make run` prints" in README.md."""
    text = (repo_root / "README.md").read_text()
    after = text.split("What `make run` prints", 1)[1]
    return re.search(r"```\n(.*?)```", after, re.S).group(1)


def _main_job(repo_root):
    """The geodem command of `make run` (the Makefile's run target)."""
    make = (repo_root / "Makefile").read_text()
    scene = re.search(r"^MAIN_SCENE \?= (\S+)", make, re.M).group(1)
    line = re.search(r"^run:.*\n\t\$\(PYTHON\) -m geodem (.*)$", make, re.M).group(1)
    return line.replace("$(MAIN_SCENE)", scene).split()


@pytest.mark.slow
def test_the_readmes_main_table_is_what_the_main_job_prints(repo_root, tmp_path):
    """The README said 77.2 GPa / 197 MPa long after the example printed 89.1 / 245: every
    row of the table the main job prints (but the wall times) stands in the README as
    printed. The main job is the Makefile's own command (five seeds)."""
    args = _main_job(repo_root)
    assert args[:1] == ["series"] and "--seeds" in args
    done = subprocess.run([sys.executable, "-m", "geodem", *args, "-o", str(tmp_path / "main"),
                           "--quiet"], capture_output=True, text=True, cwd=repo_root)
    assert done.returncode == 0, done.stderr
    printed = done.stdout.split("runs with a result;", 1)[1].split("\n", 1)[1]
    rows = [ln for ln in printed.splitlines()
            if ln.strip() and not ln.startswith(("wall time", "summary:", "  wall_time_s"))]
    block = _readme_block(repo_root)
    missing = [ln for ln in rows if ln.rstrip() not in block]
    assert not missing, "README.md's main-job table differs from the run:\n" + "\n".join(missing)
