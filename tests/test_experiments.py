"""The command that remakes the committed trial reports (grasplib.sim.experiments): resumable, atomic, checked."""

import json

import pytest

from grasplib.cli import main
from grasplib.sim import experiments as E


@pytest.fixture
def tiny(tmp_path, monkeypatch):
    monkeypatch.setattr(E, "OUT", tmp_path)
    monkeypatch.setattr(E, "REPORTS", {
        "ok": ("--method", "oracle", "--objects", "cube", "--trials", "1", "--hold", "0.5"),
        "bad": ("--method", "oracle", "--objects", "no such object", "--trials", "1"),
    })
    return tmp_path


def test_every_committed_report_has_a_command_and_every_command_names_a_report():
    made = {p.stem for p in E.OUT.glob("*.json")}
    assert made <= set(E.REPORTS), made - set(E.REPORTS)
    for name in E.REPORTS:
        assert E.command(name)[:4] == ["python", "-m", "grasplib", "trials"]


def test_a_report_is_made_then_kept_and_a_failed_run_leaves_nothing(tiny, capsys):
    assert main(["experiments", "ok"]) == 0
    report = json.loads((tiny / "ok.json").read_text())
    assert report["method"] == "oracle" and report["trials"] == 1
    stamp = (tiny / "ok.json").stat().st_mtime_ns
    assert main(["experiments", "ok"]) == 0  # it exists: kept, not remade
    assert (tiny / "ok.json").stat().st_mtime_ns == stamp
    assert "0 of 1 reports to make" in capsys.readouterr().out
    assert main(["experiments", "bad"]) == 1
    assert "bad: FAILED" in capsys.readouterr().out
    assert sorted(p.name for p in tiny.iterdir()) == ["ok.json"]  # no report, no partial file


def test_an_unknown_report_is_refused(tiny, capsys):
    assert main(["experiments", "nope"]) == 2
    assert "unknown report(s) nope" in capsys.readouterr().err


def test_the_drops_are_labelled_before_a_novel_object_report_and_only_then(tiny, monkeypatch, capsys):
    calls = []

    def make_missing(specs, workers):
        calls.append((len(specs), workers))
        return {"drops": 87, "made": 0, "already_made": 87}

    monkeypatch.setattr(E.drop_labelling, "make_missing", make_missing)
    monkeypatch.setitem(E.REPORTS, "novel_ok", E.REPORTS["ok"])
    assert main(["experiments", "ok"]) == 0 and calls == []
    assert main(["experiments", "novel_ok", "--jobs", "2"]) == 0
    assert calls == [(170, 2)]  # the novel-object trials' 170 scenes, labelled as many at a time as the reports
    assert "drop labels: 0 made, 87 already made" in capsys.readouterr().out
