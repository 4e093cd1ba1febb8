"""MAVLink transport: a TCP server endpoint per vehicle, an optional shared UDP ground-station link, and the
encoders that turn one message into bytes once for every listener.

Everything here is non-blocking and driven by one ``selectors`` loop (see :mod:`flyaq.sitl.simulator`): 50 vehicles
cost one thread, not 50. Each peer has its own parser (a MAVLink 2 parser, which also reads MAVLink 1) and an output
buffer flushed once per loop iteration. A peer that stops reading loses telemetry (``MAX_BUFFER``) rather than
growing memory without bound; replies to its own requests are never dropped.

Protocol version: vehicles speak MAVLink 2 (as ArduPilot's SERIAL0); a peer whose packets have all been MAVLink 1
gets MAVLink 1 (messages with ids above 255 cannot be sent to it).

Example::

    ep = TcpEndpoint("127.0.0.1", 0, on_message)   # on_message(peer, msg)
    ep.port                                         # the bound port
"""

import socket

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["Peer", "TcpEndpoint", "UdpGcs", "Encoder", "parse_endpoint"]

MAX_BUFFER = 256 * 1024
UDP_DATAGRAM = 1400


def parse_endpoint(text):
    """'udp:127.0.0.1:14550' / 'udpout:host:port' / 'host:port' -> (host, port)."""
    parts = text.split(":")
    if len(parts) == 3 and parts[0] in ("udp", "udpout"):
        parts = parts[1:]
    if len(parts) != 2:
        raise ValueError(f"bad endpoint {text!r}: expected udp:HOST:PORT")
    return parts[0], int(parts[1])


class Encoder:
    """Per-vehicle packers (own sequence numbers) for MAVLink 2 and, on demand, MAVLink 1."""

    def __init__(self, sysid, compid):
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav1 = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)

    def v2(self, msg):
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        return buf

    def v1(self, msg):
        if msg.id > 255:
            return None
        buf = msg.pack(self.mav1, force_mavlink1=True)
        self.mav1.seq = (self.mav1.seq + 1) & 0xFF
        return buf


class Peer:
    """One client: a TCP connection or the UDP ground-station address."""

    def __init__(self, sock, addr, udp=False):
        self.sock = sock
        self.addr = addr
        self.udp = udp
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.out = bytearray()
        self.datagrams = []  # UDP: list of bytes, each at most UDP_DATAGRAM long
        self.v1_only = False  # all packets received so far were MAVLink 1
        self.seen_v2 = False
        self.speaks_int = False  # has used MISSION_ITEM_INT / MISSION_REQUEST_INT
        self.closed = False
        self.rx_count = 0

    def feed(self, data):
        """Parse received bytes; returns the good messages."""
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception:  # a malformed stream must not kill the simulator; robust parsing resynchronises
            return []
        good = []
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                continue
            buf = m.get_msgbuf()
            if buf and buf[0] == 0xFD:
                self.seen_v2 = True
                self.v1_only = False
            elif not self.seen_v2:
                self.v1_only = True
            self.rx_count += 1
            good.append(m)
        return good

    def pending(self):
        return len(self.out) + sum(len(d) for d in self.datagrams)

    def queue(self, buf, droppable):
        if buf is None or self.closed:
            return
        if droppable and self.pending() > MAX_BUFFER:
            return
        if self.udp:
            if self.datagrams and len(self.datagrams[-1]) + len(buf) <= UDP_DATAGRAM:
                self.datagrams[-1] += buf
            else:
                self.datagrams.append(bytearray(buf))
        else:
            self.out += buf

    def flush(self):
        if self.closed:
            return
        if self.udp:
            while self.datagrams:
                try:
                    self.sock.sendto(self.datagrams[0], self.addr)
                except BlockingIOError:
                    return
                except OSError:  # e.g. ECONNREFUSED from a GCS that is not listening yet: drop and go on
                    pass
                self.datagrams.pop(0)
            return
        if not self.out:
            return
        try:
            n = self.sock.send(self.out)
        except BlockingIOError:
            return
        except OSError:
            self.close()
            return
        del self.out[:n]

    def close(self):
        if not self.closed:
            self.closed = True
            try:
                self.sock.close()
            except OSError:
                pass


class TcpEndpoint:
    """Listening socket of one vehicle (``tcp:host:port`` as an ArduPilot SITL SERIAL0)."""

    def __init__(self, host, port, selector, on_message, on_accept=None):
        self.on_accept = on_accept
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, port))
        self.sock.listen(8)
        self.sock.setblocking(False)
        self.host = host
        self.port = self.sock.getsockname()[1]
        self.peers = []
        self.selector = selector
        self.on_message = on_message
        selector.register(self.sock, 1, self._accept)  # 1 = EVENT_READ

    @property
    def endpoint(self):
        return f"tcp:{self.host}:{self.port}"

    def _accept(self):
        try:
            conn, addr = self.sock.accept()
        except (BlockingIOError, OSError):
            return
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        peer = Peer(conn, addr)
        self.peers.append(peer)
        self.selector.register(conn, 1, lambda p=peer: self._read(p))
        if self.on_accept is not None:
            self.on_accept(peer)

    def _read(self, peer):
        try:
            data = peer.sock.recv(65536)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self._drop(peer)
            return
        for m in peer.feed(data):
            self.on_message(peer, m)

    def _drop(self, peer):
        try:
            self.selector.unregister(peer.sock)
        except (KeyError, ValueError):
            pass
        peer.close()
        if peer in self.peers:
            self.peers.remove(peer)

    def prune(self):
        for p in [p for p in self.peers if p.closed]:
            self._drop(p)

    def close(self):
        for p in list(self.peers):
            self._drop(p)
        try:
            self.selector.unregister(self.sock)
        except (KeyError, ValueError):
            pass
        self.sock.close()


class UdpGcs:
    """One UDP socket shared by all vehicles: telemetry goes to ``addr``; datagrams from anywhere are commands."""

    def __init__(self, host, addr, selector, on_message):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, 0))
        self.sock.setblocking(False)
        self.peer = Peer(self.sock, addr, udp=True)
        self.selector = selector
        self.on_message = on_message
        selector.register(self.sock, 1, self._read)

    def _read(self):
        while True:
            try:
                data, src = self.sock.recvfrom(65536)
            except (BlockingIOError, OSError):
                return
            for m in self.peer.feed(data):
                self.on_message(self.peer, m)

    def close(self):
        try:
            self.selector.unregister(self.sock)
        except (KeyError, ValueError):
            pass
        self.peer.closed = True
        self.sock.close()
