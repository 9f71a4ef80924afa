"""``softgrasp demo`` into a folder that holds a run of other settings keeps it beside the new
one instead of failing or deleting it."""

from __future__ import annotations

import pytest

from softgrasp.cli import _demo, main
from softgrasp.errors import RunConfigMismatchError


def test_demo_keeps_an_old_run_of_other_settings_and_starts_afresh(tmp_path, monkeypatch, capsys):
    out = tmp_path / "demo"
    out.mkdir()
    (out / "results.csv").write_text("old results\n")
    (tmp_path / "demo.previous").mkdir()  # an earlier one already kept
    calls = []

    def plan_run(args):
        calls.append(args.out)
        if len(calls) == 1:
            raise RunConfigMismatchError(f"{args.out} holds 50 successful grasps of a "
                                         "different configuration")
        return 0

    monkeypatch.setattr(_demo._plan, "run", plan_run)
    assert main(["demo", "--out", str(out), "--no-progress"]) == 0
    assert calls == [out, out]
    assert (tmp_path / "demo.previous-2" / "results.csv").read_text() == "old results\n"
    assert not out.exists()  # the fake plan wrote nothing; the real one fills it
    assert "kept it as" in capsys.readouterr().out


def test_demo_sets_an_old_run_aside_once_and_reports_a_second_mismatch(tmp_path, monkeypatch):
    def plan_run(args):
        raise RunConfigMismatchError("again")

    monkeypatch.setattr(_demo._plan, "run", plan_run)
    (tmp_path / "demo").mkdir()
    with pytest.raises(RunConfigMismatchError):
        _demo.run(type("A", (), {"out": tmp_path / "demo", "candidates": 50, "workers": 0,
                                 "no_progress": True})())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.previous"]  # moved once
