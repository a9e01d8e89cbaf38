"""Text that cannot go stale: every package name the notebooks' prose and the docs point a reader at
(`safediff_core.studies.disturbance.recovery_times`, or the short `studies.disturbance.recovery_times`)
exists."""

from __future__ import annotations

import importlib
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "safediff_core"
TOP_LEVEL = {p.name for p in PACKAGE.iterdir() if p.is_dir() and not p.name.startswith("__")} | {
    p.stem for p in PACKAGE.glob("*.py") if not p.stem.startswith("__")
}
DOCUMENTS = [
    *sorted((ROOT / "instructor").glob("[0-9][0-9]_*.ipynb")),
    ROOT / "README.md",
    ROOT / "notebooks" / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
    ROOT / "benchmarks" / "README.md",
]
DOTTED = re.compile(r"`((?:safediff_core\.)?([A-Za-z_]\w*)(?:\.[A-Za-z_]\w*)+)")
"""A backticked dotted name; the group after an optional package prefix is its first part."""


def prose(path: Path) -> str:
    """A notebook's markdown cells (its code is run by the notebook tests), or a document's text."""
    if path.suffix != ".ipynb":
        return path.read_text()
    cells = json.loads(path.read_text())["cells"]
    return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")


FILE_PATH = re.compile(r"safediff_core/([\w/]+)\.py")
"""A module named by its file (``safediff_core/studies/table1.py``)."""


def package_references(text: str) -> set[str]:
    """Full names (``safediff_core....``) of the dotted package names in ``text`` and of the modules it
    names by file path; other file names (``cli.py``) are not references."""
    found = {"safediff_core." + m.replace("/", ".") for m in FILE_PATH.findall(text)}
    for ref, head in DOTTED.findall(text):
        if ref.endswith(".py") or (head != "safediff_core" and head not in TOP_LEVEL):
            continue
        found.add(ref if ref.startswith("safediff_core.") else f"safediff_core.{ref}")
    return found


def resolves(name: str) -> bool:
    """The longest importable module prefix of ``name``, then attributes for the rest."""
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attribute in parts[cut:]:
            if not hasattr(obj, attribute):
                return False
            obj = getattr(obj, attribute)
        return True
    return False


def test_the_reference_finder_sees_short_and_full_names_and_rejects_a_missing_one():
    text = (
        "see `studies.disturbance.recovery_times` and `safediff_core.sim.arc.DoorArc`, not `cli.py`; "
        "the table is in `safediff_core/data/recordings.py`"
    )
    assert package_references(text) == {
        "safediff_core.studies.disturbance.recovery_times",
        "safediff_core.sim.arc.DoorArc",
        "safediff_core.data.recordings",
    }
    assert not resolves("safediff_core.experiments.table1.recovery_times")
    assert not resolves("safediff_core.studies.table1.no_such_function")


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_package_name_in_the_prose_exists(path: Path):
    missing = sorted(ref for ref in package_references(prose(path)) if not resolves(ref))
    assert not missing, f"{path.relative_to(ROOT)} names what the package does not have: {', '.join(missing)}"
