"""Run-history rules of the workspace (no Textual): nothing a user saved or ran is lost
by surprise, and a run has one number from its start to its record."""

from __future__ import annotations

from types import SimpleNamespace

from auvtui.sessions.files import example_path, load_session, save_session
from auvtui.sessions.session import default_session
from auvtui.tui.state.runs import RunRecord, read_runs, runs_path, write_runs
from auvtui.tui.state.workspace import Workspace


def record(number: int) -> RunRecord:
    return RunRecord(number, "2026-12-18T10:00:00Z", {"solver": "ols", "derivatives": "paper"}, {}, {})


def saved(tmp_path, name: str, runs: int) -> object:
    path = tmp_path / name
    save_session(default_session(), path)
    if runs:
        write_runs(runs_path(path), [record(k + 1) for k in range(runs)])
    return path


def test_save_as_over_a_file_names_the_run_history_it_replaces(tmp_path):
    mine = saved(tmp_path, "mine.yaml", runs=2)
    ws = Workspace(default_session())  # a new session with one run of its own
    ws.runs.append(record(1))
    question = ws.overwrite_question(mine)
    assert question is not None and question.startswith(f"{mine} exists. Overwrite it?")
    assert "mine.runs.yaml is replaced too: its 2 runs are lost" in question
    assert "this session's 1 run takes its place" in question
    assert ws.save_to(mine) is None
    assert [r.number for r in read_runs(runs_path(mine))] == [1] and ws.unsaved_runs == 0

    # a session without runs: the old history goes (it is not this session's), said first
    other = saved(tmp_path, "other.yaml", runs=1)
    ws = Workspace(default_session())
    question = ws.overwrite_question(other)
    assert question is not None and "its 1 run is lost (this session has no runs: it is removed)" in question
    assert ws.save_to(other) is None
    assert not runs_path(other).exists()

    # a history left without its session file is asked about too; a new file is not
    orphan = saved(tmp_path, "orphan.yaml", runs=3)
    orphan.unlink()
    question = Workspace(default_session()).overwrite_question(orphan)
    assert question is not None and "its 3 runs are lost" in question
    assert Workspace(default_session()).overwrite_question(tmp_path / "new.yaml") is None

    # save as onto the session's own file: its history is the workspace's, nothing lost
    ws = Workspace(load_session(mine))
    assert [r.number for r in ws.runs] == [1]
    assert ws.overwrite_question(mine) == f"{mine} exists. Overwrite it?"
    assert ws.save_to(mine) is None and len(read_runs(runs_path(mine))) == 1


def test_an_unreadable_history_is_never_written_over(tmp_path):
    path = saved(tmp_path, "mine.yaml", runs=0)
    runs_path(path).write_text("not: [a history\n", encoding="utf-8")
    ws = Workspace(load_session(path))
    assert ws.history_error
    ws.runs.append(record(1))
    assert "could not be read" in (ws.save_history() or "")
    error = ws.save_to(path)
    assert error is not None and "run history not written: it could not be read" in error
    assert runs_path(path).read_text(encoding="utf-8") == "not: [a history\n"
    assert ws.unsaved_runs == 1


def test_runs_in_no_history_file_are_counted_and_asked_about(tmp_path):
    example = Workspace(load_session("paper-experiment"))
    assert example.unsaved_question() is None
    example.runs += [record(1), record(2)]
    assert example.save_history() is None  # a bundled example keeps no history
    assert example.unsaved_runs == 2
    assert example.unsaved_question() == "2 runs of this session are in no history file and would be lost"
    example.set_modified(True)
    assert example.unsaved_question() == (
        "The session has unsaved changes, and 2 runs of this session are in no history file (lost unless saved)"
    )
    new = Workspace(default_session())
    new.runs.append(record(1))
    assert new.unsaved_question() == "1 run of this session is in no history file and would be lost"
    assert new.save_to(tmp_path / "new.yaml") is None
    assert new.unsaved_runs == 0 and new.unsaved_question() is None

    # a session of the user's: each finished run is written, nothing to ask
    ws = Workspace(load_session(saved(tmp_path, "mine.yaml", runs=1)))
    assert ws.unsaved_question() is None
    ws.runs.append(record(2))
    assert ws.unsaved_runs == 1
    assert ws.save_history() is None and ws.unsaved_question() is None
    assert ws.load("paper-experiment") is None  # opening another: its own (empty) history
    assert ws.runs == [] and ws.unsaved_runs == 0


def test_a_run_keeps_one_number_after_opening_another_session(tmp_path, monkeypatch):
    monkeypatch.setattr(
        RunRecord,
        "from_result",
        classmethod(lambda cls, number, session, result, seconds=0.0: record(number)),
    )
    result = SimpleNamespace(identification=SimpleNamespace(dofs=()))
    ws = Workspace(load_session("paper-experiment"))
    ws.start_run()
    ws.finish_run(result)
    ws.start_run()
    ws.stop_run("cancelled", "cancelled")
    assert ws.load(str(saved(tmp_path, "mine.yaml", runs=2))) is None
    token = ws.start_run()
    assert ws.run_number == 3 and token != ws.run_number  # the worker token is not the number
    assert ws.finish_run(result).number == 3
    ws.start_run()
    assert ws.run_number == 4


def test_vehicle_limits_skip_logs():
    """A log session (the bundled trial-logs) asked which maneuvers another vehicle
    refuses: a log was flown already and has no limits to check (it raised
    AttributeError: 'LogEntry' object has no attribute 'check_limits')."""
    from auvtui.tui.state.workspace import Workspace

    ws = Workspace(load_session("trial-logs"), example_path("trial-logs"))
    assert ws.vehicle_conflicts("npsauv2") == []
    lists = ws.clamped_maneuvers("npsauv2")
    assert lists["training"] == ws.session.training
    assert lists["validation"] == ws.session.validation
