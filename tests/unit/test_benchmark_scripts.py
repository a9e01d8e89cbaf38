"""Every benchmark script is a front door that starts: ``--help`` runs, exits 0 and describes it (a
script whose imports or arguments broke fails here, not at the end of a long run)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = sorted((Path(__file__).parents[2] / "benchmarks").glob("*.py"))


def test_the_benchmark_scripts_are_found():
    assert len(SCRIPTS) >= 20 and all(s.stem.isidentifier() for s in SCRIPTS)


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda s: s.stem)
def test_a_benchmark_script_answers_help(script):
    done = subprocess.run(
        [sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith("usage:"), done.stdout[:200]
