"""The notebooks' publishing helper: every result lands with its provenance, a figure needs its words."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from safediff_core.viz.publish import Publisher  # noqa: E402


def test_each_result_is_written_with_the_notebooks_provenance_and_its_own_facts(tmp_path):
    publish = Publisher(tmp_path / "figures", "smoke", 3, "notebooks/09_x.ipynb")
    frame = pd.DataFrame({"method": ["oracle"], "AHF": [1.25]})
    table = publish.table(frame, "09_t.csv", markdown="| method |\n", episodes=4)
    assert pd.read_csv(table).equals(frame) and (tmp_path / "figures" / "09_t.md").read_text() == "| method |\n"
    record = json.loads(table.with_suffix(".json").read_text())
    assert record["figure"] == "09_t.csv" and record["episodes"] == 4
    assert (record["profile"], record["seed"], record["produced_by"]) == ("smoke", 3, "notebooks/09_x.ipynb")
    assert record["wall_time_s"] >= 0 and "machine" in record and "git_commit" in record
    text = publish.text("reading\n", "09_reading.md", profile="quick", seed=0)
    assert json.loads(text.with_suffix(".json").read_text())["profile"] == "quick", "a fact overrides the notebook's"
    assert pd.read_csv(publish.table(frame.set_index("method"), "09_i.csv", index=True))["method"].tolist() == [
        "oracle"
    ]


def test_a_figure_without_words_is_refused_and_a_record_needs_its_file(tmp_path):
    publish = Publisher(tmp_path, "smoke", 0, "t")
    fig, _ = plt.subplots()
    with pytest.raises(ValueError, match="09_f.png: a figure needs its alt text"):
        publish.figure(fig, "09_f.png", alt="  ")
    plt.close(fig)
    assert not (tmp_path / "09_f.png").exists()
    with pytest.raises(FileNotFoundError, match="09_scene.html"):
        publish.record("09_scene.html")
    (tmp_path / "09_scene.html").write_text("<html></html>")
    assert json.loads(publish.record("09_scene.html", door_id=4).read_text())["door_id"] == 4


def test_the_reports_wall_time_table_times_each_notebooks_latest_run_and_not_its_own(tmp_path):
    from safediff_core.studies.report import REPORT_NOTEBOOK, figures_index, notebook_times, results_markdown

    for notebook, seconds in (("01_dataset.ipynb", 10.0), ("01_dataset.ipynb", 250.0), (REPORT_NOTEBOOK, 2.0)):
        publish = Publisher(tmp_path, "quick", 0, f"notebooks/{notebook}")
        publish.text("x\n", f"{notebook[:2]}_{int(seconds)}.md", wall_time_s=seconds)
    times = notebook_times(figures_index(tmp_path))
    assert times.set_index("notebook")["wall time (s)"].to_dict() == {"01_dataset.ipynb": 250.0, REPORT_NOTEBOOK: 2.0}
    table = results_markdown(tmp_path).split("### Wall time per notebook")[1]
    assert "01_dataset.ipynb" in table and REPORT_NOTEBOOK not in table, "its own record is the previous run's"


def test_the_readmes_results_block_is_the_reports_headline_and_points_to_the_whole():
    """The README carries Table 1, the claims' count and the push from the committed tables; the whole
    report (each claim, DAgger, Table 2, the wall times) stays in ``08_summary.md``."""
    from safediff_core.paths import ProjectPaths
    from safediff_core.studies.report import readme_results_markdown, results_markdown

    figures = ProjectPaths.find().figures
    block, whole = readme_results_markdown(figures), results_markdown(figures)
    for heading in ("### Table 1 (simulation)", "### Disturbance (Q2"):
        assert heading in block and heading in whole
    assert "The paper's claims on our numbers" in block and "`figures/08_summary.md`" in block
    for detail in ("### On-policy data", "### Table 2 analogue", "### Wall time per notebook"):
        assert detail not in block and detail in whole, detail
    table1 = whole.split("### Table 1 (simulation)")[1].split("###")[0]
    assert table1.strip() in block, "the README's Table 1 is the report's, not another reading"
