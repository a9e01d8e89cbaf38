"""The studies' one results log: resumable, atomic, every row stamped with the commit taken before its work."""

from __future__ import annotations

import json

import pytest

from safediff_core.errors import ConfigError
from safediff_core.utils import results_log
from safediff_core.utils.results_log import ResultsLog


def _key(row):
    return (row["cell"], row["seed"])


def test_a_row_is_written_when_its_work_ends_and_a_new_log_resumes_after_it(tmp_path, monkeypatch):
    commits = iter(["before-work", "never"])
    monkeypatch.setattr(results_log, "git_commit", lambda: next(commits))
    path = tmp_path / "sub" / "study.json"
    log = ResultsLog(path, _key)
    with log.entry(("a", 0)) as row:
        row |= {"cell": "a", "seed": 0, "score": 1.5}
    assert json.loads(path.read_text()) == [{"cell": "a", "seed": 0, "score": 1.5, "commit": "before-work"}]
    again = ResultsLog(path, _key)
    assert ("a", 0) in again and ("a", 1) not in again and len(again) == 1
    with pytest.raises(ValueError, match="logged already"), again.entry(("a", 0)):
        pass


def test_work_that_fails_logs_nothing_and_keeps_the_rows_before_it(tmp_path, monkeypatch):
    monkeypatch.setattr(results_log, "git_commit", lambda: "c")
    path = tmp_path / "study.json"
    log = ResultsLog(path, _key)
    with log.entry(("a", 0)) as row:
        row |= {"cell": "a", "seed": 0}
    with pytest.raises(RuntimeError, match="killed"), log.entry(("b", 0)) as row:
        row |= {"cell": "b", "seed": 0}
        raise RuntimeError("killed mid-evaluation")
    assert [r["cell"] for r in json.loads(path.read_text())] == ["a"] and ("b", 0) not in log


def test_a_row_that_reads_back_as_another_key_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(results_log, "git_commit", lambda: "c")
    log = ResultsLog(tmp_path / "study.json", _key)
    with pytest.raises(ValueError, match="reads back as"), log.entry(("a", 0)) as row:
        row |= {"cell": "a", "seed": 1}
    assert not (tmp_path / "study.json").exists()


@pytest.mark.parametrize(("text", "message"), [("{not json", "is not valid JSON"), ('{"rows": []}', "a JSON list")])
def test_a_file_that_is_no_results_log_is_one_line_before_any_work(tmp_path, text, message):
    path = tmp_path / "study.json"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        ResultsLog(path, _key)
    assert path.read_text() == text


def test_a_cell_logged_with_other_settings_is_refused_not_reused(tmp_path, monkeypatch):
    monkeypatch.setattr(results_log, "git_commit", lambda: "c")
    log = ResultsLog(tmp_path / "study.json", _key)
    with log.entry(("a", 0)) as row:
        row |= {"cell": "a", "seed": 0, "episodes": 40}
    assert log.done(("a", 0), episodes=40) and not log.done(("b", 0), episodes=150)
    assert log.done(("a", 0), scenario_seed=7), "a row that predates a setting reads as that setting"
    with pytest.raises(ConfigError, match=r"holds \('a', 0\) measured with episodes 40, not episodes 150"):
        ResultsLog(tmp_path / "study.json", _key).done(("a", 0), episodes=150)
