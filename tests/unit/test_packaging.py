"""Packaging: exact pins in requirements.txt and environment.yml, the notebook runner, the notebooks' defaults."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _pins(lines: list[str]) -> dict[str, str]:
    pins = {}
    for line in lines:
        match = re.fullmatch(r"\s*(?:-\s+)?([A-Za-z0-9_.\-]+)==([A-Za-z0-9_.+\-]+)\s*", line)
        if match:
            pins[match.group(1).lower()] = match.group(2)
    return pins


def test_requirements_are_exact_pins():
    lines = [ln for ln in (ROOT / "requirements.txt").read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    pins = _pins(lines)
    assert len(pins) == len(lines), "every requirement must be an exact == pin"
    assert pins["torch"] == "2.13.0"
    assert pins["pybullet"] == "3.2.7"


def test_environment_yml_matches_requirements():
    req = _pins((ROOT / "requirements.txt").read_text().splitlines())
    env_lines = (ROOT / "environment.yml").read_text().splitlines()
    env = _pins(env_lines)
    assert env == req
    assert any(re.fullmatch(r"\s*-\s+python=3\.11\s*", ln) for ln in env_lines)


def test_reproduce_can_run_a_subset_of_the_notebooks_in_order():
    import pytest

    from safediff_core.errors import ConfigError
    from safediff_core.utils.notebook_runner import notebook_paths, select_notebooks

    assert select_notebooks() == notebook_paths()
    assert [p.name[:2] for p in select_notebooks(["03", "00"])] == ["00", "03"]
    with pytest.raises(ConfigError, match="no notebook numbered 42"):
        select_notebooks(["00", "42"])


def test_an_interactive_run_writes_figures_outside_the_committed_tree():
    """Each notebook's default ``figures_dir`` (what a student running it by hand gets) lies under
    ``artifacts/``; only ``make reproduce`` passes the repository's ``figures/``."""
    import json

    from safediff_core.paths import ProjectPaths
    from safediff_core.utils.notebook_runner import notebook_paths

    paths = ProjectPaths(ROOT)
    for path in notebook_paths(paths):
        cells = json.loads(path.read_text())["cells"]
        parameters = next(c for c in cells if c["cell_type"] == "code")
        values: dict = {}
        exec("".join(parameters["source"]), values)  # the parameters cell is plain assignments
        figures = (paths.notebooks / values["figures_dir"]).resolve()
        assert figures.is_relative_to(paths.artifacts), f"{path.name}: figures_dir {values['figures_dir']}"
        assert not figures.is_relative_to(paths.figures), path.name


def test_every_notebook_closes_with_a_summary_its_readings_then_its_exercises():
    import json

    for path in sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        headings = [
            "".join(cell["source"]).split("\n", 1)[0]
            for cell in json.loads(path.read_text())["cells"]
            if cell["cell_type"] == "markdown"
        ]
        sections = [h for h in headings if h.startswith("## ")]
        after = sections[sections.index("## Summary") + 1 :]
        assert after[-1] == "## Exercises", f"{path.name} ends with {after[-1]!r}"
        assert all(h.startswith(("## Graded exercise", "## Exercises")) for h in after), f"{path.name}: {after}"
        summary = next(
            "".join(c["source"])
            for c in json.loads(path.read_text())["cells"]
            if "".join(c["source"]).startswith("## Summary")
        )
        assert "**Readings**" in summary and summary.count("\n- ") >= 3, (
            f"{path.name}: a summary lists points and readings"
        )


def test_a_notebook_that_uses_models_offers_the_shipped_ones_and_opens_with_its_time():
    """Every notebook opens with its expected time; one that trains models gets them through
    ``notebook_runs`` with a ``use_pretrained`` parameter (default: the shipped models), which
    ``make reproduce`` turns off."""
    import json

    from safediff_core.utils.notebook_runner import notebook_paths

    for path in notebook_paths():
        cells = json.loads(path.read_text())["cells"]
        assert "**Time**" in "".join(cells[0]["source"]), f"{path.name}: the first cell names its expected time"
        code = "".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
        values: dict = {}
        exec("".join(next(c for c in cells if c["cell_type"] == "code")["source"]), values)
        if "notebook_runs(" in code:
            assert values.get("use_pretrained") is True, f"{path.name}: use_pretrained = True in its parameters"
        assert "train_for_profile(DATA" not in code, f"{path.name}: trains its base models without the shipped path"
