"""The command line: `hoprs paper` prints the Sec. 5 summary."""

import subprocess
import sys


def test_paper_prints_summary() -> None:
    done = subprocess.run([sys.executable, "-m", "hoprs", "paper"], capture_output=True, text=True, check=True)
    for line in (
        "cost",
        "energy",
        "final state",
        "target",
        "final error",
        "u(0)",
        "u(T)",
        "evaluations",
        "wall time",
    ):
        assert line in done.stdout


def test_bad_usage_exits_2() -> None:
    done = subprocess.run([sys.executable, "-m", "hoprs", "nonsense"], capture_output=True, text=True)
    assert done.returncode == 2
