"""The MAVLink links between the drone scripts and their vehicles, as the ground station sees them during a run.

Each drone's script connects to a relay on 127.0.0.1 instead of its vehicle; the relay forwards every byte both
ways over one ``selectors`` thread for the whole swarm. Through it the simulation can

* drop a link for a while (a radio outage: bytes read from either side are discarded, the TCP connections stay up);
* command a vehicle whose script has died (the ground station's SmartRTL), on the same link;
* read the vehicle's telemetry (``parse=True``: HEARTBEAT, GLOBAL_POSITION_INT, SYS_STATUS, SYSTEM_TIME,
  CAMERA_FEEDBACK), which is how an external vehicle (a real ArduPilot SITL) is recorded.

The relay keeps its vehicle connection when the script disconnects, so telemetry goes on after a crash.

Example::

    relays = Relays().start()
    link = relays.add("127.0.0.1", 5760, parse=True)
    link.endpoint        # 'tcp:127.0.0.1:41234' -> give it to the script's --connect
    link.down = True     # outage
    relays.stop()
"""

from __future__ import annotations

import selectors
import socket
import threading
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["Relays", "Link", "parse_tcp"]

CHUNK = 65536
MAX_PENDING = 4 * 1024 * 1024


def parse_tcp(endpoint):
    """'tcp:HOST:PORT' or 'HOST:PORT' -> (host, port)."""
    parts = str(endpoint).split(":")
    if len(parts) == 3 and parts[0] == "tcp":
        parts = parts[1:]
    if len(parts) != 2 or not parts[1].isdigit():
        raise ValueError(f"bad endpoint {endpoint!r}: expected tcp:HOST:PORT")
    return parts[0], int(parts[1])


class Link:
    """One relay: a listening socket for the script, a connection to the vehicle."""

    def __init__(self, relays, upstream, parse):
        self.relays = relays
        self.down = False
        self.parse = parse
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(4)
        self.listener.setblocking(False)
        self.port = self.listener.getsockname()[1]
        self.up = socket.create_connection(upstream, timeout=10.0)
        self.up.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.up.setblocking(False)
        self.client = None
        self.to_up = bytearray()
        self.to_client = bytearray()
        self.closed = False
        self.lock = threading.Lock()
        # telemetry (parse=True)
        self.parser = mavlink.MAVLink(None) if parse else None
        if self.parser is not None:
            self.parser.robust_parsing = True
        self.sysid = None
        self.telemetry = {}  # message type -> latest message
        self.photos = []  # CAMERA_FEEDBACK messages not yet taken
        self.time_boot = None  # (vehicle seconds, wall monotonic) of the latest time_boot_ms
        self.gcs = mavlink.MAVLink(None, srcSystem=254, srcComponent=190)

    @property
    def endpoint(self):
        return f"tcp:127.0.0.1:{self.port}"

    @property
    def connected(self):
        return self.client is not None

    def inject(self, msg):
        """Send a MAVLink message (encoded as the ground station, system 254) to the vehicle."""
        with self.lock:
            self.to_up += msg.pack(self.gcs)
        self.relays.wake()

    def command_rtl(self, sysid):
        m = mavlink.MAVLink_command_long_message(sysid, 1, mavlink.MAV_CMD_DO_SET_MODE, 0,
                                                 mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0, 0, 0, 0, 0)
        self.inject(m)
        self.inject(mavlink.MAVLink_command_long_message(sysid, 1, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0,
                                                         0, 0, 0, 0, 0, 0, 0))

    def command_smart_rtl(self, sysid):
        """SmartRTL (mode 21): the vehicle retraces the path it flew, around every zone the plan went around."""
        self.inject(mavlink.MAVLink_command_long_message(sysid, 1, mavlink.MAV_CMD_DO_SET_MODE, 0,
                                                         mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 21, 0, 0, 0,
                                                         0, 0))

    def take_photos(self):
        with self.lock:
            out, self.photos = self.photos, []
        return out

    def latest(self, mtype):
        with self.lock:
            return self.telemetry.get(mtype)

    def _observe(self, data):
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception:
            return
        with self.lock:
            for m in msgs:
                t = m.get_type()
                if t == "BAD_DATA":
                    continue
                if t == "HEARTBEAT" and m.type == mavlink.MAV_TYPE_GCS:
                    continue
                if self.sysid is None and t == "HEARTBEAT":
                    self.sysid = m.get_srcSystem()
                tb = getattr(m, "time_boot_ms", None)
                if tb is not None:
                    self.time_boot = (tb / 1000.0, time.monotonic())
                if t == "CAMERA_FEEDBACK":
                    self.photos.append(m)
                self.telemetry[t] = m

    def close(self):
        self.closed = True
        for s in (self.client, self.up, self.listener):
            if s is not None:
                try:
                    self.relays.selector.unregister(s)
                except (KeyError, ValueError, OSError):
                    pass
                try:
                    s.close()
                except OSError:
                    pass
        self.client = None


class Relays:
    """Every drone's relay, served by one thread."""

    def __init__(self):
        self.selector = selectors.DefaultSelector()
        self.links = []
        self._r, self._w = socket.socketpair()
        self._r.setblocking(False)
        self.selector.register(self._r, selectors.EVENT_READ, ("wake", None))
        self._stop = threading.Event()
        self._thread = None
        self._lock = threading.Lock()

    def add(self, host, port, parse=False) -> Link:
        link = Link(self, (host, int(port)), parse)
        with self._lock:
            self.links.append(link)
            self.selector.register(link.listener, selectors.EVENT_READ, ("accept", link))
            self.selector.register(link.up, selectors.EVENT_READ, ("up", link))
        self.wake()
        return link

    def wake(self):
        try:
            self._w.send(b"x")
        except OSError:
            pass

    def start(self):
        self._thread = threading.Thread(target=self._run, name="flyaq-relays", daemon=True)
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self.wake()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        for link in self.links:
            link.close()
        self.selector.close()
        self._r.close()
        self._w.close()

    def _run(self):
        while not self._stop.is_set():
            with self._lock:
                for link in self.links:
                    if link.closed:
                        continue
                    with link.lock:
                        want_up = bool(link.to_up)
                    self._interest(link.up, ("up", link), want_up)
                    if link.client is not None:
                        self._interest(link.client, ("client", link), bool(link.to_client))
            try:
                events = self.selector.select(0.2)
            except OSError:
                continue
            for key, mask in events:
                what, link = key.data
                if what == "wake":
                    try:
                        self._r.recv(4096)
                    except OSError:
                        pass
                    continue
                if link.closed:
                    continue
                try:
                    if what == "accept":
                        self._accept(link)
                    elif what == "up":
                        if mask & selectors.EVENT_READ:
                            self._read_up(link)
                        if mask & selectors.EVENT_WRITE and not link.closed:
                            self._write(link.up, link, "to_up")
                    elif what == "client":
                        if mask & selectors.EVENT_READ:
                            self._read_client(link)
                        if mask & selectors.EVENT_WRITE and link.client is not None:
                            self._write(link.client, link, "to_client")
                except OSError:
                    if what == "client":
                        self._drop_client(link)
                    else:
                        link.close()

    def _interest(self, sock, data, write):
        events = selectors.EVENT_READ | (selectors.EVENT_WRITE if write else 0)
        try:
            key = self.selector.get_key(sock)
            if key.events != events:
                self.selector.modify(sock, events, data)
        except (KeyError, ValueError):
            pass

    def _accept(self, link):
        conn, _ = link.listener.accept()
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        if link.client is not None:  # a new script replaces the old connection
            self._drop_client(link)
        link.client = conn
        link.to_client = bytearray()
        self.selector.register(conn, selectors.EVENT_READ, ("client", link))

    def _drop_client(self, link):
        c, link.client = link.client, None
        if c is not None:
            try:
                self.selector.unregister(c)
            except (KeyError, ValueError):
                pass
            c.close()

    def _read_up(self, link):
        data = link.up.recv(CHUNK)
        if not data:
            self._drop_client(link)
            link.close()
            return
        if link.down:
            return
        if link.parser is not None:
            link._observe(data)
        if link.client is not None and len(link.to_client) < MAX_PENDING:
            link.to_client += data

    def _read_client(self, link):
        data = link.client.recv(CHUNK)
        if not data:
            self._drop_client(link)
            return
        if link.down:
            return
        with link.lock:
            link.to_up += data

    def _write(self, sock, link, attr):
        with link.lock:
            buf = getattr(link, attr)
            if not buf:
                return
            n = sock.send(buf)
            del buf[:n]
