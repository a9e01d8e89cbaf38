"""The course site's parts: the answers never reach a page, a missing image or link is found, and
the executed copies of ``make reproduce`` are taken only when every notebook has one."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from safediff_core.book import BookError, BookSources, broken_links, build_book, executed_notebooks, site_notebook
from safediff_core.paths import ProjectPaths
from safediff_core.utils.notebook_runner import notebook_paths


def _with_output(notebook: dict, text: str) -> dict:
    for cell in notebook["cells"]:
        if cell["cell_type"] == "code":
            cell["outputs"] = [{"name": "stdout", "output_type": "stream", "text": [text]}]
    return notebook


def test_a_site_page_shows_no_answer_and_not_the_answers_full_marks():
    instructor = next(p for p in notebook_paths(instructor=True) if p.name.startswith("00_"))
    executed = _with_output(json.loads(instructor.read_text()), "00.harmful_force: correct, 2/2 points.")
    site = site_notebook(executed)
    answer_cells = [c for c in site["cells"] if c.get("metadata", {}).get("nbgrader", {}).get("solution")]
    assert answer_cells and all(c["outputs"] == [] for c in answer_cells)
    text = json.dumps(site)
    assert "### BEGIN SOLUTION" not in text and "# YOUR CODE HERE" in text
    others = [c for c in site["cells"] if c["cell_type"] == "code" and c not in answer_cells]
    assert all(c["outputs"] for c in others), "every other cell keeps its outputs"
    student = json.loads(next(p for p in notebook_paths() if p.name.startswith("00_")).read_text())
    assert site_notebook(student) == student, "a student's copy is shown as it is"


def test_a_missing_image_or_page_is_a_broken_link(tmp_path):
    (tmp_path / "_static").mkdir()
    (tmp_path / "_static" / "template.html").write_text('<link href="{{ pathto(x) }}">')
    (tmp_path / "there.png").write_bytes(b"")
    (tmp_path / "index.html").write_text(
        '<a href="https://example.org">x</a><a href="#top">y</a><img src="there.png">'
        '<img src="gone.png"><a href="page%20two.html#s">z</a>'
    )
    assert broken_links(tmp_path) == ["index.html: gone.png", "index.html: page%20two.html#s"]
    (tmp_path / "page two.html").write_text("")
    assert broken_links(tmp_path) == ["index.html: gone.png"]


def test_the_reproductions_copies_are_taken_only_when_every_notebook_has_one(tmp_path):
    root = tmp_path / "project"
    for folder in ("notebooks", "pretrained", "artifacts/quick/executed"):
        (root / folder).mkdir(parents=True)
    for name in ("00_a.ipynb", "01_b.ipynb"):
        (root / "notebooks" / name).write_text("{}")
    paths = ProjectPaths(root)
    (root / "artifacts/quick/executed/00_a.ipynb").write_text("{}")
    assert executed_notebooks(paths) is None, "a partial reproduction is not a course"
    (root / "artifacts/quick/executed/01_b.ipynb").write_text("{}")
    assert [p.name for p in executed_notebooks(paths)] == ["00_a.ipynb", "01_b.ipynb"]


def test_the_site_builds_with_the_syllabus_as_front_page_and_a_broken_figure_stops_it(tmp_path):
    paths = ProjectPaths.find()
    notebooks = tuple(p for p in notebook_paths() if p.name[:2] in ("00", "08"))
    figures = tmp_path / "figures"
    figures.mkdir()
    index = build_book(BookSources(notebooks, figures, paths.notebooks / "README.md"), tmp_path / "site")
    assert "The notebooks: a course" in index.read_text() and (index.parent / "08_results.html").exists()
    syllabus = tmp_path / "README.md"
    syllabus.write_text("# A course\n\n![a figure that is not there](figures/none.png)\n")
    with pytest.raises(BookError, match="none.png"):
        build_book(BookSources(notebooks, figures, syllabus), tmp_path / "site")
    assert index.exists(), "a failed build leaves the last site in place"
    for damage in ('{"cells": [', '{"cells": [1, 2]}'):
        broken = tmp_path / "00_overview.ipynb"
        broken.write_text(damage)
        with pytest.raises(BookError, match="00_overview.ipynb is not a notebook the site can show"):
            build_book(BookSources((broken, notebooks[1]), figures, paths.notebooks / "README.md"), tmp_path / "site")
        assert (index.parent / "08_results.html").exists(), "the last site stays"


def test_a_figures_alt_text_is_kept_in_the_png_and_its_provenance_and_the_site_reads_it(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    from safediff_core.book import figure_alt
    from safediff_core.viz.figures import save_figure
    from safediff_core.viz.publish import Publisher

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    alt = "harmful force against time: a line rising from 0 to 1 N"
    described = Publisher(tmp_path, "smoke", 0, "t").figure(fig, "00_a.png", alt=alt)
    plain = save_figure(fig, tmp_path / "00_b_plain.png", profile="smoke", seed=0, wall_time_s=0.0, produced_by="t")
    plt.close(fig)
    assert Image.open(described).info["Description"] == alt
    assert json.loads(described.with_suffix(".json").read_text())["alt"] == alt
    assert figure_alt(described) == alt and figure_alt(plain) == "00 b plain", "no alt: the file name as words"
    cell = {
        "cell_type": "code",
        "metadata": {},
        "outputs": [],
        "source": ['publish.figure(\n    fig,\n    "00_a.png",'],
    }
    page = site_notebook({"cells": [cell, {**cell, "source": ["print(1)"]}]}, tmp_path)
    assert page["cells"][0]["metadata"]["mystnb"]["image"]["alt"] == alt, "the page's image keeps its words"
    assert "mystnb" not in page["cells"][1]["metadata"] and "mystnb" not in cell["metadata"], "the input is not changed"


def test_a_page_drops_papermills_parameters_and_names_no_folder_of_the_build(tmp_path):
    injected = {
        "cell_type": "code",
        "metadata": {"tags": ["injected-parameters"]},
        "outputs": [],
        "source": [
            'figures_dir = "/build/clone/artifacts/smoke/figures"\n',
            'artifacts_dir = "/build/clone/artifacts"\n',
        ],
    }
    printed = {
        "cell_type": "code",
        "metadata": {},
        "source": ["print(path)"],
        "outputs": [
            {
                "name": "stdout",
                "output_type": "stream",
                "text": ["saved /build/clone/artifacts/smoke/figures/00_a.png\n"],
            },
            {"output_type": "execute_result", "data": {"text/plain": "'/build/clone/README.md'"}, "metadata": {}},
        ],
    }
    page = site_notebook({"cells": [injected, printed]}, root=Path("/build/clone"))
    assert len(page["cells"]) == 1, "the injected parameters are not a page's"
    outputs = page["cells"][0]["outputs"]
    assert outputs[0]["text"] == ["saved figures/00_a.png\n"], "a build folder is named by its own name"
    assert outputs[1]["data"]["text/plain"] == "'./README.md'", "the checkout is shown as the folder it is"
    site = tmp_path / "site"
    site.mkdir()
    (site / "a.html").write_text("<p>ok</p>")
    (site / "b.html").write_text(f"<p>{tmp_path}/figures</p>")
    from safediff_core.book import pages_showing

    assert pages_showing(site, str(tmp_path)) == ["b.html"]
