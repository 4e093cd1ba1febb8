"""``flyaq simulate DIR``: fly a generated plan folder in software-in-the-loop simulation (FLYAQ paper, section 5).

The run starts one simulated ArduCopter per drone at the drone's home (:class:`flyaq.sitl.Simulator`; or connects
to the given MAVLink endpoints, e.g. ArduPilot SITL instances, one per drone in swarm order), the ground station of
the generated runtime (every drone's event queue writes its done messages and reports into it; it sends the
scenario's track messages), and every drone's generated script as its own OS process::

    python DIR/scripts/<id>.py --connect tcp:127.0.0.1:<relay> --swarm DIR/sim/swarm.json --events DIR/sim/<id>.events

The scripts talk to their vehicles through relays (:mod:`flyaq.simulate.link`), so a scenario can cut a link, and
the ground station can bring home a vehicle whose script died. While flying, the run records

* ``DIR/telemetry.csv``: time, drone, latitude, longitude, altitude (m above home), heading, groundspeed, mode,
  armed, battery (% remaining), one row per drone every ``sample`` vehicle seconds;
* ``DIR/events.csv``: time, drone, kind, detail, latitude, longitude, altitude; kinds ``photo`` (a camera action:
  an image or a video start or stop, at the camera's position), ``sent`` and ``received`` (messages), ``state``
  (QBL states the scripts enter, vehicle modes, arming, landing, targets found, script exits), ``failsafe`` (a
  script's failsafe, a dead script, a fence breach);

both flushed row by row, every time on the vehicle clock in seconds (the simulator's clock, which runs ``speedup``
times faster than the wall clock; an external vehicle's ``time_boot_ms``). Scripts, their failsafes and the ground
station all measure on that clock, so a run at 20x behaves as the same run at 1x. Run files (the run's swarm file
with fresh loopback ports, event queues, script logs) go to ``DIR/sim/``.

One run per plan folder at a time (``flock`` on ``DIR/.flyaq-simulate.lock``). Every child is ended in all cases:
SIGINT, SIGTERM or SIGHUP sends SIGTERM to every script (each retraces its route home and lands), waits for the
vehicles to land, then stops them, and the result carries the signal (the CLI exits 130, 143 or 129); a second
signal stops at once; a SIGKILL ends the scripts through their parent-death signal. A script that dies has its
vehicle commanded to SmartRTL (the path it flew, backwards), and the drones waiting for its messages are told it is
lost (:mod:`flyaq.simulate.lost`). The result is 0 when every drone landed disarmed and its script exited 0.

The run's parts: :mod:`.startup` (reading the plan, starting vehicles, the run folder, the ground station),
:mod:`.commonstart` (one mission start on the vehicle clock for every script, once all are ready),
:mod:`.observe` (samples, events, the console), :mod:`.ground` (scenario, dead scripts, lost drones),
:mod:`.records` (the CSV columns, the per-drone state, the result); this module starts the scripts, runs the loop
and ends every child.

Example::

    result = simulate("public_event-plan", speedup=20)
    result.code, result.vehicle_seconds, result.wall_seconds
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from pathlib import Path

from ..errors import FlyaqError
from ..vehicledata import drone_models
from .commonstart import CommonStart
from .ground import GroundSide
from .lost import drone_lost_policy, messages_by_drone
from .observe import Observer
from .ordered import OrderedRows
from .procs import die_with_parent, lock_plan
from .records import EVENT_COLUMNS, TELEMETRY_COLUMNS, CsvLog, DroneRun, SimulationResult, cell
from .scenario import Scenario, load_scenario
from .startup import StartUp, check_endpoints, read_swarm
from .startup import MIN_WALL_SILENCE_BY_FLAVOR, MIN_WALL_SILENCE_S  # noqa: F401  importable here as before

__all__ = ["simulate", "SimulationResult", "DroneRun", "TELEMETRY_COLUMNS", "EVENT_COLUMNS"]

EVENT_LAG_WALL_S = 0.5  # wall seconds an event waits for later-arriving older ones before it is written
GRACE_S = 10.0  # wall seconds a script gets between SIGTERM and SIGKILL
START_BATCH_PER_CORE = 2  # scripts started at once per core (each imports for about half a CPU second)
START_WAIT_S = 10.0  # wall seconds a batch of scripts gets to connect before the next one starts anyway
LAND_WAIT_S = 900.0  # vehicle seconds to wait for airborne drones after their scripts ended


class _Run(StartUp, CommonStart, Observer, GroundSide):
    """One run of ``simulate``: its settings and state; start-up, observation and ground-side actions come from
    the parts it is made of."""

    def __init__(self, plan_dir, speedup, scenario, connect, timeout, sample, console, live, telemetry_cap_hz):
        self.dir = Path(plan_dir).resolve()
        self.speedup = float(speedup)
        self.connect = list(connect or [])
        self.timeout = float(timeout)
        self.sample = float(sample)
        self.console = console
        self.live = live
        self.swarm, self.drones = read_swarm(self.dir)
        check_endpoints(self.connect, self.drones)
        ids = [d.id for d in self.drones]
        if scenario is None:
            self.scenario = Scenario()
        elif isinstance(scenario, Scenario):
            self.scenario = scenario
        else:
            self.scenario = load_scenario(scenario, ids)
        if self.speedup <= 0:
            raise FlyaqError("--speedup must be > 0")
        if telemetry_cap_hz is None:
            telemetry_cap_hz = max(10.0, min(40.0, 120.0 / len(self.drones)))
        self.telemetry_cap_hz = telemetry_cap_hz
        self.by_id = {d.id: d for d in self.drones}
        self.sim = None
        self.relays = None
        self.gs = None
        self.sim_events = deque()
        self.stop_requested = 0
        self.problems = []
        self.faults = sorted(self.scenario.faults, key=lambda f: f.time)
        self.messages = list(self.scenario.messages)
        self.links_down = []  # (until, drone)
        self.gs_seen = 0
        self.policy = drone_lost_policy(self.dir)  # the mission's onDroneLost, for the ground station
        self.sends = messages_by_drone(self.dir)  # drone name -> the done messages it sends
        self.models = drone_models(self.dir)  # drone name -> its model's parameters (reserve, battery)

    def now(self, drone=None):
        """The vehicle clock in seconds: the simulator's, else the latest ``time_boot`` of ``drone``'s link (or
        of any link) run on at the external speed-up, else wall seconds since the start."""
        if self.sim is not None:
            return self.sim.clock.now
        links = [drone.link] if drone is not None else [d.link for d in self.drones]
        best = None
        for link in links:
            tb = link.time_boot if link is not None else None
            if tb is not None:
                t = tb[0] + (time.monotonic() - tb[1]) * self.speedup_external
                best = t if best is None else max(best, t)
        return best if best is not None else time.monotonic() - self.wall0

    def start_scripts(self):
        """Start the scripts, a batch of START_BATCH_PER_CORE per core at a time (see _start_due_scripts)."""
        from ..background import usable_cores

        self._to_start = list(self.drones)
        self._batch = max(2, START_BATCH_PER_CORE * usable_cores())
        self._batch_started = None
        self._start_due_scripts()

    def _start_due_scripts(self):
        # A script spends about half a second of CPU importing before it connects. Fifty of them started at once
        # keep both cores busy for seconds, and the ones already connected then read no HEARTBEAT for longer than
        # their heartbeat-loss timeout (on the vehicle clock, which does not wait): measured, 16 of 50 scripts at
        # 5x failed safe before take-off. The next batch starts once every started script is connected (or has
        # ended), or after START_WAIT_S; a mission's messages wait for late drones as for slow ones.
        if not self._to_start or self.stop_requested:
            return
        if self._batch_started is not None:
            waiting = [d for d in self.drones if d.proc is not None and d.code is None and not d.link.connected
                       and d.proc.poll() is None]
            if waiting and time.monotonic() - self._batch_started < START_WAIT_S:
                return
        batch, self._to_start = self._to_start[:self._batch], self._to_start[self._batch:]
        for d in batch:
            argv = [sys.executable, str(d.script), "--connect", d.link.endpoint, "--swarm", str(self.run_swarm),
                    "--events", str(d.events_path)]
            with open(d.log_path, "wb") as log:
                # own session: a terminal's Ctrl-C reaches simulate only, which lands the drones; parent-death
                # signal: a SIGKILL of simulate ends the scripts too
                d.proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                          cwd=str(self.dir), start_new_session=True,
                                          preexec_fn=self._preexec)
            d.status = "running"
        self._batch_started = time.monotonic()

    def all_down(self):
        """Whether every vehicle is landed and disarmed."""
        return all(not d.armed and d.landed for d in self.drones)

    def loop(self):
        """Sample, drain events, apply the scenario, start and watch the scripts until every script has ended
        and every drone is down (or the timeout, or a second signal); then one final sample."""
        live = None
        self.live_active = False
        if self.live and self.console is not None:
            from rich.live import Live

            live = Live(self.table(0.0), console=self.console, refresh_per_second=4, transient=False)
            live.start()
            self.live_active = True
        next_sample = 0.0
        next_display = 0.0
        scripts_done_at = None
        interrupted_at = None
        period_wall = self.sample / (self.speedup if self.sim is not None else 1.0)
        try:
            while True:
                t = self.now()
                if self.sim is None:
                    self._sample_links()
                elif t >= next_sample:
                    self._sample_sim()
                    next_sample = t + self.sample
                if self.sim is not None:
                    self._drain_sim_events()
                self._drain_script_events()
                self._drain_ground()
                self._scenario(t)
                self._start_due_scripts()
                self._poll_scripts(t)
                self.hand_out_start()
                self.next_breakpoint()  # the clock stops at the next scenario time (flyaq.simulate.ground)
                if self.stop_requested and interrupted_at is None:
                    interrupted_at = t
                    self.problems.append(f"interrupted ({signal.Signals(self.signal).name})")
                    self.say(f"t={t:7.1f}s interrupted by {signal.Signals(self.signal).name}: SIGTERM to the "
                             "scripts (they retrace their route home and land)")
                    self.terminate_scripts()
                    self.kill_deadline = time.monotonic() + GRACE_S
                if self.stop_requested > 1:
                    break
                if t > self.timeout and interrupted_at is None:
                    self.problems.append(f"timeout: mission not over after {self.timeout:g} s")
                    self.say(f"t={t:7.1f}s timeout: SIGTERM to the scripts (they return to launch)")
                    self.stop_requested = 1
                    interrupted_at = t
                    self.terminate_scripts()
                    self.kill_deadline = time.monotonic() + GRACE_S
                if interrupted_at is not None and time.monotonic() > self.kill_deadline:
                    self.terminate_scripts(signal.SIGKILL)
                running = [d for d in self.drones if d.code is None]
                if not running:
                    if scripts_done_at is None:
                        scripts_done_at = t
                    if self.all_down() or t - scripts_done_at > LAND_WAIT_S:
                        break
                if live is not None and time.monotonic() >= next_display:
                    live.update(self.table(t))
                    next_display = time.monotonic() + 0.25
                self.telemetry.flush()
                self.event_rows.release(t)
                time.sleep(max(0.005, min(period_wall, 0.05)))
            # a final sample: the state every drone ends in
            self._drain_script_events()
            if self.sim is not None:
                self._drain_sim_events()
                self._sample_sim()
            else:
                self._sample_links()
            self._drain_ground()
        finally:
            if live is not None:
                live.update(self.table(self.now()))
                live.stop()
                self.live_active = False

    def run(self):
        """The whole run under the plan folder's lock, signals caught: start-up, the loop, every child ended;
        the result names every problem found."""
        self.wall0 = time.monotonic()
        self.log_lines = []
        self.live_active = False
        self.speedup_external = 1.0
        self.kill_deadline = math.inf
        self.telemetry = self.events = self.event_rows = None
        self.signal = None
        self._preexec = die_with_parent()
        from ..planfolder import csv_stamp, plan_digest

        digest = plan_digest(self.dir)  # a broken manifest is refused before anything is written
        stamp = csv_stamp(digest) if digest else None
        lock = lock_plan(self.dir)  # a second run of this folder is refused here, before it touches a file
        old = {}
        if threading.current_thread() is threading.main_thread():
            def on_signal(signum, frame):
                if self.signal is None:
                    self.signal = signum
                self.stop_requested += 1

            for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                old[s] = signal.signal(s, on_signal)
        try:
            self.start_vehicles()
            self.prepare()
            self.telemetry = CsvLog(self.dir / "telemetry.csv", TELEMETRY_COLUMNS, stamp)
            self.events = CsvLog(self.dir / "events.csv", EVENT_COLUMNS, stamp)
            lag = max(1.0, EVENT_LAG_WALL_S * (self.speedup if self.sim is not None else 1.0))
            self.event_rows = OrderedRows(self.events, lag, fmt=lambda t: cell(t, 3))
            self.start_ground()
            self.wall0 = time.monotonic()
            t_start = self.now()
            self.start_scripts()
            self.loop()
            t_end = self.now()
            wall = time.monotonic() - self.wall0
        finally:
            try:
                self.shutdown()
            finally:
                for s, h in old.items():
                    signal.signal(s, h)
                lock.close()
        for d in self.drones:
            if d.code != 0 and not any(p.startswith(d.name + ":") for p in self.problems):
                self.problems.append(f"{d.name}: script exited with status {d.code}")
            if d.armed or not d.landed:
                self.problems.append(f"{d.name}: did not land (mode {d.mode}, {d.alt:.1f} m)")
        code = 0 if not self.problems else 1
        return SimulationResult(code, self.drones, t_end - t_start, wall, self.dir / "telemetry.csv",
                                self.dir / "events.csv", list(self.problems), self.signal)

    def shutdown(self):
        """End every child: SIGTERM, a grace period, SIGKILL; then the ground station, relays, simulator and
        files, each closed even when another fails."""
        if self.sim is not None:  # no scenario time holds the clock any more: the scripts land on it
            self.sim.break_at(None)
        # every child ends: SIGTERM, a grace period, SIGKILL
        live = [d for d in self.drones if d.proc is not None and d.proc.poll() is None]
        for d in live:
            try:
                d.proc.terminate()
            except OSError:
                pass
        deadline = time.monotonic() + GRACE_S
        for d in live:
            try:
                d.proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                d.proc.kill()
                d.proc.wait(timeout=5)
        for d in self.drones:
            if d.proc is not None and d.code is None:
                d.code = d.proc.returncode
                d.status = f"exit {d.code}"
        for closer in (lambda: self.gs and self.gs.stop(), lambda: self.relays and self.relays.stop(),
                       lambda: self.sim and self.sim.stop(), lambda: self.telemetry and self.telemetry.close(),
                       lambda: self.event_rows and self.event_rows.close(),
                       lambda: self.events and self.events.close()):
            try:
                closer()
            except Exception:
                pass


def simulate(plan_dir, speedup=20.0, scenario=None, connect=(), timeout=3600.0, *, sample=0.5, console=None,
             live=None, telemetry_cap_hz=None) -> SimulationResult:
    """Fly ``plan_dir`` (a ``flyaq transform`` output) in simulation; see the module docstring.

    ``scenario``: a path or a :class:`Scenario`; ``connect``: one MAVLink TCP endpoint per drone (external
    vehicles) or empty for the built-in simulator; ``timeout``: vehicle seconds before the scripts are told to
    return; ``live``: show the rich Live table (default: when ``console`` is a terminal)."""
    if live is None:
        live = console is not None and console.is_terminal
    run = _Run(plan_dir, speedup, scenario, connect, timeout, sample, console, live, telemetry_cap_hz)
    return run.run()
