"""Every course notebook executes end to end with papermill at the ``smoke`` profile, in order.

As in ``make reproduce``, the notebooks share one artifacts folder (datasets, runs and evaluations
are reused by fingerprint: notebook 04 trains only the baselines, 05 trains nothing), and one
temporary figures folder, so a test run never overwrites the committed ``figures/``, each notebook's
own outputs (by their ``NN_`` prefix) are checked, and notebook 08 reports on all of them.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from safediff_core.paths import ProjectPaths
from safediff_core.utils.notebook_runner import notebook_paths, run_notebook

REPO_ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = notebook_paths(ProjectPaths(REPO_ROOT))


def test_notebooks_are_numbered_in_sequence_and_listed_in_the_readme():
    assert [int(p.name[:2]) for p in NOTEBOOKS] == list(range(len(NOTEBOOKS))), "00, 01, ... without gaps"
    listed = re.findall(r"^\| `(\d\d_\w+\.ipynb)` \|", (REPO_ROOT / "README.md").read_text(), re.M)
    assert listed == [p.name for p in NOTEBOOKS], "the README's notebook table lists every notebook, in order"


@pytest.fixture(scope="session")
def shared_artifacts(tmp_path_factory):
    return tmp_path_factory.mktemp("artifacts")


@pytest.fixture(scope="session")
def shared_figures(tmp_path_factory):
    """One figures folder for the session, as in ``make reproduce``: notebook 08 reports on the others."""
    return tmp_path_factory.mktemp("figures")


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_at_smoke(path, tmp_path_factory, shared_artifacts, shared_figures):
    base = tmp_path_factory.mktemp(path.stem)
    executed = run_notebook(
        path,
        profile="smoke",
        seed=0,
        figures_dir=shared_figures,
        artifacts_dir=shared_artifacts,
        executed_dir=base / "executed",
        progress=False,
    )
    assert executed.exists()
    produced = sorted(f.name for f in shared_figures.iterdir() if f.name.startswith(path.name[:3]))
    assert produced, "a notebook should save at least one figure or table"
    for name in produced:
        if name.endswith((".png", ".html", ".csv")):
            assert name.rsplit(".", 1)[0] + ".json" in produced, f"{name} lacks its provenance JSON"
    if path.name.startswith("08_"):
        index = (shared_figures / "README.md").read_text()
        assert "06_table2.md" in index and "04_table1.csv" in index, "the figures index lists every notebook's files"
