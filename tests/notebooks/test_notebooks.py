"""Every course notebook executes end to end with papermill at the ``smoke`` profile, in order.

As in ``make reproduce``, the notebooks share one artifacts folder (datasets, runs and evaluations
are reused by fingerprint: notebook 04 trains only the baselines, 05 trains nothing), and one
temporary figures folder, so a test run never overwrites the committed ``figures/``, each notebook's
own outputs (by their ``NN_`` prefix) are checked, and notebook 08 reports on all of them. The
executed copies then make the course site (``make book``'s build), as CI builds it.
"""

from __future__ import annotations

import re
import shutil
import subprocess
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
def shared_executed(tmp_path_factory):
    """The executed copies of the session's notebooks, which the course site is built from."""
    return tmp_path_factory.mktemp("executed")


@pytest.fixture(scope="session")
def shared_figures(tmp_path_factory):
    """One figures folder for the session, as in ``make reproduce``: notebook 08 reports on the others."""
    return tmp_path_factory.mktemp("figures")


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_at_smoke(path, shared_artifacts, shared_figures, shared_executed):
    executed = run_notebook(
        path,
        profile="smoke",
        seed=0,
        figures_dir=shared_figures,
        artifacts_dir=shared_artifacts,
        executed_dir=shared_executed,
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


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


@pytest.mark.notebook
def test_the_course_site_builds_from_the_executed_notebooks_and_its_pages_open(shared_executed, tmp_path):
    """``make book`` from the smoke runs above: every page built, no relative link or image missing
    (``build_book`` raises on one), no page showing the checkout's path, the syllabus as front page; in
    headless Chromium where it exists."""
    from safediff_core.book import BookSources, build_book

    executed = tuple(shared_executed / p.name for p in NOTEBOOKS)
    not_run = [p.name for p in executed if not p.exists()]
    if not_run:
        pytest.skip(f"the site is built from this session's notebook runs; not executed here: {', '.join(not_run)}")
    sources = BookSources(executed, REPO_ROOT / "figures", REPO_ROOT / "notebooks" / "README.md", REPO_ROOT)
    index = build_book(sources, tmp_path / "site")  # raises on a page that shows the checkout's path
    site = index.parent
    assert "The notebooks: a course" in index.read_text(), "the syllabus is the front page"
    for path in NOTEBOOKS:
        page = (site / f"{path.stem}.html").read_text()
        assert "cell_output" in page, f"{path.stem}: the executed outputs are on its page"
    assert "### BEGIN SOLUTION" not in (site / "00_overview.html").read_text()
    assert "injected-parameters" not in (site / "00_overview.html").read_text(), "papermill's cell is not shown"
    figures = (site / "figures.html").read_text()
    assert figures.count("<img") >= len(list((REPO_ROOT / "figures").glob("*.png")))
    if CHROMIUM is None:
        pytest.skip("built and its links checked; no Chromium on this machine to open it (apt-get install chromium)")
    for page in (index, site / "02_safediff.html"):
        dom = subprocess.run(
            [
                CHROMIUM,
                "--headless=new",
                "--no-sandbox",
                "--disable-gpu",
                "--virtual-time-budget=5000",  # scripts run, then the DOM is dumped (no network wait)
                "--dump-dom",
                page.as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        ).stdout
        assert "SafeDiff" in dom and "bd-sidebar" in dom, f"{page.name} did not render with the book theme"
