"""flyaq.sitl: ArduCopter-compatible simulated multicopters for software-in-the-loop runs (paper, section 5).

ArduPilot's SITL binary is not available to flyaq, so this package provides vehicles that real MAVLink clients
(pymavlink, DroneKit, MAVProxy) cannot tell from ArduCopter SITL for what flyaq's generated scripts do: one TCP
endpoint per vehicle (``tcp:127.0.0.1:5760 + 10 i``, system id ``1 + i``), heartbeat, parameters, telemetry,
commands, guided mode, missions, fences, RTL/LAND, camera, and a ``speedup`` factor.

Example::

    from flyaq.sitl import Simulator
    with Simulator(3, speedup=10) as sim:
        print(sim.endpoints)

Command line: ``python -m flyaq.sitl --drones 3 --speedup 10 [--gcs udp:127.0.0.1:14550]``.
"""

from .simulator import DEFAULT_HOME, Simulator
from .vehicle import Vehicle, VehicleState

__all__ = ["Simulator", "Vehicle", "VehicleState", "DEFAULT_HOME", "main"]


def main(argv=None, prog="python -m flyaq.sitl"):
    from .__main__ import main as _main
    return _main(argv, prog)
