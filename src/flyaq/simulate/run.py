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
  an image or a video start or stop, at the camera's position), ``sent`` and ``received`` (messages), ``state`` (QBL states the scripts enter, vehicle modes, arming,
  landing, targets found, script exits), ``failsafe`` (a script's failsafe, a dead script, a fence breach);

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

Example::

    result = simulate("public_event-plan", speedup=20)
    result.code, result.vehicle_seconds, result.wall_seconds
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import FlyaqError
from ..escaping import visible_controls
from ..vehicledata import add_vehicle_data, battery_params, drone_models
from .link import Relays, parse_tcp
from .lost import drone_lost_policy, messages_by_drone
from .ordered import OrderedRows
from .procs import EXIT_FOR_SIGNAL, die_with_parent, lock_plan
from .scenario import Scenario, load_scenario

__all__ = ["simulate", "SimulationResult", "DroneRun", "TELEMETRY_COLUMNS", "EVENT_COLUMNS"]

TELEMETRY_COLUMNS = ("time", "drone", "latitude", "longitude", "altitude", "heading", "groundspeed", "mode", "armed",
                     "battery")
EVENT_COLUMNS = ("time", "drone", "kind", "detail", "latitude", "longitude", "altitude")
MODE_NAMES = {0: "STABILIZE", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL", 9: "LAND", 17: "BRAKE",
              21: "SMART_RTL"}
EVENT_LAG_WALL_S = 0.5  # wall seconds an event waits for later-arriving older ones before it is written
GRACE_S = 10.0  # wall seconds a script gets between SIGTERM and SIGKILL
START_BATCH_PER_CORE = 2  # scripts started at once per core (each imports for about half a CPU second)
START_WAIT_S = 10.0  # wall seconds a batch of scripts gets to connect before the next one starts anyway
LAND_WAIT_S = 900.0  # vehicle seconds to wait for airborne drones after their scripts ended


@dataclass
class DroneRun:
    id: str
    name: str
    index: int
    home: tuple  # (lat, lon)
    script: Path
    sysid: int
    proc: object = None
    code: int | None = None
    status: str = "starting"
    state: str = "-"
    photos: int = 0
    mode: str = "-"
    alt: float = 0.0
    battery: float = math.nan
    armed: bool = False
    landed: bool = True
    flew: bool = False
    link: object = None
    events_path: Path = None
    events_pos: int = 0
    log_path: Path = None
    rtl_sent_at: float | None = None
    killed: bool = False
    lost: bool = False  # the ground station declared it lost to the drones waiting for it


@dataclass
class SimulationResult:
    code: int
    drones: list
    vehicle_seconds: float
    wall_seconds: float
    telemetry: Path
    events: Path
    problems: list = field(default_factory=list)
    signal: int | None = None  # the signal (SIGINT, SIGTERM, SIGHUP) that interrupted the run

    @property
    def exit_status(self):
        """What ``flyaq simulate`` exits with: 128 + the signal when interrupted (as shells expect), else code."""
        return EXIT_FOR_SIGNAL.get(self.signal, 128 + self.signal) if self.signal else self.code

    @property
    def real_time_factor(self):
        return self.vehicle_seconds / self.wall_seconds if self.wall_seconds > 0 else 0.0


def _free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _runtime():
    from flyaq.generators.runtime import flyaq_runtime

    return flyaq_runtime


class _Csv:
    def __init__(self, path, columns, stamp=None):
        self.path = path
        self.fh = open(path, "w", newline="", encoding="utf-8")
        if stamp:  # the plan the rows belong to (flyaq.planfolder.csv_stamp)
            self.fh.write(stamp)
        self.w = csv.writer(self.fh)
        self.w.writerow(columns)
        self.fh.flush()
        self.lock = threading.Lock()

    def row(self, values):
        with self.lock:
            if self.fh is not None:
                self.w.writerow(values)

    def flush(self):
        with self.lock:
            if self.fh is not None:
                self.fh.flush()

    def close(self):
        with self.lock:
            if self.fh is not None:
                self.fh.close()
                self.fh = None


def _fmt(x, nd):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return f"{x:.{nd}f}"


MIN_WALL_SILENCE_S = 0.5  # the shortest wall-clock silence of a simulated vehicle a script takes as a link loss
# DroneKit parses every message in Python on its own thread: at 40x its listeners were seen 0.6 s of wall time late
# on a quiet machine (a heartbeat loss of 24 s of vehicle time before take-off), so its scripts get a longer floor
MIN_WALL_SILENCE_BY_FLAVOR = {"dronekit": 1.5}


class _Run:
    def __init__(self, plan_dir, speedup, scenario, connect, timeout, sample, console, live, telemetry_cap_hz):
        self.dir = Path(plan_dir).resolve()
        self.speedup = float(speedup)
        self.connect = list(connect or [])
        self.timeout = float(timeout)
        self.sample = float(sample)
        self.console = console
        self.live = live
        swarm_path = self.dir / "swarm.json"
        if not swarm_path.is_file():
            raise FlyaqError(f"{self.dir}: no swarm.json (run flyaq transform first)")
        try:
            self.swarm = json.loads(swarm_path.read_text(encoding="utf-8"))
        except ValueError as exc:
            raise FlyaqError(f"{swarm_path}: not JSON: {exc}") from None
        if not isinstance(self.swarm, dict) or not isinstance(self.swarm.get("drones"), list) \
                or not self.swarm["drones"]:
            raise FlyaqError(f"{swarm_path}: not a flyaq swarm file (no drones)")
        self.drones = []
        for i, d in enumerate(self.swarm["drones"]):
            home = d.get("home") or {}
            script = self.dir / d.get("script", f"scripts/{d['id']}.py")
            if not script.is_file():
                raise FlyaqError(f"drone '{d['id']}': no script {script}")
            if "latitude" not in home or "longitude" not in home:
                raise FlyaqError(f"drone '{d['id']}': swarm.json gives no home")
            self.drones.append(DroneRun(str(d["id"]), str(d.get("name", d["id"])), i,
                                        (float(home["latitude"]), float(home["longitude"])), script,
                                        int(d.get("sysid", i + 1))))
        if self.connect and len(self.connect) != len(self.drones):
            raise FlyaqError(f"--connect given {len(self.connect)} time(s) for {len(self.drones)} drones "
                             f"({', '.join(d.id for d in self.drones)}): one endpoint per drone, in swarm order")
        for ep in self.connect:
            try:
                parse_tcp(ep)
            except ValueError as exc:
                raise FlyaqError(f"--connect: {exc}") from None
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

    # ---------------------------------------------------------------------------------------------- clocks
    def now(self, drone=None):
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

    # ---------------------------------------------------------------------------------------------- output
    def event(self, t, drone, kind, detail, lat=None, lon=None, alt=None):
        # rows wait a moment for older ones still on their way (script event files), then go out in time order
        self.event_rows.add(t, [None, drone, kind, detail, _fmt(lat, 8), _fmt(lon, 8), _fmt(alt, 2)])
        if kind == "failsafe" or detail.startswith("script exited") or detail.startswith("fault"):
            self.say(f"t={t:7.1f}s {drone}: {kind} {detail}")

    def say(self, text):
        if self.console is not None and not self.live_active:
            self.console.print(visible_controls(text), markup=False, highlight=False)
        self.log_lines.append(text)

    # ---------------------------------------------------------------------------------------------- setup
    def prepare(self):
        run = self.dir / "sim"
        if run.exists():
            shutil.rmtree(run)
        (run / "queues").mkdir(parents=True)
        self.run_dir = run
        data = json.loads(json.dumps(self.swarm))
        data["queue_dir"] = "queues"
        data["ground_station"] = dict(data.get("ground_station") or {}, endpoint=f"127.0.0.1:{_free_port()}")
        timeouts = dict(data.get("timeouts") or {})
        timeouts.update(self.scenario.timeouts)
        if not self.connect and "heartbeat_loss_s" not in self.scenario.timeouts:
            # At K times real time, a simulator the operating system leaves unscheduled for 0.15 s of wall time is
            # 6 s of vehicle silence at 40x: the scripts would declare a heartbeat loss the simulation did not
            # have. Their timeout covers at least MIN_WALL_SILENCE_S of wall time (unchanged up to 10x; a scenario
            # that sets heartbeat_loss_s is obeyed as given).
            configured = float(timeouts.get("heartbeat_loss_s", 5.0))
            wall = MIN_WALL_SILENCE_BY_FLAVOR.get(data.get("flavor"), MIN_WALL_SILENCE_S)
            floor = wall * self.speedup
            if floor > configured:
                timeouts["heartbeat_loss_s"] = floor
                self.say(f"heartbeat-loss timeout {floor:g} s of vehicle time (configured {configured:g} s): "
                         f"{wall:g} s of wall time at {self.speedup:g}x")
        data["timeouts"] = timeouts
        data["on_drone_lost"] = self.policy
        add_vehicle_data(data, self.dir)  # a swarm.json generated before the scripts set up their vehicles
        for d, entry in zip(self.drones, data["drones"]):
            entry["endpoint"] = f"127.0.0.1:{_free_port()}"
            entry["connect"] = d.link.endpoint
            d.events_path = run / f"{d.id}.events"
            d.log_path = run / f"{d.id}.log"
        self.run_swarm = run / "swarm.json"
        self.run_swarm.write_text(json.dumps(data, indent=2), encoding="utf-8")

    def start_vehicles(self):
        if self.connect:
            self.speedup_external = 1.0
            eps = [parse_tcp(e) for e in self.connect]
            parse = True
            if self.scenario.targets:
                self.say("note: targets cannot be placed in external vehicles' worlds; ignored")
        else:
            from ..sitl import Simulator

            params = [battery_params(self.models[d.name]) if d.name in self.models else None for d in self.drones]
            self.sim = Simulator([(d.home[0], d.home[1], 0.0) for d in self.drones], speedup=self.speedup,
                                 port_base=0, telemetry_cap_hz=self.telemetry_cap_hz,
                                 on_event=self.sim_events.append, params=params)
            for t in self.scenario.targets:
                self.sim.add_target(t.name, t.longitude, t.latitude)
            self.sim.start()
            eps = [parse_tcp(e) for e in self.sim.endpoints]
            parse = False
        self.relays = Relays().start()
        for d, (host, port) in zip(self.drones, eps):
            try:
                d.link = self.relays.add(host, port, parse=parse)
            except OSError as exc:
                raise FlyaqError(f"drone '{d.id}': cannot connect to its vehicle at {host}:{port}: {exc}") from None

    def start_ground(self):
        rt = _runtime()
        swarm = rt.Swarm.load(str(self.run_swarm))
        self.gs = rt.GroundStation(swarm).start()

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

    # ---------------------------------------------------------------------------------------------- sampling
    def _sample_sim(self):
        t = self.sim.clock.now
        for d, v in zip(self.drones, self.sim.vehicles):
            s = v.state
            d.mode, d.alt, d.battery, d.armed, d.landed = s.mode, s.alt, s.battery_remaining, s.armed, s.landed
            d.flew = d.flew or not s.landed
            self.telemetry.row([_fmt(s.time_boot_s, 3), d.name, _fmt(s.lat, 8), _fmt(s.lon, 8), _fmt(s.alt, 2),
                                _fmt(s.heading, 1), _fmt(s.groundspeed, 2), s.mode, int(s.armed),
                                s.battery_remaining])
        return t

    def _sample_links(self):
        m = mavlink()
        for d in self.drones:
            link = d.link
            hb, pos, st = link.latest("HEARTBEAT"), link.latest("GLOBAL_POSITION_INT"), link.latest("SYS_STATUS")
            t = self.now(d)
            if hb is not None:
                d.mode = MODE_NAMES.get(hb.custom_mode, str(hb.custom_mode))
                d.armed = bool(hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
            if st is not None:
                d.battery = st.battery_remaining
            for p in link.take_photos():
                d.photos += 1
                self.event(t, d.name, "photo", f"image {p.img_idx}", p.lat / 1e7, p.lng / 1e7, p.alt_rel)
            if pos is None:
                continue
            d.alt = pos.relative_alt / 1000.0
            d.landed = d.alt < 0.3 and not d.armed
            d.flew = d.flew or d.alt > 1.0
            hdg = pos.hdg / 100.0 if pos.hdg != 65535 else math.nan
            self.telemetry.row([_fmt(t, 3), d.name, _fmt(pos.lat / 1e7, 8), _fmt(pos.lon / 1e7, 8), _fmt(d.alt, 2),
                                _fmt(hdg, 1), _fmt(math.hypot(pos.vx, pos.vy) / 100.0, 2), d.mode, int(d.armed),
                                "" if st is None else st.battery_remaining])

    def _drain_sim_events(self):
        by_sysid = {i + 1: d for i, d in enumerate(self.drones)}
        while self.sim_events:
            e = self.sim_events.popleft()
            d = by_sysid.get(e.get("sysid"))
            if d is None:
                continue
            kind, t = e.get("type"), e.get("time")
            pos = (e.get("lat"), e.get("lon"), e.get("alt"))
            if kind == "photo":
                d.photos += 1
                self.event(t, d.name, "photo", f"image {e.get('img_idx')}", *pos)
            elif kind == "video":
                # a camera action at a planned point, as the telemetry checker counts them ("photo" kind)
                self.event(t, d.name, "photo", "video start" if e.get("recording") else "video stop", *pos)
            elif kind == "mode":
                self.event(t, d.name, "state", f"vehicle mode {e.get('mode')} (was {e.get('previous')})")
            elif kind == "arm":
                self.event(t, d.name, "state", "vehicle armed" if e.get("armed") else
                           f"vehicle disarmed ({e.get('reason', '')})")
            elif kind == "landed":
                left = e.get("remaining")
                self.event(t, d.name, "state", "vehicle landed" if left is None else
                           f"vehicle landed with {100 * left:.1f} % of its battery", *pos)
                self._check_reserve(d, t, left)
            elif kind == "found":
                self.event(t, d.name, "state", f"camera found target {e.get('target')}", *pos)
            elif kind == "fence":
                self.event(t, d.name, "failsafe", f"fence breach {e.get('breach')}: {e.get('action')}", *pos)
            elif kind == "battery_failsafe":
                stage, left = e.get("stage", "low"), e.get("remaining")
                what = f"battery failsafe ({stage}, {100 * left:.1f} % left)" if left is not None else \
                    "battery failsafe"
                self.event(t, d.name, "failsafe", what, *pos)
                self.problems.append(f"{d.name}: {what} at t={t:.1f} s")

    def _check_reserve(self, d, t, left):
        """A landing below the drone model's reserve is a violation (the plan promised at least the reserve)."""
        model = self.models.get(d.name)
        if left is None or model is None or left >= model["reserve"]:
            return
        self.problems.append(f"{d.name}: landed at t={t:.1f} s with {100 * left:.1f} % of its battery, below its "
                             f"reserve of {100 * model['reserve']:.0f} %")

    def _drain_script_events(self):
        for d in self.drones:
            p = d.events_path
            try:
                with open(p, "rb") as fh:
                    fh.seek(d.events_pos)
                    data = fh.read()
            except OSError:
                continue
            end = data.rfind(b"\n")
            if end < 0:
                continue
            d.events_pos += end + 1
            for line in data[:end].split(b"\n"):
                try:
                    rec = json.loads(line)
                except ValueError:
                    continue
                t = rec.get("time")
                if t is None:
                    t = self.now(d)
                kind, detail = str(rec.get("kind", "")), str(rec.get("detail", ""))
                if kind == "state" and not detail.startswith(("FAILSAFE", "mission complete")):
                    d.state = detail
                self.event(t, rec.get("drone", d.name), kind, detail, rec.get("latitude"), rec.get("longitude"),
                           rec.get("altitude"))

    def _drain_ground(self):
        hist = self.gs.mailbox.messages()
        for m in hist[self.gs_seen:]:
            self.event(self.now(), "ground", "received", f"{m['kind']} {m['name']} from {m['from']}")
            data = m.get("data") or {}
            d = self.by_id.get(m["from"])
            if m["kind"] == "report" and data.get("failsafe") and d is not None:
                # its failsafe fired: it abandons the mission and will send no more done messages
                self._lose(d, f"failsafe {data.get('failsafe')}")
        self.gs_seen = len(hist)

    def _lose(self, d, why):
        """Tell every drone still flying its mission that ``d`` is lost, with the messages it will never send and
        the mission's policy (flyaq.simulate.lost): the ones waiting for it go on or come home at once."""
        if d.lost:
            return
        d.lost = True
        dests = [o for o in self.drones if o is not d and not o.lost and o.code is None]
        if not dests:
            return
        names = self.sends.get(d.name, [])
        self.gs.send(d.id, drones=[o.id for o in dests], kind="lost",
                     data={"drone": d.name, "policy": self.policy, "messages": names}, timeout=0)
        self.event(self.now(), "ground", "sent", f"lost {d.name} ({why}; {self.policy}) to "
                   f"{','.join(o.id for o in dests)}")

    # ---------------------------------------------------------------------------------------------- scenario
    def _scenario(self, t):
        while self.messages and self.messages[0].time <= t:
            m = self.messages.pop(0)
            dests = m.drones if m.drones is not None else [d.id for d in self.drones]
            if m.kind == "found":
                self.gs.declare_found(m.target, drones=dests, timeout=0)
                detail = f"found {m.target} to {','.join(dests)}"
            else:
                self.gs.send_track(m.name, drones=dests, timeout=0)
                detail = f"ground {m.name} to {','.join(dests)}"
            self.event(t, "ground", "sent", detail)
        while self.faults and self.faults[0].time <= t:
            f = self.faults.pop(0)
            d = self.by_id[f.drone]
            if f.kind == "kill":
                if d.proc is not None and d.proc.poll() is None:
                    d.killed = True
                    d.proc.kill()
                self.event(t, d.name, "state", "fault: script killed (SIGKILL)")
            else:
                self._set_link_down(d, True)
                self.links_down.append((t + f.duration, d))
                self.event(t, d.name, "state", f"fault: link down for {f.duration:g} s")
        for item in list(self.links_down):
            until, d = item
            if t >= until:
                self._set_link_down(d, False)
                self.links_down.remove(item)
                self.event(t, d.name, "state", "fault: link up")

    def _set_link_down(self, d, down):
        """Cut or restore ``d``'s link at its relay, and tell our simulator (if we run one): a vehicle whose link
        is cut must not hold the clock waiting for lock-step answers that cannot come."""
        d.link.down = down
        if self.sim is not None:
            self.sim.set_link_down(self.drones.index(d), down)

    # ---------------------------------------------------------------------------------------------- processes
    def _poll_scripts(self, t):
        for d in self.drones:
            if d.proc is None or d.code is not None:
                continue
            code = d.proc.poll()
            if code is None:
                continue
            d.code = code
            d.status = f"exit {code}"
            self.event(t, d.name, "state", f"script exited with status {code}")
            if code != 0:
                self._lose(d, f"script exited with status {code}")
            if code not in (0, 3):
                # the ground station notices the dead script: report, and bring the vehicle home itself, along
                # the path it flew (SmartRTL), not RTL's straight line through the zones the plan went around
                self.event(t, d.name, "failsafe", f"ground station: script died (status {code}) in {d.state}; "
                           "SmartRTL commanded")
                self.problems.append(f"{d.name}: script died with status {code}")
                if not d.landed or d.armed:
                    d.link.command_smart_rtl(d.sysid)
                    d.rtl_sent_at = t
        for d in self.drones:  # re-send until the vehicle obeys (the link may be down)
            if d.rtl_sent_at is not None and d.armed and d.mode not in ("SMART_RTL", "LAND") \
                    and t - d.rtl_sent_at > 1.0:
                d.link.command_smart_rtl(d.sysid)
                d.rtl_sent_at = t

    def terminate_scripts(self, sig=signal.SIGTERM):
        for d in self.drones:
            if d.proc is not None and d.proc.poll() is None:
                try:
                    d.proc.send_signal(sig)
                except OSError:
                    pass

    # ---------------------------------------------------------------------------------------------- display
    def table(self, t):
        from rich.table import Table

        from ..escaping import terminal_text

        tab = Table(title=f"flyaq simulate {self.dir.name}: t = {t:,.1f} s (vehicle clock)", expand=False)
        for col in ("drone", "script", "mode", "alt (m)", "state / task", "photos", "battery"):
            tab.add_column(col, justify="right" if col in ("alt (m)", "photos", "battery") else "left",
                           overflow="ellipsis", no_wrap=True, max_width=40 if col == "state / task" else None)
        for d in self.drones:
            # names and states come from the mission (and through the scripts' reports): text, never markup
            tab.add_row(terminal_text(d.name), terminal_text(d.status), terminal_text(d.mode), f"{d.alt:.1f}",
                        terminal_text(d.state), str(d.photos),
                        "-" if not math.isfinite(d.battery) else f"{d.battery:.0f}%")
        return tab

    # ---------------------------------------------------------------------------------------------- main loop
    def all_down(self):
        return all(not d.armed and d.landed for d in self.drones)

    def loop(self):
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
            self.telemetry = _Csv(self.dir / "telemetry.csv", TELEMETRY_COLUMNS, stamp)
            self.events = _Csv(self.dir / "events.csv", EVENT_COLUMNS, stamp)
            lag = max(1.0, EVENT_LAG_WALL_S * (self.speedup if self.sim is not None else 1.0))
            self.event_rows = OrderedRows(self.events, lag, fmt=lambda t: _fmt(t, 3))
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


def mavlink():
    from pymavlink.dialects.v20 import ardupilotmega

    return ardupilotmega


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
