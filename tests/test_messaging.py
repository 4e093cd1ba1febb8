"""Messaging across OS processes (paper sections 3.2 and 5): synchronous writes into the receiver's queues over TCP,
acknowledged after fsync, retried until acknowledged, duplicates dropped, order per sender kept."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import pytest

from flyaq.generators.runtime import flyaq_runtime as rt

RECEIVER = r"""
import json, sys, time
from flyaq.generators.runtime import flyaq_runtime as rt
store, port, expect = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
mb = rt.Mailbox('r', '127.0.0.1', port, store).start()
print('ready', flush=True)
deadline = time.monotonic() + 90
while len(mb.messages()) < expect and time.monotonic() < deadline:
    time.sleep(0.02)
time.sleep(0.5)  # let the last acknowledgements go out
print(json.dumps([[m['from'], m['name']] for m in mb.messages()]), flush=True)
mb.stop()
"""

SENDER = r"""
import sys
from flyaq.generators.runtime import flyaq_runtime as rt
port, ident, n = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
swarm = rt.Swarm({'drones': [{'id': 'r', 'endpoint': '127.0.0.1:%d' % port}]})
ms = rt.Messenger(ident, swarm)
for i in range(n):
    ms.send(['r'], 'done', '%s-%d' % (ident, i), timeout=0)
ok = ms.flush(90)
print('sent' if ok else 'timeout', flush=True)
ms.close()
"""

HOVER = r"""
import sys
from flyaq.generators.runtime import flyaq_runtime as rt
store, port = sys.argv[1], int(sys.argv[2])
alts = [[x for x in a.split(',') if x] for a in sys.argv[3:]]
mb = rt.Mailbox('r', '127.0.0.1', port, store).start()
print('ready', flush=True)
print('released %d' % mb.wait_any(alts), flush=True)
mb.stop()
"""


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Procs:
    def __init__(self):
        self.procs = []

    def start(self, code, *args):
        p = subprocess.Popen([sys.executable, "-c", code, *map(str, args)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        self.procs.append(p)
        return p

    def kill_all(self):
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            try:
                p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                pass


@pytest.fixture
def procs():
    ps = Procs()
    yield ps
    ps.kill_all()


def wait_line(p, prefix, timeout=30):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = p.stdout.readline()
        if line.startswith(prefix):
            return line.strip()
        if not line and p.poll() is not None:
            raise AssertionError(f"process ended: {p.stderr.read()[-2000:]}")
    raise AssertionError(f"no {prefix!r} line within {timeout} s")


def received(p):
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err[-2000:]
    return json.loads(out.strip().splitlines()[-1])


def store_lines(store):
    if not os.path.exists(store):
        return []
    with open(store) as fh:
        return [json.loads(x) for x in fh if x.strip()]


def test_receiver_starting_late_loses_nothing(procs, tmp_path):
    port, store = free_port(), str(tmp_path / "q" / "r.jsonl")
    sender = procs.start(SENDER, port, "d1", 40)
    time.sleep(1.0)  # the sender is retrying against a closed port
    assert sender.poll() is None
    recv = procs.start(RECEIVER, store, port, 40)
    assert wait_line(sender, "sent", 60) == "sent"
    assert received(recv) == [["d1", f"d1-{i}"] for i in range(40)]


def test_receiver_restart_loses_nothing_and_keeps_order(procs, tmp_path):
    port, store = free_port(), str(tmp_path / "r.jsonl")
    n = 300
    recv = procs.start(RECEIVER, store, port, n)
    wait_line(recv, "ready")
    sender = procs.start(SENDER, port, "d1", n)
    deadline = time.monotonic() + 30
    while len(store_lines(store)) < 30 and time.monotonic() < deadline:
        time.sleep(0.005)
    recv.kill()  # SIGKILL mid-stream: no clean shutdown
    recv.communicate(timeout=10)
    got_before = len(store_lines(store))
    assert 30 <= got_before < n
    time.sleep(0.5)
    recv2 = procs.start(RECEIVER, store, port, n)
    assert wait_line(sender, "sent", 90) == "sent"
    assert received(recv2) == [["d1", f"d1-{i}"] for i in range(n)]
    ids = [(r["msg"]["from"], r["msg"]["id"]) for r in store_lines(store) if r["op"] == "recv"]
    assert len(ids) == len(set(ids)) == n


def test_duplicates_dropped_even_after_restart(procs, tmp_path):
    port, store = free_port(), str(tmp_path / "r.jsonl")
    frame = {"t": "msg", "from": "d2", "id": "boot.1", "kind": "done", "name": "done_T0_d2"}
    for round_ in range(2):
        recv = procs.start(RECEIVER, store, port, 2)  # expects 2, gets 1: ends after its deadline, so kill it
        wait_line(recv, "ready")
        with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
            for _ in range(3):
                rt.send_frame(s, frame)
                assert rt.recv_frame(s) == {"t": "ack", "id": "boot.1"}
        recv.kill()
        recv.communicate(timeout=10)
    recs = [r for r in store_lines(store) if r["op"] == "recv"]
    assert len(recs) == 1 and recs[0]["msg"]["name"] == "done_T0_d2"


def test_order_per_sender_with_concurrent_senders(procs, tmp_path):
    port, store = free_port(), str(tmp_path / "r.jsonl")
    recv = procs.start(RECEIVER, store, port, 150)
    wait_line(recv, "ready")
    senders = [procs.start(SENDER, port, ident, 50) for ident in ("a", "b", "c")]
    for s in senders:
        assert wait_line(s, "sent", 60) == "sent"
    got = received(recv)
    assert len(got) == 150
    for ident in ("a", "b", "c"):
        assert [name for who, name in got if who == ident] == [f"{ident}-{i}" for i in range(50)]


def _swarm(port):
    return rt.Swarm({"drones": [{"id": "r", "endpoint": f"127.0.0.1:{port}"}]})


def test_hover_released_only_when_all_messages_arrived(procs, tmp_path):
    port, store = free_port(), str(tmp_path / "r.jsonl")
    hover = procs.start(HOVER, store, port, "done_a,done_b,m")
    wait_line(hover, "ready")
    ms = rt.Messenger("d2", _swarm(port))
    try:
        assert ms.send(["r"], "done", "done_a", timeout=20) == []
        assert ms.send(["r"], "ground", "other", timeout=20) == []
        assert ms.send(["r"], "done", "done_b", timeout=20) == []
        time.sleep(0.8)
        assert hover.poll() is None  # still hovering: 'm' is missing
        assert ms.send(["r"], "ground", "m", timeout=20) == []
        assert wait_line(hover, "released", 20) == "released 0"
    finally:
        ms.close()


def test_notify_track_waits_for_whichever_comes(procs, tmp_path):
    port, store = free_port(), str(tmp_path / "r.jsonl")
    hover = procs.start(HOVER, store, port, "m", "m_prime")
    wait_line(hover, "ready")
    ms = rt.Messenger("ground", _swarm(port))
    try:
        assert ms.send(["r"], "ground", "m_prime", timeout=20) == []
        assert wait_line(hover, "released", 20) == "released 1"
        hover.communicate(timeout=20)
    finally:
        ms.close()
    # taking is persisted: a restarted receiver does not see 'm_prime' again, so it waits for the next one
    hover2 = procs.start(HOVER, store, port, "m", "m_prime")
    wait_line(hover2, "ready")
    time.sleep(0.5)
    assert hover2.poll() is None


def test_ground_station_receives_reports_and_declares_found(tmp_path):
    gport, dport = free_port(), free_port()
    swarm = rt.Swarm({"drones": [{"id": "d1", "endpoint": f"127.0.0.1:{dport}"}],
                      "ground_station": {"endpoint": f"127.0.0.1:{gport}"}, "queue_dir": str(tmp_path)},
                     str(tmp_path / "swarm.json"))
    gs = rt.GroundStation(swarm).start()
    mission = rt.Mission("d1", swarm)
    try:
        mission.report("hotspot at 44,11")
        mission.notify([], "done_PGT_d1", ground=True)
        got = gs.wait_for(lambda m: m["kind"] == "done", 20)
        assert got[0]["name"] == "done_PGT_d1" and got[0]["from"] == "d1"
        assert gs.wait_for(lambda m: m["kind"] == "report", 20)[0]["name"] == "hotspot at 44,11"
        assert not mission.guard(("found", ""))
        assert gs.declare_found("", timeout=20) == []
        assert mission.guard(("found", "")) and mission.guard(("not", ("found", "tg"))) is True
        assert gs.send_track("m", timeout=20) == []
        assert mission.hover(["m"]) == 0
    finally:
        mission.close()
        gs.stop()
