"""Waiting on the ground (issue 15, item 6): a drone whose first task waits for another task's messages waits for
them before it takes off, takes off when the schedule says they are one flight away (or when they arrive, if
earlier), and its Hovers in the air time out from the schedule and its spare energy, not after a fixed 900 s."""

from __future__ import annotations

import threading
import time

import pytest
from helpers.cli import run_cli
from helpers.flights import read_csv
from helpers.missions import sequenced_mission
from helpers.qbl import chain_ops

from flyaq.models.elements import value_of
from flyaq.summary import drone_speeds, release_times, summarize_qbl
from flyaq.transform import build_models
from flyaq.transformations.schedule import MIN_MARGIN_S, ground_waits


def _first_ops(dbs):
    return chain_ops(dbs, limit=3)


def test_the_waiting_drone_takes_off_one_flight_before_its_messages(ws):
    b = sequenced_mission(ws)
    models = build_models(ws, b.mission)
    qbl = models.qbl
    dbs = {d.drone.name: d for d in qbl.behaviours}
    # d1 has nothing to wait for: it takes off at once; d2 waits on the ground for done(first,d1), then takes off
    assert _first_ops(dbs["d1"])[0].eClass.name == "TakeOff"
    assert ground_waits(dbs["d1"]) is None
    wait = ground_waits(dbs["d2"])
    assert wait is not None and [m.name for m in wait.messages] == ["done(first,d1)"]
    assert _first_ops(dbs["d2"])[1].eClass.name == "TakeOff"
    # the take-off time: the message's estimated time minus the flight from the ground to the task's entry
    speeds = drone_speeds(b.mission)
    release = release_times(qbl, speeds)["done(first,d1)"]
    rows = {r.drone: r for r in summarize_qbl(qbl, speeds)}
    segs = rows["d2"].segments
    entry = next(s for s in segs[1:] if s.op == "Hover" and s.messages)
    flight = entry.start - segs[0].end
    assert release > flight > 5.0
    assert wait.takeOffAt == pytest.approx(release - flight, abs=0.1)
    # so the estimate has d2 on the ground for the wait and at the entry as the message comes
    assert segs[0].wait == pytest.approx(wait.takeOffAt, abs=1e-6)
    assert entry.wait < 0.2
    # the Hover in the air times out after its planned wait plus the sortie's spare energy (here: plenty)
    hover = value_of(next(t for t in dbs["d2"].transitions if t.operation is not wait and
                          t.operation.eClass.name == "Hover" and len(t.operation.messages)), "operation")
    assert hover.eIsSet("timeout") and not hover.eIsSet("takeOffAt")
    endurance, reserve = float(b.model.endurance), float(b.model.reserve)
    sortie = segs[-1].end - segs[0].end
    assert endurance * (1 - reserve) - sortie - 1.0 <= hover.timeout <= endurance * (1 - reserve)
    assert hover.timeout >= entry.wait + MIN_MARGIN_S


def test_the_checker_accepts_the_wait_on_the_ground(ws, tmp_path):
    b = sequenced_mission(ws)
    src = b.save(tmp_path / "mission.xmi")
    out = tmp_path / "plan"
    r = run_cli("transform", src, "-o", out)
    assert r.returncode == 0, r.stderr
    text = (out / "scripts" / "d2.py").read_text()
    assert "m.ground_wait(['done(first,d1)'], " in text and "timeout=" in text
    assert "m.ground_wait(" not in (out / "scripts" / "d1.py").read_text()
    r = run_cli("check", out)
    assert r.returncode == 0, r.stdout + r.stderr


class _Clock:
    """A vehicle clock the test moves by hand."""

    t_vehicle = 0.0

    def now(self):
        return self.t_vehicle


class _Box:
    def __init__(self):
        self.cond = threading.Condition()
        self.queued = set()

    def _find(self, name, kinds):
        return ("d1", {"name": name}) if name in self.queued else None


def _mission():
    import flyaq.generators.runtime.flyaq_runtime as rt

    m = rt.Mission.__new__(rt.Mission)
    m.t = dict(rt.DEFAULT_TIMEOUTS)
    m.clock, m.mailbox, m.lost, m.event_log, m.vehicle = _Clock(), _Box(), {}, None, None
    m.lockstep = None  # no simulator to keep in lock step in this bare rig
    m.check = lambda: None  # the heartbeat and failsafe checks have their own tests; no vehicle here
    return m


def _run_in_thread(fn):
    done = threading.Event()
    threading.Thread(target=lambda: (fn(), done.set()), daemon=True).start()
    return done


def test_runtime_ground_wait_ends_at_the_take_off_time_or_when_the_messages_came():
    m = _mission()
    done = _run_in_thread(lambda: m.ground_wait(["done(first,d1)"], 100.0))
    time.sleep(0.2)
    m.clock.t_vehicle = 99.0
    assert not done.wait(0.3)  # not yet: neither the time nor the message
    m.clock.t_vehicle = 100.5
    assert done.wait(2.0)  # the scheduled take-off time
    # the message first: the wait ends at once, and leaves the message for the entry Hover (nothing consumed)
    m = _mission()
    done = _run_in_thread(lambda: m.ground_wait(["done(first,d1)"], 1e6))
    time.sleep(0.2)
    assert not done.is_set()
    m.mailbox.queued.add("done(first,d1)")
    assert done.wait(2.0)
    assert "done(first,d1)" in m.mailbox.queued


@pytest.mark.slow
def test_flown_the_waiting_drone_stays_on_the_ground_and_lands_with_its_reserve(ws, tmp_path):
    from flyaq.simulate import simulate

    b = sequenced_mission(ws)
    src = b.save(tmp_path / "mission.xmi")
    out = tmp_path / "plan"
    assert run_cli("transform", src, "-o", out).returncode == 0
    res = simulate(out, speedup=40.0, timeout=1200.0)
    assert res.code == 0, res.problems
    events = read_csv(out / "events.csv")
    start = next(float(e["time"]) for e in events if e["drone"] == "d2" and e["kind"] == "state")
    sent = next(float(e["time"]) for e in events if e["drone"] == "d1" and e["kind"] == "sent"
                and "done(first,d1)" in e["detail"])
    rows = read_csv(out / "telemetry.csv")
    d2 = [r for r in rows if r["drone"] == "d2"]
    took_off = next(float(r["time"]) for r in d2 if r["armed"] == "1")
    # on the ground, disarmed, for the whole wait: until the scheduled take-off, well after the start
    assert all(float(r["altitude"]) < 0.5 for r in d2 if float(r["time"]) < took_off)
    assert took_off - start > 30.0
    assert took_off < sent  # it took off before the message came, to be at the entry when it does
    reserve = 100.0 * float(b.model.reserve)
    for name in ("d1", "d2"):
        mine = [r for r in rows if r["drone"] == name]
        assert mine[-1]["armed"] == "0" and float(mine[-1]["altitude"]) < 0.5
        assert float(mine[-1]["battery"]) >= reserve, (name, mine[-1]["battery"])
    r = run_cli("check", out, "--telemetry")
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_checker_does_not_take_the_ground_wait_for_the_messages(ws, tmp_path):
    """The ground wait may end at its take-off time before the messages: a plan whose entry Hover no longer waits
    for them (hand-edited) flies the task unenabled, and the checker says so."""
    b = sequenced_mission(ws)
    src = b.save(tmp_path / "mission.xmi")
    out = tmp_path / "plan"
    assert run_cli("transform", src, "-o", out).returncode == 0
    qbl = out / "mission.qbl.xmi"
    text = qbl.read_text()
    entry = [line for line in text.splitlines() if 'xsi:type="qbl:Hover"' in line and "timeout=" in line]
    assert len(entry) == 1
    qbl.write_text(text.replace(entry[0], entry[0].replace(' messages="//@messages.0"', "")))
    r = run_cli("check", out)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "flies task second without first waiting" in r.stdout
