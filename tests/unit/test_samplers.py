"""The sampler study's paired comparison on hand-made traces whose differences we know."""

from __future__ import annotations

import pandas as pd
import pytest
from test_metrics import make_trace

from safediff_core.studies.samplers import NON_INFERIORITY, non_inferior, paired_differences


def traces(harmful: list[float], opened: list[bool]) -> pd.DataFrame:
    """One episode per entry: a constant harmful force, the door past 30 degrees or not."""
    return pd.concat(
        [make_trace(i, [f] * 10, 40.0 if ok else 10.0) for i, (f, ok) in enumerate(zip(harmful, opened, strict=True))]
    )


def test_paired_differences_are_the_entrys_metrics_minus_the_references():
    reference = traces([2.0, 3.0, 4.0, 5.0], [True, True, True, True])
    entry = traces([2.5, 3.5, 4.5, 5.5], [True, True, True, False])  # +0.5 N on every scenario, one door lost
    delta = paired_differences(entry, reference, resamples=200)
    assert delta["dAHF"] == pytest.approx(0.5)
    assert delta["dAHF_ci"] == pytest.approx([0.5, 0.5]), "every paired resample moves by the same 0.5 N"
    assert delta["dSuR"] == pytest.approx(-25.0)
    low, high = delta["dSuR_ci"]
    assert low <= -25.0 <= high and high <= 0.0
    assert not non_inferior(delta), "25 points lost"
    assert non_inferior({"dSuR": NON_INFERIORITY["SuR"], "dAHF": NON_INFERIORITY["AHF"]}), "the margin is inclusive"
    assert not non_inferior({"dSuR": 0.0, "dAHF": NON_INFERIORITY["AHF"] + 1e-3})


def test_a_paired_comparison_refuses_other_scenarios():
    with pytest.raises(ValueError, match="same scenarios"):
        paired_differences(traces([1.0, 2.0], [True, True]), traces([1.0], [True]))


def test_a_student_is_non_inferior_on_the_stress_doors_only_where_its_whole_interval_is():
    """The stress verdict reads the paired interval's far end: a point estimate inside the margins with an
    interval across them is not non-inferior; one whose interval stays inside is."""
    from safediff_core.studies.student_stress import interval_non_inferior

    inside = {"dSuR": -1.0, "dSuR_ci": [-2.7, 0.0], "dAHF": 0.1, "dAHF_ci": [-0.1, 0.28]}
    assert interval_non_inferior(inside)
    assert not interval_non_inferior({**inside, "dSuR_ci": [-4.0, 1.0]}), "SuR interval crosses -3 points"
    assert not interval_non_inferior({**inside, "dAHF_ci": [0.0, 0.35]}), "AHF interval crosses +0.3 N"


def test_the_stress_declaration_is_kept_and_a_changed_one_refused(tmp_path):
    from safediff_core.studies.student_stress import declare_stress as declare

    path = tmp_path / "declaration.json"
    first = declare(path, 150, 53, ("safediff",))
    assert declare(path, 150, 53, ("safediff",)) == first, "the stored declaration is kept"
    with pytest.raises(ValueError, match="not re-chosen"):
        declare(path, 150, 54, ("safediff",))


def test_the_stress_table_gives_the_student_both_verdicts_and_the_teacher_none():
    from safediff_core.studies.student_stress import STUDENT, TEACHER, student_stress_markdown

    def row(label: str, interval: bool) -> dict:
        scores = {"SuR": 95.0, "SuR_ci": [90.0, 98.0], "AHF": 5.1, "AHF_ci": [4.8, 5.4]}
        differences = {"dSuR": -1.0, "dSuR_ci": [-3.5, 1.0], "dAHF": 0.1, "dAHF_ci": [0.0, 0.2]}
        verdicts = {"non_inferior": True, "interval_non_inferior": interval}
        return {"method": "safediff", "label": label, "passes": 2, **scores, **differences, **verdicts}

    record = {
        "declaration": {"episodes": 150, "base_seed": 53, "commit": "a" * 40, "declared_utc": "2026-12-25T00:00:00"},
        "oracle": {"SuR": 99.3, "SuR_ci": [98.0, 100.0], "AHF": 1.1},
        "margins": {"SuR": -3.0, "AHF": 0.3},
        "rows": [row(TEACHER, True), row(STUDENT, False)],
        "git_commit": "b" * 40,
        "machine": {"processor": "x86_64"},
    }
    teacher, student = student_stress_markdown(record).strip().splitlines()[-2:]
    assert teacher.endswith("| - | - | - | - |")
    assert student.endswith("| -1.0 [-3.5, 1.0] | 0.10 [0.00, 0.20] | yes | no |")
