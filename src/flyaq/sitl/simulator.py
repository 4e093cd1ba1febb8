"""Run N simulated ArduCopters in one process, each on its own MAVLink TCP endpoint as ArduPilot SITL instances are
(``tcp:127.0.0.1:5760``, ``5770``, ...), optionally also streaming to a ground-station UDP address.

One thread runs a ``selectors`` loop for every socket and steps the physics of every vehicle at a fixed rate on the
shared vehicle clock, which runs ``speedup`` times faster than wall time. Reading ``vehicles[i].state`` and
``events`` from other threads is safe.

Example::

    with Simulator(2, speedup=5, port_base=0) as sim:
        sim.endpoints            # ['tcp:127.0.0.1:40123', 'tcp:127.0.0.1:40125']
        sim.add_target("person", 149.1653, -35.3632)
        sim.vehicles[0].state.mode
"""

import math
import selectors
import socket
import threading
import time

from .clock import SimClock
from .link import TcpEndpoint, UdpGcs, parse_endpoint
from .lockstep import LOCKSTEP_NOTICE_WALL_S
from .physics import offset_to_latlon
from .vehicle import Vehicle

__all__ = ["Simulator", "DEFAULT_HOME"]

DEFAULT_HOME = (-35.363261, 149.165230, 584.0)  # ArduPilot SITL's default location (CMAC, Canberra)
SPACING_M = 5.0  # default homes of a swarm: a line eastwards, 5 m apart, so vehicles do not start inside each other


class Simulator:
    """N ArduCopter-compatible vehicles; ``homes`` is a count or a list of (lat, lon[, alt])."""

    def __init__(self, homes=1, speedup=1.0, port_base=5760, gcs=None, host="127.0.0.1", *, physics_hz=20.0,
                 ekf_delay=2.0, telemetry_cap_hz=10.0, params=None, on_event=None):
        if isinstance(homes, int):
            if homes < 1:
                raise ValueError("need at least one vehicle")
            homes = [(*offset_to_latlon(DEFAULT_HOME[0], DEFAULT_HOME[1], 0.0, SPACING_M * i), DEFAULT_HOME[2])
                     for i in range(homes)]
        homes = [tuple(float(x) for x in h) for h in homes]
        for h in homes:
            if len(h) not in (2, 3) or not (-90 <= h[0] <= 90 and -180 <= h[1] <= 180):
                raise ValueError(f"bad home {h!r}: expected (lat, lon[, alt])")
        self.homes = [h if len(h) == 3 else (h[0], h[1], 0.0) for h in homes]
        self.speedup = float(speedup)
        self.port_base = int(port_base)
        self.host = host
        self.gcs_address = parse_endpoint(gcs) if gcs else None
        self.clock = SimClock(speedup=self.speedup, step=1.0 / float(physics_hz))
        self.lock = threading.RLock()
        self._events = []
        self._events_lock = threading.Lock()
        self._on_event = on_event
        self._targets = []
        self.vehicles = [
            Vehicle(i + 1, h, self.clock, targets=self._targets, emit=self._record, lock=self.lock,
                    ekf_delay=ekf_delay, telemetry_cap_hz=telemetry_cap_hz,
                    params=params[i] if isinstance(params, (list, tuple)) else params)
            for i, h in enumerate(self.homes)]
        self.selector = None
        self.tcp = []
        self.gcs = None
        self._thread = None
        self._stop = threading.Event()
        self._wake_r = self._wake_w = None
        self.iterations = 0
        self.started_wall = None
        # the ground station holds the clock while it hands every script the common mission start (hold_clock)
        self.ground_hold = False
        self.breakpoint = None  # vehicle seconds where the clock stops until moved (break_at): a scenario's time
        self.breakpoint_ticks = None  # the same as a tick count

    # ------------------------------------------------------------------ public API
    @property
    def endpoints(self):
        return [ep.endpoint for ep in self.tcp]

    @property
    def events(self):
        """A copy of every event so far: dicts with 'type' (photo, found, mode, arm, landed, fence, ...),
        'sysid', 'time' (vehicle seconds) and type-specific fields."""
        with self._events_lock:
            return list(self._events)

    def add_target(self, name, lon, lat):
        """A search target on the ground at (lon, lat), found by a vehicle whose camera footprint contains it."""
        with self.lock:
            self._targets.append((str(name), float(lat), float(lon)))

    def set_link_down(self, index, down):
        """Vehicle ``index`` (0-based) has its link cut (``down``) or restored by a fault outside the simulator
        (a relay): a cut link does not hold the lock-step clock (see Vehicle.set_link_down)."""
        with self.lock:
            self.vehicles[index].set_link_down(down)

    def hold_clock(self, on):
        """Hold the swarm's clock (``on``) or let it run: ``flyaq simulate`` holds it while every script learns the
        vehicle time of the common mission start, so that none can begin after it (the held swarm sends its
        SYSTEM_TIME notices, as for a lock-step hold)."""
        with self.lock:
            self.ground_hold = bool(on)

    def break_at(self, seconds):
        """Stop the swarm's clock when it reaches vehicle time ``seconds`` (None: run on), until the next call:
        ``flyaq simulate`` applies a scenario's fault or message at that very vehicle time, not at whenever its
        loop (on wall time) next looks at the clock. A time already past holds the clock where it is."""
        with self.lock:
            self.breakpoint = None if seconds is None else float(seconds)
            self.breakpoint_ticks = None if seconds is None else \
                int(math.ceil(float(seconds) / self.clock.step - 1e-9))

    def _held(self):
        """Whether the clock must not step now: a ground hold, a breakpoint reached, or a lock-step client."""
        bp = self.breakpoint_ticks
        return self.ground_hold or (bp is not None and self.clock.ticks >= bp) or \
            any(v.lockstep_holds() for v in self.vehicles)

    def client_ended(self, index):
        """The script of vehicle ``index`` (0-based) has ended (its process exited): the lock step no longer
        waits for it, even while a relay keeps its link open (see Vehicle.lockstep_client_ended)."""
        with self.lock:
            self.vehicles[index].lockstep_client_ended()

    @property
    def real_time_factor(self):
        """Vehicle seconds per wall second achieved since start (equals ``speedup`` when keeping up)."""
        if self.started_wall is None:
            return 0.0
        wall = time.monotonic() - self.started_wall
        return self.clock.now / wall if wall > 0 else 0.0

    def start(self):
        if self._thread is not None:
            return self
        self.selector = selectors.DefaultSelector()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self.selector.register(self._wake_r, selectors.EVENT_READ, self._drain_wake)
        try:
            for i, v in enumerate(self.vehicles):
                port = 0 if self.port_base == 0 else self.port_base + 10 * i
                self.tcp.append(TcpEndpoint(self.host, port, self.selector,
                                            on_message=lambda peer, m, v=v: v.handle(peer, m),
                                            on_accept=v.attach))
            if self.gcs_address is not None:
                self.gcs = UdpGcs(self.host, self.gcs_address, self.selector, self._gcs_message)
                for v in self.vehicles:
                    v.attach(self.gcs.peer)
        except OSError:
            self._close_sockets()
            raise
        self._stop.clear()
        self.clock.start()
        self.started_wall = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="flyaq-sitl", daemon=True)
        self._thread.start()
        return self

    def stop(self):
        if self._thread is None:
            return
        self._stop.set()
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass
        self._thread.join(timeout=5.0)
        self._thread = None
        self._close_sockets()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def wait_until(self, predicate, timeout):
        """Poll ``predicate()`` (wall ``timeout`` seconds); True if it became true."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(0.02)
        return bool(predicate())

    # ------------------------------------------------------------------ internals
    def _record(self, event):
        with self._events_lock:
            self._events.append(event)
        if self._on_event is not None:
            try:
                self._on_event(event)
            except Exception:  # a user callback must not stop the simulation
                pass

    def _gcs_message(self, peer, m):
        for v in self.vehicles:  # each vehicle filters on target_system (0 = broadcast)
            v.handle(peer, m)

    def _drain_wake(self):
        try:
            self._wake_r.recv(64)
        except OSError:
            pass

    def _run(self):
        clock = self.clock
        dt = clock.step
        # Catch up at most 0.5 s of wall time at once (a host that is briefly busy elsewhere costs nothing);
        # beyond that the clock re-anchors and the achieved speed-up drops, as SITL's does under load.
        max_steps = max(1, int(math.ceil(0.5 * clock.speedup / dt)))
        prune_at = 0
        held = False
        notice_at = None  # wall time of the next SYSTEM_TIME notice while the swarm is held (lockstep module)
        while not self._stop.is_set():
            # held: a client in lock step has not acted on its last position sample; its answer wakes the select
            timeout = 0.05 if held else min(max(clock.wall_of_next_step() - time.monotonic(), 0.0), 0.05)
            events = self.selector.select(timeout)
            with self.lock:
                for key, _ in events:
                    key.data()
                n = clock.steps_due(max_steps=max_steps)
                held = self._held()
                for i in range(n):
                    if held:
                        clock.hold(n - i)  # the steps not run are not owed later (no burst)
                        break
                    clock.advance()
                    for v in self.vehicles:
                        v.step(dt)
                    # telemetry on the step it falls due, so a client in lock step sees every sample's time
                    for v in self.vehicles:
                        v.telemetry()
                    held = self._held()
                for v in self.vehicles:
                    v.telemetry()
                    v.missions.poll()
                notice_at = self._hold_notices(held, notice_at)
            for ep in self.tcp:
                for p in ep.peers:
                    p.flush()
            if self.gcs is not None:
                self.gcs.peer.flush()
            self.iterations += 1
            if self.iterations >= prune_at:
                prune_at = self.iterations + 50
                with self.lock:
                    for ep, v in zip(self.tcp, self.vehicles):
                        ep.prune()
                        v.peers = [p for p in v.peers if not p.closed]

    def _hold_notices(self, held, notice_at):
        """While the swarm is held longer than LOCKSTEP_NOTICE_WALL_S, every vehicle tells its clients its time,
        which stands still (the scripts' clocks then do not take the silence for a cut link); returns the wall
        time of the next notice, None when not held."""
        if not held:
            return None
        now = time.monotonic()
        if notice_at is None:
            return now + LOCKSTEP_NOTICE_WALL_S
        if now >= notice_at:
            for v in self.vehicles:
                v.send_hold_notice()
            return now + LOCKSTEP_NOTICE_WALL_S
        return notice_at

    @property
    def lockstep_drops(self):
        """Holds that ended without the client's acknowledgement, over every vehicle (see flyaq.sitl.lockstep)."""
        return sum(v.lockstep_drops for v in self.vehicles)

    def _close_sockets(self):
        for ep in self.tcp:
            ep.close()
        self.tcp = []
        if self.gcs is not None:
            self.gcs.close()
            self.gcs = None
        for s in (self._wake_r, self._wake_w):
            if s is not None:
                s.close()
        self._wake_r = self._wake_w = None
        if self.selector is not None:
            self.selector.close()
            self.selector = None
        for v in self.vehicles:
            v.peers = []
