"""The QBL of a large plan saved by a forked process (flyaq.background): the same bytes, and a failure of that
process is an error that leaves nothing written."""

import os
import signal

import pytest

from helpers import EXAMPLES

import flyaq.transform as T
from flyaq.errors import FlyaqError
from flyaq.resources import ModelSet
from flyaq.workspace import Workspace

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")

MISSION = EXAMPLES / "public_event" / "mission.xmi"


@pytest.fixture()
def forced(monkeypatch):
    """Every transform saves its QBL in the background (the example is small; pytest may run other threads)."""
    jobs = []
    real = T.save_in_background

    def recording(*args):
        job = real(*args)
        jobs.append(job)
        return job

    monkeypatch.setattr(T, "BACKGROUND_SAVE_MIN_ELEMENTS", 0)
    monkeypatch.setattr(T, "can_fork", lambda: True)
    monkeypatch.setattr(T, "save_in_background", recording)
    return jobs


def break_saving(monkeypatch, file_name, what_happens):
    """ModelSet.save runs ``what_happens()`` instead of saving ``file_name`` (the forked child inherits it)."""
    real_save = ModelSet.save

    def save(self, root, path, *a, **k):
        if path.name == file_name:
            what_happens()
        return real_save(self, root, path, *a, **k)

    monkeypatch.setattr(ModelSet, "save", save)


def raise_(exc):
    raise exc


def test_background_save_writes_the_bytes_of_the_in_place_save(tmp_path, forced, monkeypatch):
    reports = []
    res = T.transform(Workspace(), MISSION, tmp_path / "bg", scripts=False,
                      while_writing=lambda r: reports.append(r.qbl.mission) or "report")
    # one child wrote Divide, Appr and Cover while MML2QBL ran, another the QBL while the report was made
    assert [sorted(p.name for p in job.paths) for job in forced] == [["appr.xmi", "cover.xmi", "divide.xmi"],
                                                                      ["mission.qbl.xmi"]]
    assert all(job.done for job in forced)
    assert res.report == "report" and reports == ["public_event"]
    monkeypatch.setattr(T, "can_fork", lambda: False)
    T.transform(Workspace(), MISSION, tmp_path / "here", scripts=False)
    assert len(forced) == 2
    for name in T.OUTPUT_FILES:
        assert (tmp_path / "bg" / name).read_bytes() == (tmp_path / "here" / name).read_bytes(), name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bg", "here"]  # no temporary folder left


def test_a_failing_background_save_is_an_error_and_nothing_is_written(tmp_path, forced, monkeypatch):
    break_saving(monkeypatch, "mission.qbl.xmi", lambda: raise_(OSError("disk full (test)")))
    out = tmp_path / "out"
    with pytest.raises(FlyaqError, match=r"mission\.qbl\.xmi: not written: disk full \(test\)"):
        T.transform(Workspace(), MISSION, out, scripts=False)
    assert len(forced) == 2 and all(job.done for job in forced)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_killed_background_save_is_an_error_and_nothing_is_written(tmp_path, forced, monkeypatch):
    # the writing process dies (out of memory, killed)
    break_saving(monkeypatch, "mission.qbl.xmi", lambda: os.kill(os.getpid(), signal.SIGKILL))
    out = tmp_path / "out"
    with pytest.raises(FlyaqError, match=r"mission\.qbl\.xmi: not written: the writing process was killed by "
                                         r"signal 9"):
        T.transform(Workspace(), MISSION, out, scripts=False)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_an_error_while_the_background_save_runs_stops_it(tmp_path, forced):
    def boom(result):
        raise RuntimeError("report failed (test)")

    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="report failed"):
        T.transform(Workspace(), MISSION, out, scripts=False, while_writing=boom)
    for job in forced:
        assert job.done
        with pytest.raises(ChildProcessError):
            os.waitpid(job.pid, os.WNOHANG)  # reaped: no zombie left
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_failing_cover_writer_names_its_file(tmp_path, forced, monkeypatch):
    break_saving(monkeypatch, "appr.xmi", lambda: raise_(OSError("no space (test)")))
    out = tmp_path / "out"
    with pytest.raises(FlyaqError, match=r"^appr\.xmi: not written: no space \(test\)$"):
        T.transform(Workspace(), MISSION, out, scripts=False)
    assert not out.exists() and list(tmp_path.iterdir()) == []
