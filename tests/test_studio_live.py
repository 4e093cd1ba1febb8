"""The studio's live feed (GET /api/live, server-sent events) against uvicorn on 127.0.0.1: a thread writes the
rows flyaq simulate writes (stamped with the plan's digest, flushed as it goes, a row split across two writes)
under the run lock and waits for each batch to reach the client before the next, so the feed is shown to be live,
not a buffered replay; then releases the lock and the feed ends. No token, or a file of another plan: refused."""

import json
import shutil
import threading

import httpx
import pytest

from flyaq.export.plan import load_plan_data
from flyaq.planfolder import csv_stamp, plan_digest
from flyaq.simulate.procs import lock_plan
from flyaq.simulate.run import EVENT_COLUMNS, TELEMETRY_COLUMNS
from flyaq.studio.cli import serve_in_thread
from flyaq.studio.session import Session
from flyaq.workspace import Workspace

from helpers import EXAMPLES
from helpers.studio import TOKEN


@pytest.fixture()
def studio(tmp_path, example_plans):
    shutil.copy(EXAMPLES / "public_event" / "mission.xmi", tmp_path / "pe.xmi")
    plan = tmp_path / "public_event-plan"
    shutil.copytree(example_plans("public_event"), plan)
    session = Session(tmp_path, mission="pe.xmi")
    url, stop = serve_in_thread(session, token=TOKEN)
    yield plan, url
    stop()
    session.close()


def messages(response):
    """(event, data) pairs of an SSE response, as they arrive; comments skipped."""
    kind = None
    for line in response.iter_lines():
        if line.startswith("event: "):
            kind = line[len("event: "):]
        elif line.startswith("data: "):
            yield kind, json.loads(line[len("data: "):])


def _open(path, digest, columns):
    fh = open(path, "w", encoding="utf-8", newline="")
    fh.write(csv_stamp(digest) + ",".join(columns) + "\n")
    fh.flush()
    return fh


def test_the_feed_follows_a_run_live_in_order_and_ends_with_the_lock(studio):
    plan, url = studio
    drones = load_plan_data(Workspace(), plan).drones
    batches = [[(s.end, d.name, s.to) for d in drones for s in d.segments[k:k + 1]] for k in range(4)]
    got = threading.Event()
    lock = lock_plan(plan)
    failures = []

    def fly():
        try:
            tele = _open(plan / "telemetry.csv", plan_digest(plan), TELEMETRY_COLUMNS)
            ev = _open(plan / "events.csv", plan_digest(plan), EVENT_COLUMNS)
            for k, batch in enumerate(batches):
                for t, name, p in batch:
                    row = f"{t:.3f},{name},{p[1]:.8f},{p[0]:.8f},{p[2]:.2f},0,5,AUTO,1,{90 - k}\n"
                    tele.write(row[:10])  # half a row: the feed must wait for its end
                    tele.flush()
                    tele.write(row[10:])
                ev.write(f"{batch[0][0]:.3f},{batch[0][1]},state,\"batch {k}, <b>\",0,0,0\n")
                tele.flush()
                ev.flush()
                assert got.wait(20), f"batch {k} did not reach the client"
                got.clear()
        except Exception as exc:  # reported by the test thread
            failures.append(exc)
        finally:
            lock.close()  # the run ended

    writer = threading.Thread(target=fly, daemon=True)
    received = []
    with httpx.Client(headers={"X-Flyaq-Token": TOKEN}, timeout=30) as client:
        with client.stream("GET", url + "api/live") as r:
            assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
            assert "connect-src 'self'" in r.headers["content-security-policy"]
            writer.start()
            for kind, data in messages(r):
                received.append((kind, data))
                if kind == "flight":
                    got.set()
    writer.join(10)
    assert not failures, failures
    assert received[-1] == ("end", {"reason": "the run ended"})
    flights = [d for k, d in received if k == "flight"]
    assert [f["detail"] for f in flights] == [f"batch {k}, <b>" for k in range(4)]  # in order, as data
    positions = [d for k, d in received if k == "position"]
    for d in drones:
        mine = [p for p in positions if p["drone"] == d.name]
        assert [p["t"] for p in mine] == sorted(p["t"] for p in mine)
        last = d.segments[3].to
        assert mine[-1]["latlng"] == [round(last[1], 8), round(last[0], 8)] and mine[-1]["battery"] == 87
        assert mine[-1]["mode"] == "AUTO" and mine[-1]["alt"] == round(last[2], 2)


def test_no_token_or_another_plans_files_are_refused(studio):
    plan, url = studio
    assert httpx.get(url + "api/live", timeout=10).status_code == 403
    lock = lock_plan(plan)
    try:
        _open(plan / "telemetry.csv", "0" * 64, TELEMETRY_COLUMNS).close()
        r = httpx.get(url + "api/live", headers={"X-Flyaq-Token": TOKEN}, timeout=10)
    finally:
        lock.close()
    events = list(messages(r))
    assert events[-1][0] == "refused" and "another plan" in events[-1][1], events


def _collect(folder, disconnected_after=None, **kw):
    import asyncio

    from flyaq.studio.live import live_stream

    turns = []

    async def gone():
        turns.append(1)
        return disconnected_after is not None and len(turns) > disconnected_after

    async def run():
        return [chunk async for chunk in live_stream(folder, gone, poll=0.01, **kw)]

    return asyncio.run(run()), len(turns)


def test_the_feed_is_bounded_by_the_client_and_by_a_run_that_never_starts(example_plans, tmp_path):
    plan = tmp_path / "plan"
    shutil.copytree(example_plans("public_event"), plan)
    lock = lock_plan(plan)  # a run flying forever: only the client's leaving ends the feed
    try:
        chunks, turns = _collect(plan, disconnected_after=5, heartbeat=0.0)
    finally:
        lock.close()
    assert turns == 6 and chunks[0].startswith(b":") and b": heartbeat\n\n" in chunks
    assert not any(c.startswith(b"event:") for c in chunks)
    chunks, _ = _collect(plan, wait_start=0.05)  # no run holds the lock
    assert chunks[-1] == b'event: end\ndata: {"reason":"no flyaq simulate started"}\n\n'


def test_only_whole_rows_of_this_run_are_read(example_plans, tmp_path):
    import os

    from flyaq.studio.live import CsvTail

    plan = tmp_path / "plan"
    shutil.copytree(example_plans("public_event"), plan)
    fh = _open(plan / "events.csv", plan_digest(plan), EVENT_COLUMNS)
    tail = CsvTail(plan, "events.csv")
    fh.write('1.000,d1,state,"a, b')  # a row being written: not read yet
    fh.flush()
    assert tail.rows() == []
    fh.write('",0,0,0\n2.000,d2,photo,x,1,2,3\n')
    fh.flush()
    assert [(r["drone"], r["detail"]) for r in tail.rows()] == [("d1", "a, b"), ("d2", "x")]
    assert tail.rows() == []
    fh.close()
    # a file older than the run lock was left by an earlier run: not read until the new run rewrites it
    st = os.stat(plan / "events.csv")
    assert CsvTail(plan, "events.csv").rows(not_before_ns=st.st_mtime_ns + 1) == []


def test_a_client_that_leaves_ends_its_feed_on_the_server(studio, monkeypatch):
    import time

    import flyaq.studio.live as live

    plan, url = studio
    probes = []
    real = live.run_is_flying
    monkeypatch.setattr(live, "run_is_flying", lambda folder: probes.append(1) or real(folder))
    lock = lock_plan(plan)  # a run that never ends: only the client's leaving can end the feed
    try:
        with httpx.Client(headers={"X-Flyaq-Token": TOKEN}, timeout=10) as client:
            with client.stream("GET", url + "api/live") as r:
                lines = r.iter_lines()  # kept: a dropped iterator closes the response
                next(lines)
                deadline = time.monotonic() + 10
                while len(probes) < 3:  # it polls (every 0.25 s)
                    assert time.monotonic() < deadline, "the feed does not poll"
                    time.sleep(0.05)
        deadline = time.monotonic() + 5
        while True:  # within a few polls of the client leaving, the polling stops for good
            seen = len(probes)
            time.sleep(1.0)
            if len(probes) == seen:
                break
            assert time.monotonic() < deadline, "the feed kept polling after its client left"
    finally:
        lock.close()
