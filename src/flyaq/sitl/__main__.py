"""``python -m flyaq.sitl``: run simulated ArduCopters until SIGINT or SIGTERM.

Example::

    python -m flyaq.sitl --drones 2 --home -35.3632,149.1652,584 --home -35.3633,149.1660 --speedup 5
"""

import argparse
import signal
import sys
import threading
from pathlib import Path

from ..errors import FlyaqError

__all__ = ["main", "parse_home"]


def parse_home(text):
    try:
        parts = [float(x) for x in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) not in (2, 3) or not (-90 <= parts[0] <= 90 and -180 <= parts[1] <= 180):
        raise FlyaqError(f"--home {text!r}: expected LAT,LON[,ALT] in degrees and metres")
    return tuple(parts)


def build_parser(prog="python -m flyaq.sitl"):
    p = argparse.ArgumentParser(prog=prog, description="Simulated ArduCopter vehicles (MAVLink "
                                "TCP endpoints tcp:HOST:PORT_BASE+10*i, system ids 1..N).")
    p.add_argument("--drones", "-n", type=int, default=None, help="number of vehicles (default: one per --home, "
                   "or 1)")
    p.add_argument("--home", action="append", default=[], metavar="LAT,LON[,ALT]",
                   help="home of the next vehicle (repeat); missing homes are placed 5 m apart eastwards")
    p.add_argument("--speedup", type=float, default=1.0, help="vehicle clock / wall clock (default 1)")
    p.add_argument("--port-base", type=int, default=5760, help="TCP port of vehicle 1 (default 5760; 0 = any)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--gcs", default=None, metavar="udp:HOST:PORT",
                   help="also stream all telemetry to this ground station and accept its commands")
    p.add_argument("--physics-hz", type=float, default=20.0, help="physics steps per vehicle second (default 20)")
    p.add_argument("--extension", action="append", default=[], metavar="DIR",
                   help="extension folder, as every flyaq command takes; loaded and checked (a broken one is an "
                        "error), though vehicles read no mission")
    return p


def main(argv=None, prog="python -m flyaq.sitl"):
    from .simulator import DEFAULT_HOME, Simulator
    from .physics import offset_to_latlon
    args = build_parser(prog).parse_args(argv)
    try:
        if args.extension:
            from ..workspace import Workspace

            Workspace(extension_dirs=[Path(e) for e in args.extension])
        homes = [parse_home(h) for h in args.home]
        n = args.drones if args.drones is not None else max(len(homes), 1)
        if n < 1:
            raise FlyaqError("--drones must be at least 1")
        if len(homes) > n:
            raise FlyaqError(f"{len(homes)} --home given for {n} drones")
        base = homes[-1] if homes else DEFAULT_HOME
        first = 1 if homes else 0  # the default home itself is vehicle 1's; a given home is already used
        for k in range(n - len(homes)):
            homes.append((*offset_to_latlon(base[0], base[1], 0.0, 5.0 * (first + k)),
                          base[2] if len(base) > 2 else 0.0))
        if args.speedup <= 0:
            raise FlyaqError("--speedup must be > 0")
        if not 0 <= args.port_base <= 65535 - 10 * (n - 1):
            raise FlyaqError(f"--port-base {args.port_base}: ports must fit below 65536")
        sim = Simulator(homes, speedup=args.speedup, port_base=args.port_base, gcs=args.gcs, host=args.host,
                        physics_hz=args.physics_hz)
        sim.start()
    except FlyaqError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    done = threading.Event()

    def _quit(signum, frame):
        done.set()

    old = {s: signal.signal(s, _quit) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for v, ep in zip(sim.vehicles, sim.endpoints):
            print(f"vehicle {v.sysid}: {ep} home {v.origin[0]:.7f},{v.origin[1]:.7f},{v.origin[2]:.1f}", flush=True)
        if args.gcs:
            print(f"ground station: {args.gcs}", flush=True)
        print(f"speedup {args.speedup:g}; Ctrl-C to stop", flush=True)
        while not done.wait(0.5):
            pass
    finally:
        sim.stop()
        for s, h in old.items():
            signal.signal(s, h)
    return 0


if __name__ == "__main__":
    sys.exit(main())
