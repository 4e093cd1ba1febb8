"""``python -m flyaq.sitl``: run simulated ArduCopters until SIGINT or SIGTERM.

The stop signals are blocked in every thread from before the simulator starts and taken by the main thread with
``sigwait``: no Python signal handler runs, so none can interrupt the main thread while it holds a lock the
handler needs. (A handler that set a ``threading.Event`` the main thread was waiting on deadlocked when the signal
came while ``Event.wait`` held the event's own lock: ``flyaq sitl`` then never exited after SIGTERM, seen once in
a loaded full test run.) Where ``sigwait`` does not exist the handler only sets a flag.

Example::

    python -m flyaq.sitl --drones 2 --home -35.3632,149.1652,584 --home -35.3633,149.1660 --speedup 5
"""

import argparse
import signal
import sys
import time
from pathlib import Path

from ..errors import FlyaqError

__all__ = ["main", "parse_home", "STOP_SIGNALS"]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _block_stop_signals():
    """Block the stop signals in this thread and every thread it starts from now on; returns the mask to restore
    (None where the platform has no ``pthread_sigmask``)."""
    if not hasattr(signal, "pthread_sigmask") or not hasattr(signal, "sigwait"):
        return None
    return signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)


def _wait_for_stop(blocked):
    """Return once SIGINT or SIGTERM came: taken by ``sigwait`` when blocked, else by a handler that sets a flag
    (no lock taken in it)."""
    if blocked is not None:
        signal.sigwait(STOP_SIGNALS)
        return
    got = []
    old = {s: signal.signal(s, lambda signum, frame: got.append(signum)) for s in STOP_SIGNALS}
    try:
        while not got:
            time.sleep(0.2)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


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
    except (FlyaqError, OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    blocked = _block_stop_signals()  # before the simulator's thread starts: it inherits the mask
    try:
        try:
            sim.start()
        except (OSError, ValueError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        try:
            for v, ep in zip(sim.vehicles, sim.endpoints):
                print(f"vehicle {v.sysid}: {ep} home {v.origin[0]:.7f},{v.origin[1]:.7f},{v.origin[2]:.1f}",
                      flush=True)
            if args.gcs:
                print(f"ground station: {args.gcs}", flush=True)
            print(f"speedup {args.speedup:g}; Ctrl-C to stop", flush=True)
            _wait_for_stop(blocked)
        finally:
            sim.stop()
    finally:
        if blocked is not None:
            while set(signal.sigpending()) & set(STOP_SIGNALS):  # a second Ctrl-C while stopping: taken, not
                signal.sigwait(STOP_SIGNALS)                      # raised once the mask is restored
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    return 0


if __name__ == "__main__":
    sys.exit(main())
