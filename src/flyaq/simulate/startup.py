"""The start-up of a simulated run: the plan folder's swarm file read and checked, the vehicles started (the
built-in simulator, or connections to external ones) behind their relays, the run folder ``DIR/sim/`` with the
run's swarm file (fresh loopback ports, the scenario's timeouts, the heartbeat-loss floor), and the ground station.

Used as a part of :class:`flyaq.simulate.run._Run`, whose constructor sets the attributes these methods read.
"""

from __future__ import annotations

import json
import random
import shutil
import socket
from pathlib import Path

from ..errors import FlyaqError
from ..vehicledata import add_vehicle_data, battery_params
from .link import Relays, parse_tcp
from .records import DroneRun

__all__ = ["read_swarm", "check_endpoints", "StartUp", "MIN_WALL_SILENCE_S", "MIN_WALL_SILENCE_BY_FLAVOR"]

MIN_WALL_SILENCE_S = 0.5  # the shortest wall-clock silence of a simulated vehicle a script takes as a link loss
# DroneKit parses every message in Python on its own thread: at 40x its listeners were seen 0.6 s of wall time late
# on a quiet machine (a heartbeat loss of 24 s of vehicle time before take-off), so its scripts get a longer floor
MIN_WALL_SILENCE_BY_FLAVOR = {"dronekit": 1.5}


def _ephemeral_range():
    """The kernel's range of ports for outgoing connections (Linux; a common default elsewhere)."""
    try:
        lo, hi = (int(v) for v in open("/proc/sys/net/ipv4/ip_local_port_range").read().split())
        return lo, hi
    except (OSError, ValueError):
        return 32768, 60999


def _free_port():
    """A loopback TCP port free now (for the run's ground station and the scripts' endpoints), chosen at random
    below the kernel's ephemeral range: the listener binds it later (in another process), and a port the kernel
    gave out with bind(0) can in the meantime become the local port of some outgoing connection (a script's link
    to its vehicle, another run's), which made a script die with 'Address already in use' in parallel test runs."""
    lo, _ = _ephemeral_range()
    first = max(1024, lo - 12000)
    rng = random.SystemRandom()
    for _ in range(64):
        port = rng.randrange(first, lo)
        s = socket.socket()
        try:
            s.bind(("127.0.0.1", port))
            return port
        except OSError:
            continue
        finally:
            s.close()
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _runtime():
    """The generated scripts' runtime module (its Swarm and GroundStation run the ground side)."""
    from flyaq.generators.runtime import flyaq_runtime

    return flyaq_runtime


def read_swarm(plan_dir: Path):
    """The plan folder's ``swarm.json`` and a :class:`DroneRun` per drone in swarm order; FlyaqError naming the
    file or the drone when it is missing, not JSON, without drones, or a drone has no script or no home."""
    swarm_path = plan_dir / "swarm.json"
    if not swarm_path.is_file():
        raise FlyaqError(f"{plan_dir}: no swarm.json (run flyaq transform first)")
    try:
        swarm = json.loads(swarm_path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise FlyaqError(f"{swarm_path}: not JSON: {exc}") from None
    if not isinstance(swarm, dict) or not isinstance(swarm.get("drones"), list) or not swarm["drones"]:
        raise FlyaqError(f"{swarm_path}: not a flyaq swarm file (no drones)")
    drones = []
    for i, d in enumerate(swarm["drones"]):
        home = d.get("home") or {}
        script = plan_dir / d.get("script", f"scripts/{d['id']}.py")
        if not script.is_file():
            raise FlyaqError(f"drone '{d['id']}': no script {script}")
        if "latitude" not in home or "longitude" not in home:
            raise FlyaqError(f"drone '{d['id']}': swarm.json gives no home")
        drones.append(DroneRun(str(d["id"]), str(d.get("name", d["id"])), i,
                               (float(home["latitude"]), float(home["longitude"])), script, int(d.get("sysid", i + 1))))
    return swarm, drones


def check_endpoints(connect, drones):
    """``--connect``: none, or one valid TCP endpoint per drone (FlyaqError otherwise)."""
    if connect and len(connect) != len(drones):
        raise FlyaqError(f"--connect given {len(connect)} time(s) for {len(drones)} drones "
                         f"({', '.join(d.id for d in drones)}): one endpoint per drone, in swarm order")
    for ep in connect:
        try:
            parse_tcp(ep)
        except ValueError as exc:
            raise FlyaqError(f"--connect: {exc}") from None


class StartUp:
    """The run's start-up steps, in the order :meth:`_Run.run` calls them: vehicles, run folder, ground station."""

    def start_vehicles(self):
        """The built-in simulator with one vehicle per drone at its home (or the ``--connect``
        endpoints), and a relay per vehicle (FlyaqError naming the drone when one cannot be reached)."""
        if self.connect:
            self.speedup_external = 1.0
            eps = [parse_tcp(e) for e in self.connect]
            parse = True
            if self.scenario.targets:
                self.say("note: targets cannot be placed in external vehicles' worlds; ignored")
        else:
            from ..sitl import Simulator
            from ..terrain import plan_terrain

            ground = plan_terrain(self.dir)  # the plan's own ground under every vehicle (None: flat)
            params = [battery_params(self.models[d.name]) if d.name in self.models else None for d in self.drones]
            self.sim = Simulator([(d.home[0], d.home[1], 0.0) for d in self.drones], speedup=self.speedup,
                                 port_base=0, telemetry_cap_hz=self.telemetry_cap_hz,
                                 on_event=self.sim_events.append, params=params)
            for v in self.sim.vehicles if ground is not None else ():
                v.use_terrain(ground)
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

    def prepare(self):
        """A fresh ``DIR/sim/`` with the event queues and the run's swarm file: fresh loopback ports, the
        scenario's timeouts, the heartbeat-loss floor, the mission's lost-drone policy, vehicle data, the
        common mission start."""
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
        # every script waits for one mission start from the ground station (flyaq.simulate.commonstart)
        data["common_start"] = True
        self.start_at, self.started_ids = None, set()
        self.mission_zero = None  # the common start on the run's clock (now()): a scenario's times count from it
        add_vehicle_data(data, self.dir)  # a swarm.json generated before the scripts set up their vehicles
        for d, entry in zip(self.drones, data["drones"]):
            entry["endpoint"] = f"127.0.0.1:{_free_port()}"
            entry["connect"] = d.link.endpoint
            d.events_path = run / f"{d.id}.events"
            d.log_path = run / f"{d.id}.log"
        self.run_swarm = run / "swarm.json"
        self.run_swarm.write_text(json.dumps(data, indent=2), encoding="utf-8")

    def start_ground(self):
        """The runtime's ground station over the run's swarm file."""
        rt = _runtime()
        swarm = rt.Swarm.load(str(self.run_swarm))
        self.gs = rt.GroundStation(swarm).start()
