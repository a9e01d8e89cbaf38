"""Every course notebook executes end to end with papermill at the ``smoke`` profile, in order.

As in ``make reproduce``, the notebooks share one artifacts folder (datasets, runs and evaluations
are reused by fingerprint: notebook 04 trains only the baselines, 05 trains nothing). Figures go to
a temporary folder per notebook, so a test run never overwrites the committed ``figures/`` and each
notebook's own outputs are checked.
"""

from __future__ import annotations

import pytest

from safediff_core.notebook_runner import notebook_paths, run_notebook

NOTEBOOKS = notebook_paths()


def test_notebooks_exist():
    assert [p.name[:2] for p in NOTEBOOKS] == sorted(p.name[:2] for p in NOTEBOOKS)
    assert NOTEBOOKS and NOTEBOOKS[0].name == "00_overview.ipynb"


@pytest.fixture(scope="session")
def shared_artifacts(tmp_path_factory):
    return tmp_path_factory.mktemp("artifacts")


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_at_smoke(path, tmp_path_factory, shared_artifacts):
    base = tmp_path_factory.mktemp(path.stem)
    executed = run_notebook(
        path,
        profile="smoke",
        seed=0,
        figures_dir=base / "figures",
        artifacts_dir=shared_artifacts,
        executed_dir=base / "executed",
        progress=False,
    )
    assert executed.exists()
    produced = sorted(f.name for f in (base / "figures").iterdir())
    assert produced, "a notebook should save at least one figure or table"
    for name in produced:
        if name.endswith((".png", ".html", ".csv")):
            assert name.rsplit(".", 1)[0] + ".json" in produced, f"{name} lacks its provenance JSON"
